//! `tapas levers`: speed against error of the settings that set a tap's cost — the static criterion and
//! its threshold, the opt-in settle drag, the time step, the neighbour-list skin and the model — each
//! against the reference setting (DESIGN §1: dt 1e-4, KE 1e-6 translational + rotational, no drag).
//!
//! Settle levers are measured **paired**: every tap of one reference chain is stopped after its cycle, and
//! each settle variant continues from that same state; the chain goes on with the reference. The change of
//! an observable is then the mean of per-tap differences, whose standard error is far smaller than the
//! tap-to-tap fluctuation. Levers that act during the cycle (dt, skin, model) change the trajectory from its
//! first step on, and are measured as separate chains: stationary means per Γ with standard errors
//! corrected for the lag-1 correlation of successive taps. The reference chain, which costs most of a run,
//! can be kept on disk, as can every chain lever, and reused once its first tap, run again, reproduces it
//! (`--cache`).

use std::fmt::Write as _;

use rayon::prelude::*;

use crate::analysis::layer::{LayerParams, layer_members};
use crate::analysis::stress::{Contact, force_moments, trace_xz};
use crate::analysis::surface::{SurfaceParams, depths, surface};
use crate::analysis::voronoi::{CellArea, cell_areas, phi_local};
use crate::error::{Error, Result};
use crate::perf::cputime;
use crate::run::config::TapConfig;
use crate::run::simulate::{run_cycle, tap as run_tap};
use crate::sim::pack::{StaticCriterion, settle, settled_pack};
use crate::sim::{Engine, Model, Params};

/// The layer observables of one static configuration (paper Sec. III C), computed in process with the
/// same functions as the stages.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Obs {
    /// φ_conf: mean Voronoi φ_local over the layer.
    pub phi: f64,
    /// Layer mean of Tr Σ = Σxx + Σzz (negative under compression).
    pub trace: f64,
    /// Centre-of-mass height of the whole pack.
    pub zcm: f64,
    /// Layer population N_a.
    pub n_a: usize,
}

/// φ_conf, Tr Σ and z_cm of the engine's current state, for the layer `layer` below the default surface.
pub fn observe(engine: &Engine, layer: &LayerParams) -> Result<Obs> {
    let width = engine.params().width;
    let kin = engine.kinematics();
    let xs: Vec<f64> = kin.iter().map(|k| k.x.x).collect();
    let zs: Vec<f64> = kin.iter().map(|k| k.x.z).collect();
    let profile = surface(&xs, &zs, width, &SurfaceParams::default())?;
    let members = layer_members(&xs, &depths(&profile, &xs, &zs), width, layer)?;
    let ids: Vec<u32> = (0..kin.len() as u32).collect();
    let points: Vec<[f64; 2]> = xs.iter().zip(&zs).map(|(&x, &z)| [x, z]).collect();
    let areas = cell_areas(&ids, &points)?;
    let positions: Vec<[f64; 3]> = kin.iter().map(|k| [k.x.x, k.x.y, k.x.z]).collect();
    let contacts: Vec<Contact> = engine.contacts().iter().map(stress_contact).collect();
    let sigma = force_moments(&contacts, &positions)?;
    let (mut phi, mut trace, mut n_a) = (0.0, 0.0, 0usize);
    for (i, _) in members.iter().enumerate().filter(|(_, m)| **m) {
        let CellArea::Bounded(a) = areas[i] else {
            return Err(Error::Geometry(format!(
                "layer grain {i} has an unbounded Voronoi cell"
            )));
        };
        phi += phi_local(a);
        trace += trace_xz(&sigma[i]);
        n_a += 1;
    }
    if n_a == 0 {
        return Err(Error::Geometry(format!(
            "the layer D{} T{} is empty: the column is too short for it",
            layer.depth, layer.thickness
        )));
    }
    Ok(Obs {
        phi: phi / n_a as f64,
        trace: trace / n_a as f64,
        zcm: engine.center_of_mass_z(),
        n_a,
    })
}

