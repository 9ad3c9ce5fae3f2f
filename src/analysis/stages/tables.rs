//! The surface, layer, voronoi and stress stages as table-to-table functions (docs/analysis.md).

use std::collections::HashMap;

use rayon::prelude::*;

use super::*;
use crate::analysis::layer::{LayerParams, flat_depths, layer_members};
use crate::analysis::stress::force_moments;
use crate::analysis::surface::{SurfaceParams, depths, surface};
use crate::analysis::voronoi::{CellArea, cell_areas, phi_local};
use crate::error::Result;
use crate::io::schema::{ColumnData, run_col, stage_col};
use crate::io::table::Table;

/// The surface stage: per-grain depths and the free-surface profile of every configuration.
pub fn surface_stage(configs: &Table, width: f64, p: &SurfaceParams) -> Result<(Columns, Columns)> {
    let (mut tap, mut grain, mut depth) = (Vec::new(), Vec::new(), Vec::new());
    let (mut ptap, mut px, mut pz) = (Vec::new(), Vec::new(), Vec::new());
    let confs = configurations(configs)?;
    let per_config: Vec<Result<_>> = confs
        .par_iter()
        .map(|c| {
            let prof =
                surface(c.x, c.z, width, p).map_err(|e| configs.error(&format!("tap {}: {e}", c.tap)))?;
            let d = depths(&prof, c.x, c.z);
            Ok((prof, d))
        })
        .collect();
    for (c, r) in confs.iter().zip(per_config) {
        let (prof, d) = r?;
        for (g, d) in d.into_iter().enumerate() {
            tap.push(c.tap);
            grain.push(g as u32);
            depth.push(d);
        }
        for (k, z) in prof.z.iter().enumerate() {
            ptap.push(c.tap);
            px.push(prof.x0 + k as f64 * prof.dx);
            pz.push(*z);
        }
    }
    Ok((
        vec![
            ColumnData::U32(tap),
            ColumnData::U32(grain),
            ColumnData::F64(depth),
        ],
        vec![ColumnData::U32(ptap), ColumnData::F64(px), ColumnData::F64(pz)],
    ))
}

/// The layer stage: members of the layer of analysis in every configuration. A flat layer (`p.flat`)
/// takes its depths from the mean of each configuration's surface profile (`profile`, required then).
pub fn layer_stage(
    configs: &Table,
    surface_t: &Table,
    profile: Option<&Table>,
    width: f64,
    p: &LayerParams,
) -> Result<Columns> {
    let depth = surface_t.f64(stage_col::DEPTH)?;
    if surface_t.len() != configs.len() {
        return Err(surface_t.error(&format!(
            "{} rows, but {} has {}",
            surface_t.len(),
            configs.path().display(),
            configs.len()
        )));
    }
    let profiles: HashMap<u32, std::ops::Range<usize>> = match (p.flat, profile) {
        (false, _) => HashMap::new(),
        (true, Some(t)) => t.groups(run_col::TAP)?.into_iter().collect(),
        (true, None) => {
            return Err(surface_t.error("a flat layer needs the surface profile (profile.parquet)"));
        }
    };
    let (mut tap, mut grain) = (Vec::new(), Vec::new());
    let mut row = 0;
    for c in configurations(configs)? {
        let local = &depth[row..row + c.x.len()];
        row += c.x.len();
        let flat;
        let d = match profile.filter(|_| p.flat) {
            Some(t) => {
                let r = profiles
                    .get(&c.tap)
                    .ok_or_else(|| t.error(&format!("no profile for tap {}", c.tap)))?;
                flat = flat_depths(&t.f64(stage_col::SURFACE_Z)?[r.clone()], c.z);
                &flat[..]
            }
            None => local,
        };
        let m = layer_members(c.x, c.z, d, width, p)
            .map_err(|e| configs.error(&format!("tap {}: {e}", c.tap)))?;
        for (g, _) in m.iter().enumerate().filter(|(_, m)| **m) {
            tap.push(c.tap);
            grain.push(g as u32);
        }
    }
    Ok(vec![ColumnData::U32(tap), ColumnData::U32(grain)])
}

/// The voronoi stage: Voronoi cell area and φ_local of each layer grain (Delaunay of all x–z centres).
/// A layer grain with an unbounded cell is an error naming it.
pub fn voronoi_stage(configs: &Table, layer: &Table) -> Result<Columns> {
    let members = members_by_tap(layer)?;
    let confs = configurations(configs)?;
    // One Delaunay per configuration, in parallel; results concatenated in tap order (deterministic).
    let per_config: Vec<Result<Vec<(u32, f64)>>> = confs
        .par_iter()
        .map(|c| {
            let Some(m) = members.get(&c.tap) else {
                return Ok(Vec::new());
            };
            let points: Vec<[f64; 2]> = c.x.iter().zip(c.z).map(|(&x, &z)| [x, z]).collect();
            let cells =
                cell_areas(c.grain, &points).map_err(|e| configs.error(&format!("tap {}: {e}", c.tap)))?;
            m.iter()
                .map(|&g| match cells.get(g as usize) {
                    Some(CellArea::Bounded(a)) => Ok((g, *a)),
                    _ => Err(layer.error(&format!(
                        "tap {}: layer grain {g} has an unbounded Voronoi cell (on the hull): the layer reaches the surface",
                        c.tap
                    ))),
                })
                .collect()
        })
        .collect();
    let (mut tap, mut grain, mut area, mut phi) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for (c, r) in confs.iter().zip(per_config) {
        for (g, a) in r? {
            tap.push(c.tap);
            grain.push(g);
            area.push(a);
            phi.push(phi_local(a));
        }
    }
    Ok(vec![
        ColumnData::U32(tap),
        ColumnData::U32(grain),
        ColumnData::F64(area),
        ColumnData::F64(phi),
    ])
}

/// The stress stage: Σ_i^{αβ} of every grain of every configuration (all 9 components, literal sign).
pub fn stress_stage(configs: &Table, contacts: &Table) -> Result<Columns> {
    let by_tap = contacts_by_tap(contacts)?;
    let (mut tap, mut grain) = (Vec::new(), Vec::new());
    let mut comps: Vec<Vec<f64>> = vec![Vec::new(); 9];
    let confs = configurations(configs)?;
    if let Some(extra) = by_tap.keys().find(|t| !confs.iter().any(|c| c.tap == **t)) {
        return Err(contacts.error(&format!(
            "tap {extra} has contacts but no configuration in {}",
            configs.path().display()
        )));
    }
    let empty = Vec::new();
    let per_config: Vec<Result<Vec<[[f64; 3]; 3]>>> = confs
        .par_iter()
        .map(|c| {
            let pos: Vec<[f64; 3]> = (0..c.x.len()).map(|k| [c.x[k], c.y[k], c.z[k]]).collect();
            force_moments(by_tap.get(&c.tap).unwrap_or(&empty), &pos)
                .map_err(|e| contacts.error(&format!("tap {}: {e}", c.tap)))
        })
        .collect();
    for (c, s) in confs.iter().zip(per_config) {
        for (g, t) in s?.iter().enumerate() {
            tap.push(c.tap);
            grain.push(g as u32);
            for (k, v) in t.iter().flatten().enumerate() {
                comps[k].push(*v);
            }
        }
    }
    let mut cols = vec![ColumnData::U32(tap), ColumnData::U32(grain)];
    cols.extend(comps.into_iter().map(ColumnData::F64));
    Ok(cols)
}
