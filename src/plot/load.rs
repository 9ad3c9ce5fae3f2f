//! Reading the figures' inputs back from stored tables: the ensemble table as rows, and one static
//! configuration with its layer and surface profile as a picture.

use std::path::Path;

use crate::analysis::layer::LayerParams;
use crate::ensemble::rows::EnsembleRow;
use crate::ensemble::rows::ensemble_rows;
use crate::error::{Error, Result};
use crate::io::parquet::read_metadata;
use crate::io::schema::{self, ColumnData, run_col, stage_col};
use crate::io::stage_files::read_input;
use crate::io::table::Table;
use crate::plot::data::ConfigPicture;

/// Reads an ensemble table written by `tapas ensemble`.
pub fn read_ensemble(path: &Path) -> Result<Vec<EnsembleRow>> {
    if !path.is_file() {
        return Err(Error::Format {
            path: path.to_path_buf(),
            what: "input missing: produce it with `tapas ensemble`".into(),
        });
    }
    let s = schema::ensemble_schema();
    let t = Table::read(path, &s)?;
    let columns = s
        .fields()
        .iter()
        .map(|f| match f.data_type() {
            arrow::datatypes::DataType::UInt32 => t.u32(f.name()).map(|v| ColumnData::U32(v.to_vec())),
            _ => t.f64(f.name()).map(|v| ColumnData::F64(v.to_vec())),
        })
        .collect::<Result<Vec<_>>>()?;
    let rows = ensemble_rows(&columns, &s);
    if rows.is_empty() {
        return Err(t.error("no rows: nothing to plot"));
    }
    Ok(rows)
}

/// The picture of configuration `tap` (default: the last) of the run in `dir`, with the members of layer
/// `layer` and the free-surface profile.
pub fn config_picture(dir: &Path, layer: &str, tap: Option<u32>) -> Result<ConfigPicture> {
    let configs = read_input(dir, schema::CONFIGS_FILE)?;
    let profile = read_input(dir, schema::PROFILE_FILE)?;
    let layer_name = schema::layer_file(layer);
    let members = read_input(dir, &layer_name)?;
    let taps = read_input(dir, schema::TAPS_FILE)?;
    let params = read_metadata(&dir.join(&layer_name))?
        .into_iter()
        .find(|(k, _)| k == crate::io::schema::metadata::STAGE_PARAMS)
        .and_then(|(_, v)| LayerParams::from_metadata(&v))
        .ok_or_else(|| {
            members.error("metadata `tapas.stage_params` missing or not `depth=… thickness=… wall_margin=…`")
        })?;
    let groups = configs.groups(run_col::TAP)?;
    let (tap, rows) = match tap {
        None => groups.last().cloned(),
        Some(t) => groups.iter().find(|(k, _)| *k == t).cloned(),
    }
    .ok_or_else(|| configs.error(&format!("no configuration for tap {tap:?}")))?;
    let (x, z) = (configs.f64(run_col::X)?, configs.f64(run_col::Z)?);
    let mut in_layer = vec![false; rows.len()];
    let grains = members.u32(run_col::GRAIN)?;
    for (t, r) in members.groups(run_col::TAP)? {
        if t == tap {
            for &g in &grains[r] {
                let slot = in_layer
                    .get_mut(g as usize)
                    .ok_or_else(|| members.error(&format!("tap {tap}: grain {g} out of range")))?;
                *slot = true;
            }
        }
    }
    let (px, pz) = (profile.f64(stage_col::XS)?, profile.f64(stage_col::SURFACE_Z)?);
    let pr = profile
        .groups(run_col::TAP)?
        .into_iter()
        .find(|(t, _)| *t == tap)
        .map(|(_, r)| r)
        .ok_or_else(|| profile.error(&format!("no profile for tap {tap}")))?;
    let cfg = crate::io::run_dir::read_run_info(dir)?;
    let trow = taps.u32(run_col::TAP)?.iter().position(|&t| t == tap);
    let gamma = trow.map(|k| taps.f64(run_col::GAMMA).map(|g| g[k])).transpose()?;
    let system = dir
        .components()
        .rev()
        .take(3)
        .collect::<Vec<_>>()
        .into_iter()
        .rev()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect::<Vec<_>>()
        .join(", ");
    Ok(ConfigPicture {
        title: format!(
            "{system}: tap {tap}{}, N = {}, layer D = {}, T = {}",
            gamma.map(|g| format!(" (Γ = {g})")).unwrap_or_default(),
            cfg.n_grains,
            params.depth,
            params.thickness
        ),
        width: cfg.width,
        x: x[rows.clone()].to_vec(),
        z: z[rows].to_vec(),
        in_layer,
        profile_x: px[pr.clone()].to_vec(),
        profile_z: pz[pr].to_vec(),
        layer_depths: [params.depth, params.depth + params.thickness],
    })
}
