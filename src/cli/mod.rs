//! Command-line interface: one clap subcommand per stage; each handler parses its flags, calls the
//! library and reports. One file per group of commands: simulate (simulate, campaign), stages (the
//! per-run analysis stages), statistics (ensemble, plot), report, perf (the benchmarks), interop (import,
//! export, info).

use clap::{Parser, Subcommand};

mod interop;
mod perf;
mod report;
mod simulate;
mod stages;
mod statistics;

pub use interop::{ExportCmd, ImportCmd, InfoArgs};
pub use perf::{BenchArgs, BenchChainArgs, BenchLammpsArgs, BenchSizesArgs, LeversArgs};
pub use report::ReportArgs;
pub use simulate::{CampaignArgs, SimulateArgs};
pub use stages::{LayerArgs, LayerRef, PathArg, SurfaceArgs};
pub use statistics::{EnsembleArgs, PlotArgs};

/// tapas — Tapped Packing Analysis Suite.
#[derive(Debug, Parser)]
#[command(name = "tapas", version, about, propagate_version = true)]
pub struct Cli {
    /// The stage to run.
    #[command(subcommand)]
    pub command: Command,
}

/// The stages.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Engine throughput (particle-steps per second) on settled packs, at rest and during a tap.
    Bench(BenchArgs),
    /// Seconds per analysis stage over a stored campaign (default 10 runs × 1000 configurations × 2000
    /// grains), 1 and 2 threads side by side, and the Voronoi tessellation of 100 000 points.
    BenchChain(BenchChainArgs),
    /// Speed against error: each setting that sets a tap's cost (static criterion, settle drag, dt, skin,
    /// model) against the reference, on one system; prints a Markdown report (and writes it with --out).
    Levers(LeversArgs),
    /// Side by side with LAMMPS on the same model and pack, serially: particle-steps per CPU second, steps
    /// per tap, CPU seconds per static configuration, and the ratios.
    BenchLammps(BenchLammpsArgs),
    /// How speed holds as the cell grows: packs of N = 546 to 38 376, tapas on 1 and 2 threads and LAMMPS
    /// for the same steps, at rest and in a tap, repeated; ranges, and a figure.
    BenchSizes(BenchSizesArgs),
    /// One realization: pour, settle, then the descending Γ ramp; every static configuration to Parquet.
    Simulate(SimulateArgs),
    /// Sizes × realizations into a hive-partitioned tree; skips finished runs, resumes unfinished ones.
    Campaign(CampaignArgs),
    /// Prints a commented default run.toml.
    InitConfig,
    /// Prints the analysis defaults (layers, K_avg) as `make` variables, for the pipelines to include.
    Defaults,
    /// Free-surface profile and grain depths of every configuration (surface.parquet, profile.parquet).
    Surface(SurfaceArgs),
    /// Membership of the layer of analysis (layer_NAME.parquet).
    Layer(LayerArgs),
    /// Voronoi areas and φ_local of the layer grains (voronoi_NAME.parquet).
    Voronoi(LayerRef),
    /// Force-moment tensor Σ of every grain (stress.parquet).
    Stress(PathArg),
    /// One row per configuration: N_a, φ_conf, Tr Σ, Σ components, z_cm, roughness, coordination.
    Observables(LayerRef),
    /// Campaign statistics: realization and ensemble averages, √N_a-scaled fluctuations, ε, collapse
    /// metric (realizations_NAME, ensemble_NAME, collapse_NAME .parquet at the tree's root).
    Ensemble(EnsembleArgs),
    /// Figures (SVG and PNG) from the ensemble tables: the paper's Figs. 1–8.
    Plot(PlotArgs),
    /// The paper's findings measured on a campaign, each with its error and a verdict: report.md and a
    /// self-contained report.html (figures embedded) next to the figures.
    Report(ReportArgs),
    /// Runs made elsewhere into run directories of the data contract (LAMMPS, LIGGGHTS dumps).
    #[command(subcommand)]
    Import(ImportCmd),
    /// Configurations for other tools: extended XYZ (OVITO, ASE), LAMMPS data files.
    #[command(subcommand)]
    Export(ExportCmd),
    /// What a run directory or campaign tree holds: systems, realizations, taps, flags, stages, sizes.
    Info(InfoArgs),
}
/// An error and its causes on one line, each said once: a cause whose text its parent already quotes
/// (`path: No space left on device` above `No space left on device`) is left out.
pub fn error_text(e: &anyhow::Error) -> String {
    let mut text = String::new();
    for cause in e.chain() {
        let c = cause.to_string();
        if text.is_empty() {
            text = c;
        } else if !text.contains(&c) {
            text = format!("{text}: {c}");
        }
    }
    text
}

/// The defaults the pipelines share with the commands, as `make` assignments that a command line or the
/// environment overrides (`?=`): the layers of the means and of the fluctuations, and K_avg.
pub fn make_defaults() -> String {
    format!(
        "# Written by `tapas defaults`: the commands' own defaults.\nLAYER ?= {}\nFLAYER ?= {}\nK_AVG ?= {}\n",
        crate::analysis::layer::DEFAULT_NAME,
        crate::analysis::layer::FLUCT_NAME,
        crate::ensemble::statistics::DEFAULT_K_AVG
    )
}

/// Runs the parsed command.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Bench(a) => perf::run_bench(&a),
        Command::BenchChain(a) => perf::run_bench_chain(&a),
        Command::Levers(a) => perf::run_levers(&a),
        Command::BenchLammps(a) => perf::run_bench_lammps(&a),
        Command::BenchSizes(a) => perf::run_bench_sizes(&a),
        Command::Simulate(a) => simulate::run_simulate(&a),
        Command::Campaign(a) => simulate::run_campaign_cmd(&a),
        Command::InitConfig => {
            print!("{}", crate::run::config::commented_default());
            Ok(())
        }
        Command::Defaults => {
            print!("{}", make_defaults());
            Ok(())
        }
        Command::Surface(a) => stages::stage_surface(&a),
        Command::Layer(a) => stages::stage_layer(&a),
        Command::Voronoi(a) => stages::stage_voronoi(&a),
        Command::Stress(a) => stages::stage_stress(&a),
        Command::Observables(a) => stages::stage_observables(&a),
        Command::Ensemble(a) => statistics::stage_ensemble(&a),
        Command::Plot(a) => statistics::stage_plot(&a),
        Command::Report(a) => report::run(&a),
        Command::Import(a) => interop::run_import(&a),
        Command::Export(a) => interop::run_export(&a),
        Command::Info(a) => interop::run_info(&a),
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn an_error_chain_says_each_cause_once() {
        let io = std::io::Error::from_raw_os_error(28);
        let e: anyhow::Error = crate::error::Error::io("t/a.parquet", io).into();
        let text = super::error_text(&e);
        assert_eq!(text, "t/a.parquet: No space left on device (os error 28)");
        let e = anyhow::anyhow!("inner cause").context("outer");
        assert_eq!(super::error_text(&e), "outer: inner cause");
    }

    #[test]
    fn the_make_defaults_are_the_commands_defaults() {
        assert_eq!(
            super::make_defaults().lines().skip(1).collect::<Vec<_>>(),
            ["LAYER ?= D10_T3_M2", "FLAYER ?= D10_T15_M2", "K_AVG ?= 100"]
        );
    }
}
