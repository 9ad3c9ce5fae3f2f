//! The chain cache (`--cache`, e.g. benches/levers-cache/): a chain's samples kept as JSON, bit for bit,
//! and reused only when the settings match and its first tap, run again, reproduces the kept state.

use super::measure::{Sample, paired};
use super::observe::LayerObservables;
use super::settings::LeversParams;
use crate::error::{Error, Result};
use crate::run::config::TapConfig;
use crate::sim::Params;
use crate::sim::pack::StaticCriterion;

/// A chain as kept on disk: every sample's floats as their bits, so a reuse is exact.
#[derive(serde::Serialize, serde::Deserialize)]
struct CachedChain {
    /// Everything the chain depends on, as `chain_key` writes it.
    key: String,
    /// `fingerprint` of the state after the first tap.
    first_tap: u64,
    /// `[Γ][tap]`.
    samples: Vec<Vec<CachedSample>>,
}

/// One `Sample`, floats as bits.
#[derive(serde::Serialize, serde::Deserialize)]
struct CachedSample {
    phi: u64,
    trace: u64,
    zcm: u64,
    cpu: u64,
    n_a: usize,
    settle_steps: u64,
    reached: bool,
}

impl CachedSample {
    fn of(x: &Sample) -> Self {
        CachedSample {
            phi: x.obs.phi.to_bits(),
            trace: x.obs.trace.to_bits(),
            zcm: x.obs.zcm.to_bits(),
            cpu: x.cpu.to_bits(),
            n_a: x.obs.n_a,
            settle_steps: x.settle_steps,
            reached: x.reached,
        }
    }

    fn sample(&self) -> Sample {
        Sample {
            obs: LayerObservables {
                phi: f64::from_bits(self.phi),
                trace: f64::from_bits(self.trace),
                zcm: f64::from_bits(self.zcm),
                n_a: self.n_a,
            },
            settle_steps: self.settle_steps,
            cpu: f64::from_bits(self.cpu),
            reached: self.reached,
            max_shift: 0.0,
        }
    }
}

/// What a chain depends on besides the engine's arithmetic (which the first tap's fingerprint checks):
/// the system, ramp, layer, model parameters, criterion and seed.
pub(super) fn chain_key(p: &LeversParams, params: &Params, criterion: &StaticCriterion, seed: u64) -> String {
    let params = Params {
        width: p.width,
        ..params.clone()
    };
    let l = &p.layer;
    serde_json::json!({
        "width": p.width, "height": p.height, "gammas": p.gammas, "taps": p.taps_per_gamma,
        "warmup": p.warmup, "seed": seed, "max_settle_steps": p.max_settle_steps,
        "layer": [l.depth, l.thickness, l.wall_margin], "criterion": criterion,
        "params": params, "tap": format!("{:?}", TapConfig::default()),
    })
    .to_string()
}

/// A chain's samples `[Γ][tap]` from the file `dir/{label}_…_seed{seed}.json` if it has the same `key` and
/// `run(true)`, the first tap run again, reproduces its fingerprint (an engine whose arithmetic changed
/// fails this); otherwise `run(false)` computes them and they are written there. A file that cannot be
/// read, or was kept for other settings, is recomputed and replaced, with a log line. Returns whether the
/// samples came from the file.
pub(super) fn cached_chain(
    p: &LeversParams,
    seed: u64,
    dir: &std::path::Path,
    label: &str,
    key: String,
    run: impl Fn(bool) -> Result<(Vec<Vec<Sample>>, u64)>,
    log: &(impl Fn(&str) + Sync),
) -> Result<(Vec<Vec<Sample>>, bool)> {
    let gammas: Vec<String> = p.gammas.iter().map(f64::to_string).collect();
    let label: String = label
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "+-.".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect();
    let name = format!(
        "{label}_L{}_h{}_G{}_K{}+{}_seed{seed}.json",
        p.width,
        p.height,
        gammas.join(","),
        p.taps_per_gamma,
        p.warmup
    );
    let path = dir.join(name);
    let kept = match std::fs::read(&path) {
        Ok(bytes) => match serde_json::from_slice::<CachedChain>(&bytes) {
            Ok(c)
                if c.key == key
                    && c.samples.len() == p.gammas.len()
                    && c.samples.iter().all(|g| g.len() == p.taps_per_gamma as usize) =>
            {
                Some(c)
            }
            Ok(_) => {
                log(&format!(
                    "{}: kept for other settings; recomputed",
                    path.display()
                ));
                None
            }
            Err(e) => {
                log(&format!("{}: unreadable ({e}); recomputed", path.display()));
                None
            }
        },
        Err(_) => None,
    };
    if let Some(c) = kept {
        let (_, first) = run(true)?;
        if first == c.first_tap {
            log(&format!("seed {seed}: {} (first tap verified)", path.display()));
            let samples = c
                .samples
                .iter()
                .map(|g| g.iter().map(CachedSample::sample).collect())
                .collect();
            return Ok((samples, true));
        }
        log(&format!(
            "{}: the first tap no longer reproduces it (the engine changed); recomputed",
            path.display()
        ));
    }
    let (samples, first_tap) = run(false)?;
    let c = CachedChain {
        key,
        first_tap,
        samples: samples
            .iter()
            .map(|g| g.iter().map(CachedSample::of).collect())
            .collect(),
    };
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let text = serde_json::to_vec(&c).map_err(|e| Error::Format {
        path: path.clone(),
        what: e.to_string(),
    })?;
    crate::io::run_dir::atomic_write(&path, &text)?;
    Ok((samples, false))
}

/// The reference chain of `seed` through `cached_chain` (the paired run with the reference as its one
/// settle variant is that chain).
pub(super) fn cached_reference(
    p: &LeversParams,
    seed: u64,
    dir: &std::path::Path,
    log: &(impl Fn(&str) + Sync),
) -> Result<(Vec<Vec<Vec<Sample>>>, bool)> {
    let params = Params::default();
    let key = chain_key(p, &params, &p.settles[0].criterion, seed);
    let run = |first_tap_only| {
        let (s, first) = paired(p, seed, first_tap_only, log)?;
        Ok((
            s.into_iter()
                .map(|g| g.into_iter().map(|t| t[0]).collect())
                .collect(),
            first,
        ))
    };
    let (s, cached) = cached_chain(p, seed, dir, "reference", key, run, log)?;
    Ok((
        s.into_iter()
            .map(|g| g.into_iter().map(|x| vec![x]).collect())
            .collect(),
        cached,
    ))
}
