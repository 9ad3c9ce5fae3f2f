//! Ballistic jumps over contact-free flight (`Params::ballistic`, and per grain `Params::ballistic_grains`)
//! give the stepped trajectory up to rounding, take none while a contact is open, and skip a good part of
//! the settle after a strong tap.

mod common;

use common::{omega, params, v3};
use tapas::run::simulate::run_cycle;
use tapas::sim::pack::{StaticCriterion, settle};
use tapas::sim::{Engine, Model};

/// Four grains apart, thrown in different directions: each flies, hits a wall or the base, bounces.
fn thrown(ballistic: bool, ballistic_grains: bool) -> Engine {
    let p = tapas::sim::Params {
        ballistic,
        ballistic_grains,
        ..params(Model::Quasi2d, 8.3)
    };
    let pos = [
        v3(1.0, 0.55, 3.0),
        v3(3.0, 0.55, 5.0),
        v3(5.0, 0.55, 2.0),
        v3(7.0, 0.55, 6.0),
    ];
    let mut e = Engine::new(p, &pos, 1).unwrap();
    for (i, v) in [
        v3(-1.5, 0.0, 2.0),
        v3(0.3, 0.01, 4.0),
        v3(0.7, -0.02, -1.0),
        v3(0.9, 0.0, 0.5),
    ]
    .into_iter()
    .enumerate()
    {
        e.set_velocity(i, v);
    }
    e.compute_forces(false);
    e
}

#[test]
fn jumps_reproduce_the_stepped_trajectory_through_bounces() {
    for grains in [false, true] {
        jumps_follow_the_stepped_bounces(grains);
    }
}

/// Whole-cell jumps (`grains` false) or per-grain free flight alone (`grains` true).
fn jumps_follow_the_stepped_bounces(grains: bool) {
    let (mut stepped, mut jumped) = (thrown(false, false), thrown(!grains, grains));
    // Mechanical energy per grain (m = g = 1).
    let energy = |e: &Engine| e.kinetic_energy().total() + e.center_of_mass_z();
    let e0 = energy(&stepped);
    // 6 time units in chunks of 100 steps, as a settle runs: flights, wall and base impacts, more flight.
    // Before the first contact the two differ only by rounding; each stiff impact then amplifies the
    // difference (by ~sqrt(k/m) ≈ 300 in velocity), as it would any rounding difference.
    let (mut dev_free, mut dev_x) = (0.0f64, 0.0f64);
    let mut touched = false;
    for _ in 0..600 {
        stepped.run(100).unwrap();
        jumped.run(100).unwrap();
        assert_eq!(stepped.step_index(), jumped.step_index());
        touched |= !stepped.contacts().is_empty();
        for (a, b) in stepped.kinematics().iter().zip(jumped.kinematics()) {
            let d = (a.x - b.x).norm().max((a.v - b.v).norm());
            if !touched {
                dev_free = dev_free.max(d);
            }
            dev_x = dev_x.max((a.x - b.x).norm());
        }
    }
    let skipped = if grains {
        jumped.free_grain_steps() / 4
    } else {
        jumped.jumped_steps()
    };
    eprintln!(
        "per grain {grains}: before the first contact {dev_free:e}, positions over the run {dev_x:e}, \
         steps not stepped per grain {skipped}"
    );
    // Impacts happened (inelastic: mechanical energy per grain was lost), much of the time was jumped.
    assert!(energy(&stepped) < 0.9 * e0, "{} vs {e0}", energy(&stepped));
    assert!((energy(&stepped) - energy(&jumped)).abs() < 1e-3 * e0);
    assert!(skipped > 10_000, "{skipped}");
    assert!(dev_free < 1e-9, "deviation before any contact {dev_free:e}");
    assert!(dev_x < 1e-3, "position deviation {dev_x:e}");
}

