//! The tables of a run directory as the stages read and write them: which schema each file has and which
//! command makes it (the file → schema registry), and a stage's file written beside its inputs with the
//! stage, its parameters and inputs, and the run's own parameters in the metadata.

use std::path::Path;

use crate::error::{Error, Result};
use crate::io::parquet::{read_metadata, write_table};
use crate::io::schema::{self, Columns, batch_from, metadata};
use crate::io::table::Table;

/// Reads the run table `file` of `dir` with its schema; when missing, the error names the command that
/// produces it.
pub fn read_input(dir: &Path, file: &str) -> Result<Table> {
    let (schema, producer) = match file {
        schema::CONFIGS_FILE => (schema::configs_schema(), "tapas simulate"),
        schema::CONTACTS_FILE => (schema::contacts_schema(), "tapas simulate"),
        schema::TAPS_FILE => (schema::taps_schema(), "tapas simulate"),
        schema::SURFACE_FILE => (schema::surface_schema(), "tapas surface"),
        schema::PROFILE_FILE => (schema::profile_schema(), "tapas surface"),
        schema::STRESS_FILE => (schema::stress_schema(), "tapas stress"),
        f if f.starts_with("layer_") => (schema::layer_schema(), "tapas layer"),
        f if f.starts_with("voronoi_") => (schema::voronoi_schema(), "tapas voronoi"),
        f if f.starts_with("observables_") => (schema::observables_schema(), "tapas observables"),
        other => {
            return Err(Error::Format {
                path: dir.join(other),
                what: "not a table of the data contract".into(),
            });
        }
    };
    let path = dir.join(file);
    if !path.is_file() {
        return Err(Error::Format {
            path,
            what: format!("input missing: produce it with `{producer}`"),
        });
    }
    Table::read(&path, &schema)
}

/// Writes a stage's output next to its inputs with metadata: the stage, its parameters and inputs, and the
/// run's own parameters carried over from configs.parquet.
pub fn write_output(
    dir: &Path,
    file: &str,
    schema: arrow::datatypes::SchemaRef,
    columns: Columns,
    stage: &str,
    params: &str,
    inputs: &[&str],
) -> Result<()> {
    let mut meta: Vec<(String, String)> = read_metadata(&dir.join(schema::CONFIGS_FILE))?
        .into_iter()
        .filter(|(k, _)| k == metadata::RUN)
        .collect();
    meta.push((metadata::TABLE.into(), stage.into()));
    meta.push((metadata::STAGE_PARAMS.into(), params.into()));
    meta.push((metadata::STAGE_INPUTS.into(), inputs.join(",")));
    let batch = batch_from(schema.clone(), columns)?;
    write_table(&dir.join(file), schema, &meta, &[batch])
}
