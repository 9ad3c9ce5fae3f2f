//! A settled column carries its weight on the walls; a tap lifts a resting grain at the analytic phase.

mod common;

use common::{omega, params, settled, v3};
use tapas::sim::cell::Wall;
use tapas::sim::pack::{StaticCriterion, settle};
use tapas::sim::{Engine, Model};

#[test]
fn settled_column_weight_is_carried_by_the_walls() {
    for model in [Model::Quasi2d, Model::Planar] {
        let n = 220;
        let mut e = settled(params(model, 15.3), n, 11, 1_500_000);
        let crit = StaticCriterion::default();
        let ke = e.kinetic_energy();
        assert!(ke.translational < crit.ke_threshold, "{model:?}: KE {ke:?}");
        // At the stored static state the instantaneous balance holds to the bed's residual vibration.
        let support = crit.support(&e);
        assert!(
            (support - 1.0).abs() < 1e-2,
            "{model:?}: walls carry {support} of the weight at rest"
        );
        // Relax further (translational KE < 1e-8) and average over 2 time units: the residual is then the
        // change of the bed's momentum over the window, far below 1e-4 of the weight.
        let tight = StaticCriterion {
            ke_threshold: 1e-8,
            include_rotation: false,
            ..crit
        };
        assert!(
            settle(&mut e, &tight, 1_000_000, |_| {}).unwrap().reached,
            "{model:?}: no tight settle"
        );
        let window = 20_000;
        let mut sum = nalgebra::Vector3::zeros();
        for _ in 0..window {
            e.step().unwrap();
            sum += e.wall_loads().iter().sum::<nalgebra::Vector3<f64>>();
        }
        let vertical = sum.z / window as f64;
        let weight = n as f64;
        eprintln!(
            "{model:?}: instantaneous support {support}, window-mean support {}",
            vertical / weight
        );
        assert!(
            (vertical / weight - 1.0).abs() < 1e-4,
            "{model:?}: walls carry {vertical}, weight {weight}"
        );
        let loads = e.wall_loads();
        // The base carries most of it; the side walls carry some by friction (Janssen effect).
        assert!(loads[Wall::Base as usize].z > 0.5 * weight);
    }
}

/// A grain resting on the base when a Γ = 2 tap starts, optionally co-moving with the cell at t0;
/// returns the time after t0 at which it first leaves the base and its velocity then.
fn lift_off(co_moving: bool) -> (f64, f64) {
    let p = params(Model::Quasi2d, 27.3);
    let dt = p.dt;
    let mut e = Engine::new(p.clone(), &[v3(5.0, 0.55, 0.5 - 1.0 / p.kn)], 1).unwrap();
    e.run(3000).unwrap();
    let (gamma, w) = (2.0, omega());
    let amplitude = gamma / (w * w);
    let start = e.step_index();
    e.start_tap(amplitude, w);
    if co_moving {
        e.set_velocity(0, v3(0.0, 0.0, amplitude * w));
    }
    let base = Wall::Base as usize;
    for _ in 0..20_000 {
        e.step().unwrap();
        if e.wall_slots()[0].wall[base].overlap <= 0.0 {
            return ((e.step_index() - start) as f64 * dt, e.kinematics()[0].v.z);
        }
    }
    panic!("the grain never left the base");
}

#[test]
fn grain_leaves_the_base_when_its_acceleration_reaches_minus_g() {
    // A grain moving with the base leaves it when the base decelerates faster than g:
    // −A ω² sin ωt = −g, i.e. sin ωt = 1/Γ.
    let (t, _) = lift_off(true);
    let w = omega();
    let expect = (1.0f64 / 2.0).asin() / w;
    let period = 2.0 * std::f64::consts::PI / w;
    assert!(
        (t - expect).abs() < 0.01 * period,
        "left at t = {t}, expected {expect} (period {period})"
    );
}

#[test]
fn literal_sine_tap_starts_with_an_impact() {
    // z = A sin ωt starts with velocity Aω (paper Sec. III A, as LAMMPS's moving region): a resting grain is
    // struck, leaves after one wall contact time with ≈ (1 + e_n) A ω.
    let (t, v) = lift_off(false);
    let w = omega();
    let a_omega = 2.0 / w;
    let tc = tapas::sim::Params::default().collision_time(1.0);
    assert!(t < 1.2 * tc, "left after {t}, contact time {tc}");
    assert!(
        (v / (1.464 * a_omega) - 1.0).abs() < 0.05,
        "launch speed {v}, (1+e) A ω = {}",
        1.464 * a_omega
    );
}

