//! The observables stage: one row per configuration of a layer's N_a, φ_conf, Σ, z_cm, roughness and
//! coordination (the paper's Sec. III C–D).

use std::collections::HashMap;

use super::*;
use crate::analysis::stress::trace_xz;
use crate::analysis::surface::roughness;
use crate::error::Result;
use crate::io::schema::{ColumnData, run_col, stage_col};
use crate::io::table::Table;

/// Inputs of the observables stage.
pub struct ObservablesInput<'a> {
    /// configs.parquet.
    pub configs: &'a Table,
    /// contacts.parquet (for coordination numbers).
    pub contacts: &'a Table,
    /// profile.parquet.
    pub profile: &'a Table,
    /// The layer file.
    pub layer: &'a Table,
    /// The voronoi file of that layer.
    pub voronoi: &'a Table,
    /// stress.parquet.
    pub stress: &'a Table,
}

/// The observables stage: one row per configuration with N_a, φ_conf (both definitions), layer means of
/// Tr Σ and Σ components, z_cm, surface roughness and the layer's coordination number.
pub fn observables_stage(inp: &ObservablesInput) -> Result<Columns> {
    let members = members_by_tap(inp.layer)?;
    let vor_phi = inp.voronoi.f64(stage_col::PHI_LOCAL)?;
    let vor_area = inp.voronoi.f64(stage_col::AREA)?;
    let vor_groups: HashMap<u32, std::ops::Range<usize>> =
        inp.voronoi.groups(run_col::TAP)?.into_iter().collect();
    let prof_z = inp.profile.f64(stage_col::SURFACE_Z)?;
    let prof_groups: HashMap<u32, std::ops::Range<usize>> =
        inp.profile.groups(run_col::TAP)?.into_iter().collect();
    let sig: Vec<&[f64]> = stage_col::SIGMA
        .iter()
        .flatten()
        .map(|n| inp.stress.f64(n))
        .collect::<Result<_>>()?;
    let stress_groups: HashMap<u32, std::ops::Range<usize>> =
        inp.stress.groups(run_col::TAP)?.into_iter().collect();
    let (ci, cj) = (inp.contacts.u32(run_col::I)?, inp.contacts.i64(run_col::J)?);
    let contact_groups: HashMap<u32, std::ops::Range<usize>> =
        inp.contacts.groups(run_col::TAP)?.into_iter().collect();
    let mut rows: Vec<ObservablesRow> = Vec::new();
    let (mut taps, mut n_a) = (Vec::new(), Vec::new());
    let confs = configurations(inp.configs)?;
    if let Some(extra) = contact_groups
        .keys()
        .find(|t| !confs.iter().any(|c| c.tap == **t))
    {
        return Err(inp.contacts.error(&format!(
            "tap {extra} has contacts but no configuration in {}",
            inp.configs.path().display()
        )));
    }
    for c in confs {
        let m = members.get(&c.tap).map(Vec::as_slice).unwrap_or(&[]);
        let n = m.len();
        let vr = vor_groups.get(&c.tap).cloned().unwrap_or(0..0);
        if vr.len() != n {
            return Err(inp
                .voronoi
                .error(&format!("tap {}: {} rows for {n} layer grains", c.tap, vr.len())));
        }
        let sr = stress_groups
            .get(&c.tap)
            .cloned()
            .ok_or_else(|| inp.stress.error(&format!("tap {} missing", c.tap)))?;
        let pr = prof_groups
            .get(&c.tap)
            .cloned()
            .ok_or_else(|| inp.profile.error(&format!("tap {} missing", c.tap)))?;
        let n_grains = c.x.len();
        if sr.len() != n_grains {
            return Err(inp
                .stress
                .error(&format!("tap {}: {} rows for {n_grains} grains", c.tap, sr.len())));
        }
        if let Some(&g) = m.iter().find(|&&g| g as usize >= n_grains) {
            return Err(inp
                .layer
                .error(&format!("tap {}: grain {g} out of range (N = {n_grains})", c.tap)));
        }
        let mut coordination = vec![0u32; n_grains];
        for k in contact_groups.get(&c.tap).cloned().unwrap_or(0..0) {
            let ids = [i64::from(ci[k]), cj[k]];
            for id in ids.into_iter().filter(|&id| id >= 0) {
                let slot = coordination.get_mut(id as usize).ok_or_else(|| {
                    inp.contacts
                        .error(&format!("row {k}: grain {id} out of range (N = {n_grains})"))
                })?;
                *slot += 1;
            }
        }
        let mean = |f: &dyn Fn(u32) -> f64| {
            if n == 0 {
                0.0
            } else {
                m.iter().map(|&g| f(g)).sum::<f64>() / n as f64
            }
        };
        let sig = &sig;
        let start = sr.start;
        let comp = |k: usize| move |g: u32| sig[k][start + g as usize];
        let phi_conf = if n == 0 {
            0.0
        } else {
            vor_phi[vr.clone()].iter().sum::<f64>() / n as f64
        };
        let area_sum: f64 = vor_area[vr].iter().sum();
        let tensor = |g: u32| {
            let b = sr.start + g as usize;
            let t = [
                [sig[0][b], sig[1][b], sig[2][b]],
                [sig[3][b], sig[4][b], sig[5][b]],
                [sig[6][b], sig[7][b], sig[8][b]],
            ];
            trace_xz(&t)
        };
        let prof = crate::analysis::surface::Profile {
            x0: 0.0,
            dx: 1.0,
            z: prof_z[pr].to_vec(),
        };
        taps.push(c.tap);
        n_a.push(n as u32);
        rows.push(ObservablesRow {
            phi_conf,
            phi_conf_area: if area_sum > 0.0 {
                n as f64 * std::f64::consts::FRAC_PI_4 / area_sum
            } else {
                0.0
            },
            tr_sigma: mean(&tensor),
            sigma_xx: mean(&comp(0)),
            sigma_yy: mean(&comp(4)),
            sigma_zz: mean(&comp(8)),
            sigma_xz: mean(&comp(2)),
            sigma_zx: mean(&comp(6)),
            z_cm: c.z.iter().sum::<f64>() / c.z.len() as f64,
            roughness: roughness(&prof),
            coordination: mean(&|g| f64::from(coordination[g as usize])),
        });
    }
    let column = |f: fn(&ObservablesRow) -> f64| ColumnData::F64(rows.iter().map(f).collect());
    // In the order of `schema::observables_schema`.
    Ok(vec![
        ColumnData::U32(taps),
        ColumnData::U32(n_a),
        column(|r| r.phi_conf),
        column(|r| r.phi_conf_area),
        column(|r| r.tr_sigma),
        column(|r| r.sigma_xx),
        column(|r| r.sigma_yy),
        column(|r| r.sigma_zz),
        column(|r| r.sigma_xz),
        column(|r| r.sigma_zx),
        column(|r| r.z_cm),
        column(|r| r.roughness),
        column(|r| r.coordination),
    ])
}

/// The layer averages of one configuration (the observables table's columns after `tap` and `n_a`).
struct ObservablesRow {
    /// φ_conf: mean φ_local of the layer grains (paper Sec. III C).
    phi_conf: f64,
    /// N_a (π d²/4) / Σ A_cell: the area-weighted definition.
    phi_conf_area: f64,
    /// Mean Tr Σ (xz trace) of the layer grains.
    tr_sigma: f64,
    sigma_xx: f64,
    sigma_yy: f64,
    sigma_zz: f64,
    sigma_xz: f64,
    sigma_zx: f64,
    /// Centre-of-mass height of all grains.
    z_cm: f64,
    /// Roughness of the free-surface profile.
    roughness: f64,
    /// Mean contacts (walls included) per layer grain.
    coordination: f64,
}
