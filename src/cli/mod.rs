//! Command-line interface: one clap subcommand per stage; each handler parses its flags, calls the
//! library and reports.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::{Args, Parser, Subcommand};

mod report;

use crate::analysis::layer::LayerParams;
use crate::analysis::stages::{find_runs, layer_run, observables_run, stress_run, surface_run, voronoi_run};
use crate::analysis::surface::SurfaceParams;
use crate::ensemble::collapse::{CollapseRow, collapse};
use crate::ensemble::statistics::{EnsembleParams, ensemble};
use crate::io::parquet::write_table;
use crate::io::schema;
use crate::perf::bench;
use crate::plot::figures;
use crate::plot::load::{config_picture, read_ensemble};
use crate::run::campaign::{CampaignConfig, run_campaign};
use crate::run::config::{RunConfig, commented_default};
use crate::run::simulate::{Mode, Progress, simulate};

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
    /// One realization: pour, settle, then the descending Γ ramp; every static configuration to Parquet.
    Simulate(SimulateArgs),
    /// Sizes × realizations into a hive-partitioned tree; skips finished runs, resumes unfinished ones.
    Campaign(CampaignArgs),
    /// Prints a commented default run.toml.
    InitConfig,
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
    Report(report::ReportArgs),
}

/// Flags of `tapas ensemble`.
#[derive(Debug, Args)]
pub struct EnsembleArgs {
    /// Campaign tree (L=…/h=…/realization=…/).
    pub path: PathBuf,
    /// Layer definition whose observables are averaged.
    #[arg(long, default_value = "D10_T3_M2")]
    pub layer: String,
    /// Configurations averaged per realization and Γ: the last K_avg at that Γ (the paper: 100).
    #[arg(long, default_value_t = 100)]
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
    #[arg(long, default_value = "D10_T3_M2")]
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
    #[arg(long, default_value_t = 10.0)]
    pub depth: f64,
    /// Thickness T [d] (the paper: 3; 15 for fluctuations).
    #[arg(long, default_value_t = 3.0)]
    pub thickness: f64,
    /// Minimum distance of a layer grain's centre from the side walls [d].
    #[arg(long, default_value_t = 2.0)]
    pub wall_margin: f64,
    /// A horizontal band: depth below the configuration's mean surface height, not the local surface
    /// (the paper's Sec. III D comparison; default name D…_T…_M…_flat; needs profile.parquet).
    #[arg(long)]
    pub flat: bool,
    /// Name of this layer definition (default from the parameters, e.g. D10_T3_M2).
    #[arg(long)]
    pub name: Option<String>,
}

/// A path and the layer definition to use.
#[derive(Debug, Args)]
pub struct LayerRef {
    /// Run directory or campaign tree.
    pub path: PathBuf,
    /// Layer definition name (as written by `tapas layer`).
    #[arg(long, default_value = "D10_T3_M2")]
    pub layer: String,
}

/// Flags of `tapas simulate`.
#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// The run configuration (see `tapas init-config`).
    #[arg(long, required_unless_present = "resume")]
    pub config: Option<PathBuf>,
    /// Output run directory.
    #[arg(long, required_unless_present = "resume")]
    pub out: Option<PathBuf>,
    /// Continue the interrupted run in this directory from its checkpoint.
    #[arg(long, conflicts_with_all = ["config", "out", "force"])]
    pub resume: Option<PathBuf>,
    /// Replace the tapas output already in --out.
    #[arg(long)]
    pub force: bool,
    /// Override `seed`.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Override `tap.taps_per_gamma`.
    #[arg(long)]
    pub taps_per_gamma: Option<u32>,
    /// Override `n_grains`.
    #[arg(long)]
    pub n_grains: Option<usize>,
    /// Override `model.width`.
    #[arg(long)]
    pub width: Option<f64>,
    /// Override `threads`.
    #[arg(long)]
    pub threads: Option<usize>,
}