/// `params` with the model switches of the `pipelines/paper.toml` settle: ballistic flight of the cell and
/// of each grain without neighbours (its criterion is `StaticCriterion::campaign()`).
pub fn paper_settle_model(params: Params) -> Params {
    Params {
        ballistic: true,
        ballistic_grains: true,
        ..params
    }
}

/// `params` with predicted velocities at δt 2e-4, the step that halves the cycle, flight and landing.
pub fn predicted_at_2e4(params: Params) -> Params {
    predicted_at(params, 2e-4)
}

/// `params` with predicted velocities at the step `dt` for the whole tap.
pub fn predicted_at(params: Params, dt: f64) -> Params {
    Params {
        dt,
        predicted_velocity: true,
        ..params
    }
}

/// A settle variant (paired lever).
#[derive(Debug, Clone)]
pub struct SettleVariant {
    /// Label in the report.
    pub name: String,
    /// Its static criterion.
    pub criterion: StaticCriterion,
    /// Whether contact-free flight is jumped over (`Params::ballistic`).
    pub ballistic: bool,
    /// Whether grains without neighbours fly on their parabolas unstepped (`Params::ballistic_grains`).
    pub ballistic_grains: bool,
}

/// A chain variant (unpaired lever): model parameters and criterion of a whole chain.
#[derive(Debug, Clone)]
pub struct ChainVariant {
    /// Label in the report.
    pub name: String,
    /// Engine parameters (width is overwritten with the system's).
    pub params: Params,
    /// Static criterion.
    pub criterion: StaticCriterion,
}

/// What `tapas levers` measures.
#[derive(Debug, Clone)]
pub struct LeversParams {
    /// Cell width L.
    pub width: f64,
    /// Nominal height h (N = ceil(h L)).
    pub height: u32,
    /// Γ values, one descending ramp.
    pub gammas: Vec<f64>,
    /// Taps per Γ that are averaged.
    pub taps_per_gamma: u32,
    /// Taps per Γ discarded first (the ramp's memory of the previous Γ).
    pub warmup: u32,
    /// Seeds of the initial placement: each seed is an independent repetition of the whole experiment, and
    /// the report pools them (more seeds resolve smaller changes of the chain levers).
    pub seeds: Vec<u64>,
    /// Layer of the observables.
    pub layer: LayerParams,
    /// Settle variants; the first is the reference.
    pub settles: Vec<SettleVariant>,
    /// Chain variants (the paired run's reference chain is their reference).
    pub chains: Vec<ChainVariant>,
    /// Step cap of one settle.
    pub max_settle_steps: u64,
    /// Directory of chains kept between runs (see [`cached_chain`]): the chain levers, and the reference
    /// when it is the one settle variant (the paired run is then a plain chain).
    pub cache: Option<std::path::PathBuf>,
}

impl LeversParams {
    /// Grains N = ceil(h L).
    pub fn n_grains(&self) -> usize {
        (f64::from(self.height) * self.width).ceil() as usize
    }
}

