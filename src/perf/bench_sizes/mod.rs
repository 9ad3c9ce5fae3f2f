//! `tapas bench-sizes`: how the engine's speed holds as the cell grows. Settled packs from N = 546 to
//! 38 376 (widths 27.3–319.8 d, heights 20–120 d), a fixed number of steps at rest and from the start of
//! a Γ = 10 tap, tapas on 1 and 2 threads and LAMMPS (`run` after `read_data`) on the same packs, all in
//! one run, repeated, and given as ranges over the repetitions.
//!
//! The large packs are built from poured ones placed side by side (the side walls between them removed)
//! and settled again, which keeps the preparation within minutes (packs are made once and kept). Their
//! grains are numbered in a seeded random order: tapping scrambles any order within tens of taps (in the
//! stored runs the median label distance of contact partners reaches that of a random numbering by tap 20,
//! docs/speed-vs-error.md), so that is the order an aged pack has. tapas is timed on it renumbered in space
//! order, as every tap now starts (`Engine::renumber_in_space`), and, 1 thread, on the scrambled order.

use std::path::{Path, PathBuf};
use std::time::Instant;

use nalgebra::Vector3;
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;

use crate::error::{Error, Result};
use crate::perf::cputime;
use crate::perf::lammps_steps::{self, Phase};
use crate::run::checkpoint;
use crate::run::config::TapConfig;
use crate::sim::engine::Snapshot;
use crate::sim::pack::{settle, settled_pack};
use crate::sim::{Engine, Params};

mod tables;
pub use tables::{best_table, figure_series, table};

/// One pack of the benchmark: `tiles` copies of a poured pack of `base_n` grains in a cell `base_width` wide.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SizeCase {
    /// Grains poured in one tile.
    pub base_n: usize,
    /// Width of one tile [d].
    pub base_width: f64,
    /// Tiles side by side.
    pub tiles: usize,
}

impl SizeCase {
    /// Grains in the pack.
    pub fn n(&self) -> usize {
        self.base_n * self.tiles
    }
    /// Cell width [d] (to 1e-9 d, so that 6 × 53.3 reads 319.8).
    pub fn width(&self) -> f64 {
        (self.base_width * self.tiles as f64 * 1e9).round() / 1e9
    }
}

/// The sizes: the paper's N = 546 (L = 27.3) and N = 2132 (L = 53.3), 4 tiles of the latter (h ≈ 40),
/// and 6 tiles of a 6396-grain pour at L = 53.3 (h ≈ 120).
pub const SIZES: [SizeCase; 4] = [
    SizeCase {
        base_n: 546,
        base_width: 27.3,
        tiles: 1,
    },
    SizeCase {
        base_n: 2132,
        base_width: 53.3,
        tiles: 1,
    },
    SizeCase {
        base_n: 2132,
        base_width: 53.3,
        tiles: 4,
    },
    SizeCase {
        base_n: 6396,
        base_width: 53.3,
        tiles: 6,
    },
];

/// Γ of the tap phase.
pub const TAP_GAMMA: f64 = 10.0;

/// The settled pack of `case`, kept in `dir` (read when present, else made and saved): the tile poured
/// and settled with the campaign's settle, copied side by side, renumbered at random (seed 1) and settled
/// again (at most `cap` steps).
pub fn pack(case: SizeCase, dir: &Path, cap: u64, log: &mut impl FnMut(&str)) -> Result<(Params, Snapshot)> {
    let params = Params {
        width: case.width(),
        ..Params::default()
    };
    let file = dir.join(format!("pack-N{}-L{}.ckpt", case.n(), case.width()));
    if file.exists() {
        return Ok((params, checkpoint::load(&file)?.snapshot));
    }
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let criterion = crate::run::preset::SettlePreset::quick().criterion;
    let tile_params = Params {
        width: case.base_width,
        ..Params::default()
    };
    log(&format!(
        "pouring {} grains at L = {} (once; kept in {})",
        case.base_n,
        case.base_width,
        file.display()
    ));
    let tile = settled_pack(&tile_params, case.base_n, 1, &criterion, cap)?;
    let mut positions: Vec<Vector3<f64>> = (0..case.tiles)
        .flat_map(|t| {
            let dx = t as f64 * case.base_width;
            tile.kinematics()
                .iter()
                .map(move |k| k.x + Vector3::new(dx, 0.0, 0.0))
        })
        .collect();
    positions.shuffle(&mut ChaCha8Rng::seed_from_u64(1));
    let mut e = Engine::new(params.clone(), &positions, 1)?;
    if case.tiles > 1 {
        log(&format!(
            "settling {} tiles side by side (N = {}, L = {})",
            case.tiles,
            case.n(),
            case.width()
        ));
    }
    let out = settle(&mut e, &criterion, cap, |_| {})?;
    e.stop_drive();
    log(&format!(
        "N = {}: settled in {} steps ({})",
        case.n(),
        out.steps,
        if out.reached { "static" } else { "capped" }
    ));
    Ok((params, crate::perf::bench::save_pack(&file, e.snapshot())?))
}

