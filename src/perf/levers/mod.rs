//! `tapas levers`: speed against error of the settings that set a tap's cost — the static criterion and
//! its threshold, the opt-in settle drag, the time step, the neighbour-list skin and the model — each
//! against the reference setting (docs/model.md: dt 1e-4, KE 1e-6 translational + rotational, no drag).
//!
//! Settle levers are measured **paired**: every tap of one reference chain is stopped after its cycle, and
//! each settle variant continues from that same state; the chain goes on with the reference. The change of
//! an observable is then the mean of per-tap differences, whose standard error is far smaller than the
//! tap-to-tap fluctuation. Levers that act during the cycle (dt, skin, model) change the trajectory from its
//! first step on, and are measured as separate chains: stationary means per Γ with standard errors
//! corrected for the lag-1 correlation of successive taps. The reference chain, which costs most of a run,
//! can be kept on disk, as can every chain lever, and reused once its first tap, run again, reproduces it
//! (`--cache`).

mod cache;
mod measure;
mod observe;
mod report;
mod settings;
mod stats;

pub use measure::{Measured, Sample, SeedRun, measure};
pub use observe::{LayerObservables, layer_observables, stress_contact};
pub use report::report;
pub use settings::{
    ChainVariant, LeversParams, SettleVariant, default_chains, default_settles, predicted_at,
    predicted_at_2e4,
};
pub use stats::{mean_se_autocorrelated, mean_se_indep, pooled};
