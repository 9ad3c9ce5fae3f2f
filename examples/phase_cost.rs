//! Where a tap's CPU time goes with a given settle: cycle, flight (walls carrying < 90 % of the weight),
//! and the landed bed by decades of its translational KE per grain (diagnostic; CPU seconds of the thread).
//!
//! `cargo run --release --example phase_cost -- WIDTH N GAMMA TAPS [paper|predicted]` (`predicted`: the
//! `paper` settle with predicted velocities at δt 2e-4)
use std::time::Instant;

use tapas::run::config::TapConfig;
use tapas::run::simulate::run_cycle;
use tapas::sim::Params;
use tapas::sim::pack::{StaticCriterion, settle, settled_pack};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (width, n, gamma, taps): (f64, usize, f64, usize) = (
        args[0].parse().unwrap(),
        args[1].parse().unwrap(),
        args[2].parse().unwrap(),
        args[3].parse().unwrap(),
    );
    let predicted = args.get(4).is_some_and(|a| a == "predicted");
    let paper = predicted || args.get(4).is_some_and(|a| a == "paper");
    let mut params = Params {
        width,
        ..Params::default()
    };
    let mut c = StaticCriterion::default();
    let mut e = settled_pack(&params, n, 1, &c, 3_000_000).unwrap();
    if paper {
        params.ballistic = true;
        params.ballistic_grains = true;
        if predicted {
            params.dt = 2e-4;
            params.predicted_velocity = true;
        }
        c = tapas::run::preset::SettlePreset::quick().criterion;
        e = tapas::sim::Engine::from_snapshot(params.clone(), &e.snapshot(), 1).unwrap();
    }
    let tap = TapConfig::default();
    // Per phase: steps, seconds, list builds.
    let mut acc = [(0u64, 0.0f64, 0u64); 6];
    let names = [
        "cycle",
        "flight",
        "landed, KE > 1e-1",
        "landed, KE 1e-1 … 1e-2",
        "landed, KE 1e-2 … 1e-3",
        "landed, KE < 1e-3",
    ];
    let t_all = Instant::now();
    // Thread CPU seconds, read only where a phase ends (a read costs microseconds, 10 ms resolution).
    let cpu = || tapas::perf::cputime::thread_seconds().expect("CPU seconds need Linux /proc");
    for _ in 0..taps {
        let (t0, s0, b0) = (cpu(), e.step_index(), e.rebuilds());
        run_cycle(&mut e, tap.amplitude(gamma), tap.omega()).unwrap();
        let mut start = (cpu(), e.step_index(), e.rebuilds());
        acc[0].0 += start.1 - s0;
        acc[0].1 += start.0 - t0;
        acc[0].2 += start.2 - b0;
        let mut phase = 1;
        let mut close = |acc: &mut [(u64, f64, u64); 6], phase: usize, e: &tapas::sim::Engine| {
            let now = (cpu(), e.step_index(), e.rebuilds());
            acc[phase].0 += now.1 - start.1;
            acc[phase].1 += now.0 - start.0;
            acc[phase].2 += now.2 - start.2;
            start = now;
        };
        settle(&mut e, &c, 3_000_000, |e| {
            let mut next = phase;
            if next == 1 && c.support(e) >= c.min_support {
                next = 2;
            }
            let ke = e.kinetic_energy().translational;
            for (k, lim) in [(3, 1e-1), (4, 1e-2), (5, 1e-3)] {
                if next >= 2 && next < k && ke < lim {
                    next = k;
                }
            }
            if next != phase {
                close(&mut acc, phase, e);
                phase = next;
            }
        })
        .unwrap();
        close(&mut acc, phase, &e);
        e.stop_drive();
    }
    let total: f64 = acc.iter().map(|a| a.1).sum();
    println!(
        "N = {n}, L = {width}, Γ = {gamma}, {taps} taps, settle {}",
        match (paper, predicted) {
            (_, true) => "paper, predicted velocities at δt 2e-4",
            (true, false) => "paper",
            _ => "reference",
        }
    );
    println!("| phase | steps per tap | s per tap | µs per step | share | steps per list build |");
    println!("|---|---|---|---|---|---|");
    for (name, (s, t, b)) in names.iter().zip(acc) {
        println!(
            "| {name} | {:.0} | {:.3} | {:.1} | {:.0} % | {:.0} |",
            s as f64 / taps as f64,
            t / taps as f64,
            1e6 * t / s.max(1) as f64,
            100.0 * t / total,
            s as f64 / b.max(1) as f64
        );
    }
    println!(
        "total {:.2} CPU s per tap ({:.1} s wall)",
        total / taps as f64,
        t_all.elapsed().as_secs_f64()
    );
}
