//! What the levers study compares: the system and ramp (`LeversParams`), the settle variants measured
//! paired and the chain variants measured as separate chains, with their default lists.

use crate::analysis::layer::LayerParams;
use crate::run::preset::SettlePreset;
use crate::sim::pack::StaticCriterion;
use crate::sim::{Model, Params};

/// `params` with predicted velocities at δt 2e-4, the step that halves the cycle, flight and landing.
pub fn predicted_at_2e4(params: Params) -> Params {
    predicted_at(params, 2e-4)
}

/// `params` with predicted velocities at the step `dt` for the whole tap.
pub fn predicted_at(params: Params, dt: f64) -> Params {
    Params {
        dt,
        predicted_velocity: true,
        ..params
    }
}

/// A settle variant (paired lever).
#[derive(Debug, Clone)]
pub struct SettleVariant {
    /// Label in the report.
    pub name: String,
    /// Its static criterion.
    pub criterion: StaticCriterion,
    /// Whether contact-free flight is jumped over (`Params::ballistic`).
    pub ballistic: bool,
    /// Whether grains without neighbours fly on their parabolas unstepped (`Params::ballistic_grains`).
    pub ballistic_grains: bool,
}

/// A chain variant (unpaired lever): model parameters and criterion of a whole chain.
#[derive(Debug, Clone)]
pub struct ChainVariant {
    /// Label in the report.
    pub name: String,
    /// Engine parameters (width is overwritten with the system's).
    pub params: Params,
    /// Static criterion.
    pub criterion: StaticCriterion,
}

/// What `tapas levers` measures.
#[derive(Debug, Clone)]
pub struct LeversParams {
    /// Cell width L.
    pub width: f64,
    /// Nominal height h (N = ceil(h L)).
    pub height: u32,
    /// Γ values, one descending ramp.
    pub gammas: Vec<f64>,
    /// Taps per Γ that are averaged.
    pub taps_per_gamma: u32,
    /// Taps per Γ discarded first (the ramp's memory of the previous Γ).
    pub warmup: u32,
    /// Seeds of the initial placement: each seed is an independent repetition of the whole experiment, and
    /// the report pools them (more seeds resolve smaller changes of the chain levers).
    pub seeds: Vec<u64>,
    /// Layer of the observables.
    pub layer: LayerParams,
    /// Settle variants; the first is the reference.
    pub settles: Vec<SettleVariant>,
    /// Chain variants (the paired run's reference chain is their reference).
    pub chains: Vec<ChainVariant>,
    /// Step cap of one settle.
    pub max_settle_steps: u64,
    /// Directory of chains kept between runs (see [`cached_chain`](super::cache::cached_chain)): the chain levers, and the reference
    /// when it is the one settle variant (the paired run is then a plain chain).
    pub cache: Option<std::path::PathBuf>,
}

impl LeversParams {
    /// Grains N = ceil(h L).
    pub fn n_grains(&self) -> usize {
        (f64::from(self.height) * self.width).ceil() as usize
    }
}

/// The default settle variants: the reference, the translational-only criterion, thresholds 1e-5 and 1e-7,
/// ballistic flight (whole cell, and per grain), translational only with ballistic flight (with threshold
/// 1e-6 and 1e-5), sleeping grains (three rules, and on top of the `paper.toml` settle), a coarse settle
/// step (two steps, three thresholds, on top of the earlier `paper.toml` settle, and that settle as it is
/// now, `SettlePreset::quick().criterion`), a force-balance criterion (two tolerances), and the drag.
pub fn default_settles() -> Vec<SettleVariant> {
    let r = StaticCriterion::default();
    let variant =
        |name: &str, criterion: StaticCriterion, ballistic: bool, ballistic_grains: bool| SettleVariant {
            name: name.into(),
            criterion,
            ballistic,
            ballistic_grains,
        };
    let mk =
        |name: &str, criterion: StaticCriterion, ballistic: bool| variant(name, criterion, ballistic, false);
    let per_grain = |name: &str, criterion: StaticCriterion| variant(name, criterion, true, true);
    // Sleeping grains by a rule (speed, wake force; 500 quiet steps) on top of `base`.
    let sleeping = |base: StaticCriterion, speed: f64, wake_force: f64| StaticCriterion {
        sleep_speed: speed,
        sleep_steps: 500,
        wake_force,
        ..base
    };
    // The coarse settle step `dt` once the translational energy per grain is below `below`.
    let coarse = |base: StaticCriterion, dt: f64, below: f64| StaticCriterion {
        settle_dt: dt,
        settle_dt_below: below,
        ..base
    };
    let trans = StaticCriterion {
        include_rotation: false,
        ..r
    };
    // The criterion of the `paper.toml` settle: translational only, threshold 1e-5.
    let paper = StaticCriterion {
        ke_threshold: 1e-5,
        ..trans
    };
    vec![
        mk("reference (KE 1e-6, trans+rot)", r, false),
        mk("translational only", trans, false),
        mk(
            "KE 1e-5",
            StaticCriterion {
                ke_threshold: 1e-5,
                ..r
            },
            false,
        ),
        mk(
            "KE 1e-7",
            StaticCriterion {
                ke_threshold: 1e-7,
                ..r
            },
            false,
        ),
        mk("ballistic flight", r, true),
        mk("translational only + ballistic", trans, true),
        mk("translational only, KE 1e-5 + ballistic", paper, true),
        per_grain("ballistic flight, also per grain", r),
        per_grain("translational only, KE 1e-5 + ballistic per grain", paper),
        per_grain(
            "translational only, KE 1e-5 + ballistic per grain + sleep v 1e-3",
            sleeping(paper, 1e-3, 0.3),
        ),
        mk("sleep v 1e-3, 500 steps, wake 0.3", sleeping(r, 1e-3, 0.3), false),
        mk("sleep v 1e-3, 500 steps, wake 0.1", sleeping(r, 1e-3, 0.1), false),
        mk("sleep v 1e-2, 500 steps, wake 1", sleeping(r, 1e-2, 1.0), false),
        mk(
            "translational only, KE 1e-5 + ballistic + sleep v 1e-3",
            sleeping(paper, 1e-3, 0.3),
            true,
        ),
        mk(
            "force balance 1e-2 m g, translational",
            StaticCriterion {
                force_tolerance: 1e-2,
                ..trans
            },
            false,
        ),
        mk(
            "force balance 1e-3 m g, translational",
            StaticCriterion {
                force_tolerance: 1e-3,
                ..trans
            },
            false,
        ),
        mk("settle dt 2e-4 below KE 1e-3", coarse(r, 2e-4, 1e-3), false),
        mk("settle dt 3.5e-4 below KE 1e-3", coarse(r, 3.5e-4, 1e-3), false),
        mk("settle dt 3.5e-4 below KE 1e-2", coarse(r, 3.5e-4, 1e-2), false),
        mk("settle dt 3.5e-4 below KE 1e-1", coarse(r, 3.5e-4, 1e-1), false),
        per_grain(
            "translational only, KE 1e-5 + ballistic per grain + settle dt 3.5e-4 below KE 1e-3",
            coarse(paper, 3.5e-4, 1e-3),
        ),
        per_grain(
            "translational only, KE 1e-5 + ballistic per grain + settle dt 3.5e-4 below KE 1e-2 (paper.toml)",
            SettlePreset::quick().criterion,
        ),
        mk(
            "drag 5 below KE 1e-3",
            StaticCriterion {
                damping: 5.0,
                damping_below: 1e-3,
                ..r
            },
            false,
        ),
    ]
}

