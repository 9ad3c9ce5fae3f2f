//! The campaign-level tables: realization and ensemble statistics per Γ, and the collapse metric.

use std::sync::Arc;

use arrow::datatypes::{DataType, Field, Schema, SchemaRef};

use super::{f64_fields, field, hive, run_col};

/// Column names of the campaign-level tables (realization and ensemble statistics, collapse metric).
pub mod campaign_col {
    use super::super::stage_col;

    /// Grains N of the system.
    pub const N_GRAINS: &str = "n_grains";
    /// Configurations averaged.
    pub const CONFIGS: &str = "configs";
    /// Taps inside the averaging window that did not reach the static criterion.
    pub const FLAGGED: &str = "flagged";
    /// Realizations averaged.
    pub const REALIZATIONS: &str = "realizations";
    /// Mean layer population N_a.
    pub const N_A: &str = "n_a";
    /// Effective flight from Eq. 2, ε = 1 + (Aω)²/(2 g h).
    pub const EPS_EQ2: &str = "eps_eq2";
    /// Measured effective flight per tap (Eq. 1): max z_cm during the tap / z_cm at rest before it.
    pub const EPS_MEASURED: &str = "eps_measured";
    /// Per-configuration quantities averaged by the ensemble stage (observables columns, and ε measured).
    pub const QUANTITIES: [&str; 10] = [
        stage_col::PHI_CONF,
        stage_col::PHI_CONF_AREA,
        stage_col::TR_SIGMA,
        stage_col::SIGMA[0][0],
        stage_col::SIGMA[1][1],
        stage_col::SIGMA[2][2],
        stage_col::SIGMA[0][2],
        stage_col::Z_CM,
        stage_col::COORDINATION,
        EPS_MEASURED,
    ];
    /// Quantities whose fluctuations are also given scaled by √N_a.
    pub const SCALED: [&str; 2] = [stage_col::PHI_CONF, stage_col::TR_SIGMA];
    /// Realization table: mean of `q` over the window. Ensemble table: mean over realizations of that.
    pub fn mean(q: &str) -> String {
        q.to_string()
    }
    /// Realization table: standard deviation of `q` over the window (Δq_realiz). Ensemble table: mean
    /// over realizations of Δq_realiz (Δq).
    pub fn fluct(q: &str) -> String {
        format!("d_{q}")
    }
    /// Δq √N_a (realization level, then averaged).
    pub fn scaled(q: &str) -> String {
        format!("d_{q}_sqrt_na")
    }
    /// Ensemble table: standard deviation over realizations of the column `c` (its error bar).
    pub fn err(c: &str) -> String {
        format!("{c}_err")
    }
    /// Quantities whose window is tested for stationarity and ergodicity.
    pub const STATIONARITY: [&str; 2] = [stage_col::PHI_CONF, stage_col::TR_SIGMA];
    /// Realization table: integrated autocorrelation time of `q` over the window. Ensemble table: its
    /// mean over realizations.
    pub fn tau_int(q: &str) -> String {
        format!("tau_int_{q}")
    }
    /// Realization table: least-squares slope of `q` against the tap index over the window (its
    /// standard error in [`err`] of this name).
    pub fn drift(q: &str) -> String {
        format!("drift_{q}")
    }
    /// Ensemble table: the ergodicity ratio F of `q` (scatter of the realization means over the
    /// within-window noise corrected for autocorrelation; ≈ 1 when stationary and ergodic).
    pub fn ergodicity(q: &str) -> String {
        format!("ergodicity_{q}")
    }
    /// Ensemble table: the drift of `q` over the window pooled over realizations, in units of its error.
    pub fn drift_z(q: &str) -> String {
        format!("drift_z_{q}")
    }
    /// Ensemble table: 1 when no stationarity test rejects at 1 %, else 0.
    pub const STATIONARY: &str = "stationary";
    /// Relaxation table: taps at each Γ.
    pub const TAPS_AT_GAMMA: &str = "taps_at_gamma";
    /// Relaxation table: taps before the averaging window.
    pub const DISCARDED: &str = "discarded";
    /// Relaxation table: taps `q` takes to relax after the change of Γ.
    pub fn relaxation(q: &str) -> String {
        format!("relax_{q}")
    }
    /// Collapse table: the abscissa (gamma, eps_eq2, eps_measured).
    pub const AXIS: &str = "axis";
    /// Collapse table: the observable compared.
    pub const OBSERVABLE: &str = "observable";
    /// Collapse table: heights compared.
    pub const CURVES: &str = "curves";
    /// Collapse table: common abscissa range, low end.
    pub const X_LO: &str = "x_lo";
    /// Collapse table: common abscissa range, high end.
    pub const X_HI: &str = "x_hi";
    /// Collapse table: mean over the common range of (max − min) across the h-curves.
    pub const SPREAD: &str = "spread";
    /// Collapse table: mean error bar of the curves over the common range (spread / mean_err < 1: the
    /// curves agree within their error bars).
    pub const MEAN_ERR: &str = "mean_err";
}

