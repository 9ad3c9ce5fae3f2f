//! Sleeping grains (opt-in settle acceleration): frozen grains keep exact forces, wake when pushed, and a
//! settle with them ends static by the reference test, bit-identically for one and two threads.

mod common;

use common::{omega, params, settled, state_bits, v3};
use tapas::run::simulate::run_cycle;
use tapas::sim::engine::SleepRule;
use tapas::sim::pack::{StaticCriterion, settle};
use tapas::sim::{Engine, Model};

const RULE: SleepRule = SleepRule {
    speed: 1e-3,
    steps: 500,
    wake_force: 0.3,
};

fn sleeping_criterion() -> StaticCriterion {
    StaticCriterion {
        sleep_speed: RULE.speed,
        sleep_steps: RULE.steps,
        wake_force: RULE.wake_force,
        ..StaticCriterion::default()
    }
}

/// A settled pack of 150 grains (L = 8.3) right after one Γ = 6 cycle.
fn after_cycle() -> Engine {
    let mut e = settled(params(Model::Quasi2d, 8.3), 150, 5, 1_500_000);
    let w = omega();
    run_cycle(&mut e, 6.0 / (w * w), w).unwrap();
    e
}

/// Largest |force| (gravity included) on any grain.
fn max_net_force(e: &Engine) -> f64 {
    e.loads().iter().map(|l| l.force.norm()).fold(0.0, f64::max)
}

#[test]
fn a_sleeping_settle_ends_static_with_most_grain_steps_skipped_and_exact_frozen_forces() {
    let start = after_cycle();
    let params = start.params().clone();
    let snap = start.snapshot();

    let mut reference = Engine::from_snapshot(params.clone(), &snap, 1).unwrap();
    let r = settle(&mut reference, &StaticCriterion::default(), 2_000_000, |_| {}).unwrap();
    assert!(r.reached);

    let mut e = Engine::from_snapshot(params.clone(), &snap, 1).unwrap();
    let (mut most_asleep, mut checked, mut worst, mut calls) = (0, 0, 0.0f64, 0u64);
    let out = settle(&mut e, &sleeping_criterion(), 2_000_000, |e| {
        most_asleep = most_asleep.max(e.sleeping());
        calls += 1;
        // Every 50 checks: a fresh evaluation of all forces gives, on each sleeping grain none of whose
        // neighbours is awake, the loads it kept without evaluating them.
        if e.sleeping() > 0 && calls % 50 == 0 {
            let mut fresh = Engine::from_snapshot(params.clone(), &e.snapshot(), 1).unwrap();
            fresh.compute_forces(false);
            for (i, s) in e.sleep_slots().iter().enumerate() {
                if s.asleep && !s.active {
                    let (kept, now) = (&e.loads()[i], &fresh.loads()[i]);
                    worst = worst
                        .max((kept.force - now.force).norm())
                        .max((kept.torque - now.torque).norm());
                    checked += 1;
                }
            }
        }
    })
    .unwrap();
    let n = e.len() as u64;
    let skipped = e.slept_grain_steps() as f64 / (n * out.steps) as f64;
    eprintln!(
        "reference {} steps, sleeping {} steps; {skipped:.3} of grain-steps slept; at most {most_asleep} asleep; \
         {checked} frozen loads checked, worst difference {worst:.3e}; net force max {:.3e} vs {:.3e}",
        r.steps,
        out.steps,
        max_net_force(&e),
        max_net_force(&reference)
    );
    assert!(out.reached && out.rotation_settled);
    assert!(skipped > 0.2, "only {skipped} of the grain-steps slept");
    assert!(
        most_asleep as f64 > 0.9 * n as f64,
        "at most {most_asleep} of {n} asleep"
    );
    assert!(checked > 500, "{checked} frozen loads checked");
    assert!(
        worst < 1e-9,
        "a frozen grain's kept load differs from a fresh one by {worst}"
    );
    // The stored state: every grain awake again, static by the reference test, forces balanced as well
    // as the reference's (its residual is the bed's vibration at KE 1e-6).
    assert_eq!(e.sleeping(), 0);
    assert!(StaticCriterion::default().holds_total(&e));
    assert!(
        max_net_force(&e) < 1.0,
        "net force up to {} m g on a grain",
        max_net_force(&e)
    );
    // The same tap settles to nearly the same bed.
    let dz = (e.center_of_mass_z() - reference.center_of_mass_z()).abs();
    assert!(dz < 0.02, "centre of mass differs by {dz}");
}