/// Mean height of the grains' tops, 2 ⟨z⟩ + d/2 [d]: what "h" means for a pack of uniform density.
pub fn pack_height(snap: &Snapshot) -> f64 {
    let mean = snap.kin.iter().map(|k| k.x.z).sum::<f64>() / snap.kin.len() as f64;
    2.0 * mean + 0.5
}

/// One timing: a code on one pack, phase and thread count.
#[derive(Debug, Clone, PartialEq)]
pub struct Timing {
    /// "tapas" or "LAMMPS".
    pub code: String,
    /// Grains.
    pub n: usize,
    /// Rest or tap.
    pub phase: Phase,
    /// Threads (LAMMPS: 1).
    pub threads: usize,
    /// Steps timed (repeats of one segment included).
    pub steps: u64,
    /// Wall seconds of the timed steps.
    pub wall: f64,
    /// CPU seconds of the timed steps (all threads).
    pub cpu: f64,
}

impl Timing {
    /// Particle-steps per wall second.
    pub fn per_wall_s(&self) -> f64 {
        self.n as f64 * self.steps as f64 / self.wall
    }
    /// Particle-steps per CPU second.
    pub fn per_cpu_s(&self) -> f64 {
        self.n as f64 * self.steps as f64 / self.cpu
    }
    /// The rate the tables give: per CPU second on one thread, per wall second on more.
    pub fn rate(&self) -> f64 {
        if self.threads == 1 {
            self.per_cpu_s()
        } else {
            self.per_wall_s()
        }
    }
}

/// Repeats of a `steps`-step segment so that one timing lasts about `seconds` at `rate` p-steps/s.
pub fn repeats(n: usize, steps: u64, rate: f64, seconds: f64) -> u64 {
    ((seconds * rate / (n as f64 * steps as f64)).ceil() as u64).max(1)
}

/// Times `repeats` × `steps` steps of tapas (labelled `code`) from `snap` in `phase` on `threads` threads; every repeat
/// starts from the snapshot (made untimed), so each times the same segment.
#[allow(clippy::too_many_arguments)]
pub fn time_tapas(
    code: &str,
    params: &Params,
    snap: &Snapshot,
    phase: Phase,
    threads: usize,
    steps: u64,
    repeats: u64,
) -> Result<Timing> {
    let tap = TapConfig::default();
    let (mut wall, mut cpu) = (0.0, 0.0);
    for _ in 0..repeats {
        let mut e = Engine::from_snapshot(params.clone(), snap, threads)?;
        if phase == Phase::Tap {
            e.start_tap(tap.amplitude(TAP_GAMMA), tap.omega());
        }
        let c0 = cputime::process_seconds();
        let t0 = Instant::now();
        e.run(steps)?;
        wall += t0.elapsed().as_secs_f64();
        cpu += match (c0, cputime::process_seconds()) {
            (Some(a), Some(b)) => b - a,
            _ => t0.elapsed().as_secs_f64() * threads as f64,
        };
    }
    Ok(Timing {
        code: code.into(),
        n: snap.kin.len(),
        phase,
        threads,
        steps: steps * repeats,
        wall,
        cpu,
    })
}

/// Times LAMMPS (`lmp`) on the same segment, `repeats` runs of `steps` steps from the pack, each its own
/// process; the time is LAMMPS's "Loop time" (setup and reading excluded), serial, so wall = CPU.
pub fn time_lammps(
    lmp: &Path,
    params: &Params,
    snap: &Snapshot,
    phase: Phase,
    steps: u64,
    repeats: u64,
    dir: &Path,
) -> Result<Timing> {
    let mut wall = 0.0;
    for _ in 0..repeats {
        wall += lammps_steps::run(lmp, params, snap, phase, steps, dir)?;
    }
    Ok(Timing {
        code: "LAMMPS".into(),
        n: snap.kin.len(),
        phase,
        threads: 1,
        steps: steps * repeats,
        wall,
        cpu: wall,
    })
}

/// Where the packs and LAMMPS's files of a benchmark rooted at `dir` live.
pub fn packs_dir(dir: &Path) -> PathBuf {
    dir.join("packs")
}

/// What to time.
#[derive(Debug, Clone)]
pub struct Options {
    /// Steps of one timed segment.
    pub steps: u64,
    /// Repetitions of the whole set (the ranges are over these).
    pub reps: usize,
    /// Thread counts of tapas.
    pub threads: Vec<usize>,
    /// Phases timed.
    pub phases: Vec<Phase>,
    /// LAMMPS binary (`None`: tapas only).
    pub lmp: Option<PathBuf>,
    /// Each timing lasts about this long (short segments are repeated) [s].
    pub seconds: f64,
    /// Also time tapas (1 thread) on the packs in their scrambled order, as every tap started before the
    /// engine renumbered grains in space order.
    pub scrambled: bool,
}