/// Flags of `tapas campaign`.
#[derive(Debug, Args)]
pub struct CampaignArgs {
    /// The campaign configuration (systems, realizations, run template).
    #[arg(long)]
    pub config: PathBuf,
    /// Root of the hive-partitioned tree.
    #[arg(long)]
    pub out: PathBuf,
    /// Realizations run at a time (default: the number of cores).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Print the partition of every run (`L=…/h=…/realization=…`), one per line, and exit.
    #[arg(long)]
    pub list: bool,
    /// Run only this partition (as printed by --list); lets make or a scheduler run realizations as
    /// separate jobs.
    #[arg(long)]
    pub only: Option<PathBuf>,
}

/// Flags of `tapas bench`.
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Steps timed per case.
    #[arg(long, default_value_t = 20_000)]
    pub steps: u64,
    /// Cap on the settling steps of each prepared pack.
    #[arg(long, default_value_t = 400_000)]
    pub settle_cap: u64,
    /// Only the N = 546 systems (skips N = 2132).
    #[arg(long)]
    pub quick: bool,
}

/// Flags of `tapas bench-chain`.
#[derive(Debug, Args)]
pub struct BenchChainArgs {
    /// Where the benchmark campaign is written (reused when complete).
    #[arg(long, default_value = "target/bench-chain")]
    pub dir: PathBuf,
    /// Runs in the campaign.
    #[arg(long, default_value_t = 10)]
    pub runs: usize,
    /// Configurations per run.
    #[arg(long, default_value_t = 1000)]
    pub configs: usize,
    /// Grains per configuration.
    #[arg(long, default_value_t = 2000)]
    pub grains: usize,
    /// Cell width (d).
    #[arg(long, default_value_t = 53.3)]
    pub width: f64,
    /// Thread counts timed, side by side.
    #[arg(long, value_delimiter = ',', default_value = "1,2")]
    pub threads: Vec<usize>,
}

