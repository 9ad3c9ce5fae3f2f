//! `tapas campaign`: sizes × realizations expanded into a hive-partitioned tree
//! (`L=27.3/h=20/realization=3/`), one realization per worker, finished runs skipped, unfinished ones resumed.

use std::path::{Path, PathBuf};
use std::sync::Mutex;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::io::lock::{Access, lock_dir};
use crate::io::run_dir::RUN_TOML;
use crate::run::config::RunConfig;
use crate::run::simulate::{Mode, Progress, Summary, is_complete, simulate_locked};

/// One system size: width L and nominal height h; N = ceil(h L), so that int(N/L) = h (paper Sec. III B).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct System {
    /// Cell width L [d] (non-commensurate with d).
    pub width: f64,
    /// Nominal height h = int(N/L).
    pub height: u32,
    /// Realizations of this system, when it is not the campaign's `realizations` (cheap systems can
    /// afford more).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub realizations: Option<u32>,
}

impl System {
    /// Number of grains N = ceil(h L).
    pub fn n_grains(&self) -> usize {
        (f64::from(self.height) * self.width).ceil() as usize
    }
    /// The hive partition path of realization `r`.
    pub fn partition(&self, r: u32) -> PathBuf {
        crate::io::run_dir::HiveKeys {
            width: self.width,
            height: f64::from(self.height),
            realization: r,
        }
        .partition()
    }
}

/// Most realizations a campaign may ask for per system.
pub const MAX_REALIZATIONS: u32 = 100_000;

/// campaign.toml.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CampaignConfig {
    /// System sizes.
    pub systems: Vec<System>,
    /// Realizations per system.
    pub realizations: u32,
    /// Seed of realization r is `seed_base + r`.
    #[serde(default = "default_seed_base")]
    pub seed_base: u64,
    /// Template for every run (its `n_grains`, `seed`, `model.width` are set per run).
    #[serde(default)]
    pub run: RunConfig,
}

fn default_seed_base() -> u64 {
    1
}

/// One run of a campaign.
#[derive(Debug, Clone)]
pub struct Job {
    /// Directory of the run.
    pub dir: PathBuf,
    /// Its configuration.
    pub config: RunConfig,
}

impl CampaignConfig {
    /// Parses campaign.toml; errors name the key.
    pub fn from_toml(text: &str, origin: &str) -> Result<CampaignConfig> {
        let c: CampaignConfig = toml::from_str(text).map_err(|e| Error::Format {
            path: origin.into(),
            what: e.to_string().trim_end().to_string(),
        })?;
        if c.systems.is_empty() {
            return Err(Error::Parameter {
                name: "systems".into(),
                value: "[]".into(),
                allowed: "at least one".into(),
            });
        }
        let counts = std::iter::once(("realizations".to_string(), c.realizations)).chain(
            c.systems
                .iter()
                .enumerate()
                .filter_map(|(k, s)| s.realizations.map(|r| (format!("systems[{k}].realizations"), r))),
        );
        for (name, r) in counts {
            if r == 0 {
                return Err(Error::Parameter {
                    name,
                    value: "0".into(),
                    allowed: ">= 1".into(),
                });
            }
            // A campaign is days of CPU: bound it before anything is built per realization.
            if r > MAX_REALIZATIONS {
                return Err(Error::Parameter {
                    name,
                    value: r.to_string(),
                    allowed: format!("1 ..= {MAX_REALIZATIONS}"),
                });
            }
        }
        for (k, s) in c.systems.iter().enumerate() {
            if let Some(j) = c.systems[..k]
                .iter()
                .position(|o| o.width == s.width && o.height == s.height)
            {
                return Err(Error::Parameter {
                    name: format!("systems[{k}]"),
                    value: format!("width = {}, height = {}", s.width, s.height),
                    allowed: format!("a system not listed before (it repeats systems[{j}])"),
                });
            }
            // Realizations differ only by their seed: validating one per system validates them all.
            c.job(s, 0, Path::new("."))
                .config
                .validate()
                .map_err(|e| match e {
                    Error::Parameter { name, value, allowed } => Error::Parameter {
                        name: format!("systems[{k}]: {name}"),
                        value,
                        allowed,
                    },
                    other => other,
                })?;
        }
        Ok(c)
    }

    /// Every run of the campaign under `root`, system by system.
    pub fn jobs(&self, root: &Path) -> Vec<Job> {
        let mut out = Vec::new();
        for s in &self.systems {
            for r in 0..s.realizations.unwrap_or(self.realizations) {
                out.push(self.job(s, r, root));
            }
        }
        out
    }

    /// Realization `r` of system `s`.
    fn job(&self, s: &System, r: u32, root: &Path) -> Job {
        let mut config = self.run.clone();
        config.n_grains = s.n_grains();
        config.model.width = s.width;
        config.seed = self.seed_base.wrapping_add(u64::from(r));
        config.threads = 1;
        Job {
            dir: root.join(s.partition(r)),
            config,
        }
    }
}