/// The default settle variants: the reference, the translational-only criterion, thresholds 1e-5 and 1e-7,
/// ballistic flight (whole cell, and per grain), translational only with ballistic flight (with threshold
/// 1e-6 and 1e-5), sleeping grains (three rules, and on top of the `paper.toml` settle), a coarse settle
/// step (two steps, three thresholds, on top of the earlier `paper.toml` settle, and that settle as it is
/// now, `StaticCriterion::campaign()`), a force-balance criterion (two tolerances), and the drag.
pub fn default_settles() -> Vec<SettleVariant> {
    let r = StaticCriterion::default();
    let variant =
        |name: &str, criterion: StaticCriterion, ballistic: bool, ballistic_grains: bool| SettleVariant {
            name: name.into(),
            criterion,
            ballistic,
            ballistic_grains,
        };
    let mk =
        |name: &str, criterion: StaticCriterion, ballistic: bool| variant(name, criterion, ballistic, false);
    let per_grain = |name: &str, criterion: StaticCriterion| variant(name, criterion, true, true);
    // Sleeping grains by a rule (speed, wake force; 500 quiet steps) on top of `base`.
    let sleeping = |base: StaticCriterion, speed: f64, wake_force: f64| StaticCriterion {
        sleep_speed: speed,
        sleep_steps: 500,
        wake_force,
        ..base
    };
    // The coarse settle step `dt` once the translational energy per grain is below `below`.
    let coarse = |base: StaticCriterion, dt: f64, below: f64| StaticCriterion {
        settle_dt: dt,
        settle_dt_below: below,
        ..base
    };
    let trans = StaticCriterion {
        include_rotation: false,
        ..r
    };
    // The criterion of the `paper.toml` settle: translational only, threshold 1e-5.
    let paper = StaticCriterion {
        ke_threshold: 1e-5,
        ..trans
    };
    vec![
        mk("reference (KE 1e-6, trans+rot)", r, false),
        mk("translational only", trans, false),
        mk(
            "KE 1e-5",
            StaticCriterion {
                ke_threshold: 1e-5,
                ..r
            },
            false,
        ),
        mk(
            "KE 1e-7",
            StaticCriterion {
                ke_threshold: 1e-7,
                ..r
            },
            false,
        ),
        mk("ballistic flight", r, true),
        mk("translational only + ballistic", trans, true),
        mk("translational only, KE 1e-5 + ballistic", paper, true),
        per_grain("ballistic flight, also per grain", r),
        per_grain("translational only, KE 1e-5 + ballistic per grain", paper),
        per_grain(
            "translational only, KE 1e-5 + ballistic per grain + sleep v 1e-3",
            sleeping(paper, 1e-3, 0.3),
        ),
        mk("sleep v 1e-3, 500 steps, wake 0.3", sleeping(r, 1e-3, 0.3), false),
        mk("sleep v 1e-3, 500 steps, wake 0.1", sleeping(r, 1e-3, 0.1), false),
        mk("sleep v 1e-2, 500 steps, wake 1", sleeping(r, 1e-2, 1.0), false),
        mk(
            "translational only, KE 1e-5 + ballistic + sleep v 1e-3",
            sleeping(paper, 1e-3, 0.3),
            true,
        ),
        mk(
            "force balance 1e-2 m g, translational",
            StaticCriterion {
                force_tolerance: 1e-2,
                ..trans
            },
            false,
        ),
        mk(
            "force balance 1e-3 m g, translational",
            StaticCriterion {
                force_tolerance: 1e-3,
                ..trans
            },
            false,
        ),
        mk("settle dt 2e-4 below KE 1e-3", coarse(r, 2e-4, 1e-3), false),
        mk("settle dt 3.5e-4 below KE 1e-3", coarse(r, 3.5e-4, 1e-3), false),
        mk("settle dt 3.5e-4 below KE 1e-2", coarse(r, 3.5e-4, 1e-2), false),
        mk("settle dt 3.5e-4 below KE 1e-1", coarse(r, 3.5e-4, 1e-1), false),
        per_grain(
            "translational only, KE 1e-5 + ballistic per grain + settle dt 3.5e-4 below KE 1e-3",
            coarse(paper, 3.5e-4, 1e-3),
        ),
        per_grain(
            "translational only, KE 1e-5 + ballistic per grain + settle dt 3.5e-4 below KE 1e-2 (paper.toml)",
            StaticCriterion::campaign(),
        ),
        mk(
            "drag 5 below KE 1e-3",
            StaticCriterion {
                damping: 5.0,
                damping_below: 1e-3,
                ..r
            },
            false,
        ),
    ]
}

