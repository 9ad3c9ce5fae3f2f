//! Prints the kinetic energy and wall support every 2000 steps of one tap's settle (diagnostic).
use tapas::run::config::TapConfig;
use tapas::run::simulate::run_cycle;
use tapas::sim::pack::{DEFAULT_AREA_FRACTION, StaticCriterion, random_column, settle};
use tapas::sim::{Engine, Params};

fn main() {
    let args: Vec<f64> = std::env::args().skip(1).map(|a| a.parse().unwrap()).collect();
    let (width, n, gamma) = (args[0], args[1] as usize, args[2]);
    // A fourth argument 1: ballistic flight, whole cell and per grain.
    let free = args.get(3).is_some_and(|&a| a > 0.0);
    let params = Params {
        width,
        ballistic: free,
        ballistic_grains: free,
        ..Params::default()
    };
    let c = StaticCriterion::default();
    let pos = random_column(&params, n, 1, DEFAULT_AREA_FRACTION).unwrap();
    let mut e = Engine::new(params, &pos, 1).unwrap();
    settle(&mut e, &c, 3_000_000, |_| {}).unwrap();
    e.stop_drive();
    let tap = TapConfig::default();
    let t0 = std::time::Instant::now();
    for k in 0..2 {
        let s0 = e.step_index();
        run_cycle(&mut e, tap.amplitude(gamma), tap.omega()).unwrap();
        let mut last = 0;
        let out = settle(&mut e, &c, 3_000_000, |e| {
            let s = e.step_index() - s0;
            if s - last >= 5000 {
                last = s;
                let ke = e.kinetic_energy();
                let vmax = e.kinematics().iter().map(|k| k.v.norm()).fold(0.0, f64::max);
                let nc = e.contacts().len();
                // Share of grains that are quiet (speed and rim speed below each threshold): what
                // freezing quiet grains could save.
                let quiet = |vs: f64| {
                    e.kinematics().iter().filter(|k| k.v.norm() < vs && 0.5 * k.omega.norm() < vs).count() as f64
                        / e.len() as f64
                };
                // Share of grains with no listed neighbour: in free flight until the next list build.
                let mut listed = vec![false; e.len()];
                for p in e.pairs() {
                    listed[p.i as usize] = true;
                    listed[p.j as usize] = true;
                }
                let lone = listed.iter().filter(|&&l| !l).count() as f64 / e.len() as f64;
                println!("{:.2} s tap {k} step {s} free grain-steps {} lone {lone:.2} contacts {nc} ke_t {:.3e} ke_r {:.3e} vmax {:.3e} support {:.3} zcm {:.4} quiet(1e-2,1e-3,1e-4) {:.2} {:.2} {:.2}", t0.elapsed().as_secs_f64(), e.free_grain_steps(), ke.translational, ke.rotational, vmax, c.support(e), e.center_of_mass_z(), quiet(1e-2), quiet(1e-3), quiet(1e-4));
            }
        }).unwrap();
        e.stop_drive();
        println!("tap {k}: static at {} total {}", out.steps_static, out.steps);
    }
}
