//! The Verlet-list engine against a brute-force O(N²) evaluation, and bit-identical runs.

mod common;

use std::collections::BTreeMap;

use common::{omega, params, poured, state_bits};
use tapas::sim::reference::brute_force_loads;
use tapas::sim::{Engine, Model};

/// Compares the engine's forces at its current state with the brute-force evaluation from the same
/// histories; returns the largest relative difference of forces and torques.
fn compare_with_brute_force(e: &mut Engine) -> f64 {
    let snap = e.snapshot();
    let mut pair_h: BTreeMap<(u32, u32), _> = e
        .pairs()
        .iter()
        .filter(|p| p.overlap > 0.0)
        .map(|p| ((p.i, p.j), p.history))
        .collect();
    let mut wall_h: Vec<_> = e.wall_slots().iter().map(|w| w.wall.map(|c| c.history)).collect();
    let reference = brute_force_loads(e, &mut pair_h, &mut wall_h);
    e.compute_forces(true);
    let scale = reference.iter().map(|l| l.force.norm()).fold(1.0, f64::max);
    let mut worst = 0.0f64;
    for (a, b) in e.loads().iter().zip(&reference) {
        worst = worst
            .max((a.force - b.force).norm() / scale)
            .max((a.torque - b.torque).norm() / scale);
    }
    // Updated histories agree exactly: per contact both evaluate the same law on the same inputs.
    let listed = e.pairs().iter().filter(|p| p.overlap > 0.0).count();
    assert_eq!(
        listed,
        pair_h.len(),
        "contacts found by the list and by brute force"
    );
    for p in e.pairs().iter().filter(|p| p.overlap > 0.0) {
        assert_eq!(
            p.history,
            pair_h[&(p.i, p.j)],
            "history of pair ({}, {})",
            p.i,
            p.j
        );
    }
    // Leave the engine exactly as it was.
    *e = Engine::from_snapshot(e.params().clone(), &snap, 1).unwrap();
    worst
}

#[test]
fn verlet_list_forces_equal_brute_force_after_many_rebuilds() {
    for model in [Model::Quasi2d, Model::Planar] {
        // A dense random pack: pour, then tap hard so the list is rebuilt many times.
        let mut e = poured(params(model, 12.3), 250, 3, 60_000, 1);
        let w = omega();
        e.start_tap(8.0 / (w * w), w);
        let builds0 = e.rebuilds();
        let mut worst = 0.0f64;
        for _ in 0..12 {
            e.run(5_000).unwrap();
            worst = worst.max(compare_with_brute_force(&mut e));
        }
        assert!(
            e.rebuilds() - builds0 > 50,
            "{model:?}: only {} rebuilds",
            e.rebuilds() - builds0
        );
        // Same law, same histories; only the summation order differs: rounding level.
        assert!(worst < 1e-12, "{model:?}: largest relative difference {worst:e}");
    }
}

#[test]
fn one_and_two_threads_and_two_runs_are_bit_identical() {
    let run = |threads: usize| {
        let mut e = poured(params(Model::Quasi2d, 12.3), 300, 9, 40_000, threads);
        let w = omega();
        e.start_tap(6.0 / (w * w), w);
        e.run(60_000).unwrap();
        assert_eq!(e.step_index(), 100_000);
        state_bits(&e)
    };
    let one = run(1);
    let two = run(2);
    let again = run(1);
    assert_eq!(one.len(), two.len());
    assert!(one == two, "1 and 2 threads differ");
    assert!(one == again, "two runs with one seed differ");
}

#[test]
fn snapshot_restore_continues_bit_for_bit() {
    let mut a = poured(params(Model::Quasi2d, 12.3), 200, 4, 30_000, 1);
    let snap = a.snapshot();
    a.run(20_000).unwrap();
    let mut b = Engine::from_snapshot(a.params().clone(), &snap, 2).unwrap();
    b.run(20_000).unwrap();
    assert!(state_bits(&a) == state_bits(&b));
}
