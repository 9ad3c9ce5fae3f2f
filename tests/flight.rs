//! Ballistic jumps over contact-free flight (`Params::ballistic`) give the stepped trajectory up to rounding,
//! take none while a contact is open, and skip a good part of the settle after a strong tap.

mod common;

use common::{omega, params, v3};
use tapas::run::simulate::run_cycle;
use tapas::sim::pack::{StaticCriterion, settle};
use tapas::sim::{Engine, Model};

/// Four grains apart, thrown in different directions: each flies, hits a wall or the base, bounces.
fn thrown(ballistic: bool) -> Engine {
    let p = tapas::sim::Params {
        ballistic,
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
    let (mut stepped, mut jumped) = (thrown(false), thrown(true));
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
    eprintln!(
        "before the first contact {dev_free:e}, positions over the run {dev_x:e}, jumped {}",
        jumped.jumped_steps()
    );
    // Impacts happened (inelastic: mechanical energy per grain was lost), much of the time was jumped.
    assert!(energy(&stepped) < 0.9 * e0, "{} vs {e0}", energy(&stepped));
    assert!((energy(&stepped) - energy(&jumped)).abs() < 1e-3 * e0);
    assert!(jumped.jumped_steps() > 10_000, "{}", jumped.jumped_steps());
    assert!(dev_free < 1e-9, "deviation before any contact {dev_free:e}");
    assert!(dev_x < 1e-3, "position deviation {dev_x:e}");
}

#[test]
fn a_strong_tap_settles_to_an_equally_dense_pack_with_much_of_the_flight_jumped() {
    // N = 120 in L = 10.3 at Γ = 16: the bed flies free for a while after the cycle.
    let base = common::settled(params(Model::Quasi2d, 10.3), 120, 3, 2_000_000);
    let a = 16.0 / (omega() * omega());
    let mut costs = Vec::new();
    for ballistic in [false, true] {
        let p = tapas::sim::Params {
            ballistic,
            ..params(Model::Quasi2d, 10.3)
        };
        let mut e = Engine::from_snapshot(p, &base.snapshot(), 1).unwrap();
        run_cycle(&mut e, a, omega()).unwrap();
        let out = settle(&mut e, &StaticCriterion::default(), 2_000_000, |_| {}).unwrap();
        assert!(out.reached);
        costs.push((out.steps, e.jumped_steps(), e.center_of_mass_z()));
    }
    let (plain, jump) = (costs[0], costs[1]);
    eprintln!(
        "settle steps {} vs {} ({} jumped), z_cm {:.4} vs {:.4}",
        plain.0, jump.0, jump.1, plain.2, jump.2
    );
    assert_eq!(plain.1, 0);
    // The free flight after a Γ = 16 tap is a sizeable part of the settle.
    assert!(jump.1 as f64 > 0.1 * jump.0 as f64, "{jump:?}");
    // The jumps are not free of rounding, so the two settles end in different but equally dense packs.
    assert!((plain.2 - jump.2).abs() < 0.02 * plain.2, "{plain:?} {jump:?}");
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
