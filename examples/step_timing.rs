//! Engine speed on fixed work, for comparing two builds on a noisy machine: the same prepared pack (cached in
//! a file), then repeatedly 10 000 steps at rest and a Γ = 16 cycle followed by 150 000 steps of flight and
//! landing; prints the fastest and the median repetition of each, one thread (diagnostic).
//!
//! `cargo run --release --example step_timing -- WIDTH N REPS PACK_FILE [rest]` (`rest`: only the steps at
//! rest, for an instruction count under `valgrind --tool=callgrind`)
use std::time::Instant;

use tapas::perf::bench::{TimingArgs, cached_pack, timing_args};
use tapas::run::config::TapConfig;
use tapas::run::simulate::run_cycle;
use tapas::sim::Engine;

fn main() -> tapas::error::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let TimingArgs {
        params,
        n,
        reps,
        file,
        more,
    } = timing_args(&args)?;
    let rest_only = more.first().is_some_and(|a| a == "rest");
    let snap = cached_pack(&params, n, &file)?;
    let tap = TapConfig::default();
    let (mut rest, mut tapped) = (Vec::new(), Vec::new());
    let mut check = 0.0;
    for _ in 0..reps {
        let mut e = Engine::from_snapshot(params.clone(), &snap, 1)?;
        let t = Instant::now();
        e.run(10_000)?;
        rest.push(t.elapsed().as_secs_f64());
        if rest_only {
            tapped.push(0.0);
            continue;
        }
        let mut e = Engine::from_snapshot(params.clone(), &snap, 1)?;
        let t = Instant::now();
        run_cycle(&mut e, tap.amplitude(16.0), tap.omega())?;
        e.run(150_000)?;
        tapped.push(t.elapsed().as_secs_f64());
        check = e.center_of_mass_z();
    }
    let stats = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        (v[0], v[v.len() / 2])
    };
    let (r0, rm) = stats(&mut rest);
    let (t0, tm) = stats(&mut tapped);
    println!(
        "N = {n}: rest 10000 steps min {r0:.3} s median {rm:.3} s; tap 16 + 150000 steps min {t0:.3} s median {tm:.3} s; z_cm after {check:.12}"
    );
    Ok(())
}
