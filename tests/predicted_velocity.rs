//! Predicted velocities in the contact law (`Params::predicted_velocity`): second-order restitution,
//! unchanged statics, rigid-body friction and free flight, and the same bits for one and two threads, after
//! a restore, and with sleeping grains and per-grain free flight.

mod common;

use common::{omega, params, poured, resting_grain, settled, state_bits, v3};
use tapas::sim::collision::collisions;
use tapas::sim::engine::SleepRule;
use tapas::sim::pack::{StaticCriterion, settle};
use tapas::sim::{Engine, Model, Params};

fn predicted(width: f64) -> Params {
    Params {
        predicted_velocity: true,
        ..params(Model::Quasi2d, width)
    }
}

#[test]
fn predicted_velocities_make_the_restitution_second_order() {
    // The dashpot no longer lags by δt/2: the error of e_n falls by ~4 when δt halves (measured 4.6 and 8
    // from 2e-4 to 1e-4), and at 1e-4 it is a fraction of the half-step scheme's (−0.0013, −0.0015).
    let (plain, pred) = (params(Model::Quasi2d, 27.3), predicted(27.3));
    let (e_pair, e_wall) = (plain.restitution(0.5), plain.restitution(1.0));
    let err = |p: &Params, dt: f64| {
        let r = collisions(p, dt, 32).unwrap();
        (r.e_pair - e_pair, r.e_wall - e_wall)
    };
    let (pair2, wall2) = err(&pred, 2e-4);
    let (pair1, wall1) = err(&pred, 1e-4);
    let (plain_pair1, plain_wall1) = err(&plain, 1e-4);
    for (name, coarse, fine, plain_fine) in [
        ("grain–grain", pair2, pair1, plain_pair1),
        ("grain–wall", wall2, wall1, plain_wall1),
    ] {
        assert!(
            (coarse / fine).abs() > 3.0,
            "{name}: errors {coarse} at 2e-4, {fine} at 1e-4"
        );
        assert!(
            fine.abs() < 0.3 * plain_fine.abs(),
            "{name}: {fine} against {plain_fine} at 1e-4"
        );
    }
}

#[test]
fn a_resting_grain_keeps_its_static_overlap() {
    // At rest the prediction adds nothing: the overlap stays m g / k_n and the grain does not creep.
    let mut e = resting_grain(predicted(27.3));
    let z = 0.5 - 1.0 / e.params().kn;
    e.run(20_000).unwrap();
    let k = e.kinematics()[0];
    assert!((k.x.z - z).abs() < 1e-12, "z moved by {:e}", k.x.z - z);
    assert!(
        k.v.norm() < 1e-12 && k.omega.norm() < 1e-12,
        "v = {}, ω = {}",
        k.v,
        k.omega
    );
}

#[test]
fn a_sliding_sphere_still_ends_rolling_at_five_sevenths() {
    // Rigid-body result: v_final = (5/7) v0 and ω r = v, whatever the scheme's dashpot timing.
    let mut e = resting_grain(predicted(27.3));
    e.set_velocity(0, v3(1.0, 0.0, 0.0));
    e.run(30_000).unwrap();
    let k = e.kinematics()[0];
    assert!((k.v.x / (5.0 / 7.0) - 1.0).abs() < 0.01, "final v = {}", k.v.x);
    assert!(
        (k.omega.y * 0.5 - k.v.x).abs() < 0.01,
        "ω r = {}",
        k.omega.y * 0.5
    );
}

