//! `tapas ensemble` as one call: the statistics of one layer over a campaign tree and the collapse metric,
//! written as the four tables at the tree's root (realizations, ensemble, relaxation, collapse), each
//! with the stage's parameters, inputs and warnings in its metadata.

use std::path::Path;

use super::collapse::{CollapseRow, collapse};
use super::rows::EnsembleRow;
use super::statistics::{EnsembleParams, ensemble};
use crate::error::Result;
use crate::io::lock::TreeLocks;
use crate::io::parquet::write_table;
use crate::io::run_dir::find_runs;
use crate::io::schema;

/// What the stage computed, for the summary it prints.
#[derive(Debug, Clone)]
pub struct EnsembleTables {
    /// The ensemble, one row per system and Γ.
    pub rows: Vec<EnsembleRow>,
    /// The collapse metric's rows.
    pub collapse: Vec<CollapseRow>,
    /// Guard-rail warnings (short windows, flagged taps, missing realizations).
    pub warnings: Vec<String>,
    /// Notes of the collapse metric (curves it could not compare).
    pub notes: Vec<String>,
}

/// Computes layer `p.layer`'s statistics over `tree` and the collapse metric (`samples` abscissae), and
/// writes the four tables. Holds the runs shared and the layer's table set exclusive.
pub fn write_ensemble(tree: &Path, p: &EnsembleParams, samples: usize) -> Result<EnsembleTables> {
    // One writer of a layer's tables; no run read beside its writer (other layers run side by side).
    let mut locks = TreeLocks::default();
    locks.read_runs(&find_runs(tree)?)?;
    locks.write(&tree.join(schema::ensemble_file(&p.layer)))?;
    let out = ensemble(tree, p)?;
    let (collapse_rows, notes) = collapse(&out.rows, samples);
    let params = format!("layer={} k_avg={} samples={samples}", p.layer, p.k_avg);
    let inputs = format!("{},{}", schema::observables_file(&p.layer), schema::TAPS_FILE);
    let meta = |table: &str| {
        vec![
            (schema::metadata::TABLE.to_string(), table.to_string()),
            (schema::metadata::STAGE_PARAMS.to_string(), params.clone()),
            (schema::metadata::STAGE_INPUTS.to_string(), inputs.clone()),
            (schema::metadata::WARNINGS.to_string(), out.warnings.join("\n")),
        ]
    };
    let tables = [
        (
            schema::realizations_file(&p.layer),
            schema::realizations_schema(),
            out.realizations,
            "realizations",
        ),
        (
            schema::ensemble_file(&p.layer),
            schema::ensemble_schema(),
            out.ensemble,
            "ensemble",
        ),
        (
            schema::relaxation_file(&p.layer),
            schema::relaxation_schema(),
            out.relaxation,
            "relaxation",
        ),
        (
            schema::collapse_file(&p.layer),
            schema::collapse_schema(),
            collapse_columns(&collapse_rows),
            "collapse",
        ),
    ];
    for (file, s, cols, table) in tables {
        let batch = schema::batch_from(s.clone(), cols)?;
        write_table(&tree.join(file), s, &meta(table), &[batch])?;
    }
    Ok(EnsembleTables {
        rows: out.rows,
        collapse: collapse_rows,
        warnings: out.warnings,
        notes,
    })
}

fn collapse_columns(rows: &[CollapseRow]) -> Vec<schema::ColumnData> {
    use schema::ColumnData::{F64, Str, U32};
    vec![
        F64(rows.iter().map(|r| r.width).collect()),
        Str(rows.iter().map(|r| r.observable.to_string()).collect()),
        Str(rows.iter().map(|r| r.axis.to_string()).collect()),
        U32(rows.iter().map(|r| r.curves).collect()),
        F64(rows.iter().map(|r| r.x_lo).collect()),
        F64(rows.iter().map(|r| r.x_hi).collect()),
        F64(rows.iter().map(|r| r.spread).collect()),
        F64(rows.iter().map(|r| r.mean_err).collect()),
    ]
}