/// Flags of `tapas bench-lammps`.
#[derive(Debug, Args)]
pub struct BenchLammpsArgs {
    /// The LAMMPS binary (Debian package `lammps`).
    #[arg(long, default_value = "lmp")]
    pub lmp: PathBuf,
    /// Systems as N:L.
    #[arg(long, value_delimiter = ',', default_value = "546:27.3,2132:53.3")]
    pub systems: Vec<String>,
    /// Γ values, descending.
    #[arg(long, value_delimiter = ',', default_value = "16,6")]
    pub gammas: Vec<f64>,
    /// Taps per Γ.
    #[arg(long, default_value_t = 2)]
    pub taps: u32,
    /// Seed of the prepared pack.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Leave out the lines of tapas with the settle of `pipelines/paper.toml` (translational KE < 1e-5,
    /// ballistic flight, the step 3.5e-4 once the bed has landed), with and without predicted velocities.
    #[arg(long)]
    pub no_fast: bool,
    /// Leave out the lines of tapas with that settle and predicted velocities (`[model]
    /// predicted_velocity`) at δt 2e-4 and at δt 3.5e-4.
    #[arg(long)]
    pub no_predicted: bool,
    /// Runs at a time (LAMMPS and tapas side by side; each serial and timed in CPU seconds).
    #[arg(long, default_value_t = 2)]
    pub jobs: usize,
    /// Working directory of the LAMMPS runs.
    #[arg(long, default_value = "target/bench-lammps")]
    pub dir: PathBuf,
    /// Also write the table to this file (atomically).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Flags of `tapas levers`.
#[derive(Debug, Args)]
pub struct LeversArgs {
    /// Cell width L (d).
    #[arg(long, default_value_t = 13.3)]
    pub width: f64,
    /// Nominal height h (N = ceil(h L)).
    #[arg(long, default_value_t = 20)]
    pub height: u32,
    /// Γ values, descending.
    #[arg(long, value_delimiter = ',', default_value = "16,6")]
    pub gammas: Vec<f64>,
    /// Taps per Γ that are averaged.
    #[arg(long, default_value_t = 40)]
    pub taps: u32,
    /// Taps per Γ discarded first.
    #[arg(long, default_value_t = 5)]
    pub warmup: u32,
    /// Seeds of the initial placement: each is a whole independent repetition, pooled in the report.
    #[arg(long, value_delimiter = ',', default_value = "1")]
    pub seeds: Vec<u64>,
    /// Layer depth D below the surface.
    #[arg(long, default_value_t = 10.0)]
    pub depth: f64,
    /// Layer thickness T.
    #[arg(long, default_value_t = 3.0)]
    pub thickness: f64,
    /// Only the paired settle levers (no separate chains for dt, skin and the model).
    #[arg(long)]
    pub no_chains: bool,
    /// Only the levers whose names contain one of these strings (the reference always runs), e.g. `dt`;
    /// `=NAME` keeps only the lever named exactly NAME (`=dt 2e-4`: the chain, not the settle step).
    #[arg(long, value_delimiter = ',')]
    pub only: Vec<String>,
    /// Only the single-collision table: restitution and friction of one collision against the time step,
    /// averaged over this many phases of the first contact (a few seconds; no taps).
    #[arg(long, value_name = "PHASES")]
    pub collisions: Option<usize>,
    /// With `--collisions`: the contact law sees predicted velocities (`[model] predicted_velocity`).
    #[arg(long, requires = "collisions")]
    pub predicted_velocity: bool,
    /// Tasks at a time (each single-threaded, timed in CPU seconds).
    #[arg(long, default_value_t = 2)]
    pub jobs: usize,
    /// Keep each seed's chains in this directory and reuse them in later runs with the same settings,
    /// each once its first tap, run again, reproduces it bit for bit: every chain lever, and the reference
    /// when it is the one settle lever (e.g. with `--only` naming chain levers alone).
    #[arg(long, value_name = "DIR")]
    pub cache: Option<PathBuf>,
    /// Also write the report to this file (atomically).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Runs the parsed command.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Bench(a) => run_bench(&a),
        Command::BenchChain(a) => run_bench_chain(&a),
        Command::Levers(a) => run_levers(&a),
        Command::BenchLammps(a) => run_bench_lammps(&a),
        Command::Simulate(a) => run_simulate(&a),
        Command::Campaign(a) => run_campaign_cmd(&a),
        Command::InitConfig => {
            print!("{}", commented_default());
            Ok(())
        }
        Command::Surface(a) => stage_surface(&a),
        Command::Layer(a) => stage_layer(&a),
        Command::Voronoi(a) => stage_voronoi(&a),
        Command::Stress(a) => stage_stress(&a),
        Command::Observables(a) => stage_observables(&a),
        Command::Ensemble(a) => stage_ensemble(&a),
        Command::Plot(a) => stage_plot(&a),
        Command::Report(a) => report::run(&a),
    }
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
            let r = f(dir);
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

fn stage_surface(a: &SurfaceArgs) -> anyhow::Result<()> {
    let p = SurfaceParams {
        dx: a.dx,
        median_width: a.median_width,
        smooth_width: a.smooth_width,
    };
    p.validate()?;
    each_run(&a.path, "surface", |dir| surface_run(dir, &p))
}

fn stage_layer(a: &LayerArgs) -> anyhow::Result<()> {
    let p = LayerParams {
        depth: a.depth,
        thickness: a.thickness,
        wall_margin: a.wall_margin,
        flat: a.flat,
    };
    p.validate()?;
    let name = a.name.clone().unwrap_or_else(|| p.default_name());
    each_run(&a.path, "layer", |dir| layer_run(dir, &p, &name))
}

fn stage_voronoi(a: &LayerRef) -> anyhow::Result<()> {
    each_run(&a.path, "voronoi", |dir| voronoi_run(dir, &a.layer))
}

fn stage_stress(a: &PathArg) -> anyhow::Result<()> {
    each_run(&a.path, "stress", stress_run)
}

fn stage_observables(a: &LayerRef) -> anyhow::Result<()> {
    each_run(&a.path, "observables", |dir| observables_run(dir, &a.layer))
}

fn stage_ensemble(a: &EnsembleArgs) -> anyhow::Result<()> {
    let t0 = Instant::now();
    let p = EnsembleParams {
        layer: a.layer.clone(),
        k_avg: a.k_avg,
    };
    let out = ensemble(&a.path, &p)?;
    for w in &out.warnings {
        eprintln!("ensemble: warning: {w}");
    }
    let (collapse_rows, notes) = collapse(&out.rows, a.samples);
    for n in &notes {
        eprintln!("ensemble: note: {n}");
    }
    let params = format!("layer={} k_avg={} samples={}", a.layer, a.k_avg, a.samples);
    let inputs = format!("{},{}", schema::observables_file(&a.layer), schema::TAPS_FILE);
    let meta = |table: &str| {
        vec![
            ("tapas.table".to_string(), table.to_string()),
            ("tapas.stage_params".to_string(), params.clone()),
            ("tapas.stage_inputs".to_string(), inputs.clone()),
            ("tapas.warnings".to_string(), out.warnings.join("\n")),
        ]
    };
    let write = |file: String, s: arrow::datatypes::SchemaRef, cols, table: &str| -> anyhow::Result<()> {
        let batch = schema::batch_from(s.clone(), cols)?;
        write_table(&a.path.join(file), s, &meta(table), &[batch])?;
        Ok(())
    };
    write(
        schema::realizations_file(&a.layer),
        schema::realizations_schema(),
        out.realizations.clone(),
        "realizations",
    )?;
    write(
        schema::ensemble_file(&a.layer),
        schema::ensemble_schema(),
        out.ensemble.clone(),
        "ensemble",
    )?;
    write(
        schema::collapse_file(&a.layer),
        schema::collapse_schema(),
        collapse_columns(&collapse_rows),
        "collapse",
    )?;
    println!(
        "{:>6} {:>4} {:>6} {:>7} {:>3} {:>6} {:>15} {:>15} {:>13} {:>15}",
        "L", "h", "Γ", "ε(Eq.2)", "R", "N_a", "φ ± sd", "−TrΣ ± sd", "Δφ√N_a", "ε measured"
    );
    for r in &out.rows {
        println!(
            "{:>6} {:>4} {:>6} {:>7.3} {:>3} {:>6.1} {:>8.4} ± {:<6.4} {:>7.2} ± {:<5.2} {:>6.3} ± {:<4.3} {:>7.2} ± {:<5.2}",
            r.width,
            r.height,
            r.gamma,
            r.eps_eq2,
            r.realizations,
            r.n_a,
            r.phi.mean,
            r.phi.err,
            -r.tr.mean,
            r.tr.err,
            r.dphi_sqrt_na.mean,
            r.dphi_sqrt_na.err,
            r.eps_measured.mean,
            r.eps_measured.err
        );
    }
    println!(
        "\ncollapse of the h-curves (mean max−min spread on the common range; ratio < 1: within error bars)"
    );
    println!(
        "{:>6} {:>9} {:>13} {:>3} {:>17} {:>10} {:>10} {:>7}",
        "L", "observable", "axis", "h's", "range", "spread", "mean err", "ratio"
    );
    for c in &collapse_rows {
        println!(
            "{:>6} {:>9} {:>13} {:>3} {:>8.3}–{:<8.3} {:>10.5} {:>10.5} {:>7}",
            c.width,
            c.observable,
            c.axis,
            c.curves,
            c.x_lo,
            c.x_hi,
            c.spread,
            c.mean_err,
            if c.mean_err > 0.0 {
                format!("{:.2}", c.spread / c.mean_err)
            } else {
                "–".into()
            }
        );
    }
    eprintln!(
        "ensemble: {} rows, {} collapse rows, {} warnings ({:.2} s)",
        out.rows.len(),
        collapse_rows.len(),
        out.warnings.len(),
        t0.elapsed().as_secs_f64()
    );
    Ok(())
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

fn stage_plot(a: &PlotArgs) -> anyhow::Result<()> {
    let t0 = Instant::now();
    let out = a.out.clone().unwrap_or_else(|| a.path.join("figures"));
    let means = read_ensemble(&a.path.join(schema::ensemble_file(&a.layer)))?;
    let fl = a.fluct_layer.as_deref().unwrap_or(&a.layer);
    let fluct = read_ensemble(&a.path.join(schema::ensemble_file(fl)))?;
    // The paper's Fig. 2: the widest system's (then tallest's) first realization, last configuration. Read
    // before any figure is written, so a bad input leaves every figure as it was.
    let runs = find_runs(&a.path)?;
    let mut sized = Vec::new();
    for d in &runs {
        let c = crate::io::run_dir::read_run_info(d)?;
        sized.push((c.width, c.n_grains, d));
    }
    // Runs are sorted, so among equal sizes the first is realization 0 (max_by keeps the last maximum).
    let pick = sized
        .iter()
        .rev()
        .max_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)))
        .map(|s| s.2.clone())
        .unwrap_or_else(|| runs[0].clone());
    let pic = config_picture(&pick, &a.layer, None)?;
    figures::register_fonts();
    let layers = figures::FigureLayers {
        means: &a.layer,
        fluct: fl,
        fig8_width: a.width,
    };
    let mut written = figures::ensemble_figures(&means, &fluct, &layers, &out)?;
    written.extend(figures::configuration_figure(&pic, &out, "fig2_configuration")?);
    for w in &written {
        println!("{}", w.display());
    }
    eprintln!(
        "plot: {} files in {} ({:.2} s)",
        written.len(),
        out.display(),
        t0.elapsed().as_secs_f64()
    );
    Ok(())
}

