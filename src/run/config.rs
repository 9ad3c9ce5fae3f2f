//! run.toml: the parameters of one realization (model, system size, tap ramp, static criterion, seed),
//! parsed strictly (unknown keys are errors) and validated with errors that name the key.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::sim::Params;
use crate::sim::pack::StaticCriterion;

/// The tap protocol: a descending ramp of Γ, K taps at each (paper Sec. III A).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TapConfig {
    /// Γ values, strictly decreasing.
    pub gammas: Vec<f64>,
    /// Taps per Γ (paper: 200).
    pub taps_per_gamma: u32,
    /// Tap frequency [Hz] (paper: 33).
    pub frequency_hz: f64,
    /// Physical grain diameter [m], which sets the time unit sqrt(d/g) (not given in the paper: 1 mm).
    pub d_phys: f64,
    /// Cap on the steps of a settle after a tap; a tap hitting it is flagged, not kept silently as static.
    pub max_settle_steps: u64,
}

impl Default for TapConfig {
    fn default() -> Self {
        TapConfig {
            gammas: vec![20.0, 15.0, 10.0, 7.0, 5.0],
            taps_per_gamma: 200,
            frequency_hz: 33.0,
            d_phys: 1e-3,
            max_settle_steps: 3_000_000,
        }
    }
}

impl TapConfig {
    /// ω in reduced units: 2π f sqrt(d_phys/g).
    pub fn omega(&self) -> f64 {
        2.0 * std::f64::consts::PI * self.frequency_hz * (self.d_phys / 9.81).sqrt()
    }
    /// Tap amplitude A = Γ g/ω² [d].
    pub fn amplitude(&self, gamma: f64) -> f64 {
        let w = self.omega();
        gamma / (w * w)
    }
}

/// Preparation of the initial pack.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PrepareConfig {
    /// Projected area fraction of the dilute random column.
    pub area_fraction: f64,
    /// Cap on the settling steps of the poured column.
    pub max_settle_steps: u64,
}

impl Default for PrepareConfig {
    fn default() -> Self {
        PrepareConfig {
            area_fraction: crate::sim::pack::DEFAULT_AREA_FRACTION,
            max_settle_steps: 3_000_000,
        }
    }
}

/// Everything one realization needs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RunConfig {
    /// Number of grains N.
    pub n_grains: usize,
    /// Seed of the initial placement (realizations differ only by it).
    pub seed: u64,
    /// Worker threads of the force loop (results do not depend on it).
    pub threads: usize,
    /// Model and contact parameters.
    pub model: Params,
    /// Tap ramp.
    pub tap: TapConfig,
    /// Static criterion.
    #[serde(rename = "static")]
    pub static_criterion: StaticCriterion,
    /// Preparation.
    pub prepare: PrepareConfig,
}

impl Default for RunConfig {
    fn default() -> Self {
        RunConfig {
            n_grains: 546,
            seed: 1,
            threads: 1,
            model: Params::default(),
            tap: TapConfig::default(),
            static_criterion: StaticCriterion::default(),
            prepare: PrepareConfig::default(),
        }
    }
}

/// A run configuration as text, split into the configuration proper and the `tapas_version` a run
/// directory's run.toml records (None for a hand-written configuration).
pub fn split_recorded_version(text: &str) -> (String, Option<String>) {
    let mut version = None;
    let body: Vec<&str> = text
        .lines()
        .filter(|l| match l.strip_prefix("tapas_version") {
            Some(rest) => {
                version = Some(
                    rest.trim_start()
                        .trim_start_matches('=')
                        .trim()
                        .trim_matches('"')
                        .to_string(),
                );
                false
            }
            None => true,
        })
        .collect();
    (body.join("\n"), version)
}

fn bad(name: &str, value: impl ToString, allowed: &str) -> Error {
    Error::Parameter {
        name: name.into(),
        value: value.to_string(),
        allowed: allowed.into(),
    }
}

impl RunConfig {
    /// Parses TOML text; `origin` names the source in errors. Unknown keys are errors naming the key.
    pub fn from_toml(text: &str, origin: &str) -> Result<RunConfig> {
        let cfg: RunConfig = toml::from_str(text).map_err(|e| Error::Format {
            path: origin.into(),
            what: e.to_string().trim_end().to_string(),
        })?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// Parses a run directory's stored run.toml: its recorded `tapas_version` set aside, the rest as
    /// [`RunConfig::from_toml`] reads it.
    pub fn from_recorded(text: &str, origin: &str) -> Result<RunConfig> {
        RunConfig::from_toml(&split_recorded_version(text).0, origin)
    }

    /// The resolved configuration as TOML (every key, defaults included).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).unwrap_or_default()
    }

