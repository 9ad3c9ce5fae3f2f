//! The benchmarks on the command line: `tapas bench`, `bench-chain`, `bench-lammps`, `levers`.

use std::path::PathBuf;
use std::time::Instant;

use clap::Args;

use crate::perf::bench;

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

/// Flags of `tapas bench-sizes`.
#[derive(Debug, Args)]
pub struct BenchSizesArgs {
    /// Grain counts timed, among 546, 2132, 8528 and 38376 (default: all).
    #[arg(long, value_delimiter = ',')]
    pub sizes: Vec<usize>,
    /// Steps of one timed segment (short ones are repeated to last about --seconds).
    #[arg(long, default_value_t = 3000)]
    pub steps: u64,
    /// Repetitions of the whole set, over which the ranges are given.
    #[arg(long, default_value_t = 3)]
    pub reps: usize,
    /// Thread counts of tapas.
    #[arg(long, value_delimiter = ',', default_value = "1,2")]
    pub threads: Vec<usize>,
    /// Phases timed: rest, tap.
    #[arg(long, value_delimiter = ',', default_value = "rest,tap")]
    pub phases: Vec<String>,
    /// The LAMMPS binary.
    #[arg(long, default_value = "lmp")]
    pub lmp: PathBuf,
    /// tapas only.
    #[arg(long)]
    pub no_lammps: bool,
    /// Wall seconds one timing should last about.
    #[arg(long, default_value_t = 2.0)]
    pub seconds: f64,
    /// Leave out tapas on the packs in scrambled order (as taps started before grains were renumbered).
    #[arg(long)]
    pub no_scrambled: bool,
    /// Working directory: the packs (made once, reused), LAMMPS's files, the figure.
    #[arg(long, default_value = "target/bench-sizes")]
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

pub(super) fn run_bench(a: &BenchArgs) -> anyhow::Result<()> {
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
        crate::io::run_dir::atomic_write(out, text.as_bytes())?;
    }
    Ok(())
}

pub(super) fn run_bench_lammps(a: &BenchLammpsArgs) -> anyhow::Result<()> {
    use crate::perf::bench_lammps::{BenchSystem, SideBySide, side_by_side};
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
    let o = SideBySide {
        lmp: a.lmp.clone(),
        systems,
        gammas: a.gammas.clone(),
        taps: a.taps,
        seed: a.seed,
        quick_settle: !a.no_fast,
        predicted: !a.no_predicted,
        jobs: a.jobs,
        dir: a.dir.clone(),
    };
    let text = side_by_side(&o, &mut |l| eprint!("{l}"))?;
    print_and_save(&text, a.out.as_deref())
}

pub(super) fn run_bench_sizes(a: &BenchSizesArgs) -> anyhow::Result<()> {
    use crate::perf::bench_sizes::{Options, SIZES, best_table, figure_series, measure, table};
    use crate::perf::lammps_steps::Phase;
    let cases: Vec<_> = if a.sizes.is_empty() {
        SIZES.to_vec()
    } else {
        a.sizes
            .iter()
            .map(|&n| {
                SIZES
                    .iter()
                    .copied()
                    .find(|c| c.n() == n)
                    .ok_or_else(|| crate::Error::Parameter {
                        name: "--sizes".into(),
                        value: n.to_string(),
                        allowed: "546, 2132, 8528, 38376".into(),
                    })
            })
            .collect::<crate::Result<_>>()?
    };
    let phases = a
        .phases
        .iter()
        .map(|p| match p.as_str() {
            "rest" => Ok(Phase::Rest),
            "tap" => Ok(Phase::Tap),
            _ => Err(crate::Error::Parameter {
                name: "--phases".into(),
                value: p.clone(),
                allowed: "rest, tap".into(),
            }),
        })
        .collect::<crate::Result<_>>()?;
    let o = Options {
        steps: a.steps.max(1),
        reps: a.reps.max(1),
        threads: a.threads.clone(),
        phases,
        lmp: (!a.no_lammps).then(|| a.lmp.clone()),
        seconds: a.seconds,
        scrambled: !a.no_scrambled,
    };
    let measured = measure(&cases, &o, &a.dir, &mut |l| eprintln!("bench-sizes: {l}"))?;
    let figure = crate::plot::bench::scaling_figure(&figure_series(&measured), &a.dir, "bench-sizes")?;
    let text = format!(
        "{}\n{} steps per segment (short ones repeated to about {} s), {} repetitions, ranges over them; tapas from \
         the settled pack's snapshot, LAMMPS `run` after `read_data` of the same pack (its Loop time). Figure: {}.\n\n\
         The fastest repetition of each (another tenant of the machine only slows a timing down):\n\n{}",
        table(&measured),
        o.steps,
        o.seconds,
        o.reps,
        figure[0].display(),
        best_table(&measured)
    );
    print_and_save(&text, a.out.as_deref())
}

pub(super) fn run_levers(a: &LeversArgs) -> anyhow::Result<()> {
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

pub(super) fn run_collisions(a: &LeversArgs, phases: usize) -> anyhow::Result<()> {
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

pub(super) fn run_bench_chain(a: &BenchChainArgs) -> anyhow::Result<()> {
    use crate::perf::bench_chain::{ChainSize, chain_report};
    let size = ChainSize {
        runs: a.runs,
        configs: a.configs,
        grains: a.grains,
        width: a.width,
    };
    print!(
        "{}",
        chain_report(&a.dir, &size, &a.threads, &mut |l| eprintln!("{l}"))?
    );
    Ok(())
}
