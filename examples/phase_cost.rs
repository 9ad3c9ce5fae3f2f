//! Where a tap's CPU time goes with a given settle: cycle, flight (walls carrying < 90 % of the weight),
//! and the landed bed by decades of its translational KE per grain (diagnostic).
//!
//! `cargo run --release --example phase_cost -- WIDTH N GAMMA TAPS [paper]`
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
    let paper = args.get(4).is_some_and(|a| a == "paper");
    let mut params = Params {
        width,
        ..Params::default()
    };
    let mut c = StaticCriterion::default();
    let mut e = settled_pack(&params, n, 1, &c, 3_000_000).unwrap();
    if paper {
        params.ballistic = true;
        params.ballistic_grains = true;
        c = StaticCriterion::paper();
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
    for _ in 0..taps {
        let t0 = Instant::now();
        let (s0, b0) = (e.step_index(), e.rebuilds());
        run_cycle(&mut e, tap.amplitude(gamma), tap.omega()).unwrap();
        acc[0].0 += e.step_index() - s0;
        acc[0].1 += t0.elapsed().as_secs_f64();
        acc[0].2 += e.rebuilds() - b0;
        let mut last = (Instant::now(), e.step_index(), e.rebuilds());
        let mut phase = 1;
        settle(&mut e, &c, 3_000_000, |e| {
            let now = (Instant::now(), e.step_index(), e.rebuilds());
            acc[phase].0 += now.1 - last.1;
            acc[phase].1 += (now.0 - last.0).as_secs_f64();
            acc[phase].2 += now.2 - last.2;
            last = now;
            if phase == 1 && c.support(e) >= c.min_support {
                phase = 2;
            }
            let ke = e.kinetic_energy().translational;
            for (k, lim) in [(3, 1e-1), (4, 1e-2), (5, 1e-3)] {
                if phase >= 2 && phase < k && ke < lim {
                    phase = k;
                }
            }
        })
        .unwrap();
        e.stop_drive();
    }
    let total: f64 = acc.iter().map(|a| a.1).sum();
    println!(
        "N = {n}, L = {width}, Γ = {gamma}, {taps} taps, settle {}",
        if paper { "paper" } else { "reference" }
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
        "total {:.2} s per tap ({:.1} s wall)",
        total / taps as f64,
        t_all.elapsed().as_secs_f64()
    );
}