fn read_text(path: &Path) -> anyhow::Result<String> {
    std::fs::read_to_string(path).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))
}

/// Progress on stderr: a bar on a terminal, otherwise a plain line at most every 10 s and at the end.
struct Reporter {
    bar: Option<indicatif::ProgressBar>,
    last: Mutex<Instant>,
}

use std::sync::Mutex;

impl Reporter {
    fn new(total: u64) -> Reporter {
        let bar = std::io::stderr().is_terminal().then(|| {
            let b = indicatif::ProgressBar::new(total);
            if let Ok(style) = indicatif::ProgressStyle::with_template(
                "{elapsed_precise} [{bar:30}] {pos}/{len} taps  {msg}  ETA {eta}",
            ) {
                b.set_style(style);
            }
            b
        });
        Reporter {
            bar,
            last: Mutex::new(Instant::now()),
        }
    }

    fn tap(&self, label: &str, p: &Progress) {
        let r = &p.row;
        let msg = format!(
            "{label}Γ={} tap {} steps {}+{}{}",
            r.gamma,
            r.tap,
            r.cycle_steps,
            r.settle_steps,
            if r.reached_static {
                ""
            } else {
                " (settle cap hit: flagged)"
            }
        );
        if let Some(b) = &self.bar {
            b.inc(1);
            b.set_message(msg);
            return;
        }
        let mut last = self.last.lock().unwrap_or_else(|e| e.into_inner());
        if !r.reached_static || last.elapsed().as_secs_f64() >= 10.0 || p.done == p.total {
            eprintln!("[{}/{}] {msg} ({:.1} s)", p.done, p.total, p.seconds);
            *last = Instant::now();
        }
    }

    fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish();
        }
    }
}

fn run_simulate(a: &SimulateArgs) -> anyhow::Result<()> {
    let (config, dir, mode) = if let Some(dir) = &a.resume {
        (None, dir.clone(), Mode::Resume)
    } else {
        let (Some(path), Some(out)) = (&a.config, &a.out) else {
            anyhow::bail!("--config and --out are required unless --resume is given");
        };
        let mut cfg = RunConfig::from_toml(&read_text(path)?, &path.display().to_string())?;
        if let Some(v) = a.seed {
            cfg.seed = v;
        }
        if let Some(v) = a.taps_per_gamma {
            cfg.tap.taps_per_gamma = v;
        }
        if let Some(v) = a.n_grains {
            cfg.n_grains = v;
        }
        if let Some(v) = a.width {
            cfg.model.width = v;
        }
        if let Some(v) = a.threads {
            cfg.threads = v;
        }
        cfg.validate()?;
        (
            Some(cfg),
            out.clone(),
            if a.force { Mode::Force } else { Mode::New },
        )
    };
    let total = match &config {
        Some(c) => c.total_taps(),
        None => crate::run::simulate::read_run_config(&dir)?.total_taps(),
    };
    let rep = Reporter::new(u64::from(total));
    let t0 = Instant::now();
    let s = simulate(config.as_ref(), &dir, mode, |p| rep.tap("", p))?;
    rep.finish();
    if s.already_complete {
        eprintln!("{}: run already complete", dir.display());
        return Ok(());
    }
    eprintln!(
        "{}: {} taps, {} steps, {} flagged (settle cap), {} with spinning grains, {:.1} s ({:.1} s simulating, {:.2} s writing = {:.2} %)",
        dir.display(),
        s.taps,
        s.steps,
        s.capped,
        s.spinning,
        t0.elapsed().as_secs_f64(),
        s.sim_seconds,
        s.write_seconds,
        100.0 * s.write_seconds / s.sim_seconds.max(1e-9)
    );
    Ok(())
}