/// The default chain variants: dt 2e-4 and 5e-5, predicted velocities at 2e-4 and 1e-4, the `paper.toml`
/// settle, that settle with each of its three parts left out, and with predicted velocities at 2e-4 and at
/// 3.5e-4, skin 0.1 and 0.4, the planar model.
pub fn default_chains() -> Vec<ChainVariant> {
    let p = Params::default();
    let c = StaticCriterion::default();
    let mk = |name: &str, params: Params| ChainVariant {
        name: name.into(),
        params,
        criterion: c,
    };
    let paper = ChainVariant {
        name: "paper.toml settle".into(),
        params: SettlePreset::quick().model(p.clone()),
        criterion: SettlePreset::quick().criterion,
    };
    vec![
        mk(
            "dt 2e-4",
            Params {
                dt: 2e-4,
                ..p.clone()
            },
        ),
        mk(
            "dt 5e-5",
            Params {
                dt: 5e-5,
                ..p.clone()
            },
        ),
        mk("predicted velocity at dt 2e-4", predicted_at_2e4(p.clone())),
        mk(
            "predicted velocity at dt 1e-4",
            Params {
                predicted_velocity: true,
                ..p.clone()
            },
        ),
        // The whole `pipelines/paper.toml` settle as a chain (its parts were measured paired, tap by tap,
        // which cannot see an effect that carries over from one tap to the next); then the same on top of
        // the step that halves the cycle, flight and landing (a chain: the step changes the trajectory).
        paper.clone(),
        // Its parts as chains, each left out in turn: the coarse step, the criterion (translational, 1e-5),
        // and ballistic flight.
        ChainVariant {
            name: "paper.toml settle without the coarse step".into(),
            params: paper.params.clone(),
            criterion: StaticCriterion {
                settle_dt: c.settle_dt,
                settle_dt_below: c.settle_dt_below,
                ..paper.criterion
            },
        },
        ChainVariant {
            name: "paper.toml settle with the reference criterion".into(),
            params: paper.params.clone(),
            criterion: StaticCriterion {
                settle_dt: paper.criterion.settle_dt,
                settle_dt_below: paper.criterion.settle_dt_below,
                ..c
            },
        },
        ChainVariant {
            name: "paper.toml settle without ballistic flight".into(),
            params: p.clone(),
            criterion: paper.criterion,
        },
        ChainVariant {
            name: "paper.toml settle with predicted velocity at dt 2e-4".into(),
            params: predicted_at_2e4(paper.params.clone()),
            criterion: paper.criterion,
        },
        // The whole tap at the settle's coarse step, the largest that resolves a collision by 20 steps.
        // Predicted velocities keep the restitution error second order: 0.8 % in e_n at 3.5e-4 against 0.2 %
        // of the reference at 1e-4; the tangential errors stay first order, 3 % against 1 % in the spin
        // after an oblique impact (`tapas levers --collisions 8 [--predicted-velocity]`).
        ChainVariant {
            name: "paper.toml settle with predicted velocity at dt 3.5e-4".into(),
            params: predicted_at(paper.params, paper.criterion.settle_dt),
            criterion: paper.criterion,
        },
        mk(
            "skin 0.1",
            Params {
                skin: 0.1,
                ..p.clone()
            },
        ),
        mk(
            "skin 0.4",
            Params {
                skin: 0.4,
                ..p.clone()
            },
        ),
        mk(
            "2D model",
            Params {
                model: Model::Planar,
                ..p
            },
        ),
    ]
}
