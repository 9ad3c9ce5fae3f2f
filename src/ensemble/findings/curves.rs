//! The realization table of one layer as curves: per system (L, h), per realization, the realization
//! statistics at each position of the Γ ramp; ensemble curves (mean ± standard error over realizations)
//! on any abscissa, for all realizations or a bootstrap resample of them.

use std::collections::BTreeMap;
use std::path::Path;

use crate::error::Result;
use crate::io::schema::{self, campaign_col, hive, run_col, stage_col};
use crate::io::table::Table;

use super::stats::mean_se;

/// A realization statistic the findings use (columns of the realization table).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Q {
    /// φ_realiz: mean of φ_conf over the window.
    Phi,
    /// Δφ_realiz.
    DPhi,
    /// Δφ_realiz √N_a.
    DPhiScaled,
    /// Tr Σ_realiz (literal sign, negative under compression).
    Tr,
    /// ΔTrΣ_realiz.
    DTr,
    /// ΔTrΣ_realiz √N_a.
    DTrScaled,
    /// Σxx.
    Sxx,
    /// Σyy (normal to the cell plane).
    Syy,
    /// Σzz.
    Szz,
    /// Centre-of-mass height at rest.
    Zcm,
    /// Measured ε (Eq. 1).
    EpsMeasured,
    /// Mean layer population N_a.
    NA,
    /// Integrated autocorrelation time of φ_conf over the window.
    TauPhi,
    /// Integrated autocorrelation time of Tr Σ over the window.
    TauTr,
}

const ALL: [Q; 14] = [
    Q::Phi,
    Q::DPhi,
    Q::DPhiScaled,
    Q::Tr,
    Q::DTr,
    Q::DTrScaled,
    Q::Sxx,
    Q::Syy,
    Q::Szz,
    Q::Zcm,
    Q::EpsMeasured,
    Q::NA,
    Q::TauPhi,
    Q::TauTr,
];

impl Q {
    /// The realization-table column.
    pub fn column(self) -> String {
        match self {
            Q::Phi => campaign_col::mean(stage_col::PHI_CONF),
            Q::DPhi => campaign_col::fluct(stage_col::PHI_CONF),
            Q::DPhiScaled => campaign_col::scaled(stage_col::PHI_CONF),
            Q::Tr => campaign_col::mean(stage_col::TR_SIGMA),
            Q::DTr => campaign_col::fluct(stage_col::TR_SIGMA),
            Q::DTrScaled => campaign_col::scaled(stage_col::TR_SIGMA),
            Q::Sxx => campaign_col::mean(stage_col::SIGMA[0][0]),
            Q::Syy => campaign_col::mean(stage_col::SIGMA[1][1]),
            Q::Szz => campaign_col::mean(stage_col::SIGMA[2][2]),
            Q::Zcm => campaign_col::mean(stage_col::Z_CM),
            Q::EpsMeasured => campaign_col::mean(campaign_col::EPS_MEASURED),
            Q::NA => campaign_col::N_A.to_string(),
            Q::TauPhi => campaign_col::tau_int(stage_col::PHI_CONF),
            Q::TauTr => campaign_col::tau_int(stage_col::TR_SIGMA),
        }
    }
    /// How a report writes it.
    pub fn symbol(self) -> &'static str {
        match self {
            Q::Phi => "φ",
            Q::DPhi => "Δφ",
            Q::DPhiScaled => "Δφ√N_a",
            Q::Tr => "Tr Σ",
            Q::DTr => "ΔTrΣ",
            Q::DTrScaled => "ΔTrΣ√N_a",
            Q::Sxx => "Σxx",
            Q::Syy => "Σyy",
            Q::Szz => "Σzz",
            Q::Zcm => "z_cm",
            Q::EpsMeasured => "ε (measured)",
            Q::NA => "N_a",
            Q::TauPhi => "τ_int(φ)",
            Q::TauTr => "τ_int(Tr Σ)",
        }
    }
    fn index(self) -> usize {
        ALL.iter().position(|&q| q == self).expect("listed")
    }
}

