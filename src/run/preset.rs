//! The quick settle: the one named settle preset of the run configuration — its static criterion and the
//! model switches it needs, defined here only — with its bias against the reference criterion as measured
//! data. `pipelines/paper.toml` and `pipelines/findings.toml` use it (pinned by `tests/presets.rs`); a
//! stored run is recognised as using it by comparing its parsed configuration, never its text.

use super::config::RunConfig;
use crate::sim::Params;
use crate::sim::pack::StaticCriterion;

/// A shift of an observable's ensemble mean, as measured against the reference criterion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeasuredShift {
    /// The observable, as the report names it (`⟨φ_conf⟩`, `⟨Tr Σ⟩`).
    pub observable: &'static str,
    /// Γ of the measurement.
    pub gamma: f64,
    /// Preset minus reference.
    pub shift: f64,
    /// Standard error of the shift (over the seeds of the study).
    pub se: f64,
}

/// How the preset's bias was measured, and what it came to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeasuredBias {
    /// How: against what, in which form.
    pub method: &'static str,
    /// The study: seeds, taps, system.
    pub study: &'static str,
    /// Where it is documented (section of `docs/speed-vs-error.md`).
    pub source: &'static str,
    /// The shifts measured.
    pub shifts: &'static [MeasuredShift],
    /// Upper bound of the φ shift at two standard errors.
    pub phi_bound: f64,
}

/// A settle preset: the static criterion and the model switches that go with it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SettlePreset {
    /// Its name in reports and docs.
    pub name: &'static str,
    /// What it does, in a line.
    pub summary: &'static str,
    /// The static criterion.
    pub criterion: StaticCriterion,
    /// `Params::ballistic`: the whole cell jumps over contact-free flight.
    pub ballistic: bool,
    /// `Params::ballistic_grains`: single grains without neighbours fly on their parabolas.
    pub ballistic_grains: bool,
    /// Its bias against the reference criterion, as measured.
    pub bias: MeasuredBias,
}

/// The quick settle's bias: `tapas levers` as a chain over 36 seeds (docs/speed-vs-error.md).
const QUICK_BIAS: MeasuredBias = MeasuredBias {
    method: "as a chain against the reference criterion",
    study: "36 seeds × 48 taps per Γ, N = 266",
    source: "docs/speed-vs-error.md, “The `paper.toml` settle as a chain, over 36 seeds”",
    shifts: &[
        MeasuredShift {
            observable: "⟨φ_conf⟩",
            gamma: 16.0,
            shift: 0.0006,
            se: 0.0006,
        },
        MeasuredShift {
            observable: "⟨φ_conf⟩",
            gamma: 6.0,
            shift: 0.0004,
            se: 0.0006,
        },
        MeasuredShift {
            observable: "⟨Tr Σ⟩",
            gamma: 16.0,
            shift: -0.18,
            se: 0.20,
        },
        MeasuredShift {
            observable: "⟨Tr Σ⟩",
            gamma: 6.0,
            shift: -0.07,
            se: 0.15,
        },
    ],
    phi_bound: 0.0018,
};

impl SettlePreset {
    /// The quick settle: translational kinetic energy alone below 1e-5, the step 3.5e-4 once the landed
    /// bed's translational energy per grain is below 1e-2, and ballistic flight of the cell and of single
    /// grains — the shortcuts `tapas levers` measured within error of the reference (dt 1e-4, KE 1e-6
    /// translational + rotational).
    pub fn quick() -> SettlePreset {
        SettlePreset {
            name: "quick settle",
            summary: "translational KE < 1e-5, step 3.5e-4 below KE 1e-2, ballistic flight of the cell and of single grains",
            criterion: StaticCriterion {
                include_rotation: false,
                ke_threshold: 1e-5,
                settle_dt: 3.5e-4,
                settle_dt_below: 1e-2,
                ..StaticCriterion::default()
            },
            ballistic: true,
            ballistic_grains: true,
            bias: QUICK_BIAS,
        }
    }

