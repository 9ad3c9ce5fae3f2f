//! The report's view of the stationarity tests: per system and Γ the ergodicity ratios, drifts and the
//! flag (from the ensemble table), the points left out of every verdict, and the relaxation after each
//! step down in Γ (from the relaxation table).

use std::path::Path;

use crate::ensemble::stationarity::ALPHA_STATIONARITY;
use crate::error::Result;
use crate::io::schema::{self, campaign_col, hive, run_col, stage_col};
use crate::io::table::Table;

use super::{Detail, System, num};

/// The stationarity table of layer `layer` and the list of its non-stationary points.
pub fn stationarity_table(tree: &Path, layer: &str) -> Result<(Detail, Vec<String>)> {
    let t = Table::read(
        &tree.join(schema::ensemble_file(layer)),
        &schema::ensemble_schema(),
    )?;
    let (w, h, g) = (t.f64(hive::WIDTH)?, t.f64(hive::HEIGHT)?, t.f64(run_col::GAMMA)?);
    let (r, flag) = (
        t.u32(campaign_col::REALIZATIONS)?,
        t.u32(campaign_col::STATIONARY)?,
    );
    let col = |f: fn(&str) -> String, q: &str| t.f64(&f(q));
    let (phi, tr) = (stage_col::PHI_CONF, stage_col::TR_SIGMA);
    let (fp, ft) = (
        col(campaign_col::ergodicity, phi)?,
        col(campaign_col::ergodicity, tr)?,
    );
    let (zp, zt) = (col(campaign_col::drift_z, phi)?, col(campaign_col::drift_z, tr)?);
    let (tp, tt) = (col(campaign_col::tau_int, phi)?, col(campaign_col::tau_int, tr)?);
    let mut d = Detail {
        caption: format!(
            "Stationarity and ergodicity of the averaged window per system and Γ (layer `{layer}`): F = K var(realization \
             means) / (2τ̄ · mean window variance), ≈ 1 when the realizations sample one state; drift z = the \
             pooled trend across the window in units of its error; each test at {} % against F(R − 1, R(K − 1)/2τ̄) \
             and the normal distribution",
            100.0 * ALPHA_STATIONARITY
        ),
        header: [
            "system",
            "Γ",
            "R",
            "τ_int φ",
            "F φ",
            "F Tr Σ",
            "drift z φ",
            "drift z Tr Σ",
            "stationary",
        ]
        .map(String::from)
        .to_vec(),
        rows: Vec::new(),
    };
    let mut excluded = Vec::new();
    for k in 0..t.len() {
        let ok = flag[k] == 1;
        if !ok {
            excluded.push(format!("L = {}, h = {}, Γ = {}", w[k], h[k], num(g[k], 2)));
        }
        d.rows.push(vec![
            format!("L = {}, h = {}", w[k], h[k]),
            num(g[k], 2),
            r[k].to_string(),
            format!("{} / {}", num(tp[k], 2), num(tt[k], 2)),
            num(fp[k], 2),
            num(ft[k], 2),
            num(zp[k], 2),
            num(zt[k], 2),
            if ok { "yes" } else { "**no**" }.into(),
        ]);
    }
    Ok((d, excluded))
}

/// The relaxation table of layer `layer`, when the ensemble stage wrote one.
pub fn relaxation_table(tree: &Path, layer: &str) -> Result<Option<Detail>> {
    let path = tree.join(schema::relaxation_file(layer));
    if !path.is_file() {
        return Ok(None);
    }
    let t = Table::read(&path, &schema::relaxation_schema())?;
    let (w, h, g) = (t.f64(hive::WIDTH)?, t.f64(hive::HEIGHT)?, t.f64(run_col::GAMMA)?);
    let (n, disc) = (
        t.u32(campaign_col::TAPS_AT_GAMMA)?,
        t.u32(campaign_col::DISCARDED)?,
    );
    let rp = t.u32(&campaign_col::relaxation(stage_col::PHI_CONF))?;
    let rt = t.u32(&campaign_col::relaxation(stage_col::TR_SIGMA))?;
    let mut d = Detail {
        caption: format!(
            "Relaxation after each change of Γ (layer `{layer}`): taps until the mean over realizations stays within \
             2.58 σ/√R of the window mean (σ: one configuration's scatter), against the taps discarded before the \
             window; the first Γ follows the poured pack"
        ),
        header: [
            "system",
            "Γ",
            "taps",
            "discarded",
            "relaxation φ",
            "relaxation Tr Σ",
            "discard enough",
        ]
        .map(String::from)
        .to_vec(),
        rows: Vec::new(),
    };
    for k in 0..t.len() {
        d.rows.push(vec![
            format!("L = {}, h = {}", w[k], h[k]),
            num(g[k], 2),
            n[k].to_string(),
            disc[k].to_string(),
            rp[k].to_string(),
            rt[k].to_string(),
            if rp[k].max(rt[k]) <= disc[k] {
                "yes"
            } else {
                "**no**"
            }
            .into(),
        ]);
    }
    Ok(Some(d))
}

/// The Γ left out of one system: (L, h, the Γ).
pub type LeftOut = (f64, f64, Vec<f64>);

/// The systems restricted to their stationary points, and the Γ left out per system (for the report and
/// for the depth profiles).
pub fn only_stationary(systems: &[System]) -> (Vec<System>, Vec<LeftOut>) {
    let mut kept = Vec::new();
    let mut dropped = Vec::new();
    for s in systems {
        let (k, d) = s.stationary_only();
        dropped.push((s.width, s.height, d));
        if !k.gammas.is_empty() {
            kept.push(k);
        }
    }
    (kept, dropped)
}
