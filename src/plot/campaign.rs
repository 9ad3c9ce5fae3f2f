//! `tapas plot` as one call: the paper's figures of a campaign tree — Figs. 1 and 3–8 from the ensemble
//! tables of two layers, Fig. 2 from one run's stored configuration — written as SVG and PNG.

use std::path::{Path, PathBuf};

use super::figures::{self, FigureLayers};
use super::load::{config_picture, read_ensemble};
use crate::error::Result;
use crate::io::lock::TreeLocks;
use crate::io::run_dir::{find_runs, read_run_info};
use crate::io::schema;

/// Draws the figures of `tree` into `out`: means from layer `layers.means`, fluctuations from
/// `layers.fluct`. Every input is read before the first figure is written, so a bad input leaves every
/// figure as it was. Holds the runs and the two ensemble tables shared and `out` exclusive. Returns the
/// paths written.
pub fn campaign_figures(tree: &Path, layers: &FigureLayers, out: &Path) -> Result<Vec<PathBuf>> {
    let runs = find_runs(tree)?;
    let mut locks = TreeLocks::default();
    locks.read_runs(&runs)?;
    locks.read(&tree.join(schema::ensemble_file(layers.means)))?;
    locks.read(&tree.join(schema::ensemble_file(layers.fluct)))?;
    locks.write_dir(out)?;
    let means = read_ensemble(&tree.join(schema::ensemble_file(layers.means)))?;
    let fluct = read_ensemble(&tree.join(schema::ensemble_file(layers.fluct)))?;
    // The paper's Fig. 2: the widest system's (then tallest's) first realization, last configuration.
    let mut sized = Vec::new();
    for d in &runs {
        let c = read_run_info(d)?;
        sized.push((c.width, c.n_grains, d));
    }
    // Runs are sorted, so among equal sizes the first is realization 0 (max_by keeps the last maximum).
    let pick = sized
        .iter()
        .rev()
        .max_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)))
        .map(|s| s.2.clone())
        .unwrap_or_else(|| runs[0].clone());
    let pic = config_picture(&pick, layers.means, None)?;
    let mut written = figures::ensemble_figures(&means, &fluct, layers, out)?;
    written.extend(figures::configuration_figure(&pic, out, "fig2_configuration")?);
    Ok(written)
}
