//! Running the levers study: the paired reference chain with every settle variant after each cycle, the
//! chain variants, each seed in parallel, and what they measure (`Sample`, `SeedRun`, `Measured`).

use rayon::prelude::*;

use super::cache::{cached_chain, cached_reference, chain_key};
use super::observe::{LayerObservables, layer_observables};
use super::settings::{ChainVariant, LeversParams};
use crate::error::{Error, Result};
use crate::perf::cputime;
use crate::run::config::TapConfig;
use crate::run::simulate::{run_cycle, tap as run_tap};
use crate::sim::pack::{StaticCriterion, settle, settled_pack};
use crate::sim::{Engine, Params};

/// One settle of one tap.
#[derive(Debug, Clone, Copy)]
pub struct Sample {
    /// Observables at rest.
    pub obs: LayerObservables,
    /// Steps of the settle.
    pub settle_steps: u64,
    /// CPU seconds of the cycle plus this settle (cost of one static configuration).
    pub cpu: f64,
    /// Whether the criterion was met before the cap.
    pub reached: bool,
    /// Largest distance of a grain from where the reference settle put it (0 for the reference).
    pub max_shift: f64,
}

/// Everything measured from one seed: `paired[g][t][v]` for Γ index g, averaged tap t, settle variant v;
/// `chains[c][g][t]`.
#[derive(Debug, Clone)]
pub struct SeedRun {
    /// The seed of the initial placement.
    pub seed: u64,
    /// Paired settles.
    pub paired: Vec<Vec<Vec<Sample>>>,
    /// Chain variants.
    pub chains: Vec<Vec<Vec<Sample>>>,
    /// Whether the reference chain was read from the cache (its CPU seconds are then those of the run
    /// that computed it).
    pub reference_cached: bool,
    /// Whether each chain variant was read from the cache.
    pub chains_cached: Vec<bool>,
}

/// Everything measured, one entry per seed in the order of `LeversParams::seeds`.
#[derive(Debug, Clone)]
pub struct Measured {
    /// Per seed.
    pub runs: Vec<SeedRun>,
}

fn prepared(p: &LeversParams, params: &Params, c: &StaticCriterion, seed: u64) -> Result<Engine> {
    settled_pack(params, p.n_grains(), seed, c, p.max_settle_steps)
}

fn max_shift(a: &Engine, b: &Engine) -> f64 {
    a.kinematics()
        .iter()
        .zip(b.kinematics())
        .map(|(p, q)| (p.x - q.x).norm())
        .fold(0.0, f64::max)
}

/// The paired run: one reference chain; after each cycle every settle variant from the same state. Also
/// returns the fingerprint of the chain's state after its first tap; with `first_tap_only` it stops there.
pub(super) fn paired(
    p: &LeversParams,
    seed: u64,
    first_tap_only: bool,
    log: &(impl Fn(&str) + Sync),
) -> Result<(Vec<Vec<Vec<Sample>>>, u64)> {
    let params = Params {
        width: p.width,
        ..Params::default()
    };
    let tap = TapConfig::default();
    let reference = p.settles[0].criterion;
    let mut engine = prepared(p, &params, &reference, seed)?;
    let mut out = Vec::new();
    let mut first = None;
    for &gamma in &p.gammas {
        let mut taps = Vec::new();
        for t in 0..p.warmup + p.taps_per_gamma {
            let (zmax, cycle_cpu) =
                cputime::timed(|| run_cycle(&mut engine, tap.amplitude(gamma), tap.omega()));
            zmax?;
            let snap = engine.snapshot();
            let settled: Vec<Result<(Engine, u64, bool, f64)>> = p
                .settles
                .par_iter()
                .map(|v| {
                    let vp = Params {
                        ballistic: v.ballistic,
                        ballistic_grains: v.ballistic_grains,
                        ..params.clone()
                    };
                    let mut e = Engine::from_snapshot(vp, &snap, 1)?;
                    let (out, cpu) =
                        cputime::timed(|| settle(&mut e, &v.criterion, p.max_settle_steps, |_| {}));
                    let out = out?;
                    e.stop_drive();
                    Ok((e, out.steps, out.reached, cpu))
                })
                .collect();
            let settled = settled.into_iter().collect::<Result<Vec<_>>>()?;
            if t >= p.warmup {
                let mut row = Vec::new();
                for (e, steps, reached, cpu) in &settled {
                    row.push(Sample {
                        obs: layer_observables(e, &p.layer)?,
                        settle_steps: *steps,
                        cpu: cycle_cpu + cpu,
                        reached: *reached,
                        max_shift: max_shift(e, &settled[0].0),
                    });
                }
                taps.push(row);
            }
            engine = settled.into_iter().next().map(|s| s.0).ok_or_else(|| {
                Error::Geometry("no settle variants: the first one is the reference".into())
            })?;
            if first.is_none() {
                first = Some(fingerprint(&engine));
                if first_tap_only {
                    return Ok((out, first.unwrap_or_default()));
                }
            }
            log(&format!(
                "seed {seed} paired: Γ = {gamma}, tap {}/{}",
                t + 1,
                p.warmup + p.taps_per_gamma
            ));
        }
        out.push(taps);
    }
    Ok((out, first.unwrap_or_default()))
}