    /// `params` with the preset's model switches (every other parameter as given).
    pub fn model(&self, params: Params) -> Params {
        Params {
            ballistic: self.ballistic,
            ballistic_grains: self.ballistic_grains,
            ..params
        }
    }

    /// Whether `cfg` settles as this preset does (criterion and switches equal; the rest is free).
    pub fn is_used_by(&self, cfg: &RunConfig) -> bool {
        cfg.static_criterion == self.criterion
            && cfg.model.ballistic == self.ballistic
            && cfg.model.ballistic_grains == self.ballistic_grains
    }

    /// The preset a configuration settles with, if any.
    pub fn of(cfg: &RunConfig) -> Option<SettlePreset> {
        [SettlePreset::quick()].into_iter().find(|p| p.is_used_by(cfg))
    }

    /// The measured bias in words: the shifts of each observable with their standard errors, and the
    /// bound on φ.
    pub fn bias_text(&self) -> String {
        let b = &self.bias;
        let signed = |x: f64| {
            if x < 0.0 {
                format!("−{}", -x)
            } else {
                format!("+{x}")
            }
        };
        let mut observables: Vec<&str> = b.shifts.iter().map(|s| s.observable).collect();
        observables.dedup();
        let moves: Vec<String> = observables
            .iter()
            .map(|o| {
                let each: Vec<String> = b
                    .shifts
                    .iter()
                    .filter(|s| s.observable == *o)
                    .map(|s| format!("{} ± {} (Γ = {})", signed(s.shift), s.se, s.gamma))
                    .collect();
                format!("{o} by {}", each.join(" and "))
            })
            .collect();
        format!(
            "Measured {} ({}), it moves {}: not resolved, below {} in φ at two standard errors ({}).",
            b.method,
            b.study,
            moves.join(" and "),
            signed(b.phi_bound),
            b.source
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_quick_settle_is_recognised_by_its_settings_alone() {
        let q = SettlePreset::quick();
        let mut cfg = RunConfig::default();
        assert_eq!(SettlePreset::of(&cfg), None);
        cfg.static_criterion = q.criterion;
        cfg.model = q.model(cfg.model.clone());
        assert_eq!(SettlePreset::of(&cfg), Some(q));
        // Through run.toml and back: the comparison is of parsed values.
        let back = RunConfig::from_toml(&cfg.to_toml(), "test").unwrap();
        assert!(q.is_used_by(&back));
        // Any one part changed is another settle.
        for change in [
            |c: &mut RunConfig| c.static_criterion.ke_threshold = 1e-6,
            |c: &mut RunConfig| c.static_criterion.include_rotation = true,
            |c: &mut RunConfig| c.static_criterion.settle_dt = 0.0,
            |c: &mut RunConfig| c.model.ballistic_grains = false,
        ] {
            let mut other = back.clone();
            change(&mut other);
            assert!(!q.is_used_by(&other));
        }
        // Parameters outside the settle do not matter.
        let mut wider = back.clone();
        wider.model.width = 55.3;
        wider.seed = 9001;
        assert!(q.is_used_by(&wider));
    }

    #[test]
    fn the_bias_reads_as_measured() {
        let t = SettlePreset::quick().bias_text();
        assert_eq!(
            t,
            "Measured as a chain against the reference criterion (36 seeds × 48 taps per Γ, N = 266), it moves \
             ⟨φ_conf⟩ by +0.0006 ± 0.0006 (Γ = 16) and +0.0004 ± 0.0006 (Γ = 6) and ⟨Tr Σ⟩ by −0.18 ± 0.2 (Γ = 16) \
             and −0.07 ± 0.15 (Γ = 6): not resolved, below +0.0018 in φ at two standard errors (docs/speed-vs-error.md, \
             “The `paper.toml` settle as a chain, over 36 seeds”)."
        );
    }
}