fn run_campaign_cmd(a: &CampaignArgs) -> anyhow::Result<()> {
    let cfg = CampaignConfig::from_toml(&read_text(&a.config)?, &a.config.display().to_string())?;
    let mut jobs = cfg.jobs(&a.out);
    if a.list {
        use std::io::Write as _;
        let mut out = std::io::stdout().lock();
        for j in &jobs {
            let rel = j.dir.strip_prefix(&a.out).unwrap_or(&j.dir);
            // A closed pipe (`| head`) ends the listing quietly.
            if writeln!(out, "{}", rel.display()).is_err() {
                break;
            }
        }
        return Ok(());
    }
    if let Some(only) = &a.only {
        let want = a.out.join(only);
        jobs.retain(|j| j.dir == want);
        if jobs.is_empty() {
            anyhow::bail!(
                "--only {}: no such run in {} (see `tapas campaign --list`)",
                only.display(),
                a.config.display()
            );
        }
    }
    let workers = a
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let total: u64 = jobs.iter().map(|j| u64::from(j.config.total_taps())).sum();
    let rep = Reporter::new(total);
    let root = a.out.clone();
    let outcomes = run_campaign(&jobs, workers, &|dir, p| {
        let label = dir.strip_prefix(&root).unwrap_or(dir).display().to_string();
        rep.tap(&format!("{label}: "), p)
    });
    rep.finish();
    let outcomes = outcomes?;
    for o in &outcomes {
        eprintln!(
            "{}: {} ({} taps, {} flagged)",
            o.dir.display(),
            o.how,
            o.summary.taps,
            o.summary.capped
        );
    }
    Ok(())
}

fn run_bench(a: &BenchArgs) -> anyhow::Result<()> {
    let mut systems = bench::default_systems();
    if a.quick {
        systems.retain(|s| s.n < 1000);
    }
    eprintln!("{}", bench::header());
    let rows = bench::run(&systems, a.steps, a.settle_cap, |line| eprintln!("{line}"))?;
    println!("{}", bench::header());
    for r in &rows {
        println!("{}", bench::format_row(r));
    }
    for pair in rows.chunks(2) {
        if let [one, two] = pair {
            println!(
                "{:<20} {:<10} 2 threads / 1 thread = {:.2}",
                one.system,
                one.phase,
                two.particle_steps_per_s / one.particle_steps_per_s
            );
        }
    }
    Ok(())
}

/// Prints a report and, with `--out`, writes it there too (atomically).
fn print_and_save(text: &str, out: Option<&std::path::Path>) -> anyhow::Result<()> {
    print!("{text}");
    if let Some(out) = out {
        crate::run::atomic_write(out, text.as_bytes())?;
    }
    Ok(())
}