/// FNV-1a over the bits of every grain's position, velocity and angular velocity: equal fingerprints
/// mean, but for a 2^-64 chance, the same state to the last bit.
fn fingerprint(engine: &Engine) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for k in engine.kinematics() {
        for x in k.x.iter().chain(k.v.iter()).chain(k.omega.iter()) {
            for b in x.to_bits().to_le_bytes() {
                h = (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
            }
        }
    }
    h
}

/// One chain variant: its own prepared pack and ramp, observables after every averaged tap.
/// Also returns the fingerprint of the state after the first tap; with `first_tap_only` it stops there.
fn chain(
    p: &LeversParams,
    v: &ChainVariant,
    seed: u64,
    first_tap_only: bool,
    log: &(impl Fn(&str) + Sync),
) -> Result<(Vec<Vec<Sample>>, u64)> {
    let params = Params {
        width: p.width,
        ..v.params.clone()
    };
    params.validate()?;
    let tap = TapConfig::default();
    let mut engine = prepared(p, &params, &v.criterion, seed)?;
    let mut out = Vec::new();
    let mut first = None;
    for &gamma in &p.gammas {
        let mut taps = Vec::new();
        for t in 0..p.warmup + p.taps_per_gamma {
            let (res, cpu) = cputime::timed(|| {
                let (a, w) = (tap.amplitude(gamma), tap.omega());
                run_tap(&mut engine, a, w, &v.criterion, p.max_settle_steps)
            });
            let (_, o, _) = res?;
            let (steps, reached) = (o.steps, o.reached);
            if first.is_none() {
                first = Some(fingerprint(&engine));
                if first_tap_only {
                    return Ok((out, first.unwrap_or_default()));
                }
            }
            if t >= p.warmup {
                taps.push(Sample {
                    obs: layer_observables(&engine, &p.layer)?,
                    settle_steps: steps,
                    cpu,
                    reached,
                    max_shift: f64::NAN,
                });
            }
        }
        log(&format!("seed {seed} chain {}: Γ = {gamma} done", v.name));
        out.push(taps);
    }
    Ok((out, first.unwrap_or_default()))
}

/// Runs the paired experiment and the chains, `jobs` at a time (each task single-threaded, so its CPU
/// seconds are its own).
pub fn measure(p: &LeversParams, jobs: usize, log: impl Fn(&str) + Sync) -> Result<Measured> {
    if p.settles.is_empty() || p.gammas.is_empty() || p.taps_per_gamma < 2 || p.seeds.is_empty() {
        return Err(Error::Parameter {
            name: "levers".into(),
            value: format!(
                "{} settle variants, {} Γ values, {} taps per Γ, {} seeds",
                p.settles.len(),
                p.gammas.len(),
                p.taps_per_gamma,
                p.seeds.len()
            ),
            allowed: "at least one variant (the reference), one Γ, 2 taps per Γ and one seed".into(),
        });
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs.max(1))
        .build()
        .map_err(|e| Error::Parameter {
            name: "--jobs".into(),
            value: jobs.to_string(),
            allowed: format!("a thread count the system can start ({e})"),
        })?;
    let one = |seed: u64| -> Result<SeedRun> {
        let (pa, ch) = rayon::join(
            || match &p.cache {
                Some(dir) if p.settles.len() == 1 => cached_reference(p, seed, dir, &log),
                _ => paired(p, seed, false, &log).map(|(s, _)| (s, false)),
            },
            || {
                p.chains
                    .par_iter()
                    .map(|v| match &p.cache {
                        Some(dir) => {
                            let key = chain_key(p, &v.params, &v.criterion, seed);
                            let run = |first_tap_only| chain(p, v, seed, first_tap_only, &log);
                            cached_chain(p, seed, dir, &v.name, key, run, &log)
                        }
                        None => chain(p, v, seed, false, &log).map(|(s, _)| (s, false)),
                    })
                    .collect::<Result<Vec<_>>>()
            },
        );
        let (paired, reference_cached) = pa?;
        let (chains, chains_cached) = ch?.into_iter().unzip();
        Ok(SeedRun {
            seed,
            paired,
            chains,
            reference_cached,
            chains_cached,
        })
    };
    pool.install(|| {
        let runs = p.seeds.par_iter().map(|&s| one(s)).collect::<Result<Vec<_>>>()?;
        Ok(Measured { runs })
    })
}