/// The abscissa a curve is drawn against.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Axis {
    /// Γ = A ω² / g.
    Gamma,
    /// Eq. 2 with h_0 the nominal height h: ε = 1 + (Aω)²/(2 g h).
    EpsNominal,
    /// Eq. 2 with h_0 the centre-of-mass height at rest: ε = 1 + (Aω)²/(2 g z_cm).
    EpsRest,
    /// Eq. 1 measured: h_max / h_0 of the centre of mass in each tap.
    EpsMeasured,
}

impl Axis {
    /// How a report writes it.
    pub fn label(self) -> &'static str {
        match self {
            Axis::Gamma => "Γ",
            Axis::EpsNominal => "ε (Eq. 2, h₀ = h)",
            Axis::EpsRest => "ε (Eq. 2, h₀ = z_cm at rest)",
            Axis::EpsMeasured => "ε (Eq. 1, measured)",
        }
    }
}

/// One system of a layer's realization table.
#[derive(Debug, Clone, PartialEq)]
pub struct System {
    /// Width L (d).
    pub width: f64,
    /// Nominal height h (d).
    pub height: f64,
    /// Grains N.
    pub n_grains: u32,
    /// Γ at each ramp position.
    pub gammas: Vec<f64>,
    /// A ω at each ramp position.
    pub a_omega: Vec<f64>,
    /// Realization ids, in the order of `values`.
    pub realizations: Vec<u32>,
    /// Configurations averaged per realization at each ramp position (K).
    pub configs: Vec<f64>,
    /// Whether each ramp position passed the stationarity tests (the ensemble table's flag).
    pub stationary: Vec<bool>,
    /// values[r][k][q]: realization r at ramp position k.
    values: Vec<Vec<[f64; ALL.len()]>>,
}

/// A curve: abscissa, mean and standard error per ramp position (ramp order, highest Γ first).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Curve {
    /// Abscissae.
    pub x: Vec<f64>,
    /// Means over realizations.
    pub y: Vec<f64>,
    /// Standard errors (standard deviation over realizations / √R).
    pub se: Vec<f64>,
}

