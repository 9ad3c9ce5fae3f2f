//! `tapas report TREE`: the flags, then the report module (`crate::report`) does the work.

use std::path::PathBuf;

use clap::Args;

use crate::report::{ReportOptions, report, tally};

/// Flags of `tapas report`.
#[derive(Debug, Args)]
pub struct ReportArgs {
    /// Campaign tree holding the realization tables (`tapas ensemble` for each layer first).
    pub path: PathBuf,
    /// Layer of the means (the paper: 10 d below the surface, 3 d thick).
    #[arg(long, default_value = crate::analysis::layer::DEFAULT_NAME)]
    pub layer: String,
    /// Layer of the fluctuations (the paper: 15 d thick).
    #[arg(long, default_value = crate::analysis::layer::FLUCT_NAME)]
    pub fluct_layer: String,
    /// Configurations per realization and Γ in the pressure-depth profiles (F6): the last K_avg.
    #[arg(long, default_value_t = crate::ensemble::statistics::DEFAULT_K_AVG)]
    pub k_avg: u32,
    /// Least distance from the side walls of the grains in the pressure-depth profiles [d].
    #[arg(long, default_value_t = 2.0)]
    pub wall_margin: f64,
    /// Directory of the figures (`tapas plot --out`); default PATH/figures.
    #[arg(long)]
    pub figures: Option<PathBuf>,
    /// Where report.md and report.html go; default: the figures directory.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// `tapas report`.
pub fn run(a: &ReportArgs) -> anyhow::Result<()> {
    let t0 = std::time::Instant::now();
    let r = report(&ReportOptions {
        tree: a.path.clone(),
        layer: a.layer.clone(),
        fluct_layer: a.fluct_layer.clone(),
        k_avg: a.k_avg,
        wall_margin: a.wall_margin,
        figures: a.figures.clone(),
        out: a.out.clone(),
    })?;
    for f in &r.findings {
        println!("{:4} {:15} {}", f.id, f.verdict.tag(), f.value);
    }
    println!("{}", tally(&r.findings));
    for w in &r.written {
        println!("{}", w.display());
    }
    let secs = t0.elapsed().as_secs_f64();
    eprintln!("report: {} findings ({secs:.2} s)", r.findings.len());
    Ok(())
}
