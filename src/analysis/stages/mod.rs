//! The per-run analysis stages as table-to-table functions (surface, layer, voronoi, stress, observables;
//! docs/analysis.md, the paper's Sec. III C–D) and the thin wrappers that read a run directory's Parquet files,
//! call them, and write the stage's own file next to the inputs (atomically, with its parameters and inputs
//! in the metadata).
//!
//! - `tables`: surface, layer, voronoi and stress as table-to-table functions;
//! - `observables`: the per-configuration observables of a layer;
//! - `run_files`: one driver per stage, reading and writing through `io::stage_files`.

mod observables;
mod run_files;
mod tables;

pub use observables::{ObservablesInput, observables_stage};
pub use run_files::*;
pub use tables::*;

use std::collections::HashMap;

use crate::analysis::stress::Contact;
use crate::error::Result;
use crate::io::schema::{Columns, run_col};
use crate::io::table::Table;

/// One configuration of a configs table: grain ids and positions.
struct Config<'a> {
    tap: u32,
    grain: &'a [u32],
    x: &'a [f64],
    y: &'a [f64],
    z: &'a [f64],
}

fn configurations(t: &Table) -> Result<Vec<Config<'_>>> {
    let (grain, x, y, z) = (
        t.u32(run_col::GRAIN)?,
        t.f64(run_col::X)?,
        t.f64(run_col::Y)?,
        t.f64(run_col::Z)?,
    );
    let mut out = Vec::new();
    for (tap, r) in t.groups(run_col::TAP)? {
        for (k, &g) in grain[r.clone()].iter().enumerate() {
            if g as usize != k {
                return Err(t.error(&format!(
                    "row {}: tap {tap}: grain {g} where {k} expected (grains 0..N in order)",
                    r.start + k
                )));
            }
        }
        out.push(Config {
            tap,
            grain: &grain[r.clone()],
            x: &x[r.clone()],
            y: &y[r.clone()],
            z: &z[r],
        });
    }
    Ok(out)
}

/// Layer members per tap.
fn members_by_tap(layer: &Table) -> Result<HashMap<u32, Vec<u32>>> {
    let grains = layer.u32(run_col::GRAIN)?;
    Ok(layer
        .groups(run_col::TAP)?
        .into_iter()
        .map(|(t, r)| (t, grains[r].to_vec()))
        .collect())
}

/// Contacts of each tap as stress-function input (force on i = normal + tangential).
fn contacts_by_tap(t: &Table) -> Result<HashMap<u32, Vec<Contact>>> {
    let (i, j) = (t.u32(run_col::I)?, t.i64(run_col::J)?);
    let p = [t.f64(run_col::PX)?, t.f64(run_col::PY)?, t.f64(run_col::PZ)?];
    let fnv = [t.f64(run_col::FNX)?, t.f64(run_col::FNY)?, t.f64(run_col::FNZ)?];
    let ftv = [t.f64(run_col::FTX)?, t.f64(run_col::FTY)?, t.f64(run_col::FTZ)?];
    let mut out = HashMap::new();
    for (tap, r) in t.groups(run_col::TAP)? {
        let v: Vec<Contact> = r
            .map(|k| Contact {
                i: i[k],
                j: j[k],
                point: [p[0][k], p[1][k], p[2][k]],
                force_on_i: [
                    fnv[0][k] + ftv[0][k],
                    fnv[1][k] + ftv[1][k],
                    fnv[2][k] + ftv[2][k],
                ],
            })
            .collect();
        out.insert(tap, v);
    }
    Ok(out)
}