/// The code label of tapas timed on a scrambled pack.
pub const SCRAMBLED: &str = "tapas, scrambled order";

/// One pack and its timings over every repetition.
#[derive(Debug, Clone)]
pub struct Measured {
    /// The pack.
    pub case: SizeCase,
    /// Its height [d] ([`pack_height`]).
    pub height: f64,
    /// Every timing, repetitions in order.
    pub timings: Vec<Timing>,
}

/// Times every case of `cases` (packs made or read in `dir`), repetition by repetition, so that a change of
/// the machine's load spreads over all sizes rather than falling on one.
pub fn measure(
    cases: &[SizeCase],
    o: &Options,
    dir: &Path,
    log: &mut impl FnMut(&str),
) -> Result<Vec<Measured>> {
    let mut packs = Vec::new();
    let mut out = Vec::new();
    for &case in cases {
        let (params, scrambled) = pack(case, &packs_dir(dir), 2_000_000, log)?;
        // What every tap starts from: the grains renumbered in space order.
        let mut e = Engine::from_snapshot(params.clone(), &scrambled, 1)?;
        e.renumber_in_space()?;
        out.push(Measured {
            case,
            height: pack_height(&scrambled),
            timings: Vec::new(),
        });
        packs.push((params, e.snapshot(), scrambled));
    }
    for rep in 0..o.reps {
        for (m, (params, ordered, scrambled)) in out.iter_mut().zip(&packs) {
            let n = m.case.n();
            let mut record = |t: Timing| {
                log(&format!("rep {rep}: {}", line(&t)));
                m.timings.push(t);
            };
            for &phase in &o.phases {
                for &t in &o.threads {
                    let r = repeats(n, o.steps, 1.5e7 * t as f64, o.seconds);
                    record(time_tapas("tapas", params, ordered, phase, t, o.steps, r)?);
                }
                if o.scrambled {
                    let r = repeats(n, o.steps, 1.0e7, o.seconds);
                    record(time_tapas(SCRAMBLED, params, scrambled, phase, 1, o.steps, r)?);
                }
                if let Some(lmp) = &o.lmp {
                    let r = repeats(n, o.steps, 7e6, o.seconds);
                    let work = dir.join(format!("lammps-N{n}"));
                    record(time_lammps(lmp, params, ordered, phase, o.steps, r, &work)?);
                }
            }
        }
    }
    Ok(out)
}

fn line(t: &Timing) -> String {
    format!(
        "N = {:>6} {:<9} {:<6} {} thread(s): {:>9.3e} p-steps/wall s, {:>9.3e} p-steps/CPU s ({} steps)",
        t.n,
        t.phase.label(),
        t.code,
        t.threads,
        t.per_wall_s(),
        t.per_cpu_s(),
        t.steps
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_span_the_paper_and_the_wide_cells() {
        let n: Vec<usize> = SIZES.iter().map(SizeCase::n).collect();
        assert_eq!(n, [546, 2132, 8528, 38_376]);
        let w: Vec<f64> = SIZES.iter().map(SizeCase::width).collect();
        assert!((w[3] - 319.8).abs() < 1e-9 && (w[2] - 213.2).abs() < 1e-9);
    }

    #[test]
    fn rates_and_repeats() {
        let t = Timing {
            code: "tapas".into(),
            n: 1000,
            phase: Phase::Rest,
            threads: 2,
            steps: 2000,
            wall: 0.1,
            cpu: 0.2,
        };
        assert!((t.per_wall_s() - 2e7).abs() < 1e-3 && (t.per_cpu_s() - 1e7).abs() < 1e-3);
        // 2 s at 1e7 p-steps/s of 1000 grains × 2000 steps (0.2 s each): 10 repeats; never fewer than 1.
        assert_eq!(repeats(1000, 2000, 1e7, 2.0), 10);
        assert_eq!(repeats(100_000, 2000, 1e7, 2.0), 1);
    }

    #[test]
    fn height_of_a_uniform_column() {
        let kin = (0..100)
            .map(|k| crate::sim::Kinematics {
                x: Vector3::new(0.5, 0.55, 0.5 + f64::from(k) * 0.1),
                ..Default::default()
            })
            .collect();
        let snap = Snapshot {
            step: 0,
            drive: crate::sim::cell::Drive::Rest,
            kin,
            loads: vec![],
            walls: vec![],
            pairs: vec![],
            reference: vec![],
            builds: 0,
        };
        // ⟨z⟩ = 0.5 + 4.95 = 5.45, so h = 11.4.
        assert!((pack_height(&snap) - 11.4).abs() < 1e-12);
    }
}
