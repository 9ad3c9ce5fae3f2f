//! Campaign statistics and figures on the command line: `tapas ensemble` (realization and ensemble
//! tables, collapse metric, printed summary) and `tapas plot`.

use std::path::PathBuf;
use std::time::Instant;

use clap::Args;

use crate::ensemble::statistics::EnsembleParams;
use crate::ensemble::summary;
use crate::ensemble::tables::write_ensemble;
use crate::plot::campaign::campaign_figures;
use crate::plot::figures::FigureLayers;

/// Flags of `tapas ensemble`.
#[derive(Debug, Args)]
pub struct EnsembleArgs {
    /// Campaign tree (L=…/h=…/realization=…/).
    pub path: PathBuf,
    /// Layer definition whose observables are averaged.
    #[arg(long, default_value = crate::analysis::layer::DEFAULT_NAME)]
    pub layer: String,
    /// Configurations averaged per realization and Γ: the last K_avg at that Γ (the paper: 100).
    #[arg(long, default_value_t = crate::ensemble::statistics::DEFAULT_K_AVG)]
    pub k_avg: u32,
    /// Abscissae sampled on the common range of the h-curves by the collapse metric.
    #[arg(long, default_value_t = 50)]
    pub samples: usize,
}

/// Flags of `tapas plot`.
#[derive(Debug, Args)]
pub struct PlotArgs {
    /// Campaign tree holding the ensemble tables.
    pub path: PathBuf,
    /// Layer of the means (φ, Tr Σ).
    #[arg(long, default_value = crate::analysis::layer::DEFAULT_NAME)]
    pub layer: String,
    /// Layer of the fluctuations (the paper: 15 d thick); default: --layer.
    #[arg(long)]
    pub fluct_layer: Option<String>,
    /// Output directory (default: PATH/figures).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Width of Fig. 8 (default: the widest with two heights or more).
    #[arg(long)]
    pub width: Option<f64>,
}

pub(super) fn stage_ensemble(a: &EnsembleArgs) -> anyhow::Result<()> {
    let t0 = Instant::now();
    let p = EnsembleParams {
        layer: a.layer.clone(),
        k_avg: a.k_avg,
    };
    let out = write_ensemble(&a.path, &p, a.samples)?;
    for w in &out.warnings {
        eprintln!("ensemble: warning: {w}");
    }
    for n in &out.notes {
        eprintln!("ensemble: note: {n}");
    }
    print!("{}", summary::ensemble_table(&out.rows));
    print!("{}", summary::collapse_table(&out.collapse));
    let (rows, collapse, warnings) = (out.rows.len(), out.collapse.len(), out.warnings.len());
    let secs = t0.elapsed().as_secs_f64();
    eprintln!("ensemble: {rows} rows, {collapse} collapse rows, {warnings} warnings ({secs:.2} s)");
    Ok(())
}

pub(super) fn stage_plot(a: &PlotArgs) -> anyhow::Result<()> {
    let t0 = Instant::now();
    let out = a.out.clone().unwrap_or_else(|| a.path.join("figures"));
    let layers = FigureLayers {
        means: &a.layer,
        fluct: a.fluct_layer.as_deref().unwrap_or(&a.layer),
        fig8_width: a.width,
    };
    let written = campaign_figures(&a.path, &layers, &out)?;
    for w in &written {
        println!("{}", w.display());
    }
    let secs = t0.elapsed().as_secs_f64();
    eprintln!("plot: {} files in {} ({secs:.2} s)", written.len(), out.display());
    Ok(())
}