#[test]
fn static_criterion_does_not_stop_at_the_apex_of_a_flight() {
    // A Γ = 20 tap launches the whole bed: at the apex its kinetic energy is tiny but nothing touches the
    // base, so the criterion must wait for the landing.
    let mut e = settled(params(Model::Quasi2d, 10.3), 60, 5, 1_000_000);
    let w = omega();
    e.start_tap(20.0 / (w * w), w);
    let crit = StaticCriterion::default();
    let mut min_ke_in_flight = f64::INFINITY;
    let mut stopped_in_flight = false;
    let out = settle(&mut e, &crit, 2_000_000, |eng| {
        let airborne = eng
            .wall_slots()
            .iter()
            .all(|s| s.wall[Wall::Base as usize].overlap <= 0.0);
        if airborne {
            min_ke_in_flight = min_ke_in_flight.min(eng.kinetic_energy().translational);
            stopped_in_flight |= crit.holds(eng);
        }
    })
    .unwrap();
    assert!(out.reached);
    assert!(!stopped_in_flight, "criterion held while airborne");
    // The bed did fly: no grain touched the base for a while.
    assert!(min_ke_in_flight.is_finite(), "the bed never left the base");
    assert!(
        e.wall_loads()[Wall::Base as usize].z > 0.5 * 60.0,
        "stopped before landing"
    );
}

#[test]
fn support_guard_is_what_prevents_a_stop_at_the_apex() {
    // A grain thrown straight up has v = 0 at the apex: checked every step, kinetic energy alone stops there.
    let p = params(Model::Quasi2d, 10.3);
    let throw = |crit: StaticCriterion| {
        let mut e = Engine::new(p.clone(), &[v3(5.0, 0.55, 0.5 - 1.0 / p.kn)], 1).unwrap();
        e.run(1000).unwrap();
        e.set_velocity(0, v3(0.0, 0.0, 2.0));
        settle(&mut e, &crit, 3_000_000, |_| {}).unwrap();
        e.kinematics()[0].x.z
    };
    let energy_only = StaticCriterion {
        check_every: 1,
        confirmations: 1,
        min_support: 0.0,
        ..Default::default()
    };
    let z_stop = throw(energy_only);
    // Apex at z = 0.5 + v²/2g = 2.5.
    assert!(
        (z_stop - 2.5).abs() < 0.01,
        "energy-only criterion stopped at z = {z_stop}"
    );
    let guarded = StaticCriterion {
        check_every: 1,
        confirmations: 1,
        ..Default::default()
    };
    let z_stop = throw(guarded);
    assert!(
        (z_stop - 0.5).abs() < 1e-3,
        "guarded criterion stopped at z = {z_stop}"
    );
}

#[test]
fn a_force_balance_settle_ends_with_the_mean_net_force_below_its_tolerance() {
    // The criterion's mean net force, rebuilt from the contact list (pair forces act on i and, opposite,
    // on j; wall forces on i) plus gravity, must agree with the loads it tests, and end below tolerance.
    let mut e = settled(params(Model::Quasi2d, 8.3), 150, 5, 1_500_000);
    let w = omega();
    tapas::run::simulate::run_cycle(&mut e, 6.0 / (w * w), w).unwrap();
    let crit = StaticCriterion {
        force_tolerance: 1e-3,
        include_rotation: false,
        ..StaticCriterion::default()
    };
    assert!(
        crit.mean_net_force(&e) > crit.force_tolerance,
        "not balanced after the cycle"
    );
    let out = settle(&mut e, &crit, 2_000_000, |_| {}).unwrap();
    assert!(out.reached, "no force-balanced state in {} steps", out.steps);
    let mut net = vec![v3(0.0, 0.0, -1.0); e.len()];
    for c in e.contacts() {
        let f = c.normal + c.tangential;
        net[c.i as usize] += f;
        if let tapas::sim::Body::Grain(j) = c.other {
            net[j as usize] -= f;
        }
    }
    let mean = net.iter().map(|f| f.norm()).sum::<f64>() / e.len() as f64;
    assert!(
        (mean - crit.mean_net_force(&e)).abs() < 1e-9,
        "contacts give {mean}, loads {}",
        crit.mean_net_force(&e)
    );
    assert!(mean < 1e-3 && crit.support(&e) >= 0.9, "mean net force {mean}");
    let ke = e.kinetic_energy().translational;
    eprintln!(
        "force-balanced after {} steps: KE {ke:e}, mean net force {mean:e}",
        out.steps
    );
}
