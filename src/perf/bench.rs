//! `tapas bench`: engine throughput in particle-steps per second on settled packs, at rest and during a
//! tap, for 1 and 2 threads and both models, printed as a table.

use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::error::{Error, Result};
use crate::run::checkpoint::{self, Checkpoint, Position};
use crate::sim::engine::Snapshot;
use crate::sim::pack::{StaticCriterion, settled_pack};
use crate::sim::{Engine, Model, Params};

/// One system to benchmark.
#[derive(Debug, Clone)]
pub struct System {
    /// Label in the table.
    pub label: String,
    /// Model.
    pub model: Model,
    /// Cell width.
    pub width: f64,
    /// Number of grains.
    pub n: usize,
}

/// One row of the table.
#[derive(Debug, Clone)]
pub struct Row {
    /// System label.
    pub system: String,
    /// "rest" or "tap G=10".
    pub phase: String,
    /// Threads used.
    pub threads: usize,
    /// Steps timed.
    pub steps: u64,
    /// Wall seconds.
    pub seconds: f64,
    /// Particle-steps per second.
    pub particle_steps_per_s: f64,
    /// Mean listed pairs per grain.
    pub pairs_per_grain: f64,
}

/// The default systems: the paper's N = 546, L = 27.3 and N = 2132, L = 53.3, quasi-2D; N = 546 planar.
pub fn default_systems() -> Vec<System> {
    vec![
        System {
            label: "q2d N=546 L=27.3".into(),
            model: Model::Quasi2d,
            width: 27.3,
            n: 546,
        },
        System {
            label: "q2d N=2132 L=53.3".into(),
            model: Model::Quasi2d,
            width: 53.3,
            n: 2132,
        },
        System {
            label: "2D N=546 L=27.3".into(),
            model: Model::Planar,
            width: 27.3,
            n: 546,
        },
    ]
}

/// Prepares a settled pack (pour and settle, capped at `settle_cap` steps) for `sys`.
pub fn settled_engine(sys: &System, seed: u64, settle_cap: u64) -> Result<Engine> {
    let params = Params {
        model: sys.model,
        width: sys.width,
        ..Params::default()
    };
    settled_pack(&params, sys.n, seed, &StaticCriterion::default(), settle_cap)
}

/// The arguments `WIDTH N REPS PACK_FILE [MORE…]` of the timing examples, checked.
#[derive(Debug, Clone)]
pub struct TimingArgs {
    /// The reference parameters with the cell width `WIDTH`.
    pub params: Params,
    /// Number of grains `N`.
    pub n: usize,
    /// Repetitions `REPS` (at least 1).
    pub reps: usize,
    /// The prepared pack's file `PACK_FILE` (see [`cached_pack`]).
    pub file: PathBuf,
    /// What follows, for the example to read.
    pub more: Vec<String>,
}

/// Reads [`TimingArgs`] from `args` (without the program name); a missing or bad one is an error naming it.
pub fn timing_args(args: &[String]) -> Result<TimingArgs> {
    let arg = |k: usize, name: &str, allowed: &str| -> Result<String> {
        args.get(k).cloned().ok_or_else(|| Error::Parameter {
            name: name.into(),
            value: "(missing)".into(),
            allowed: allowed.into(),
        })
    };
    let bad = |name: &str, value: String, allowed: &str| Error::Parameter {
        name: name.into(),
        value,
        allowed: allowed.into(),
    };
    let width = arg(0, "WIDTH", "a cell width > 1 (diameters)")?;
    let width = match width.parse::<f64>() {
        Ok(w) if w.is_finite() && w > 1.0 => w,
        _ => return Err(bad("WIDTH", width, "a cell width > 1 (diameters)")),
    };
    let count = |k: usize, name: &str| -> Result<usize> {
        let v = arg(k, name, "an integer ≥ 1")?;
        match v.parse::<usize>() {
            Ok(c) if c >= 1 => Ok(c),
            _ => Err(bad(name, v, "an integer ≥ 1")),
        }
    };
    Ok(TimingArgs {
        params: Params {
            width,
            ..Params::default()
        },
        n: count(1, "N")?,
        reps: count(2, "REPS")?,
        file: PathBuf::from(arg(3, "PACK_FILE", "a file path")?),
        more: args.get(4..).unwrap_or_default().to_vec(),
    })
}