#[test]
fn a_sleeping_settle_is_bit_identical_for_one_and_two_threads() {
    let start = after_cycle();
    let snap = start.snapshot();
    let run = |threads| {
        let mut e = Engine::from_snapshot(start.params().clone(), &snap, threads).unwrap();
        let out = settle(&mut e, &sleeping_criterion(), 2_000_000, |_| {}).unwrap();
        (out.steps, e.slept_grain_steps(), state_bits(&e))
    };
    let (one, two) = (run(1), run(2));
    assert!(one.1 > 0, "nothing slept");
    assert_eq!((one.0, one.1), (two.0, two.1));
    assert!(one.2 == two.2, "states differ between 1 and 2 threads");
}

#[test]
fn a_sleeping_grain_wakes_when_a_neighbour_hits_it_and_the_cycle_wakes_all() {
    let mut e = settled(params(Model::Quasi2d, 8.3), 150, 5, 1_500_000);
    e.set_sleep(Some(RULE));
    e.run(5_000).unwrap();
    let n = e.len();
    assert!(
        e.sleeping() > n * 9 / 10,
        "{} of {n} asleep in a settled pack",
        e.sleeping()
    );
    // Left alone, a frozen grain does not move by a single bit.
    let frozen: Vec<(usize, [u64; 3])> = (0..n)
        .filter(|&i| e.sleep_slots()[i].asleep)
        .map(|i| (i, e.kinematics()[i].x.map(f64::to_bits).into()))
        .collect();
    e.run(1_000).unwrap();
    let still: Vec<_> = frozen
        .iter()
        .filter(|(i, _)| e.sleep_slots()[*i].asleep)
        .collect();
    assert!(still.len() > n * 8 / 10, "only {} stayed asleep", still.len());
    for (i, bits) in still {
        let now: [u64; 3] = e.kinematics()[*i].x.map(f64::to_bits).into();
        assert_eq!(&now, bits, "sleeping grain {i} moved");
    }
    // The top grain is thrown down at 1 d per time unit onto the bed.
    let top = (0..n)
        .max_by(|&a, &b| e.kinematics()[a].x.z.total_cmp(&e.kinematics()[b].x.z))
        .unwrap();
    let below: Vec<usize> = e
        .pairs()
        .iter()
        .filter(|p| p.overlap > 0.0 && (p.i as usize == top || p.j as usize == top))
        .map(|p| if p.i as usize == top { p.j } else { p.i } as usize)
        .collect();
    assert!(!below.is_empty());
    assert!(below.iter().all(|&j| e.sleep_slots()[j].asleep));
    let x0: Vec<_> = below.iter().map(|&j| e.kinematics()[j].x).collect();
    e.set_velocity(top, v3(0.0, 0.0, -1.0));
    e.run(200).unwrap();
    for (&j, x) in below.iter().zip(&x0) {
        let moved = (e.kinematics()[j].x - x).norm();
        assert!(moved > 1e-7, "grain {j} under the impact moved {moved}");
    }
    // A new cycle wakes everything: the tap moves the whole bed.
    let w = omega();
    e.run(20_000).unwrap();
    assert!(e.sleeping() > 0);
    e.start_tap(2.0 / (w * w), w);
    assert_eq!(e.sleeping(), 0);
    assert!(e.sleep_slots().iter().all(|s| !s.asleep));
}

#[test]
fn a_snapshot_between_taps_continues_exactly_with_sleeping_and_free_flight() {
    // Both accelerations on, strong taps (grains fly free after the cycle, then sleep in the settle). A
    // checkpoint is a snapshot after a settle: restoring it must continue bit for bit.
    let base = settled(params(Model::Quasi2d, 8.3), 150, 5, 1_500_000);
    let p = tapas::sim::Params {
        ballistic: true,
        ballistic_grains: true,
        ..base.params().clone()
    };
    let crit = StaticCriterion {
        include_rotation: false,
        ke_threshold: 1e-5,
        ..sleeping_criterion()
    };
    let w = omega();
    let tap = |e: &mut Engine| {
        run_cycle(e, 16.0 / (w * w), w).unwrap();
        let out = settle(e, &crit, 2_000_000, |_| {}).unwrap();
        assert!(out.reached);
    };
    let mut straight = Engine::from_snapshot(p.clone(), &base.snapshot(), 1).unwrap();
    tap(&mut straight);
    let mid = straight.snapshot();
    tap(&mut straight);
    tap(&mut straight);
    let mut resumed = Engine::from_snapshot(p, &mid, 2).unwrap();
    tap(&mut resumed);
    tap(&mut resumed);
    eprintln!(
        "free grain-steps {}, slept grain-steps {}",
        straight.free_grain_steps(),
        straight.slept_grain_steps()
    );
    assert!(straight.free_grain_steps() > 0 && straight.slept_grain_steps() > 0);
    assert_eq!(straight.step_index(), resumed.step_index());
    assert!(
        state_bits(&straight) == state_bits(&resumed),
        "the restored run diverged"
    );
}