fn run_bench_lammps(a: &BenchLammpsArgs) -> anyhow::Result<()> {
    use crate::perf::bench_lammps::{BenchSystem, lammps_taps, prepared, table, tapas_taps, work_dir};
    use crate::sim::pack::StaticCriterion;
    let mut systems = Vec::new();
    for s in &a.systems {
        let bad = || crate::Error::Parameter {
            name: "--systems".into(),
            value: s.clone(),
            allowed: "N:L, e.g. 546:27.3".into(),
        };
        let (n, l) = s.split_once(':').ok_or_else(bad)?;
        systems.push(BenchSystem {
            n: n.trim().parse().map_err(|_| bad())?,
            width: l.trim().parse().map_err(|_| bad())?,
        });
    }
    // The settle of `pipelines/paper.toml` (docs/speed-vs-error.md: each part within error).
    let fast = StaticCriterion::paper();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(a.jobs.max(1))
        .build()?;
    let mut rows = Vec::new();
    for sys in systems {
        eprintln!("N = {}, L = {}: preparing the pack", sys.n, sys.width);
        let engine = prepared(sys, a.seed)?;
        let dir = work_dir(&a.dir, sys);
        let plain = engine.params().clone();
        let jumps = crate::perf::levers::paper_settle_model(plain.clone());
        let predicted = crate::perf::levers::predicted_at_2e4(jumps.clone());
        let coarse = crate::perf::levers::predicted_at(jumps.clone(), fast.settle_dt);
        let reference = StaticCriterion::default();
        let mut variants = vec![(plain, reference, "tapas")];
        if !a.no_fast {
            variants.push((
                jumps,
                fast,
                "tapas, paper.toml settle: translational KE < 1e-5, ballistic flight (cell and grains), step 3.5e-4 below KE 1e-2",
            ));
            if !a.no_predicted {
                variants.push((
                    predicted,
                    fast,
                    "tapas, paper.toml settle and predicted velocities at δt 2e-4",
                ));
                variants.push((
                    coarse,
                    fast,
                    "tapas, paper.toml settle and predicted velocities at δt 3.5e-4",
                ));
            }
        }
        // LAMMPS on one worker, the tapas lines on the others (one after another with 2 jobs).
        let (lmp, ours) = pool.install(|| {
            rayon::join(
                || lammps_taps(&a.lmp, &engine, &a.gammas, a.taps, &dir),
                || {
                    use rayon::prelude::*;
                    variants
                        .par_iter()
                        .map(|(params, c, label)| tapas_taps(&engine, params, &a.gammas, a.taps, c, label))
                        .collect::<Vec<_>>()
                },
            )
        });
        let mut codes = vec![lmp?];
        for r in ours {
            codes.push(r?);
        }
        rows.push((sys, codes));
        eprint!("{}", table(&rows));
    }
    let text = format!(
        "{}\nΓ = {:?}, {} taps per Γ from the same prepared pack, seed {}; each code serial, {} at a time; \
         CPU seconds (LAMMPS: of the child process; tapas: of its thread).\n",
        table(&rows),
        a.gammas,
        a.taps,
        a.seed,
        a.jobs
    );
    print_and_save(&text, a.out.as_deref())
}

fn run_levers(a: &LeversArgs) -> anyhow::Result<()> {
    use crate::perf::levers::{LeversParams, default_chains, default_settles, measure, report};
    let layer = crate::analysis::layer::LayerParams {
        depth: a.depth,
        thickness: a.thickness,
        ..Default::default()
    };
    layer.validate()?;
    if let Some(phases) = a.collisions {
        return run_collisions(a, phases);
    }
    let keep = |name: &str| {
        a.only.is_empty()
            || a.only.iter().any(|o| match o.strip_prefix('=') {
                Some(exact) => name == exact,
                None => name.contains(o.as_str()),
            })
    };
    let p = LeversParams {
        width: a.width,
        height: a.height,
        gammas: a.gammas.clone(),
        taps_per_gamma: a.taps,
        warmup: a.warmup,
        seeds: a.seeds.clone(),
        layer,
        settles: default_settles()
            .into_iter()
            .enumerate()
            .filter(|(k, v)| *k == 0 || keep(&v.name))
            .map(|(_, v)| v)
            .collect(),
        chains: if a.no_chains {
            Vec::new()
        } else {
            default_chains().into_iter().filter(|v| keep(&v.name)).collect()
        },
        max_settle_steps: crate::run::config::TapConfig::default().max_settle_steps,
        cache: a.cache.clone(),
    };
    let t0 = Instant::now();
    let m = measure(&p, a.jobs, |l| {
        eprintln!("[{:.0} s] {l}", t0.elapsed().as_secs_f64())
    })?;
    let text = format!(
        "{}\n(tapas {} levers, {:.0} s wall on {} jobs)\n",
        report(&p, &m),
        env!("CARGO_PKG_VERSION"),
        t0.elapsed().as_secs_f64(),
        a.jobs
    );
    print_and_save(&text, a.out.as_deref())
}

