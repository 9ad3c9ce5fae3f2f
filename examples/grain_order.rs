//! Grain order against speed: one settled pack with its grains in pour order (random in space) and the same
//! grains sorted by position (rows of one diameter, then x), timed alternately in CPU seconds of the thread at rest and through a Γ = 16
//! cycle with its flight and landing, one thread (diagnostic: does memory locality matter at this N?).
//!
//! `cargo run --release --example grain_order -- WIDTH N REPS PACK_FILE`
use nalgebra::Vector3;
use tapas::perf::bench::{TimingArgs, cached_pack, timing_args};
use tapas::perf::cputime::timed;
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
        ..
    } = timing_args(&args)?;
    let snap = cached_pack(&params, n, &file)?;
    let pour: Vec<Vector3<f64>> = snap.kin.iter().map(|k| k.x).collect();
    let mut sorted = pour.clone();
    sorted.sort_by(|a, b| a.z.floor().total_cmp(&b.z.floor()).then(a.x.total_cmp(&b.x)));
    let tap = TapConfig::default();
    let mut times = [[Vec::new(), Vec::new()], [Vec::new(), Vec::new()]];
    let mut zcm = [0.0; 2];
    for _ in 0..reps {
        for (k, pos) in [&pour, &sorted].into_iter().enumerate() {
            // Both start without contact histories, so they are the same physics up to the order of sums.
            let mut e = Engine::new(params.clone(), pos, 1)?;
            let (r, rest) = timed(|| e.run(10_000));
            r?;
            times[k][0].push(rest);
            let (r, tapped) = timed(|| -> tapas::error::Result<()> {
                run_cycle(&mut e, tap.amplitude(16.0), tap.omega())?;
                e.run(150_000)?;
                Ok(())
            });
            r?;
            times[k][1].push(tapped);
            zcm[k] = e.center_of_mass_z();
        }
    }
    for (k, label) in ["pour order", "sorted"].iter().enumerate() {
        for v in times[k].iter_mut() {
            v.sort_by(f64::total_cmp);
        }
        println!(
            "N = {n}, {label}: CPU s, rest 10000 steps min {:.3} s median {:.3} s; tap 16 + 150000 steps min {:.3} s median {:.3} s; z_cm after {:.6}",
            times[k][0][0],
            times[k][0][reps / 2],
            times[k][1][0],
            times[k][1][reps / 2],
            zcm[k]
        );
    }
    Ok(())
}