#[test]
fn a_strong_tap_settles_to_an_equally_dense_pack_with_much_of_the_flight_jumped() {
    // N = 120 in L = 10.3 at Γ = 16: the bed flies free for a while after the cycle.
    let base = common::settled(params(Model::Quasi2d, 10.3), 120, 3, 2_000_000);
    let a = 16.0 / (omega() * omega());
    let mut costs = Vec::new();
    let mut bits = Vec::new();
    for (ballistic, grains, threads) in [
        (false, false, 1),
        (true, false, 1),
        (true, true, 1),
        (true, true, 2),
    ] {
        let p = tapas::sim::Params {
            ballistic,
            ballistic_grains: grains,
            ..params(Model::Quasi2d, 10.3)
        };
        let mut e = Engine::from_snapshot(p, &base.snapshot(), threads).unwrap();
        run_cycle(&mut e, a, omega()).unwrap();
        let out = settle(&mut e, &StaticCriterion::default(), 2_000_000, |_| {}).unwrap();
        assert!(out.reached);
        // Of the grain-steps not jumped over whole, the share not stepped because the grain flew free.
        let stepped = out.steps + 30_014 - e.jumped_steps();
        let free = e.free_grain_steps() as f64 / (e.len() as f64 * stepped as f64);
        costs.push((out.steps, e.jumped_steps(), e.center_of_mass_z(), free));
        bits.push(common::state_bits(&e));
    }
    let (plain, jump, per_grain) = (costs[0], costs[1], costs[2]);
    eprintln!(
        "settle steps {} vs {} ({} jumped) vs {} ({} jumped, {:.3} of grain-steps free), z_cm {:.4} vs {:.4} vs {:.4}",
        plain.0, jump.0, jump.1, per_grain.0, per_grain.1, per_grain.3, plain.2, jump.2, per_grain.2
    );
    assert_eq!(plain.1, 0);
    assert_eq!(plain.3, 0.0);
    // The free flight after a Γ = 16 tap is a sizeable part of the settle.
    assert!(jump.1 as f64 > 0.1 * jump.0 as f64, "{jump:?}");
    // Per grain, more of it is not stepped: grains fly free while others still collide.
    assert!(per_grain.3 > 0.2, "{per_grain:?}");
    // The jumps are not free of rounding, so the settles end in different packs of one tap's spread.
    assert!((plain.2 - jump.2).abs() < 0.03 * plain.2, "{plain:?} {jump:?}");
    assert!(
        (plain.2 - per_grain.2).abs() < 0.03 * plain.2,
        "{plain:?} {per_grain:?}"
    );
    // Free flight decides the same for any thread count.
    assert!(
        bits[2] == bits[3],
        "per-grain flight differs between 1 and 2 threads"
    );
}

#[test]
fn grains_flying_at_each_other_collide_as_when_stepped() {
    // Two grains thrown at each other 10 d up, closing at 3: free until the list sees them, then they
    // collide in mid-air; one more grain flies alone and lands.
    let run = |grains: bool| {
        let p = tapas::sim::Params {
            ballistic_grains: grains,
            ..params(Model::Quasi2d, 12.3)
        };
        let pos = [v3(2.0, 0.55, 10.0), v3(7.0, 0.55, 10.0), v3(10.0, 0.55, 4.0)];
        let mut e = Engine::new(p, &pos, 1).unwrap();
        e.set_velocity(0, v3(1.5, 0.0, 0.0));
        e.set_velocity(1, v3(-1.5, 0.0, 0.0));
        e.set_velocity(2, v3(0.2, 0.0, 1.0));
        e.compute_forces(false);
        let mut collided = false;
        for _ in 0..250 {
            e.run(100).unwrap();
            collided |= e.pairs().iter().any(|p| p.overlap > 0.0);
        }
        assert!(collided);
        e
    };
    let (stepped, free) = (run(false), run(true));
    let dev = stepped
        .kinematics()
        .iter()
        .zip(free.kinematics())
        .map(|(a, b)| (a.x - b.x).norm().max((a.v - b.v).norm()))
        .fold(0.0, f64::max);
    let skipped = free.free_grain_steps() as f64 / (3.0 * 25_000.0);
    eprintln!("deviation {dev:e}, {skipped:.3} of grain-steps free");
    // Head-on and elastic-ish: they rebound at e_n of the approach speed (3 in, 0.594 * 3 out).
    let rebound = (stepped.kinematics()[1].v.x - stepped.kinematics()[0].v.x).abs();
    assert!((rebound - 0.594 * 3.0).abs() < 0.05, "rebound speed {rebound}");
    assert!(dev < 1e-6, "free flight deviates from stepping by {dev:e}");
    assert!(skipped > 0.5, "only {skipped} of grain-steps free");
}

#[test]
fn no_jump_while_a_contact_is_open() {
    // A settled pack has contacts everywhere: with jumps enabled it must evolve bit for bit as without.
    let base = common::settled(params(Model::Quasi2d, 8.3), 60, 4, 2_000_000);
    let p = tapas::sim::Params {
        ballistic: true,
        ..params(Model::Quasi2d, 8.3)
    };
    let mut a = Engine::from_snapshot(base.params().clone(), &base.snapshot(), 1).unwrap();
    let mut b = Engine::from_snapshot(p, &base.snapshot(), 1).unwrap();
    a.run(5000).unwrap();
    b.run(5000).unwrap();
    assert_eq!(common::state_bits(&a), common::state_bits(&b));
}