#[test]
fn free_flight_is_the_parabola_and_per_grain_flight_follows_the_stepped_grains() {
    // Four grains thrown apart, stepped and with per-grain free flight: the same parabolas before any
    // contact (the prediction and the closing kick add up to gravity's half-kick, to rounding).
    let pos = [
        v3(1.0, 0.55, 3.0),
        v3(3.0, 0.55, 5.0),
        v3(5.0, 0.55, 2.0),
        v3(7.0, 0.55, 6.0),
    ];
    let vel = [
        v3(-1.5, 0.0, 2.0),
        v3(0.3, 0.01, 4.0),
        v3(0.7, -0.02, -1.0),
        v3(0.9, 0.0, 0.5),
    ];
    let thrown = |grains: bool| {
        let p = Params {
            ballistic_grains: grains,
            ..predicted(8.3)
        };
        let mut e = Engine::new(p, &pos, 1).unwrap();
        for (i, v) in vel.iter().enumerate() {
            e.set_velocity(i, *v);
        }
        e.compute_forces(false);
        e
    };
    let (mut stepped, mut free) = (thrown(false), thrown(true));
    let (mut dev_parabola, mut dev_free) = (0.0f64, 0.0f64);
    let mut touched = false;
    for chunk in 1..=300u64 {
        stepped.run(100).unwrap();
        free.run(100).unwrap();
        touched |= !stepped.contacts().is_empty();
        if touched {
            break;
        }
        let t = (chunk * 100) as f64 * stepped.params().dt;
        for (i, (a, b)) in stepped.kinematics().iter().zip(free.kinematics()).enumerate() {
            let exact = pos[i] + vel[i] * t + v3(0.0, 0.0, -0.5 * t * t);
            dev_parabola = dev_parabola.max((a.x - exact).norm());
            dev_free = dev_free.max((a.x - b.x).norm().max((a.v - b.v).norm()));
        }
    }
    assert!(touched, "no grain reached a wall");
    assert!(free.free_grain_steps() > 1000, "{}", free.free_grain_steps());
    assert!(
        dev_parabola < 1e-9,
        "stepped against the parabola: {dev_parabola:e}"
    );
    assert!(dev_free < 1e-9, "free flight against stepped: {dev_free:e}");
}

#[test]
fn one_and_two_threads_and_a_restore_give_the_same_bits() {
    let run = |threads: usize| {
        let mut e = poured(predicted(12.3), 300, 9, 40_000, threads);
        let w = omega();
        e.start_tap(6.0 / (w * w), w);
        e.run(30_000).unwrap();
        e
    };
    let mut one = run(1);
    let two = run(2);
    assert!(state_bits(&one) == state_bits(&two), "1 and 2 threads differ");
    let snap = one.snapshot();
    let mut restored = Engine::from_snapshot(one.params().clone(), &snap, 2).unwrap();
    one.run(20_000).unwrap();
    restored.run(20_000).unwrap();
    assert!(state_bits(&one) == state_bits(&restored), "restore differs");
}

#[test]
fn a_settle_with_sleeping_and_free_grains_ends_static_by_the_reference_test() {
    // The opt-ins together: after a Γ = 6 cycle the settle reaches rest, and the reference criterion
    // (all grains awake, KE 1e-6, translational + rotational) holds at the end.
    let mut e = settled(
        Params {
            ballistic_grains: true,
            ..predicted(8.3)
        },
        150,
        5,
        1_500_000,
    );
    let w = omega();
    tapas::run::simulate::run_cycle(&mut e, 6.0 / (w * w), w).unwrap();
    let rule = SleepRule {
        speed: 1e-3,
        steps: 500,
        wake_force: 0.3,
    };
    let c = StaticCriterion {
        sleep_speed: rule.speed,
        sleep_steps: rule.steps,
        wake_force: rule.wake_force,
        ..StaticCriterion::default()
    };
    let out = settle(&mut e, &c, 2_000_000, |_| {}).unwrap();
    assert!(out.reached, "no rest in 2e6 steps");
    let ke = e.kinetic_energy();
    assert!(ke.total() < 1e-6, "KE {} at the end", ke.total());
    // As many steps as the half-step scheme's settle of the same pack and cycle (168 900, measured).
    assert!((100_000..300_000).contains(&out.steps), "{} steps", out.steps);
}
