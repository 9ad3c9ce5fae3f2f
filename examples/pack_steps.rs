//! A fixed number of steps on one stored pack (a `tapas bench-sizes` pack), renumbered in space order, at rest
//! or from the start of a Γ = 10 cycle; prints the CPU seconds and a hash of the final state's bits, so two
//! builds can be compared for speed and bit-identity, and run under `valgrind --tool=cachegrind` (diagnostic).
//!
//! `cargo run --example pack_steps -- PACK_FILE WIDTH STEPS [rest|tap] [THREADS]`
use std::path::PathBuf;

use nalgebra::Vector3;

use tapas::error::{Error, Result};
use tapas::perf::bench_sizes::TAP_GAMMA;
use tapas::perf::cputime;
use tapas::run::checkpoint;
use tapas::run::config::TapConfig;
use tapas::sim::engine::{Snapshot, WallContact};
use tapas::sim::{Engine, Params};

/// FNV-1a over the bits of every float of the dynamic state.
fn state_hash(s: &Snapshot) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |x: f64| {
        for b in x.to_bits().to_le_bytes() {
            h = (h ^ u64::from(b)).wrapping_mul(0x100_0000_01b3);
        }
    };
    for k in &s.kin {
        k.x.iter().chain(&k.v).chain(&k.omega).for_each(|&x| eat(x));
    }
    for l in &s.loads {
        l.force.iter().chain(&l.torque).for_each(|&x| eat(x));
    }
    for w in &s.walls {
        // History of every wall, then forces, tangential forces and overlaps.
        let fields: [fn(&WallContact) -> Vector3<f64>; 3] = [|c| c.history, |c| c.force, |c| c.tangential];
        for field in fields {
            w.wall
                .iter()
                .map(field)
                .for_each(|v| v.iter().for_each(|&x| eat(x)));
        }
        w.wall.iter().for_each(|c| eat(c.overlap));
    }
    for p in &s.pairs {
        eat(f64::from(p.i) + 1e6 * f64::from(p.j));
        let vecs = [p.history, p.force, p.tangential, p.torque];
        vecs.iter().flat_map(|v| v.iter()).for_each(|&x| eat(x));
        eat(p.overlap);
    }
    h
}

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let usage = || Error::Parameter {
        name: "arguments".into(),
        value: args.join(" "),
        allowed: "PACK_FILE WIDTH STEPS [rest|tap] [THREADS]".into(),
    };
    let file = PathBuf::from(args.first().ok_or_else(usage)?);
    let width: f64 = args.get(1).and_then(|a| a.parse().ok()).ok_or_else(usage)?;
    let steps: u64 = args.get(2).and_then(|a| a.parse().ok()).ok_or_else(usage)?;
    let tap = args.get(3).is_some_and(|a| a == "tap");
    let threads: usize = args.get(4).and_then(|a| a.parse().ok()).unwrap_or(1);
    let params = Params {
        width,
        ..Params::default()
    };
    let snap = checkpoint::load(&file)?.snapshot;
    let mut e = Engine::from_snapshot(params, &snap, threads)?;
    e.renumber_in_space()?;
    if tap {
        let t = TapConfig::default();
        e.start_tap(t.amplitude(TAP_GAMMA), t.omega());
    }
    let builds0 = e.rebuilds();
    let (c0, t0) = (
        cputime::process_seconds().unwrap_or(0.0),
        std::time::Instant::now(),
    );
    e.run(steps)?;
    let cpu = cputime::process_seconds().unwrap_or(0.0) - c0;
    let wall = t0.elapsed().as_secs_f64();
    let n = e.len() as f64;
    println!(
        "N = {} pairs = {} touching = {} builds = {} steps = {steps} threads = {threads} cpu = {cpu:.3} s wall = {wall:.3} s  \
         {:.3e} p-steps/CPU s  {:.3e} p-steps/wall s  hash {:016x}",
        e.len(),
        e.pairs().len(),
        e.pairs().iter().filter(|p| p.overlap > 0.0).count(),
        e.rebuilds() - builds0,
        n * steps as f64 / cpu,
        n * steps as f64 / wall,
        state_hash(&e.snapshot_by_label())
    );
    Ok(())
}
