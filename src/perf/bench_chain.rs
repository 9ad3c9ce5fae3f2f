//! `tapas bench-chain`: seconds per analysis stage (surface → layer → voronoi → stress → observables) over
//! a stored campaign of many configurations, for 1 and 2 threads side by side, plus the Voronoi
//! tessellation of 100 000 points.
//!
//! The campaign is made once from one settled pack: each configuration is that pack with its centres
//! jittered by ≤ 1e-3 d (so every Delaunay is computed afresh) and its contact list copied. Stage costs
//! depend on the number of grains and contacts, not on the physics of the pack, so this times the stages
//! as they run on real campaigns.

use std::path::{Path, PathBuf};
use std::time::Instant;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use crate::analysis::layer::LayerParams;
use crate::analysis::stages::{layer_run, observables_run, stress_run, surface_run, voronoi_run};
use crate::analysis::surface::SurfaceParams;
use crate::error::{Error, Result};
use crate::io::parquet::{TableWriter, write_table};
use crate::io::run_dir::find_runs;
use crate::io::schema::{self, TapRow, configs_batch, contacts_batch, taps_batch};
use crate::perf::bench::{System, settled_engine};
use crate::run::config::RunConfig;
use crate::sim::Model;

/// Size of the benchmark campaign.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChainSize {
    /// Runs (realizations) in the tree.
    pub runs: usize,
    /// Configurations per run.
    pub configs: usize,
    /// Grains per configuration.
    pub grains: usize,
    /// Cell width (d).
    pub width: f64,
}

/// One line of the table: a stage's wall time with `threads` threads.
#[derive(Debug, Clone)]
pub struct StageTime {
    /// Stage name.
    pub stage: String,
    /// Threads of the pool.
    pub threads: usize,
    /// Wall seconds.
    pub seconds: f64,
}

fn marker(dir: &Path, size: &ChainSize) -> PathBuf {
    dir.join(format!(
        "complete_{}x{}x{}_{}",
        size.runs, size.configs, size.grains, size.width
    ))
}

/// Writes the benchmark campaign under `dir` unless a complete one of this size is there already;
/// returns the seconds spent (0 when reused).
pub fn prepare(dir: &Path, size: &ChainSize, log: &mut impl FnMut(&str)) -> Result<f64> {
    if marker(dir, size).is_file() {
        return Ok(0.0);
    }
    let t0 = Instant::now();
    if dir.exists() {
        std::fs::remove_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    }
    let sys = System {
        label: "chain".into(),
        model: Model::Quasi2d,
        width: size.width,
        n: size.grains,
    };
    log(&format!(
        "preparing a settled pack of {} grains (L = {})",
        size.grains, size.width
    ));
    let engine = settled_engine(&sys, 11, 600_000)?;
    let (base, contacts) = crate::run::simulate::static_rows(&engine);
    let cfg = RunConfig {
        n_grains: size.grains,
        model: engine.params().clone(),
        ..Default::default()
    };
    let runs: Vec<usize> = (0..size.runs).collect();
    runs.par_iter()
        .map(|&r| -> Result<()> {
            let run = dir
                .join(format!("{}={}", schema::hive::WIDTH, size.width))
                .join(format!(
                    "{}={}",
                    schema::hive::HEIGHT,
                    size.grains as f64 / size.width
                ))
                .join(format!("{}={r}", schema::hive::REALIZATION));
            std::fs::create_dir_all(&run).map_err(|e| Error::io(&run, e))?;
            crate::io::run_dir::atomic_write(
                &run.join(crate::io::run_dir::RUN_TOML),
                cfg.to_toml().as_bytes(),
            )?;
            let mut rng = ChaCha8Rng::seed_from_u64(r as u64);
            let mut cw = TableWriter::create(&run.join(schema::CONFIGS_FILE), schema::configs_schema(), &[])?;
            let mut kw =
                TableWriter::create(&run.join(schema::CONTACTS_FILE), schema::contacts_schema(), &[])?;
            let mut taps = Vec::with_capacity(size.configs);
            for tap in 0..size.configs as u32 {
                let xyz: Vec<[f64; 3]> = base
                    .iter()
                    .map(|p| {
                        let (dx, dz): (f64, f64) =
                            (rng.random_range(-1e-3..1e-3), rng.random_range(-1e-3..1e-3));
                        [p[0] + dx, p[1], p[2] + dz]
                    })
                    .collect();
                cw.write(&configs_batch(tap, &xyz))?;
                kw.write(&contacts_batch(tap, &contacts))?;
                taps.push(TapRow {
                    tap,
                    gamma: if tap == 0 { 0.0 } else { 10.0 },
                    cycle_steps: if tap == 0 { 0 } else { 30_000 },
                    tap_in_gamma: tap.saturating_sub(1),
                    reached_static: true,
                    rotation_settled: true,
                    omega: 2.0,
                    amplitude: 2.5,
                    zcm_rest: 18.0,
                    zcm_max: 40.0,
                    ..Default::default()
                });
            }
            cw.finish()?;
            kw.finish()?;
            write_table(
                &run.join(schema::TAPS_FILE),
                schema::taps_schema(),
                &[],
                &[taps_batch(&taps)],
            )
        })
        .collect::<Result<Vec<()>>>()?;
    crate::io::run_dir::atomic_write(&marker(dir, size), b"")?;
    Ok(t0.elapsed().as_secs_f64())
}

