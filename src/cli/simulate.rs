//! Simulating on the command line: `tapas simulate` (one realization) and `tapas campaign` (sizes ×
//! realizations), with progress on stderr.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Instant;

use clap::Args;

use crate::run::campaign::{CampaignConfig, run_campaign};
use crate::run::config::RunConfig;
use crate::run::config::split_recorded_version;
use crate::run::simulate::{Mode, Progress, simulate};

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

fn read_text(path: &Path) -> anyhow::Result<String> {
    std::fs::read_to_string(path).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))
}

/// Progress on stderr: a bar on a terminal, otherwise a plain line at most every 10 s and at the end.
struct Reporter {
    bar: Option<indicatif::ProgressBar>,
    last: Mutex<Instant>,
}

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

pub(super) fn run_simulate(a: &SimulateArgs) -> anyhow::Result<()> {
    let (config, dir, mode) = if let Some(dir) = &a.resume {
        (None, dir.clone(), Mode::Resume)
    } else {
        let (Some(path), Some(out)) = (&a.config, &a.out) else {
            anyhow::bail!("--config and --out are required unless --resume is given");
        };
        // A run directory's run.toml re-makes that run: its recorded version is checked, the rest read.
        let (text, version) = split_recorded_version(&read_text(path)?);
        if let Some(v) = version.filter(|v| v != env!("CARGO_PKG_VERSION")) {
            eprintln!(
                "simulate: warning: {} was written by tapas {v}, this is {}; the run may differ",
                path.display(),
                env!("CARGO_PKG_VERSION")
            );
        }
        let mut cfg = RunConfig::from_toml(&text, &path.display().to_string())?;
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

pub(super) fn run_campaign_cmd(a: &CampaignArgs) -> anyhow::Result<()> {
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
        match &o.held_by {
            Some(holder) => eprintln!("{}: {} by {holder}", o.dir.display(), o.how),
            None => eprintln!(
                "{}: {} ({} taps, {} flagged)",
                o.dir.display(),
                o.how,
                o.summary.taps,
                o.summary.capped
            ),
        }
    }
    let held = outcomes.iter().filter(|o| o.held_by.is_some()).count();
    if held > 0 {
        // EX_TEMPFAIL: Make and Snakemake see a failure and retry the target later.
        eprintln!(
            "campaign: {held} run(s) in use by another process were left alone; run again when it has finished"
        );
        std::process::exit(75);
    }
    Ok(())
}