/// The columns shared by the realization and ensemble tables, up to the statistics.
fn system_gamma_fields(realization: bool) -> Vec<Field> {
    let mut f = vec![
        field(hive::WIDTH, DataType::Float64),
        field(hive::HEIGHT, DataType::Float64),
    ];
    if realization {
        f.push(field(hive::REALIZATION, DataType::UInt32));
    }
    f.push(field(campaign_col::N_GRAINS, DataType::UInt32));
    f.push(field(run_col::GAMMA_INDEX, DataType::UInt32));
    f.extend(f64_fields(&[
        run_col::GAMMA,
        run_col::AMPLITUDE,
        run_col::OMEGA,
        campaign_col::EPS_EQ2,
    ]));
    if !realization {
        f.push(field(campaign_col::REALIZATIONS, DataType::UInt32));
    }
    f.push(field(campaign_col::CONFIGS, DataType::UInt32));
    f.push(field(campaign_col::FLAGGED, DataType::UInt32));
    f.push(field(campaign_col::N_A, DataType::Float64));
    f
}

/// Names of the statistics columns of the realization table, in order.
pub fn realization_stat_columns() -> Vec<String> {
    let mut names: Vec<String> = campaign_col::QUANTITIES
        .iter()
        .flat_map(|q| [campaign_col::mean(q), campaign_col::fluct(q)])
        .collect();
    names.extend(campaign_col::SCALED.iter().map(|q| campaign_col::scaled(q)));
    names
}

/// Names of the statistics columns of the ensemble table, in order: each realization statistic and its
/// error (standard deviation over realizations).
pub fn ensemble_stat_columns() -> Vec<String> {
    let mut names = vec![campaign_col::err(campaign_col::N_A)];
    for c in realization_stat_columns() {
        names.push(campaign_col::err(&c));
        names.insert(names.len() - 1, c);
    }
    names
}

/// Names of the window-test columns of the realization table, in order.
pub fn realization_window_columns() -> Vec<String> {
    campaign_col::STATIONARITY
        .iter()
        .flat_map(|q| {
            let d = campaign_col::drift(q);
            [campaign_col::tau_int(q), campaign_col::err(&d), d]
        })
        .collect()
}

/// Names of the stationarity columns of the ensemble table (all Float64), in order; the flag
/// [`campaign_col::STATIONARY`] follows them.
pub fn ensemble_stationarity_columns() -> Vec<String> {
    campaign_col::STATIONARITY
        .iter()
        .flat_map(|q| {
            [
                campaign_col::tau_int(q),
                campaign_col::ergodicity(q),
                campaign_col::drift_z(q),
            ]
        })
        .collect()
}

/// Schema of the realization table.
pub fn realizations_schema() -> SchemaRef {
    let mut f = system_gamma_fields(true);
    f.extend(
        realization_stat_columns()
            .iter()
            .chain(realization_window_columns().iter())
            .map(|n| field(n, DataType::Float64)),
    );
    Arc::new(Schema::new(f))
}

/// Schema of the ensemble table.
pub fn ensemble_schema() -> SchemaRef {
    let mut f = system_gamma_fields(false);
    f.extend(
        ensemble_stat_columns()
            .iter()
            .chain(ensemble_stationarity_columns().iter())
            .map(|n| field(n, DataType::Float64)),
    );
    f.push(field(campaign_col::STATIONARY, DataType::UInt32));
    Arc::new(Schema::new(f))
}

/// Schema of the relaxation table: one row per system and Γ, how many taps φ_conf and Tr Σ take to come
/// to their window mean after the change of Γ.
pub fn relaxation_schema() -> SchemaRef {
    let mut f = vec![
        field(hive::WIDTH, DataType::Float64),
        field(hive::HEIGHT, DataType::Float64),
        field(run_col::GAMMA_INDEX, DataType::UInt32),
        field(run_col::GAMMA, DataType::Float64),
        field(campaign_col::REALIZATIONS, DataType::UInt32),
        field(campaign_col::TAPS_AT_GAMMA, DataType::UInt32),
        field(campaign_col::DISCARDED, DataType::UInt32),
    ];
    f.extend(
        campaign_col::STATIONARITY
            .iter()
            .map(|q| field(&campaign_col::relaxation(q), DataType::UInt32)),
    );
    Arc::new(Schema::new(f))
}

/// Schema of the collapse table: one row per (L, observable, axis).
pub fn collapse_schema() -> SchemaRef {
    Arc::new(Schema::new(vec![
        field(hive::WIDTH, DataType::Float64),
        field(campaign_col::OBSERVABLE, DataType::Utf8),
        field(campaign_col::AXIS, DataType::Utf8),
        field(campaign_col::CURVES, DataType::UInt32),
        field(campaign_col::X_LO, DataType::Float64),
        field(campaign_col::X_HI, DataType::Float64),
        field(campaign_col::SPREAD, DataType::Float64),
        field(campaign_col::MEAN_ERR, DataType::Float64),
    ]))
}