impl System {
    /// `L = 13.3, h = 30`.
    pub fn name(&self) -> String {
        format!("L = {}, h = {}", self.width, self.height)
    }
    /// Realizations R.
    pub fn r(&self) -> usize {
        self.values.len()
    }
    /// The value of `q` of realization index `r` at ramp position `k`.
    pub fn value(&self, r: usize, k: usize, q: Q) -> f64 {
        self.values[r][k][q.index()]
    }
    /// The mean over the realizations `pick` (indices into `realizations`, repeats allowed) of `q` at
    /// ramp position `k`, with its standard error.
    pub fn stat(&self, q: Q, k: usize, pick: &[usize]) -> (f64, f64) {
        let v: Vec<f64> = pick.iter().map(|&r| self.value(r, k, q)).collect();
        mean_se(&v)
    }
    /// Every realization index, once.
    pub fn all(&self) -> Vec<usize> {
        (0..self.r()).collect()
    }
    /// The mean of φ (`Q::Phi`) or Tr Σ (`Q::Tr`) at ramp position `k` with its pooled standard error and
    /// degrees of freedom: se² = max(s²_R / R, 2τ̄ s̄²_K / (K R)), the larger of the error from the scatter
    /// of the R realization means and the error the within-window scatter s_K (corrected for its
    /// autocorrelation time τ̄) predicts; the degrees of freedom are those of the larger (R − 1, or
    /// R (K − 1) / 2τ̄). Never below the realization error; far more degrees of freedom when R is small
    /// and the point is ergodic.
    pub fn pooled(&self, q: Q, k: usize) -> (f64, f64, f64) {
        let (sd, tau) = match q {
            Q::Phi => (Q::DPhi, Q::TauPhi),
            Q::Tr => (Q::DTr, Q::TauTr),
            _ => unreachable!("pooled errors are defined for φ and Tr Σ"),
        };
        let all = self.all();
        let (m, se_r) = self.stat(q, k, &all);
        let r = self.r() as f64;
        let kk = self.configs[k];
        let within = all.iter().map(|&i| self.value(i, k, sd).powi(2)).sum::<f64>() / r;
        let g = 2.0 * all.iter().map(|&i| self.value(i, k, tau)).sum::<f64>() / r;
        let se_k = (g * within / (kk * r)).sqrt();
        let nu_k = r * (kk - 1.0) / g;
        if se_r.is_finite() && se_r >= se_k {
            (m, se_r, r - 1.0)
        } else {
            (m, se_k, nu_k)
        }
    }
    /// The system restricted to its stationary ramp positions, and the Γ of the positions left out.
    pub fn stationary_only(&self) -> (System, Vec<f64>) {
        let keep: Vec<usize> = (0..self.gammas.len()).filter(|&k| self.stationary[k]).collect();
        let dropped = (0..self.gammas.len())
            .filter(|&k| !self.stationary[k])
            .map(|k| self.gammas[k])
            .collect();
        let pick = |v: &[f64]| keep.iter().map(|&k| v[k]).collect::<Vec<f64>>();
        let s = System {
            width: self.width,
            height: self.height,
            n_grains: self.n_grains,
            gammas: pick(&self.gammas),
            a_omega: pick(&self.a_omega),
            realizations: self.realizations.clone(),
            configs: pick(&self.configs),
            stationary: vec![true; keep.len()],
            values: self
                .values
                .iter()
                .map(|r| keep.iter().map(|&k| r[k]).collect())
                .collect(),
        };
        (s, dropped)
    }
    /// The abscissa at ramp position `k` (ε readings from the means over `pick`).
    pub fn x(&self, axis: Axis, k: usize, pick: &[usize]) -> f64 {
        let aw2 = self.a_omega[k] * self.a_omega[k];
        match axis {
            Axis::Gamma => self.gammas[k],
            Axis::EpsNominal => 1.0 + aw2 / (2.0 * self.height),
            Axis::EpsRest => 1.0 + aw2 / (2.0 * self.stat(Q::Zcm, k, pick).0),
            Axis::EpsMeasured => self.stat(Q::EpsMeasured, k, pick).0,
        }
    }
    /// The ensemble curve of `q` against `axis` over the realizations `pick`.
    pub fn curve(&self, q: Q, axis: Axis, pick: &[usize]) -> Curve {
        let mut c = Curve::default();
        for k in 0..self.gammas.len() {
            let (m, se) = self.stat(q, k, pick);
            c.x.push(self.x(axis, k, pick));
            c.y.push(m);
            c.se.push(se);
        }
        c
    }
}