    /// Nominal height h = int(N/L) (paper Sec. III B).
    pub fn nominal_height(&self) -> u32 {
        crate::io::run_dir::nominal_height(self.n_grains, self.model.width) as u32
    }

    /// Checks ranges; errors name the key as written in run.toml.
    pub fn validate(&self) -> Result<()> {
        self.model.validate().map_err(|e| match e {
            Error::Parameter { name, value, allowed } => Error::Parameter {
                name: format!("model.{name}"),
                value,
                allowed,
            },
            other => other,
        })?;
        if self.n_grains == 0 || self.n_grains > u32::MAX as usize {
            return Err(bad(
                "n_grains",
                self.n_grains,
                "1 ..= 4294967295 (grain ids are UInt32)",
            ));
        }
        if self.threads == 0 {
            return Err(bad("threads", 0, ">= 1"));
        }
        let t = &self.tap;
        if t.gammas.is_empty() {
            return Err(bad("tap.gammas", "[]", "at least one Γ value"));
        }
        for (k, g) in t.gammas.iter().enumerate() {
            if !(g.is_finite() && *g > 0.0) {
                return Err(bad(&format!("tap.gammas[{k}]"), g, "a finite Γ > 0"));
            }
            if k > 0 && *g >= t.gammas[k - 1] {
                return Err(bad(
                    &format!("tap.gammas[{k}]"),
                    g,
                    &format!("< {} (a descending ramp)", t.gammas[k - 1]),
                ));
            }
        }
        if t.taps_per_gamma == 0 {
            return Err(bad("tap.taps_per_gamma", 0, ">= 1"));
        }
        // Tap indices are UInt32, the prepared pack included.
        if t.gammas.len() as u64 * u64::from(t.taps_per_gamma) >= u64::from(u32::MAX) {
            return Err(bad(
                "tap.taps_per_gamma",
                t.taps_per_gamma,
                &format!("< 2^32 / {} (tap indices are UInt32)", t.gammas.len()),
            ));
        }
        if !(t.d_phys.is_finite() && (1e-6..=10.0).contains(&t.d_phys)) {
            return Err(bad("tap.d_phys", t.d_phys, "1e-6 ..= 10 (metres)"));
        }
        if !(t.frequency_hz.is_finite() && t.frequency_hz > 0.0) {
            return Err(bad("tap.frequency_hz", t.frequency_hz, "> 0"));
        }
        // The cycle must be resolved by the step and fit in a run: 100 ..= 1e9 steps.
        let cycle = 2.0 * std::f64::consts::PI / (t.omega() * self.model.dt);
        if !(100.0..=1e9).contains(&cycle) {
            return Err(bad(
                "tap.frequency_hz",
                t.frequency_hz,
                &format!("a cycle of 100 ..= 1e9 steps (this one has {cycle:.3e})"),
            ));
        }
        if t.max_settle_steps == 0 {
            return Err(bad("tap.max_settle_steps", 0, ">= 1"));
        }
        let s = &self.static_criterion;
        if !(s.ke_threshold.is_finite() && s.ke_threshold > 0.0) {
            return Err(bad("static.ke_threshold", s.ke_threshold, "> 0"));
        }
        if s.check_every == 0 {
            return Err(bad("static.check_every", 0, ">= 1"));
        }
        if !(0.0..=1.0).contains(&s.min_support) {
            return Err(bad("static.min_support", s.min_support, "[0, 1]"));
        }
        // The companions of the opt-in accelerations are read only when theirs is on, but a stored run.toml
        // must round-trip exactly whatever is on, so they are finite and non-negative always.
        for (name, v) in [
            ("static.damping_below", s.damping_below),
            ("static.wake_force", s.wake_force),
            ("static.settle_dt_below", s.settle_dt_below),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(bad(name, v, ">= 0 (and > 0 when its acceleration is on)"));
            }
        }
        // An explicit drag is stable for c dt < 2; far below that it does not change the step's accuracy.
        let c_max = 0.1 / self.model.dt;
        if !(s.damping.is_finite() && (0.0..=c_max).contains(&s.damping)) {
            return Err(bad(
                "static.damping",
                s.damping,
                &format!("[0, 0.1/dt = {c_max}]"),
            ));
        }
        if s.damping > 0.0 && !(s.damping_below.is_finite() && s.damping_below > 0.0) {
            return Err(bad(
                "static.damping_below",
                s.damping_below,
                "> 0 when damping > 0",
            ));
        }
        if !(s.sleep_speed.is_finite() && s.sleep_speed >= 0.0) {
            return Err(bad("static.sleep_speed", s.sleep_speed, ">= 0"));
        }
        if s.sleep_speed > 0.0 {
            if s.sleep_steps == 0 {
                return Err(bad("static.sleep_steps", 0, ">= 1 when sleep_speed > 0"));
            }
            if !(s.wake_force.is_finite() && s.wake_force > 0.0) {
                return Err(bad("static.wake_force", s.wake_force, "> 0 when sleep_speed > 0"));
            }
            if s.damping > 0.0 {
                return Err(bad(
                    "static.sleep_speed",
                    s.sleep_speed,
                    "0 when static.damping > 0 (one settle acceleration at a time)",
                ));
            }
        }
        if !(s.settle_dt.is_finite() && s.settle_dt >= 0.0) {
            return Err(bad("static.settle_dt", s.settle_dt, ">= 0"));
        }
        if s.settle_dt > 0.0 {
            // The coarse step must pass the checks of `model.dt` (at least 20 steps per collision).
            let coarse = Params {
                dt: s.settle_dt,
                ..self.model.clone()
            };
            if let Err(Error::Parameter { allowed, .. }) = coarse.validate() {
                return Err(bad("static.settle_dt", s.settle_dt, &allowed));
            }
            if s.damping > 0.1 / s.settle_dt {
                return Err(bad(
                    "static.damping",
                    s.damping,
                    &format!("[0, 0.1/settle_dt = {}]", 0.1 / s.settle_dt),
                ));
            }
            if !(s.settle_dt_below.is_finite() && s.settle_dt_below > 0.0) {
                return Err(bad(
                    "static.settle_dt_below",
                    s.settle_dt_below,
                    "> 0 when settle_dt > 0",
                ));
            }
        }
        if !(s.force_tolerance.is_finite() && s.force_tolerance >= 0.0) {
            return Err(bad("static.force_tolerance", s.force_tolerance, ">= 0 (0 = off)"));
        }
        let p = &self.prepare;
        if !(p.area_fraction > 0.0 && p.area_fraction <= 0.5) {
            return Err(bad("prepare.area_fraction", p.area_fraction, "(0, 0.5]"));
        }
        Ok(())
    }

    /// Total taps stored by a finished run, the prepared pack included.
    pub fn total_taps(&self) -> u32 {
        // Bounded by `validate`; saturating so an unvalidated config cannot overflow.
        (self.tap.gammas.len() as u32)
            .saturating_mul(self.tap.taps_per_gamma)
            .saturating_add(1)
    }
}

