//! The paper's figures (Gago, Maza & Pugnaloni 2015, Figs. 2–8) drawn from the ensemble rows and one
//! configuration picture, each written as SVG and PNG.
//!
//! Tr Σ is stored with its literal sign (negative under compression); the figures plot −Tr Σ so the
//! curves are positive, and say so on the axis.

use std::path::{Path, PathBuf};

use super::data::ConfigPicture;
use super::picture::Picture;
use super::render::{Grid, write_svg_png};
use crate::ensemble::rows::EnsembleRow;
use crate::error::{Error, Result};

mod against_gamma;
mod epsilon;
mod fluctuations;
pub(crate) mod labels;
pub(crate) mod systems;
#[cfg(test)]
mod tests;

pub use super::render::register_fonts;
use against_gamma::{fig3, fig4};
use epsilon::fig8_default_width;
use epsilon::{eps_readings, fig8};
use fluctuations::{fig5, fig6, fig7};
use labels::layer_title;
pub(crate) use labels::{MINUS_TR_SIGMA, PHI};
use systems::Systems;
pub(crate) use systems::fmt_dim;

/// The layers the figures are drawn from, and the width of Fig. 8.
#[derive(Debug, Clone, Copy)]
pub struct FigureLayers<'a> {
    /// Layer of the means (the paper: D10_T3); Figs. 3, 4 and 8.
    pub means: &'a str,
    /// Layer of the fluctuations (the paper: D10_T15); Figs. 5, 6 and 7, as the paper's.
    pub fluct: &'a str,
    /// Width of Fig. 8; default: the widest with two heights or more (else the widest).
    pub fig8_width: Option<f64>,
}

/// Writes all ensemble figures into `out_dir` (created if missing), each as `<name>.svg` and
/// `<name>.png`: `fig1_systems`, `fig3_phi_gamma`, `fig4_tr_gamma`, `fig5_fluctuations`, `fig6_tr_phi`,
/// `fig7_phase`, `fig8_epsilon`, `fig8_epsilon_readings`.
///
/// `means` is the ensemble of the thin layer (φ, Tr Σ; Figs. 3, 4, 8); `fluct` the ensemble of the thick
/// layer (Figs. 5–7, as the paper's; may be the same slice). Each figure names its layer in its title.
/// Every figure plots −Tr Σ (Tr Σ is negative under compression). Each system (L, h) keeps one colour and
/// marker in all figures; points are joined in ramp order and non-finite values are skipped. Returns the
/// paths written, sorted.
pub fn ensemble_figures(
    means: &[EnsembleRow],
    fluct: &[EnsembleRow],
    layers: &FigureLayers,
    out_dir: &Path,
) -> Result<Vec<PathBuf>> {
    if means.is_empty() && fluct.is_empty() {
        return Err(Error::Format {
            path: out_dir.to_path_buf(),
            what: "no ensemble rows: nothing to plot".into(),
        });
    }
    register_fonts();
    std::fs::create_dir_all(out_dir).map_err(|e| Error::io(out_dir, e))?;
    let mut written = vec![];
    for (name, grid) in &grids(means, fluct, layers) {
        written.extend(write_svg_png(grid, out_dir, name)?);
    }
    written.sort();
    Ok(written)
}

/// The ensemble figures as drawings, by file stem (what [`ensemble_figures`] writes).
pub(crate) fn grids(
    means: &[EnsembleRow],
    fluct: &[EnsembleRow],
    layers: &FigureLayers,
) -> Vec<(&'static str, Grid)> {
    let systems = Systems::new(means.iter().chain(fluct));
    let width = layers
        .fig8_width
        .or_else(|| fig8_default_width(means))
        .or_else(|| systems.distinct(|s| s.0).last().copied())
        .unwrap_or(f64::NAN);
    [
        ("fig1_systems", systems::fig1(&systems, means)),
        (
            "fig3_phi_gamma",
            fig3(&systems, means).titled(layer_title("Fig. 3", layers.means)),
        ),
        (
            "fig4_tr_gamma",
            fig4(&systems, means).titled(layer_title("Fig. 4", layers.means)),
        ),
        ("fig5_fluctuations", fig5(&systems, fluct, layers.fluct)),
        ("fig6_tr_phi", fig6(&systems, fluct, layers.fluct)),
        ("fig7_phase", fig7(&systems, fluct, layers.fluct)),
        ("fig8_epsilon", fig8(&systems, means, width, layers.means)),
        ("fig8_epsilon_readings", eps_readings(&systems, means)),
    ]
    .into()
}

/// Writes the configuration picture (paper Fig. 2 analogue) as `<name>.svg` and `<name>.png`: grains as
/// circles of diameter d at equal aspect ratio, layer grains highlighted, the free surface and the two
/// layer bounds (the surface shifted down by `layer_depths`) drawn as lines. Returns the paths, sorted.
pub fn configuration_figure(pic: &ConfigPicture, out_dir: &Path, name: &str) -> Result<Vec<PathBuf>> {
    register_fonts();
    let svg = out_dir.join(format!("{name}.svg"));
    let picture = Picture::new(pic).map_err(|what| Error::Format { path: svg, what })?;
    std::fs::create_dir_all(out_dir).map_err(|e| Error::io(out_dir, e))?;
    let mut written = write_svg_png(&picture, out_dir, name)?;
    written.sort();
    Ok(written)
}