/// Reads the realization table `realizations_<layer>.parquet` at the root of `tree` into systems sorted
/// by (h, L). Realizations missing a ramp position are left out and named in the returned notes.
pub fn read_systems(tree: &Path, layer: &str) -> Result<(Vec<System>, Vec<String>)> {
    let path = tree.join(schema::realizations_file(layer));
    let t = Table::read(&path, &schema::realizations_schema())?;
    let (w, h) = (t.f64(hive::WIDTH)?, t.f64(hive::HEIGHT)?);
    let (real, n, gi) = (
        t.u32(hive::REALIZATION)?,
        t.u32(campaign_col::N_GRAINS)?,
        t.u32(run_col::GAMMA_INDEX)?,
    );
    let (g, a, o) = (
        t.f64(run_col::GAMMA)?,
        t.f64(run_col::AMPLITUDE)?,
        t.f64(run_col::OMEGA)?,
    );
    let configs = t.u32(campaign_col::CONFIGS)?;
    // The stationarity flag per (h, L, Γ index), from the ensemble table of the same layer.
    let ens_path = tree.join(schema::ensemble_file(layer));
    let e = Table::read(&ens_path, &schema::ensemble_schema())?;
    let flags: BTreeMap<(u64, u64, u32), bool> = (0..e.len())
        .map(|k| -> Result<_> {
            Ok((
                (
                    e.f64(hive::HEIGHT)?[k].to_bits(),
                    e.f64(hive::WIDTH)?[k].to_bits(),
                    e.u32(run_col::GAMMA_INDEX)?[k],
                ),
                e.u32(campaign_col::STATIONARY)?[k] == 1,
            ))
        })
        .collect::<Result<_>>()?;
    let cols: Vec<&[f64]> = ALL.iter().map(|q| t.f64(&q.column())).collect::<Result<_>>()?;
    type Key = (u64, u64);
    let mut rows: BTreeMap<Key, BTreeMap<u32, BTreeMap<u32, usize>>> = BTreeMap::new();
    for k in 0..t.len() {
        rows.entry((h[k].to_bits(), w[k].to_bits()))
            .or_default()
            .entry(real[k])
            .or_default()
            .insert(gi[k], k);
    }
    let (mut systems, mut notes) = (Vec::new(), Vec::new());
    for by_real in rows.values() {
        let positions: Vec<u32> = by_real
            .values()
            .flat_map(|m| m.keys().copied())
            .collect::<std::collections::BTreeSet<_>>()
            .into_iter()
            .collect();
        let first = *by_real
            .values()
            .next()
            .and_then(|m| m.values().next())
            .expect("a row");
        let mut s = System {
            width: w[first],
            height: h[first],
            n_grains: n[first],
            gammas: Vec::new(),
            a_omega: Vec::new(),
            realizations: Vec::new(),
            configs: Vec::new(),
            stationary: Vec::new(),
            values: Vec::new(),
        };
        let mut k_sum = vec![0.0; positions.len()];
        for (&r, m) in by_real {
            if m.len() != positions.len() {
                notes.push(format!(
                    "{}: realization {r} has {} of {} ramp positions; left out",
                    s.name(),
                    m.len(),
                    positions.len()
                ));
                continue;
            }
            if s.gammas.is_empty() {
                s.gammas = m.values().map(|&k| g[k]).collect();
                s.a_omega = m.values().map(|&k| a[k] * o[k]).collect();
                s.stationary = m
                    .iter()
                    .map(|(&p, &k)| {
                        flags
                            .get(&(h[k].to_bits(), w[k].to_bits(), p))
                            .copied()
                            .unwrap_or(false)
                    })
                    .collect();
            }
            for (j, &k) in m.values().enumerate() {
                k_sum[j] += f64::from(configs[k]);
            }
            s.realizations.push(r);
            s.values
                .push(m.values().map(|&k| std::array::from_fn(|q| cols[q][k])).collect());
        }
        if !s.values.is_empty() {
            s.configs = k_sum.iter().map(|x| x / s.values.len() as f64).collect();
            systems.push(s);
        }
    }
    Ok((systems, notes))
}

/// Systems built directly from values (tests and synthetic inputs): `values[r][k]` gives, per realization
/// and ramp position, the value of each quantity `q` through `f(q, r, k)`.
pub fn synthetic(
    width: f64,
    height: f64,
    gammas: &[f64],
    a_omega: &[f64],
    realizations: usize,
    f: impl Fn(Q, usize, usize) -> f64,
) -> System {
    System {
        width,
        height,
        n_grains: (width * height).ceil() as u32,
        gammas: gammas.to_vec(),
        a_omega: a_omega.to_vec(),
        realizations: (0..realizations as u32).collect(),
        configs: vec![16.0; gammas.len()],
        stationary: vec![true; gammas.len()],
        values: (0..realizations)
            .map(|r| {
                (0..gammas.len())
                    .map(|k| std::array::from_fn(|q| f(ALL[q], r, k)))
                    .collect()
            })
            .collect(),
    }
}