/// A commented default run.toml for `tapas init-config`.
pub fn commented_default() -> String {
    let d = RunConfig::default();
    let body = d.to_toml();
    format!(
        "# tapas run configuration: one realization of the tap ramp (reduced units m = g = d = 1).\n\
         # n_grains: N; seed: initial placement; threads: force-loop threads (results do not depend on it).\n\
         # [model]: cell and contact law (paper Sec. II; model = \"quasi2d\" or \"planar\").\n\
         #        Opt-in: ballistic = true jumps contact-free flight of the whole cell in exact parabolic\n\
         #        updates; ballistic_grains = true does so per grain without listed neighbours;\n\
         #        predicted_velocity = true evaluates the contact law with v + (dt/2) a instead of the\n\
         #        half-step velocities (second-order dashpots; not the paper's scheme).\n\
         # [tap]: descending Γ ramp, taps per Γ, tap frequency [Hz], physical diameter d_phys [m] (sets ω),\n\
         #        step cap of a settle (a tap hitting it is flagged in taps.parquet).\n\
         # [static]: static criterion: mean translational KE per grain < ke_threshold at `confirmations`\n\
         #        checks `check_every` steps apart, with the walls carrying >= min_support of the weight; then,\n\
         #        if include_rotation, up to rotation_grace_steps more until translational + rotational KE is\n\
         #        below the threshold too (otherwise the tap is stored with rotation_settled = false).\n\
         #        Opt-in settle acceleration: damping = c > 0 puts a drag -c m v, -c I w on every grain once\n\
         #        the bed has landed and its KE per grain is below damping_below, until the criterion holds;\n\
         #        the criterion must then hold again without the drag (README, speed against error).\n\
         #        Or sleeping grains: sleep_speed = v > 0 freezes a grain whose speed stays below v for\n\
         #        sleep_steps steps once the cell is at rest; it wakes when the force on it exceeds\n\
         #        wake_force [m g]; all are woken and the criterion checked again at the end.\n\
         #        And/or a coarser step: settle_dt = dt' once the bed has landed and its KE per grain is\n\
         #        below settle_dt_below; back at model.dt the criterion must hold again at the end.\n\
         #        force_tolerance = f > 0 tests force balance instead of KE: mean |net force| < f m g.\n\
         # [prepare]: dilute random column and its settle cap.\n\n{body}"
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_round_trip_and_reproduce_the_paper_omega() {
        let d = RunConfig::default();
        let back = RunConfig::from_toml(&commented_default(), "default").unwrap();
        assert_eq!(back, d);
        assert!((d.tap.omega() - 2.0934).abs() < 1e-4);
        assert!((d.tap.amplitude(1.0) - 0.22818).abs() < 1e-5);
        assert_eq!(d.nominal_height(), 20);
    }

    #[test]
    fn errors_name_the_key() {
        let e = RunConfig::from_toml("n_grains = 10\nseeed = 3\n", "run.toml")
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("run.toml: TOML parse error at line 2, column 1"),
            "{e}"
        );
        assert!(e.contains("unknown field `seeed`"), "{e}");
        let e = RunConfig::from_toml("[tap]\ngammas = [5.0, 10.0]\n", "run.toml")
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "parameter `tap.gammas[1]` = 10 is invalid: allowed < 5 (a descending ramp)"
        );
        let e = RunConfig::from_toml("[model]\nmu = -1.0\n", "run.toml")
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "parameter `model.mu` = -1 is invalid: allowed a finite number >= 0"
        );
        let e = RunConfig::from_toml("[model]\nwidht = 3.0\n", "run.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("unknown field `widht`"), "{e}");
    }

    #[test]
    fn a_sleep_rule_needs_its_steps_and_wake_force_and_no_drag() {
        let err = |text: &str| RunConfig::from_toml(text, "run.toml").unwrap_err().to_string();
        assert_eq!(
            err("[static]\nsleep_speed = 1e-3\nwake_force = 0.3\n"),
            "parameter `static.sleep_steps` = 0 is invalid: allowed >= 1 when sleep_speed > 0"
        );
        assert_eq!(
            err("[static]\nsleep_speed = 1e-3\nsleep_steps = 500\n"),
            "parameter `static.wake_force` = 0 is invalid: allowed > 0 when sleep_speed > 0"
        );
        let both = "[static]\nsleep_speed = 1e-3\nsleep_steps = 500\nwake_force = 0.3\n\
                    damping = 5.0\ndamping_below = 1e-3\n";
        assert!(
            err(both).starts_with("parameter `static.sleep_speed`"),
            "{}",
            err(both)
        );
        let ok = "[model]\nballistic_grains = true\n[static]\nsleep_speed = 1e-3\nsleep_steps = 500\nwake_force = 0.3\n";
        let c = RunConfig::from_toml(ok, "run.toml").unwrap();
        assert!(c.model.ballistic_grains);
        assert_eq!(c.static_criterion.sleep_rule().unwrap().steps, 500);
        // The resolved run.toml keeps them, and a default one does not mention them.
        assert_eq!(RunConfig::from_toml(&c.to_toml(), "again").unwrap(), c);
        assert!(!RunConfig::default().to_toml().contains("sleep"));
    }

    #[test]
    fn a_force_balance_criterion_is_named_when_negative_and_kept_when_set() {
        let e = RunConfig::from_toml("[static]\nforce_tolerance = -1e-3\n", "run.toml").unwrap_err();
        assert_eq!(
            e.to_string(),
            "parameter `static.force_tolerance` = -0.001 is invalid: allowed >= 0 (0 = off)"
        );
        let c = RunConfig::from_toml("[static]\nforce_tolerance = 1e-3\n", "run.toml").unwrap();
        assert_eq!(c.static_criterion.force_tolerance, 1e-3);
        assert_eq!(RunConfig::from_toml(&c.to_toml(), "again").unwrap(), c);
        assert!(!RunConfig::default().to_toml().contains("force_tolerance"));
    }

    #[test]
    fn a_coarse_settle_step_obeys_the_step_checks_and_needs_its_threshold() {
        let err = |text: &str| RunConfig::from_toml(text, "run.toml").unwrap_err().to_string();
        assert_eq!(
            err("[static]\nsettle_dt = 2e-4\n"),
            "parameter `static.settle_dt_below` = 0 is invalid: allowed > 0 when settle_dt > 0"
        );
        // 1e-3 resolves a grain–grain collision (t_c = 7.1e-3) in 7 steps: refused like model.dt.
        let e = err("[static]\nsettle_dt = 1e-3\nsettle_dt_below = 1e-3\n");
        assert!(
            e.starts_with("parameter `static.settle_dt` = 0.001 is invalid: allowed <= t_c/20"),
            "{e}"
        );
        assert!(err("[static]\nsettle_dt = -1e-4\n").starts_with("parameter `static.settle_dt`"));
        let ok = "[static]\nsettle_dt = 2e-4\nsettle_dt_below = 1e-3\n";
        let c = RunConfig::from_toml(ok, "run.toml").unwrap();
        assert_eq!(c.static_criterion.settle_dt, 2e-4);
        assert_eq!(RunConfig::from_toml(&c.to_toml(), "again").unwrap(), c);
        assert!(!RunConfig::default().to_toml().contains("settle_dt"));
    }
}