/// A stage applied to one run directory.
type StageFn<'a> = Box<dyn Fn(&Path) -> Result<()> + Sync + 'a>;

/// Times each stage over every run of `dir` with a pool of `threads` threads (runs in parallel, and the
/// configurations of a run in parallel inside the per-configuration stages).
pub fn time_stages(dir: &Path, threads: usize) -> Result<Vec<StageTime>> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| Error::Parameter {
            name: "threads".into(),
            value: threads.to_string(),
            allowed: format!("a thread pool could be built ({e})"),
        })?;
    let runs = find_runs(dir)?;
    let surface = SurfaceParams::default();
    let layer = LayerParams {
        depth: 10.0,
        thickness: 3.0,
        wall_margin: 2.0,
        flat: false,
        base_margin: 0.0,
    };
    let name = layer.default_name();
    let stages: Vec<(&str, StageFn)> = vec![
        ("surface", Box::new(|d: &Path| surface_run(d, &surface))),
        ("layer", Box::new(|d: &Path| layer_run(d, &layer, &name))),
        ("voronoi", Box::new(|d: &Path| voronoi_run(d, &name))),
        ("stress", Box::new(stress_run)),
        ("observables", Box::new(|d: &Path| observables_run(d, &name))),
    ];
    let mut out = Vec::new();
    for (stage, f) in &stages {
        let t0 = Instant::now();
        pool.install(|| runs.par_iter().map(|d| f(d)).collect::<Result<Vec<()>>>())?;
        out.push(StageTime {
            stage: stage.to_string(),
            threads,
            seconds: t0.elapsed().as_secs_f64(),
        });
    }
    Ok(out)
}

/// The whole benchmark as its table: the campaign made (or reused) in `dir`, the stages timed at each of
/// `threads`, the chain's speed-up, and the Voronoi tessellation of 100 000 points on one core (best of 3).
pub fn chain_report(
    dir: &Path,
    size: &ChainSize,
    threads: &[usize],
    log: &mut impl FnMut(&str),
) -> Result<String> {
    use crate::analysis::voronoi::{bench_points, cell_areas, delaunay_only};
    use std::fmt::Write as _;
    let made = prepare(dir, size, log)?;
    if made > 0.0 {
        log(&format!("campaign written in {made:.1} s"));
    }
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
    let total = size.runs * size.configs;
    let mut out = String::new();
    let line = |out: &mut String, stage: &str, t: usize, secs: f64| {
        let _ = writeln!(
            out,
            "{stage:<12} {t:>7} {secs:>9.2} {:>12.0}",
            total as f64 / secs
        );
    };
    let _ = writeln!(
        out,
        "chain over {} runs × {} configurations × {} grains = {total} configurations",
        size.runs, size.configs, size.grains
    );
    let _ = writeln!(
        out,
        "{:<12} {:>7} {:>9} {:>12}",
        "stage", "threads", "seconds", "configs/s"
    );
    let mut sums = Vec::new();
    for &t in threads {
        let times = time_stages(dir, t)?;
        for s in &times {
            line(&mut out, &s.stage, s.threads, s.seconds);
        }
        let sum: f64 = times.iter().map(|s| s.seconds).sum();
        line(&mut out, "chain", t, sum);
        sums.push((t, sum));
    }
    if let [(t1, s1), (t2, s2), ..] = sums[..] {
        let _ = writeln!(
            out,
            "chain speed-up {t2} threads / {t1} thread(s) = {:.2}",
            s1 / s2
        );
    }
    let _ = writeln!(
        out,
        "voronoi 100000 points, 1 thread: {best:.3} s (best of 3); spade's Delaunay alone {spade_only:.3} s, \
         cell areas {:.3} s",
        best - spade_only
    );
    Ok(out)
}