/// The settled pack of `n` grains for `params` (seed 1, reference criterion) kept in `file`: read when the
/// file exists, else prepared and saved, so that timing runs of two builds start from the same state.
pub fn cached_pack(params: &Params, n: usize, file: &Path) -> Result<Snapshot> {
    if file.exists() {
        return Ok(checkpoint::load(file)?.snapshot);
    }
    let e = settled_pack(params, n, 1, &StaticCriterion::default(), 3_000_000)?;
    save_pack(file, e.snapshot())
}

/// Keeps a prepared pack in `file` as a checkpoint before any tap; returns the snapshot.
pub fn save_pack(file: &Path, snapshot: Snapshot) -> Result<Snapshot> {
    let c = Checkpoint {
        position: Position {
            taps_done: 0,
            gamma_index: 0,
            tap_in_gamma: 0,
        },
        snapshot,
    };
    checkpoint::save(file, &c)?;
    Ok(c.snapshot)
}

/// Times `steps` steps of `engine` in its current phase.
fn time_steps(engine: &mut Engine, steps: u64) -> Result<f64> {
    let t0 = Instant::now();
    engine.run(steps)?;
    Ok(t0.elapsed().as_secs_f64())
}

/// Runs the benchmark: for each system, `steps` steps at rest and `steps` steps from the start of a
/// Γ = 10 tap (ω of d_phys = 1 mm, 33 Hz), each with 1 and 2 threads from the same settled state.
pub fn run(systems: &[System], steps: u64, settle_cap: u64, mut log: impl FnMut(&str)) -> Result<Vec<Row>> {
    let omega = 2.0 * std::f64::consts::PI * 33.0 * (1e-3f64 / 9.81).sqrt();
    let gamma = 10.0;
    let mut rows = Vec::new();
    for sys in systems {
        log(&format!(
            "preparing {} (pour and settle, <= {settle_cap} steps)",
            sys.label
        ));
        let base = settled_engine(sys, 7, settle_cap)?;
        let snapshot = base.snapshot();
        for phase in ["rest", "tap"] {
            for threads in [1usize, 2] {
                let mut e = Engine::from_snapshot(base.params().clone(), &snapshot, threads)?;
                if phase == "tap" {
                    e.start_tap(gamma / (omega * omega), omega);
                }
                let seconds = time_steps(&mut e, steps)?;
                let row = Row {
                    system: sys.label.clone(),
                    phase: if phase == "tap" {
                        format!("tap G={gamma}")
                    } else {
                        "rest".into()
                    },
                    threads,
                    steps,
                    seconds,
                    particle_steps_per_s: (sys.n as f64 * steps as f64) / seconds,
                    pairs_per_grain: e.pairs().len() as f64 / sys.n as f64,
                };
                log(&format_row(&row));
                rows.push(row);
            }
        }
    }
    Ok(rows)
}

/// The table header.
pub fn header() -> String {
    format!(
        "{:<20} {:<10} {:>7} {:>8} {:>9} {:>16} {:>8}",
        "system", "phase", "threads", "steps", "seconds", "particle-steps/s", "pairs/N"
    )
}

/// One table line.
pub fn format_row(r: &Row) -> String {
    format!(
        "{:<20} {:<10} {:>7} {:>8} {:>9.3} {:>16.3e} {:>8.2}",
        r.system, r.phase, r.threads, r.steps, r.seconds, r.particle_steps_per_s, r.pairs_per_grain
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(a: &[&str]) -> Vec<String> {
        a.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn timing_args_read_the_four_and_name_a_bad_one() {
        let t = timing_args(&args(&["27.3", "546", "5", "pack.bin", "rest"])).unwrap();
        assert_eq!((t.params.width, t.n, t.reps), (27.3, 546, 5));
        assert_eq!(t.file, PathBuf::from("pack.bin"));
        assert_eq!(t.more, vec!["rest".to_string()]);
        assert!(
            timing_args(&args(&["27.3", "546", "5", "p"]))
                .unwrap()
                .more
                .is_empty()
        );
        for (a, name) in [
            (vec!["x", "546", "5", "p"], "WIDTH"),
            (vec!["0.5", "546", "5", "p"], "WIDTH"),
            (vec!["27.3", "-3", "5", "p"], "N"),
            (vec!["27.3", "546", "0", "p"], "REPS"),
            (vec!["27.3", "546", "5"], "PACK_FILE"),
        ] {
            match timing_args(&args(&a)) {
                Err(Error::Parameter { name: n, .. }) => assert_eq!(n, name, "{a:?}"),
                other => panic!("{a:?}: {other:?}"),
            }
        }
    }
}