/// The default chain variants: dt 2e-4 and 5e-5, predicted velocities at 2e-4 and 1e-4, the `paper.toml`
/// settle, that settle with each of its three parts left out, and with predicted velocities at 2e-4 and at
/// 3.5e-4, skin 0.1 and 0.4, the planar model.
pub fn default_chains() -> Vec<ChainVariant> {
    let p = Params::default();
    let c = StaticCriterion::default();
    let mk = |name: &str, params: Params| ChainVariant {
        name: name.into(),
        params,
        criterion: c,
    };
    let paper = ChainVariant {
        name: "paper.toml settle".into(),
        params: paper_settle_model(p.clone()),
        criterion: StaticCriterion::campaign(),
    };
    vec![
        mk(
            "dt 2e-4",
            Params {
                dt: 2e-4,
                ..p.clone()
            },
        ),
        mk(
            "dt 5e-5",
            Params {
                dt: 5e-5,
                ..p.clone()
            },
        ),
        mk("predicted velocity at dt 2e-4", predicted_at_2e4(p.clone())),
        mk(
            "predicted velocity at dt 1e-4",
            Params {
                predicted_velocity: true,
                ..p.clone()
            },
        ),
        // The whole `pipelines/paper.toml` settle as a chain (its parts were measured paired, tap by tap,
        // which cannot see an effect that carries over from one tap to the next); then the same on top of
        // the step that halves the cycle, flight and landing (a chain: the step changes the trajectory).
        paper.clone(),
        // Its parts as chains, each left out in turn: the coarse step, the criterion (translational, 1e-5),
        // and ballistic flight.
        ChainVariant {
            name: "paper.toml settle without the coarse step".into(),
            params: paper.params.clone(),
            criterion: StaticCriterion {
                settle_dt: c.settle_dt,
                settle_dt_below: c.settle_dt_below,
                ..paper.criterion
            },
        },
        ChainVariant {
            name: "paper.toml settle with the reference criterion".into(),
            params: paper.params.clone(),
            criterion: StaticCriterion {
                settle_dt: paper.criterion.settle_dt,
                settle_dt_below: paper.criterion.settle_dt_below,
                ..c
            },
        },
        ChainVariant {
            name: "paper.toml settle without ballistic flight".into(),
            params: p.clone(),
            criterion: paper.criterion,
        },
        ChainVariant {
            name: "paper.toml settle with predicted velocity at dt 2e-4".into(),
            params: predicted_at_2e4(paper.params.clone()),
            criterion: paper.criterion,
        },
        // The whole tap at the settle's coarse step, the largest that resolves a collision by 20 steps.
        // Predicted velocities keep the restitution error second order: 0.8 % in e_n at 3.5e-4 against 0.2 %
        // of the reference at 1e-4; the tangential errors stay first order, 3 % against 1 % in the spin
        // after an oblique impact (`tapas levers --collisions 8 [--predicted-velocity]`).
        ChainVariant {
            name: "paper.toml settle with predicted velocity at dt 3.5e-4".into(),
            params: predicted_at(paper.params, paper.criterion.settle_dt),
            criterion: paper.criterion,
        },
        mk(
            "skin 0.1",
            Params {
                skin: 0.1,
                ..p.clone()
            },
        ),
        mk(
            "skin 0.4",
            Params {
                skin: 0.4,
                ..p.clone()
            },
        ),
        mk(
            "2D model",
            Params {
                model: Model::Planar,
                ..p
            },
        ),
    ]
}

