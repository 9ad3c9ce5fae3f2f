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

/// Lowest and highest of `v` (NaN-free input; empty gives NaN, NaN).
fn range(v: impl Iterator<Item = f64>) -> (f64, f64) {
    v.fold((f64::NAN, f64::NAN), |(lo, hi), x| (lo.min(x), hi.max(x)))
}

fn span((lo, hi): (f64, f64), digits: usize) -> String {
    if lo.is_nan() {
        "–".into()
    } else {
        format!("{lo:.digits$}–{hi:.digits$}")
    }
}

/// The timings of `code` on `threads` threads in `phase`, one per repetition.
fn pick<'a>(
    m: &'a Measured,
    code: &'a str,
    phase: Phase,
    threads: usize,
) -> impl Iterator<Item = &'a Timing> {
    m.timings
        .iter()
        .filter(move |t| t.code == code && t.phase == phase && t.threads == threads)
}

/// Per-repetition ratios of two series of timings (paired by repetition).
fn ratios<'a>(
    a: impl Iterator<Item = &'a Timing>,
    b: impl Iterator<Item = &'a Timing>,
    f: impl Fn(&Timing, &Timing) -> f64,
) -> (f64, f64) {
    range(a.zip(b).map(|(x, y)| f(x, y)))
}

/// The table (Markdown): ranges over the repetitions of p-steps per CPU second (1 thread), per wall second
/// (2 threads), the 2-thread speedup, LAMMPS, the ratio to LAMMPS, and tapas against its N = 546 speed.
pub fn table(measured: &[Measured]) -> String {
    use std::fmt::Write as _;
    let mut s = String::from(
        "| N | L [d] | h [d] | phase | tapas, 1 thread [10⁶ p-steps/CPU s] | scrambled order, 1 thread | tapas, 2 threads \
         [10⁶ p-steps/wall s] | 2-thread speedup (wall) | LAMMPS [10⁶ p-steps/s] | tapas ÷ LAMMPS | tapas ÷ tapas at the \
         smallest N |\n|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    let first = measured.first();
    for m in measured {
        for phase in [Phase::Rest, Phase::Tap] {
            if pick(m, "tapas", phase, 1).next().is_none() {
                continue;
            }
            let mega = |v: (f64, f64)| (v.0 / 1e6, v.1 / 1e6);
            let one = range(pick(m, "tapas", phase, 1).map(Timing::per_cpu_s));
            let two = range(pick(m, "tapas", phase, 2).map(Timing::per_wall_s));
            let mixed = range(pick(m, SCRAMBLED, phase, 1).map(Timing::per_cpu_s));
            let speedup = ratios(pick(m, "tapas", phase, 2), pick(m, "tapas", phase, 1), |a, b| {
                a.per_wall_s() / b.per_wall_s()
            });
            let lmp = range(pick(m, "LAMMPS", phase, 1).map(Timing::per_cpu_s));
            let vs = ratios(pick(m, "tapas", phase, 1), pick(m, "LAMMPS", phase, 1), |a, b| {
                a.per_cpu_s() / b.per_cpu_s()
            });
            let flat = first.map_or((f64::NAN, f64::NAN), |f| {
                ratios(pick(m, "tapas", phase, 1), pick(f, "tapas", phase, 1), |a, b| {
                    a.per_cpu_s() / b.per_cpu_s()
                })
            });
            let _ = writeln!(
                s,
                "| {} | {:.1} | {:.0} | {} | {} | {} | {} | {} | {} | {} | {} |",
                m.case.n(),
                m.case.width(),
                m.height,
                phase.label(),
                span(mega(one), 2),
                span(mega(mixed), 2),
                span(mega(two), 2),
                span(speedup, 2),
                span(mega(lmp), 2),
                span(vs, 2),
                span(flat, 2)
            );
        }
    }
    s
}

/// The fastest of the repetitions of `code` on `threads` threads in `phase` (per CPU s on one thread, per
/// wall s on more; NaN if none).
fn best(m: &Measured, code: &str, phase: Phase, threads: usize) -> f64 {
    let rate = |t: &Timing| {
        if threads == 1 {
            t.per_cpu_s()
        } else {
            t.per_wall_s()
        }
    };
    range(pick(m, code, phase, threads).map(rate)).1
}

/// The table of the fastest repetition of each code (Markdown). Another tenant of the machine can only slow
/// a timing down, so the fastest of several is the closest to what the code itself does; the ratios are of
/// those fastest (not paired).
pub fn best_table(measured: &[Measured]) -> String {
    use std::fmt::Write as _;
    let mut s = String::from(
        "| N | phase | tapas, 1 thread [10⁶ p-steps/CPU s] | tapas, 2 threads [10⁶ p-steps/wall s] | 2-thread speedup | \
         LAMMPS [10⁶ p-steps/s] | tapas ÷ LAMMPS | tapas ÷ tapas at the smallest N |\n|---|---|---|---|---|---|---|---|\n",
    );
    let cell = |x: f64, digits: usize| {
        if x.is_nan() {
            "–".to_string()
        } else {
            format!("{x:.digits$}")
        }
    };
    for m in measured {
        for phase in [Phase::Rest, Phase::Tap] {
            let one = best(m, "tapas", phase, 1);
            if one.is_nan() {
                continue;
            }
            let two = best(m, "tapas", phase, 2);
            let lmp = best(m, "LAMMPS", phase, 1);
            let first = measured.first().map_or(f64::NAN, |f| best(f, "tapas", phase, 1));
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} | {} | {} | {} |",
                m.case.n(),
                phase.label(),
                cell(one / 1e6, 2),
                cell(two / 1e6, 2),
                cell(two / one, 2),
                cell(lmp / 1e6, 2),
                cell(one / lmp, 2),
                cell(one / first, 2)
            );
        }
    }
    s
}

