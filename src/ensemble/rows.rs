//! The ensemble table as rows: one system at one tap intensity, each quantity a mean with its error bar;
//! the collapse metric, the findings and the figures read these.

use crate::io::schema::{ColumnData, campaign_col, hive, run_col, stage_col};

/// A mean with its error bar (the standard deviation over realizations, as in the paper's figures).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Stat {
    /// Mean over realizations.
    pub mean: f64,
    /// Standard deviation over realizations (0 with one realization).
    pub err: f64,
}

/// One system at one tap intensity, averaged over its realizations (the paper's Sec. III C protocol).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct EnsembleRow {
    /// Cell width L (d).
    pub width: f64,
    /// Nominal column height h = N / L (d).
    pub height: f64,
    /// Grains N.
    pub n_grains: u32,
    /// Position of Γ on the ramp (0 = first, highest).
    pub gamma_index: u32,
    /// Reduced peak acceleration Γ = A ω² / g.
    pub gamma: f64,
    /// Amplitude A (d).
    pub amplitude: f64,
    /// Angular frequency ω (sqrt(g/d)).
    pub omega: f64,
    /// Realizations averaged.
    pub realizations: u32,
    /// Configurations used in total (over realizations).
    pub configs: u32,
    /// Mean layer population N_a.
    pub n_a: f64,
    /// Packing fraction φ (mean of φ_realiz).
    pub phi: Stat,
    /// Fluctuation Δφ (mean of Δφ_realiz).
    pub dphi: Stat,
    /// Scaled fluctuation Δφ √N_a.
    pub dphi_sqrt_na: Stat,
    /// Tr Σ = Σxx + Σzz, layer mean (m g d), literal sign: negative under compression.
    pub tr: Stat,
    /// Fluctuation ΔTrΣ.
    pub dtr: Stat,
    /// Scaled fluctuation ΔTrΣ √N_a.
    pub dtr_sqrt_na: Stat,
    /// Effective flight from Eq. 2: ε = 1 + (A ω)² / (2 g h).
    pub eps_eq2: f64,
    /// Measured effective flight (Eq. 1): max centre-of-mass height during the tap over its rest height
    /// before the tap.
    pub eps_measured: Stat,
    /// Centre-of-mass height at rest (d), for ε of Eq. 2 with h₀ = z_cm.
    pub zcm: Stat,
    /// A stationarity test rejected this point (`ensemble::stationarity`): it is drawn hollow and
    /// decides no verdict.
    pub non_stationary: bool,
}

impl EnsembleRow {
    /// ε of Eq. 2 with h₀ the centre-of-mass height at rest instead of the nominal h: 1 + (Aω)²/(2 g z_cm).
    pub fn eps_rest(&self) -> f64 {
        let aw = self.amplitude * self.omega;
        1.0 + aw * aw / (2.0 * self.zcm.mean)
    }
}

/// Column `name` of `columns` (laid out as `schema`) as f64.
fn column_f64(columns: &[ColumnData], schema: &arrow::datatypes::SchemaRef, name: &str) -> Vec<f64> {
    let k = schema.index_of(name).expect("column of the schema");
    match &columns[k] {
        ColumnData::F64(v) => v.clone(),
        ColumnData::U32(v) => v.iter().map(|&x| f64::from(x)).collect(),
        ColumnData::Str(_) => unreachable!("no string columns in the ensemble schema"),
    }
}

/// The ensemble table (columns laid out as `schema`) as rows.
pub fn ensemble_rows(columns: &[ColumnData], schema: &arrow::datatypes::SchemaRef) -> Vec<EnsembleRow> {
    let get = |name: &str| column_f64(columns, schema, name);
    let stat = |name: &str| {
        let (m, e) = (get(name), get(&campaign_col::err(name)));
        m.into_iter()
            .zip(e)
            .map(|(mean, err)| Stat { mean, err })
            .collect::<Vec<_>>()
    };
    let (w, h, n, gi) = (
        get(hive::WIDTH),
        get(hive::HEIGHT),
        get(campaign_col::N_GRAINS),
        get(run_col::GAMMA_INDEX),
    );
    let (g, a, o, e2) = (
        get(run_col::GAMMA),
        get(run_col::AMPLITUDE),
        get(run_col::OMEGA),
        get(campaign_col::EPS_EQ2),
    );
    let (re, cf, na) = (
        get(campaign_col::REALIZATIONS),
        get(campaign_col::CONFIGS),
        get(campaign_col::N_A),
    );
    let phi = stat(&campaign_col::mean(stage_col::PHI_CONF));
    let dphi = stat(&campaign_col::fluct(stage_col::PHI_CONF));
    let dphi_s = stat(&campaign_col::scaled(stage_col::PHI_CONF));
    let tr = stat(&campaign_col::mean(stage_col::TR_SIGMA));
    let dtr = stat(&campaign_col::fluct(stage_col::TR_SIGMA));
    let dtr_s = stat(&campaign_col::scaled(stage_col::TR_SIGMA));
    let eps = stat(&campaign_col::mean(campaign_col::EPS_MEASURED));
    let zcm = stat(&campaign_col::mean(stage_col::Z_CM));
    let flag = get(campaign_col::STATIONARY);
    (0..w.len())
        .map(|k| EnsembleRow {
            width: w[k],
            height: h[k],
            n_grains: n[k] as u32,
            gamma_index: gi[k] as u32,
            gamma: g[k],
            amplitude: a[k],
            omega: o[k],
            realizations: re[k] as u32,
            configs: cf[k] as u32,
            n_a: na[k],
            phi: phi[k],
            dphi: dphi[k],
            dphi_sqrt_na: dphi_s[k],
            tr: tr[k],
            dtr: dtr[k],
            dtr_sqrt_na: dtr_s[k],
            eps_eq2: e2[k],
            eps_measured: eps[k],
            zcm: zcm[k],
            non_stationary: flag[k] == 0.0,
        })
        .collect()
}
