//! Grains renumbered in space order (`Engine::renumber_in_space`, before every tap): the bookkeeping is
//! exact (the state read by label is the state before, bit for bit), the dynamics of a relabelled state is
//! the same dynamics (trajectories agree to round-off growth, not bit for bit), and the order does follow
//! space after a tap has scrambled it.

mod common;

use common::{omega, params, poured};
use tapas::sim::order::{relabelled, spatial_order};
use tapas::sim::{Body, Engine, Model};

/// Mean |i − j| over the listed pairs: small when neighbours are near in memory.
fn pair_spread(e: &Engine) -> f64 {
    let p = e.pairs();
    p.iter().map(|p| f64::from(p.j - p.i)).sum::<f64>() / p.len() as f64
}

#[test]
fn renumbering_changes_no_state_read_by_label() {
    let mut e = poured(params(Model::Quasi2d, 20.3), 400, 5, 30_000, 1);
    // A tap scrambles the placement's order; the state at mid-flight is the hard case (every field live).
    e.start_tap(10.0 / (omega() * omega()), omega());
    e.run(8000).unwrap();
    let (x, snap, contacts) = (
        e.positions_by_label(),
        e.snapshot_by_label(),
        e.contacts_by_label(),
    );
    let spread_before = pair_spread(&e);
    e.renumber_in_space().unwrap();
    assert_ne!(
        e.labels()
            .iter()
            .enumerate()
            .filter(|(k, l)| *k as u32 != **l)
            .count(),
        0
    );
    assert_eq!(e.positions_by_label(), x);
    assert_eq!(e.snapshot_by_label(), snap);
    assert_eq!(e.contacts_by_label(), contacts);
    assert!(contacts.iter().all(|c| match c.other {
        Body::Grain(j) => c.i < j,
        Body::Wall(_) => true,
    }));
    // Neighbours are near in memory afterwards: a row of the 20 d cell holds ~ 20 grains.
    let spread_after = pair_spread(&e);
    assert!(spread_after < 40.0, "{spread_before} → {spread_after}");
    // Renumbering twice changes nothing more.
    let labels = e.labels().to_vec();
    e.renumber_in_space().unwrap();
    assert_eq!(e.labels(), &labels[..]);
    assert_eq!(e.snapshot_by_label(), snap);
}

#[test]
fn a_relabelled_state_follows_the_same_dynamics_to_round_off() {
    let e = poured(params(Model::Quasi2d, 20.3), 400, 7, 20_000, 1);
    let snap = e.snapshot();
    // A random-looking relabelling (multiplicative hash), and the space order: two other orders in memory.
    let n = snap.kin.len() as u32;
    let hashed: Vec<u32> = {
        let mut keyed: Vec<(u32, u32)> = (0..n).map(|k| (k.wrapping_mul(2_654_435_761), k)).collect();
        keyed.sort_unstable();
        let mut new = vec![0; n as usize];
        for (rank, (_, k)) in keyed.into_iter().enumerate() {
            new[k as usize] = rank as u32;
        }
        new
    };
    let x: Vec<_> = snap.kin.iter().map(|k| k.x).collect();
    let labels: Vec<u32> = (0..n).collect();
    let spatial = spatial_order(&x, 1.2, 20.3, &labels);
    let p = e.params().clone();
    let run = |s: &tapas::sim::engine::Snapshot| {
        let mut e = Engine::from_snapshot(p.clone(), s, 1).unwrap();
        e.start_tap(6.0 / (omega() * omega()), omega());
        e.run(4000).unwrap();
        e.snapshot()
    };
    let reference = run(&snap);
    for new in [hashed, spatial] {
        // Back in the original labels: the inverse permutation.
        let mut back = vec![0u32; new.len()];
        for (k, &v) in new.iter().enumerate() {
            back[v as usize] = k as u32;
        }
        let other = relabelled(&run(&relabelled(&snap, &new)), &back);
        let dev = reference
            .kin
            .iter()
            .zip(&other.kin)
            .map(|(a, b)| (a.x - b.x).norm())
            .fold(0.0, f64::max);
        // Sums in another order: round-off, grown over 4000 steps of a moving cell, not a different motion.
        assert!(dev < 1e-9, "largest position difference {dev:e} d");
        let bits_differ = reference.kin.iter().zip(&other.kin).any(|(a, b)| a.x != b.x);
        assert!(bits_differ || new.iter().enumerate().all(|(k, &v)| k as u32 == v));
    }
}