/// What happened to one run.
#[derive(Debug, Clone)]
pub struct JobOutcome {
    /// The run directory.
    pub dir: PathBuf,
    /// "skipped (complete)", "resumed", "new".
    pub how: &'static str,
    /// Simulation totals.
    pub summary: Summary,
    /// Who holds the run when another live process writes it (the run was left alone).
    pub held_by: Option<String>,
}

/// Runs every job with `workers` realizations at a time; finished runs are skipped, started ones resumed.
/// `report` receives each tap's progress with the run it belongs to.
pub fn run_campaign(
    jobs: &[Job],
    workers: usize,
    report: &(dyn Fn(&Path, &Progress) + Sync),
) -> Result<Vec<JobOutcome>> {
    let next = Mutex::new(0usize);
    let results: Mutex<Vec<(usize, Result<JobOutcome>)>> = Mutex::new(Vec::new());
    std::thread::scope(|scope| {
        for _ in 0..workers.max(1) {
            scope.spawn(|| {
                loop {
                    let k = {
                        let mut g = next.lock().unwrap_or_else(|e| e.into_inner());
                        let k = *g;
                        *g += 1;
                        k
                    };
                    let Some(job) = jobs.get(k) else { break };
                    let outcome = run_job(job, report);
                    let failed = outcome.is_err();
                    results
                        .lock()
                        .unwrap_or_else(|e| e.into_inner())
                        .push((k, outcome));
                    if failed {
                        break;
                    }
                }
            });
        }
    });
    let mut results = results.into_inner().unwrap_or_else(|e| e.into_inner());
    results.sort_by_key(|(k, _)| *k);
    results.into_iter().map(|(_, r)| r).collect()
}

fn run_job(job: &Job, report: &(dyn Fn(&Path, &Progress) + Sync)) -> Result<JobOutcome> {
    let dir = &job.dir;
    let outcome = |how: &'static str, summary: Summary, held_by: Option<String>| JobOutcome {
        dir: dir.clone(),
        how,
        summary,
        held_by,
    };
    if is_complete(dir) {
        return Ok(outcome("skipped (complete)", Summary::default(), None));
    }
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    // The state is read under the lock: another process may have started or finished the run meanwhile.
    let _lock = match lock_dir(dir, Access::Exclusive) {
        Ok(l) => l,
        // Another live process runs it: leave it alone, say so, and let the caller retry later.
        Err(Error::Locked { holder, .. }) => {
            return Ok(outcome("skipped (in use)", Summary::default(), Some(holder)));
        }
        Err(e) => return Err(e),
    };
    if is_complete(dir) {
        return Ok(outcome("skipped (complete)", Summary::default(), None));
    }
    let started = dir.join(RUN_TOML).is_file();
    let mode = if started { Mode::Resume } else { Mode::New };
    let summary = simulate_locked(Some(&job.config), dir, mode, |p| report(dir, p))?;
    Ok(outcome(if started { "resumed" } else { "new" }, summary, None))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_system_may_have_its_own_realization_count() {
        let c = CampaignConfig::from_toml(
            "realizations = 2\n[[systems]]\nwidth = 13.3\nheight = 10\nrealizations = 4\n[[systems]]\nwidth = 27.3\nheight = 10\n",
            "c.toml",
        )
        .unwrap();
        let jobs = c.jobs(Path::new("t"));
        let count = |w: &str| {
            jobs.iter()
                .filter(|j| j.dir.to_string_lossy().contains(w))
                .count()
        };
        assert_eq!((count("L=13.3"), count("L=27.3")), (4, 2));
        let bad = CampaignConfig::from_toml(
            "realizations = 2\n[[systems]]\nwidth = 13.3\nheight = 10\nrealizations = 0\n",
            "c.toml",
        );
        assert!(bad.unwrap_err().to_string().contains("systems[0].realizations"));
    }

    #[test]
    fn expands_sizes_and_realizations_into_hive_paths() {
        let c = CampaignConfig::from_toml(
            "realizations = 2\nseed_base = 10\n[[systems]]\nwidth = 27.3\nheight = 20\n[[systems]]\nwidth = 13.3\nheight = 10\n",
            "campaign.toml",
        )
        .unwrap();
        let jobs = c.jobs(Path::new("out"));
        assert_eq!(jobs.len(), 4);
        assert_eq!(jobs[1].dir, PathBuf::from("out/L=27.3/h=20/realization=1"));
        assert_eq!(jobs[1].config.n_grains, 546);
        assert_eq!(jobs[1].config.seed, 11);
        assert_eq!(jobs[2].config.n_grains, 133);
        assert_eq!(jobs[2].config.nominal_height(), 10);
    }
}
