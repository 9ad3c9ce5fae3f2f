//! The per-run analysis stages on the command line: surface, layer, voronoi, stress, observables, each
//! over a run directory or every complete run of a campaign tree, runs in parallel.

use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::Args;

use crate::analysis::layer::LayerParams;
use crate::analysis::stages::{layer_run, observables_run, stress_run, surface_run, voronoi_run};
use crate::analysis::surface::SurfaceParams;
use crate::io::run_dir::find_runs;

/// A run directory or a campaign tree (every complete run below it is processed).
#[derive(Debug, Args)]
pub struct PathArg {
    /// Run directory or campaign tree.
    pub path: PathBuf,
}

/// Flags of `tapas surface`.
#[derive(Debug, Args)]
pub struct SurfaceArgs {
    /// Run directory or campaign tree.
    pub path: PathBuf,
    /// Largest grid spacing of the profile [d].
    #[arg(long, default_value_t = 0.25)]
    pub dx: f64,
    /// Running-median window [d] (removes one-grain holes and lone grains on top).
    #[arg(long, default_value_t = 3.0)]
    pub median_width: f64,
    /// Moving-average window [d].
    #[arg(long, default_value_t = 2.0)]
    pub smooth_width: f64,
}

/// Flags of `tapas layer`.
#[derive(Debug, Args)]
pub struct LayerArgs {
    /// Run directory or campaign tree.
    pub path: PathBuf,
    /// Depth D of the layer's top below the free surface [d].
    #[arg(long, default_value_t = LayerParams::default().depth)]
    pub depth: f64,
    /// Thickness T [d] (the paper: 3; 15 for fluctuations).
    #[arg(long, default_value_t = LayerParams::default().thickness)]
    pub thickness: f64,
    /// Minimum distance of a layer grain's centre from the side walls [d].
    #[arg(long, default_value_t = LayerParams::default().wall_margin)]
    pub wall_margin: f64,
    /// A horizontal band: depth below the configuration's mean surface height, not the local surface
    /// (the paper's Sec. III D comparison; default name D…_T…_M…_flat; needs profile.parquet).
    #[arg(long)]
    pub flat: bool,
    /// Least height of a layer grain's centre above the base [d] (default 0; name suffix _B…).
    #[arg(long, default_value_t = LayerParams::default().base_margin)]
    pub base_margin: f64,
    /// Name of this layer definition (default from the parameters, e.g. D10_T3_M2).
    #[arg(long)]
    pub name: Option<String>,
    /// The layer whose default name this is (`D10_T3_M2_B2_flat`): its parameters read from the name,
    /// instead of the flags above (the pipelines name layers this way).
    #[arg(long, conflicts_with_all = ["depth", "thickness", "wall_margin", "flat", "base_margin", "name"])]
    pub from_name: Option<String>,
}

/// A path and the layer definition to use.
#[derive(Debug, Args)]
pub struct LayerRef {
    /// Run directory or campaign tree.
    pub path: PathBuf,
    /// Layer definition name (as written by `tapas layer`).
    #[arg(long, default_value = crate::analysis::layer::DEFAULT_NAME)]
    pub layer: String,
}

/// Runs `f` on every complete run under `path`, runs in parallel (rayon), printing one line per run;
/// the first error in run order is returned.
fn each_run(path: &Path, stage: &str, f: impl Fn(&Path) -> crate::Result<()> + Sync) -> anyhow::Result<()> {
    use rayon::prelude::*;
    let t0 = Instant::now();
    let runs = find_runs(path)?;
    let results: Vec<crate::Result<()>> = runs
        .par_iter()
        .map(|dir| {
            let t = Instant::now();
            // Shared: stages add their own files side by side, never beside a writer of the run.
            let r = crate::io::lock::lock_dir(dir, crate::io::lock::Access::Shared).and_then(|_lock| f(dir));
            if r.is_ok() {
                eprintln!("{stage}: {} ({:.2} s)", dir.display(), t.elapsed().as_secs_f64());
            }
            r
        })
        .collect();
    results.into_iter().collect::<crate::Result<Vec<()>>>()?;
    eprintln!(
        "{stage}: {} run(s) in {:.2} s",
        runs.len(),
        t0.elapsed().as_secs_f64()
    );
    Ok(())
}

pub(super) fn stage_surface(a: &SurfaceArgs) -> anyhow::Result<()> {
    let p = SurfaceParams {
        dx: a.dx,
        median_width: a.median_width,
        smooth_width: a.smooth_width,
    };
    p.validate()?;
    each_run(&a.path, "surface", |dir| surface_run(dir, &p))
}

pub(super) fn stage_layer(a: &LayerArgs) -> anyhow::Result<()> {
    let p = match &a.from_name {
        Some(n) => LayerParams::from_name(n).ok_or_else(|| {
            anyhow::anyhow!("--from-name {n}: not a layer's default name (D<depth>_T<thickness>_M<margin>[_B<base>][_flat])")
        })?,
        None => LayerParams {
            depth: a.depth,
            thickness: a.thickness,
            wall_margin: a.wall_margin,
            flat: a.flat,
            base_margin: a.base_margin,
        },
    };
    p.validate()?;
    let name = a.name.clone().unwrap_or_else(|| p.default_name());
    each_run(&a.path, "layer", |dir| layer_run(dir, &p, &name))
}

pub(super) fn stage_voronoi(a: &LayerRef) -> anyhow::Result<()> {
    each_run(&a.path, "voronoi", |dir| voronoi_run(dir, &a.layer))
}

pub(super) fn stage_stress(a: &PathArg) -> anyhow::Result<()> {
    each_run(&a.path, "stress", stress_run)
}

pub(super) fn stage_observables(a: &LayerRef) -> anyhow::Result<()> {
    each_run(&a.path, "observables", |dir| observables_run(dir, &a.layer))
}