/// The time steps of the collision table: the model's limit (20 steps per contact) down to 1/8 of the
/// paper's step.
const COLLISION_DTS: [f64; 6] = [3.5e-4, 2e-4, 1e-4, 5e-5, 2.5e-5, 1.25e-5];

fn run_collisions(a: &LeversArgs, phases: usize) -> anyhow::Result<()> {
    if phases == 0 {
        anyhow::bail!("--collisions: the number of phases must be at least 1");
    }
    let t0 = Instant::now();
    let base = crate::sim::Params {
        predicted_velocity: a.predicted_velocity,
        ..Default::default()
    };
    let text = format!(
        "{}\n(tapas {} levers --collisions {phases}{}, {:.2} s)\n",
        crate::sim::collision::collision_table(&base, &COLLISION_DTS, phases)?,
        env!("CARGO_PKG_VERSION"),
        if a.predicted_velocity {
            " --predicted-velocity"
        } else {
            ""
        },
        t0.elapsed().as_secs_f64()
    );
    print_and_save(&text, a.out.as_deref())
}

fn run_bench_chain(a: &BenchChainArgs) -> anyhow::Result<()> {
    use crate::analysis::voronoi::{bench_points, cell_areas, delaunay_only};
    use crate::perf::bench_chain::{ChainSize, prepare, time_stages};
    let size = ChainSize {
        runs: a.runs,
        configs: a.configs,
        grains: a.grains,
        width: a.width,
    };
    let made = prepare(&a.dir, &size, &mut |l| eprintln!("{l}"))?;
    if made > 0.0 {
        eprintln!("campaign written in {made:.1} s");
    }
    // Voronoi of 100 000 points on one core: best of 3.
    let pts = bench_points(100_000, 3);
    let ids: Vec<u32> = (0..pts.len() as u32).collect();
    let (mut best, mut spade_only) = (f64::INFINITY, f64::INFINITY);
    for _ in 0..3 {
        let t0 = Instant::now();
        std::hint::black_box(delaunay_only(&ids, &pts)?);
        spade_only = spade_only.min(t0.elapsed().as_secs_f64());
        let t0 = Instant::now();
        let cells = cell_areas(&ids, &pts)?;
        best = best.min(t0.elapsed().as_secs_f64());
        std::hint::black_box(cells);
    }
    let total = a.runs * a.configs;
    println!(
        "chain over {} runs × {} configurations × {} grains = {total} configurations",
        a.runs, a.configs, a.grains
    );
    println!(
        "{:<12} {:>7} {:>9} {:>12}",
        "stage", "threads", "seconds", "configs/s"
    );
    let mut sums = Vec::new();
    for &t in &a.threads {
        let times = time_stages(&a.dir, t)?;
        let mut sum = 0.0;
        for s in &times {
            println!(
                "{:<12} {:>7} {:>9.2} {:>12.0}",
                s.stage,
                s.threads,
                s.seconds,
                total as f64 / s.seconds
            );
            sum += s.seconds;
        }
        println!(
            "{:<12} {:>7} {:>9.2} {:>12.0}",
            "chain",
            t,
            sum,
            total as f64 / sum
        );
        sums.push((t, sum));
    }
    if let [(t1, s1), (t2, s2), ..] = sums[..] {
        println!("chain speed-up {t2} threads / {t1} thread(s) = {:.2}", s1 / s2);
    }
    println!(
        "voronoi 100000 points, 1 thread: {best:.3} s (best of 3); spade's Delaunay alone {spade_only:.3} s, \
         cell areas {:.3} s",
        best - spade_only
    );
    Ok(())
}
