//! The stage drivers: read a run directory's Parquet inputs, call the stage, write its file next to them
//! atomically with its parameters and inputs in the metadata.

use std::path::Path;

use super::*;
use crate::analysis::layer::LayerParams;
use crate::analysis::surface::SurfaceParams;
use crate::error::Result;
use crate::io::schema;
use crate::io::stage_files::{read_input, write_output};

/// Cell width of the run in `dir` (from its run.toml).
pub fn width_of(dir: &Path) -> Result<f64> {
    Ok(crate::io::run_dir::read_run_info(dir)?.width)
}

/// `tapas surface` on one run: surface.parquet and profile.parquet from configs.parquet.
pub fn surface_run(dir: &Path, p: &SurfaceParams) -> Result<()> {
    let configs = read_input(dir, schema::CONFIGS_FILE)?;
    let (depths, profile) = surface_stage(&configs, width_of(dir)?, p)?;
    let params = format!("{p:?}");
    let inputs = [schema::CONFIGS_FILE];
    write_output(
        dir,
        schema::SURFACE_FILE,
        schema::surface_schema(),
        depths,
        "surface",
        &params,
        &inputs,
    )?;
    write_output(
        dir,
        schema::PROFILE_FILE,
        schema::profile_schema(),
        profile,
        "profile",
        &params,
        &inputs,
    )
}

/// `tapas layer` on one run: the layer file `name` from configs.parquet and surface.parquet.
pub fn layer_run(dir: &Path, p: &LayerParams, name: &str) -> Result<()> {
    let configs = read_input(dir, schema::CONFIGS_FILE)?;
    let surf = read_input(dir, schema::SURFACE_FILE)?;
    let profile = if p.flat {
        Some(read_input(dir, schema::PROFILE_FILE)?)
    } else {
        None
    };
    let cols = layer_stage(&configs, &surf, profile.as_ref(), width_of(dir)?, p)?;
    let inputs: &[&str] = if p.flat {
        &[schema::CONFIGS_FILE, schema::SURFACE_FILE, schema::PROFILE_FILE]
    } else {
        &[schema::CONFIGS_FILE, schema::SURFACE_FILE]
    };
    write_output(
        dir,
        &schema::layer_file(name),
        schema::layer_schema(),
        cols,
        "layer",
        &p.to_metadata(),
        inputs,
    )
}

/// `tapas voronoi` on one run, for layer `layer`.
pub fn voronoi_run(dir: &Path, layer: &str) -> Result<()> {
    let layer_file = schema::layer_file(layer);
    let configs = read_input(dir, schema::CONFIGS_FILE)?;
    let members = read_input(dir, &layer_file)?;
    let cols = voronoi_stage(&configs, &members)?;
    let inputs = [schema::CONFIGS_FILE, layer_file.as_str()];
    write_output(
        dir,
        &schema::voronoi_file(layer),
        schema::voronoi_schema(),
        cols,
        "voronoi",
        layer,
        &inputs,
    )
}

/// `tapas stress` on one run.
pub fn stress_run(dir: &Path) -> Result<()> {
    let configs = read_input(dir, schema::CONFIGS_FILE)?;
    let contacts = read_input(dir, schema::CONTACTS_FILE)?;
    let cols = stress_stage(&configs, &contacts)?;
    let inputs = [schema::CONFIGS_FILE, schema::CONTACTS_FILE];
    write_output(
        dir,
        schema::STRESS_FILE,
        schema::stress_schema(),
        cols,
        "stress",
        "literal sign",
        &inputs,
    )
}

/// `tapas observables` on one run, for layer `layer`.
pub fn observables_run(dir: &Path, layer: &str) -> Result<()> {
    let (layer_file, voronoi_file) = (schema::layer_file(layer), schema::voronoi_file(layer));
    let configs = read_input(dir, schema::CONFIGS_FILE)?;
    let contacts = read_input(dir, schema::CONTACTS_FILE)?;
    let profile = read_input(dir, schema::PROFILE_FILE)?;
    let members = read_input(dir, &layer_file)?;
    let voronoi = read_input(dir, &voronoi_file)?;
    let stress = read_input(dir, schema::STRESS_FILE)?;
    let inp = ObservablesInput {
        configs: &configs,
        contacts: &contacts,
        profile: &profile,
        layer: &members,
        voronoi: &voronoi,
        stress: &stress,
    };
    let cols = observables_stage(&inp)?;
    let inputs = [
        schema::CONFIGS_FILE,
        schema::CONTACTS_FILE,
        schema::PROFILE_FILE,
        layer_file.as_str(),
        voronoi_file.as_str(),
        schema::STRESS_FILE,
    ];
    write_output(
        dir,
        &schema::observables_file(layer),
        schema::observables_schema(),
        cols,
        "observables",
        layer,
        &inputs,
    )
}