/// One settle of one tap.
#[derive(Debug, Clone, Copy)]
pub struct Sample {
    /// Observables at rest.
    pub obs: Obs,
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
fn paired(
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
                        obs: observe(e, &p.layer)?,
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
            obs: Obs {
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
fn chain_key(p: &LeversParams, params: &Params, criterion: &StaticCriterion, seed: u64) -> String {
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
fn cached_chain(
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
    crate::run::atomic_write(&path, &text)?;
    Ok((samples, false))
}

/// The reference chain of `seed` through `cached_chain` (the paired run with the reference as its one
/// settle variant is that chain).
fn cached_reference(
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
                    obs: observe(&engine, &p.layer)?,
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

/// Stationary mean and error from independent repetitions of one series: each repetition's `mean_se`,
/// pooled.
fn pooled_mean_se(series: impl Iterator<Item = Vec<f64>>) -> (f64, f64) {
    pooled(&series.map(|x| mean_se(&x)).collect::<Vec<_>>())
}

/// Mean and standard error pooled over independent repetitions, each given as its own (mean, SE): the
/// mean of the means, with SE = sqrt(Σ SE_k²)/K.
pub fn pooled(per_seed: &[(f64, f64)]) -> (f64, f64) {
    let k = per_seed.len() as f64;
    let m = per_seed.iter().map(|x| x.0).sum::<f64>() / k;
    let se = per_seed.iter().map(|x| x.1 * x.1).sum::<f64>().sqrt() / k;
    (m, se)
}

/// Mean and standard error of `x`, the error inflated by the lag-1 autocorrelation ρ of the sequence as
/// sqrt((1 + ρ)/(1 − ρ)) (ρ clamped to [0, 0.9]): successive taps are not independent.
pub fn mean_se(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    if x.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let m = x.iter().sum::<f64>() / n;
    if x.len() < 2 {
        return (m, f64::NAN);
    }
    let var = x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (n - 1.0);
    let c1 = x.windows(2).map(|w| (w[0] - m) * (w[1] - m)).sum::<f64>() / (n - 1.0);
    let rho = if var > 0.0 {
        (c1 / var).clamp(0.0, 0.9)
    } else {
        0.0
    };
    (m, (var / n).sqrt() * ((1.0 + rho) / (1.0 - rho)).sqrt())
}

/// Mean and plain standard error (independent samples, e.g. paired differences).
pub fn mean_se_indep(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let m = x.iter().sum::<f64>() / n;
    let var = x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
    (m, (var / n).sqrt())
}

fn mean(x: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = x.fold((0.0, 0usize), |(s, n), v| (s + v, n + 1));
    s / n as f64
}

/// The report, as Markdown: the system, the paired settle table and the chain table, each row a lever per
/// Γ with its cost, its speed-up and the change of ⟨φ_conf⟩, ⟨Tr Σ⟩, Δφ and ⟨z_cm⟩ against the reference.
pub fn report(p: &LeversParams, m: &Measured) -> String {
    let mut s = String::new();
    let seeds: Vec<String> = p.seeds.iter().map(u64::to_string).collect();
    let _ = writeln!(
        s,
        "System: quasi-2D, L = {}, h = {}, N = {}; layer D = {}, T = {}, margin {}; Γ = {:?}; {} taps per Γ \
         averaged after {} discarded; seed{} {}{}. Cost = CPU seconds per static configuration (cycle + \
         settle), one core.\n",
        p.width,
        p.height,
        p.n_grains(),
        p.layer.depth,
        p.layer.thickness,
        p.layer.wall_margin,
        p.gammas,
        p.taps_per_gamma,
        p.warmup,
        if seeds.len() > 1 { "s" } else { "" },
        seeds.join(", "),
        if seeds.len() > 1 {
            " (independent repetitions, pooled: taps of all seeds per Γ)"
        } else {
            ""
        }
    );
    let seeds_of = |cached: &dyn Fn(&SeedRun) -> bool| -> Vec<String> {
        m.runs
            .iter()
            .filter(|r| cached(r))
            .map(|r| r.seed.to_string())
            .collect()
    };
    let mut cached = Vec::new();
    let reference = seeds_of(&|r| r.reference_cached);
    if !reference.is_empty() {
        cached.push(format!("the reference (seeds {})", reference.join(", ")));
    }
    for (c, v) in p.chains.iter().enumerate() {
        let seeds = seeds_of(&|r| r.chains_cached[c]);
        if !seeds.is_empty() {
            cached.push(format!("{} (seeds {})", v.name, seeds.join(", ")));
        }
    }
    if !cached.is_empty() {
        let _ = writeln!(
            s,
            "Read from the cache, each after its first tap was run again and matched bit for bit (costs are \
             those of the run that computed them): {}.\n",
            cached.join("; ")
        );
    }
    let _ = writeln!(
        s,
        "### Settle levers (paired: every variant settles from the same post-cycle state)\n\n\
         Δ = variant − reference, mean over taps ± its standard error. `SE_ref` is the standard error of the \
         reference's stationary mean from the same taps: a lever is within error when |Δ| < SE_ref. `moved` \
         = taps whose final state differs from the reference's by more than 0.01 d somewhere.\n"
    );
    let _ = writeln!(
        s,
        "| Γ | variant | settle steps | cost (s) | speed-up | Δ⟨φ⟩ | Δ⟨Tr Σ⟩ | Δ⟨z_cm⟩ | moved | capped |\n|---|---|---|---|---|---|---|---|---|---|"
    );
    for (g, &gamma) in p.gammas.iter().enumerate() {
        // Paired differences are independent across taps and seeds: all taps of all seeds together.
        let taps: Vec<&Vec<Sample>> = m.runs.iter().flat_map(|r| &r.paired[g]).collect();
        let col =
            |v: usize, f: &dyn Fn(&Sample) -> f64| -> Vec<f64> { taps.iter().map(|t| f(&t[v])).collect() };
        // A stationary mean is per seed (its taps are correlated), then pooled.
        let stat = |f: &dyn Fn(&Sample) -> f64| {
            pooled_mean_se(
                m.runs
                    .iter()
                    .map(|r| r.paired[g].iter().map(|t| f(&t[0])).collect()),
            )
        };
        let ref_cost = mean(col(0, &|x| x.cpu).into_iter());
        let (phi_ref, phi_se) = stat(&|x| x.obs.phi);
        let (tr_ref, tr_se) = stat(&|x| x.obs.trace);
        let (z_ref, z_se) = stat(&|x| x.obs.zcm);
        for (v, var) in p.settles.iter().enumerate() {
            let cost = mean(col(v, &|x| x.cpu).into_iter());
            let steps = mean(col(v, &|x| x.settle_steps as f64).into_iter());
            let moved = taps.iter().filter(|t| t[v].max_shift > 0.01).count();
            let capped = taps.iter().filter(|t| !t[v].reached).count();
            let diff = |f: &dyn Fn(&Sample) -> f64| {
                let d: Vec<f64> = taps.iter().map(|t| f(&t[v]) - f(&t[0])).collect();
                mean_se_indep(&d)
            };
            let (dphi, dphi_se) = diff(&|x| x.obs.phi);
            let (dtr, dtr_se) = diff(&|x| x.obs.trace);
            let (dz, dz_se) = diff(&|x| x.obs.zcm);
            if v == 0 {
                let _ = writeln!(
                    s,
                    "| {gamma} | {} | {steps:.0} | {cost:.2} | 1 | ⟨φ⟩ = {phi_ref:.4} (SE_ref {phi_se:.4}) | ⟨Tr Σ⟩ = {tr_ref:.3} (SE_ref {tr_se:.3}) | ⟨z_cm⟩ = {z_ref:.4} (SE_ref {z_se:.4}) | – | {capped} |",
                    var.name
                );
            } else {
                let _ = writeln!(
                    s,
                    "| {gamma} | {} | {steps:.0} | {cost:.2} | {:.2} | {dphi:+.5} ± {dphi_se:.5} | {dtr:+.4} ± {dtr_se:.4} | {dz:+.5} ± {dz_se:.5} | {moved}/{} | {capped} |",
                    var.name,
                    ref_cost / cost,
                    taps.len()
                );
            }
        }
    }
    if !p.chains.is_empty() {
        let _ = writeln!(
            s,
            "\n### Chain levers (separate chains from their own prepared pack)\n\n\
             Stationary means ± standard error (corrected for tap-to-tap correlation; with several seeds, the \
             mean of the seeds' means and its pooled error); Δ against the reference chain of the paired run, \
             ± the combined error. Δφ is the standard deviation of φ_conf over taps (pooled within seeds).\n"
        );
        let _ = writeln!(
            s,
            "| Γ | variant | settle steps | cost (s) | speed-up | ⟨φ⟩ | Δ⟨φ⟩ | Δφ | ⟨Tr Σ⟩ | Δ⟨Tr Σ⟩ | ⟨z_cm⟩ | Δ⟨z_cm⟩ | capped |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|"
        );
        for (g, &gamma) in p.gammas.iter().enumerate() {
            // rows[c][k]: chain c (0 = the paired run's reference) of seed k.
            let mut rows: Vec<Vec<Vec<Sample>>> = vec![
                m.runs
                    .iter()
                    .map(|r| r.paired[g].iter().map(|t| t[0]).collect())
                    .collect(),
            ];
            for c in 0..p.chains.len() {
                rows.push(m.runs.iter().map(|r| r.chains[c][g].clone()).collect());
            }
            let names = std::iter::once("reference").chain(p.chains.iter().map(|c| c.name.as_str()));
            let stats = |seeds: &[Vec<Sample>], f: &dyn Fn(&Sample) -> f64| {
                pooled_mean_se(seeds.iter().map(|taps| taps.iter().map(f).collect()))
            };
            let sd = |seeds: &[Vec<Sample>]| {
                let var = seeds
                    .iter()
                    .map(|taps| {
                        let (m, _) = mean_se(&taps.iter().map(|x| x.obs.phi).collect::<Vec<_>>());
                        let n = taps.len() as f64;
                        taps.iter().map(|x| (x.obs.phi - m).powi(2)).sum::<f64>() / (n - 1.0)
                    })
                    .sum::<f64>()
                    / seeds.len() as f64;
                var.sqrt()
            };
            let all = |seeds: &[Vec<Sample>], f: &dyn Fn(&Sample) -> f64| mean(seeds.iter().flatten().map(f));
            let (phi0, phi0_se) = stats(&rows[0], &|x| x.obs.phi);
            let (tr0, tr0_se) = stats(&rows[0], &|x| x.obs.trace);
            let (z0, z0_se) = stats(&rows[0], &|x| x.obs.zcm);
            let cost0 = all(&rows[0], &|x| x.cpu);
            for (seeds, name) in rows.iter().zip(names) {
                let (phi, phi_se) = stats(seeds, &|x| x.obs.phi);
                let (tr, tr_se) = stats(seeds, &|x| x.obs.trace);
                let (z, z_se) = stats(seeds, &|x| x.obs.zcm);
                let cost = all(seeds, &|x| x.cpu);
                let steps = all(seeds, &|x| x.settle_steps as f64);
                let capped = seeds.iter().flatten().filter(|x| !x.reached).count();
                let _ = writeln!(
                    s,
                    "| {gamma} | {name} | {steps:.0} | {cost:.2} | {:.2} | {phi:.4} ± {phi_se:.4} | {:+.4} ± {:.4} | {:.4} | {tr:.3} ± {tr_se:.3} | {:+.3} ± {:.3} | {z:.4} ± {z_se:.4} | {:+.4} ± {:.4} | {capped} |",
                    cost0 / cost,
                    phi - phi0,
                    phi_se.hypot(phi0_se),
                    sd(seeds),
                    tr - tr0,
                    tr_se.hypot(tr0_se),
                    z - z0,
                    z_se.hypot(z0_se),
                );
            }
        }
    }
    s
}

/// An engine contact as the stress stage reads it (normal and tangential force summed).
pub fn stress_contact(c: &crate::sim::ContactRecord) -> Contact {
    let f = c.normal + c.tangential;
    Contact {
        i: c.i,
        j: crate::run::simulate::body_code(c.other),
        point: [c.point.x, c.point.y, c.point.z],
        force_on_i: [f.x, f.y, f.z],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_and_standard_errors() {
        let (m, se) = mean_se_indep(&[1.0, 2.0, 3.0, 4.0]);
        assert_eq!(m, 2.5);
        // s² = 5/3, SE = sqrt(5/12).
        assert!((se - (5.0f64 / 12.0).sqrt()).abs() < 1e-15);
        // An alternating sequence has ρ < 0, clamped to 0: the plain error.
        let x = [1.0, -1.0, 1.0, -1.0, 1.0, -1.0];
        assert_eq!(mean_se(&x).1, mean_se_indep(&x).1);
        // A slowly drifting sequence is correlated: its error is inflated.
        let y: Vec<f64> = (0..20).map(|k| (k as f64 * 0.2).sin()).collect();
        assert!(mean_se(&y).1 > 1.5 * mean_se_indep(&y).1);
    }

    #[test]
    fn pooled_repetitions() {
        // Four repetitions with equal errors: the pooled error is half of one.
        let (m, se) = pooled(&[(1.0, 0.2), (2.0, 0.2), (3.0, 0.2), (4.0, 0.2)]);
        assert_eq!(m, 2.5);
        assert!((se - 0.1).abs() < 1e-15);
        // One repetition is itself.
        assert_eq!(pooled(&[(0.7, 0.03)]), (0.7, 0.03));
    }
}
