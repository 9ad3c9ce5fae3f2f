//! Command-line interface: one clap subcommand per stage; each handler parses its flags, calls the
//! library and reports.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::{Args, Parser, Subcommand};

use crate::analysis::layer::LayerParams;
use crate::analysis::stages::{
    ObservablesInput, find_runs, input, layer_stage, observables_stage, output, stress_stage, surface_stage,
    voronoi_stage,
};
use crate::analysis::surface::SurfaceParams;
use crate::bench;
use crate::io::schema;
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

/// Runs the parsed command.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Bench(a) => run_bench(&a),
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
    }
}

/// Runs `f` on every complete run under `path`, printing one line per run.
fn each_run(path: &Path, stage: &str, f: impl Fn(&Path) -> crate::Result<()>) -> anyhow::Result<()> {
    for dir in find_runs(path)? {
        let t0 = Instant::now();
        f(&dir)?;
        eprintln!("{stage}: {} ({:.2} s)", dir.display(), t0.elapsed().as_secs_f64());
    }
    Ok(())
}

fn width_of(dir: &Path) -> crate::Result<f64> {
    Ok(crate::run::simulate::read_run_config(dir)?.model.width)
}

fn stage_surface(a: &SurfaceArgs) -> anyhow::Result<()> {
    let p = SurfaceParams {
        dx: a.dx,
        median_width: a.median_width,
        smooth_width: a.smooth_width,
    };
    p.validate()?;
    each_run(&a.path, "surface", |dir| {
        let configs = input(dir, schema::CONFIGS_FILE)?;
        let (depths, profile) = surface_stage(&configs, width_of(dir)?, &p)?;
        let params = format!("{p:?}");
        let inputs = [schema::CONFIGS_FILE];
        output(
            dir,
            schema::SURFACE_FILE,
            schema::surface_schema(),
            depths,
            "surface",
            &params,
            &inputs,
        )?;
        output(
            dir,
            schema::PROFILE_FILE,
            schema::profile_schema(),
            profile,
            "profile",
            &params,
            &inputs,
        )
    })
}

fn stage_layer(a: &LayerArgs) -> anyhow::Result<()> {
    let p = LayerParams {
        depth: a.depth,
        thickness: a.thickness,
        wall_margin: a.wall_margin,
    };
    p.validate()?;
    let name = a
        .name
        .clone()
        .unwrap_or_else(|| format!("D{}_T{}_M{}", a.depth, a.thickness, a.wall_margin));
    each_run(&a.path, "layer", |dir| {
        let configs = input(dir, schema::CONFIGS_FILE)?;
        let surf = input(dir, schema::SURFACE_FILE)?;
        let cols = layer_stage(&configs, &surf, width_of(dir)?, &p)?;
        let inputs = [schema::CONFIGS_FILE, schema::SURFACE_FILE];
        output(
            dir,
            &schema::layer_file(&name),
            schema::layer_schema(),
            cols,
            "layer",
            &format!("{p:?}"),
            &inputs,
        )
    })
}

fn stage_voronoi(a: &LayerRef) -> anyhow::Result<()> {
    let layer_file = schema::layer_file(&a.layer);
    each_run(&a.path, "voronoi", |dir| {
        let configs = input(dir, schema::CONFIGS_FILE)?;
        let layer = input(dir, &layer_file)?;
        let cols = voronoi_stage(&configs, &layer)?;
        let inputs = [schema::CONFIGS_FILE, layer_file.as_str()];
        output(
            dir,
            &schema::voronoi_file(&a.layer),
            schema::voronoi_schema(),
            cols,
            "voronoi",
            &a.layer,
            &inputs,
        )
    })
}

fn stage_stress(a: &PathArg) -> anyhow::Result<()> {
    each_run(&a.path, "stress", |dir| {
        let configs = input(dir, schema::CONFIGS_FILE)?;
        let contacts = input(dir, schema::CONTACTS_FILE)?;
        let cols = stress_stage(&configs, &contacts)?;
        let inputs = [schema::CONFIGS_FILE, schema::CONTACTS_FILE];
        output(
            dir,
            schema::STRESS_FILE,
            schema::stress_schema(),
            cols,
            "stress",
            "literal sign",
            &inputs,
        )
    })
}

fn stage_observables(a: &LayerRef) -> anyhow::Result<()> {
    let (layer_file, voronoi_file) = (schema::layer_file(&a.layer), schema::voronoi_file(&a.layer));
    each_run(&a.path, "observables", |dir| {
        let configs = input(dir, schema::CONFIGS_FILE)?;
        let contacts = input(dir, schema::CONTACTS_FILE)?;
        let profile = input(dir, schema::PROFILE_FILE)?;
        let layer = input(dir, &layer_file)?;
        let voronoi = input(dir, &voronoi_file)?;
        let stress = input(dir, schema::STRESS_FILE)?;
        let inp = ObservablesInput {
            configs: &configs,
            contacts: &contacts,
            profile: &profile,
            layer: &layer,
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
        let file = schema::observables_file(&a.layer);
        output(
            dir,
            &file,
            schema::observables_schema(),
            cols,
            "observables",
            &a.layer,
            &inputs,
        )
    })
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
    let jobs = cfg.jobs(&a.out);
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