/// The figure's series: tapas on each thread count and LAMMPS, per phase.
pub fn figure_series(measured: &[Measured]) -> Vec<crate::plot::bench::RateSeries> {
    let mut out = Vec::new();
    let lines: [(&str, usize, &str); 4] = [
        ("tapas", 1, "tapas, 1 thread (per CPU s)"),
        (SCRAMBLED, 1, "tapas, scrambled order, 1 thread"),
        ("tapas", 2, "tapas, 2 threads (per wall s)"),
        ("LAMMPS", 1, "LAMMPS 1 process"),
    ];
    for phase in [Phase::Rest, Phase::Tap] {
        for (code, threads, label) in lines {
            let points: Vec<(usize, f64, f64)> = measured
                .iter()
                .filter_map(|m| {
                    let (lo, hi) = range(pick(m, code, phase, threads).map(|t| {
                        if threads == 1 {
                            t.per_cpu_s()
                        } else {
                            t.per_wall_s()
                        }
                    }));
                    (!lo.is_nan()).then_some((m.case.n(), lo, hi))
                })
                .collect();
            if !points.is_empty() {
                out.push(crate::plot::bench::RateSeries {
                    label: format!("{label}, {}", phase.label()),
                    points,
                });
            }
        }
    }
    out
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

    fn timing(code: &str, threads: usize, wall: f64) -> Timing {
        Timing {
            code: code.into(),
            n: 1000,
            phase: Phase::Rest,
            threads,
            steps: 10_000,
            wall,
            cpu: wall * threads as f64,
        }
    }

    #[test]
    fn the_table_gives_ranges_over_repetitions_and_paired_ratios() {
        // Two repetitions: tapas 1 thread 1 s then 1.25 s (1e7, 8e6), 2 threads 0.5 s then 0.8 s, LAMMPS 2 s twice.
        let m = Measured {
            case: SIZES[0],
            height: 20.0,
            timings: vec![
                timing("tapas", 1, 1.0),
                timing("tapas", 2, 0.5),
                timing("LAMMPS", 1, 2.0),
                timing("tapas", 1, 1.25),
                timing("tapas", 2, 0.8),
                timing("LAMMPS", 1, 2.0),
            ],
        };
        let t = table(std::slice::from_ref(&m));
        let row = t.lines().nth(2).unwrap();
        // 1 thread 8.00–10.00; 2 threads 12.50–20.00 per wall s; speedups 2.00 and 1.5625; LAMMPS 5.00;
        // ratios 2.00 and 1.60; against itself 1.00.
        assert_eq!(
            row,
            "| 546 | 27.3 | 20 | rest | 8.00–10.00 | – | 12.50–20.00 | 1.56–2.00 | 5.00–5.00 | 1.60–2.00 | 1.00–1.00 |"
        );
        assert_eq!(t.lines().count(), 3, "{t}");
        // The fastest of each: 1e7, 2e7 per wall s (speedup 2.00), LAMMPS 5e6 (2.00×), itself 1.00.
        let b = best_table(std::slice::from_ref(&m));
        assert_eq!(
            b.lines().nth(2).unwrap(),
            "| 546 | rest | 10.00 | 20.00 | 2.00 | 5.00 | 2.00 | 1.00 |"
        );
        // A second, slower size: 1 thread at best 4e6, so 0.40 of the smallest; no 2-thread or LAMMPS timing.
        let mut wide = m.clone();
        wide.case = SIZES[3];
        wide.timings = vec![timing("tapas", 1, 2.5), timing("tapas", 1, 5.0)];
        let b = best_table(&[m, wide]);
        assert_eq!(
            b.lines().nth(3).unwrap(),
            "| 38376 | rest | 4.00 | – | – | – | – | 0.40 |"
        );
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
