//! Grain order: a numbering that follows space (cells of the neighbour grid, row by row from the base) and
//! the relabelling of a snapshot by any numbering, contact histories carried along. Grains that are close
//! in the cell are then close in memory, so a step's reads of neighbours stay in cache however wide the
//! cell (a pour numbers grains at random over the whole column).

use nalgebra::Vector3;

use super::engine::Snapshot;
use super::neighbor::PairSlot;

/// The new place of each grain (`new[old]`) in the order of the cells of side `cell` in the x–z plane,
/// row by row upwards and left to right along a row; grains of one cell in the order of `labels` (so the
/// order depends on the state and the grains' labels alone, not on the order they are held in).
pub fn spatial_order(positions: &[Vector3<f64>], cell: f64, width: f64, labels: &[u32]) -> Vec<u32> {
    let nx = ((width / cell).floor() as usize).max(1);
    let bx = width / nx as f64;
    let zmin = positions.iter().map(|p| p.z).fold(f64::INFINITY, f64::min);
    let key = |p: &Vector3<f64>| {
        let ix = ((p.x / bx).floor().max(0.0) as usize).min(nx - 1);
        let iz = ((p.z - zmin) / cell).floor().max(0.0) as usize;
        iz * nx + ix
    };
    let mut by_cell: Vec<(usize, u32, u32)> = positions
        .iter()
        .enumerate()
        .map(|(k, p)| (key(p), labels[k], k as u32))
        .collect();
    by_cell.sort_unstable();
    let mut new = vec![0u32; positions.len()];
    for (rank, &(_, _, old)) in by_cell.iter().enumerate() {
        new[old as usize] = rank as u32;
    }
    new
}

/// `snap` with grain `k` relabelled `new[k]` (a permutation): the same physical state. A pair whose two
/// labels swap order is seen from its other grain: history, force and its tangential part change sign,
/// the torque (equal radii: the same on both) and the overlap do not.
pub fn relabelled(snap: &Snapshot, new: &[u32]) -> Snapshot {
    let n = snap.kin.len();
    let kin = permuted(&snap.kin, new);
    let loads = permuted(&snap.loads, new);
    let walls = permuted(&snap.walls, new);
    let reference = if snap.reference.len() == n {
        permuted(&snap.reference, new)
    } else {
        snap.reference.clone()
    };
    let mut pairs: Vec<PairSlot> = snap
        .pairs
        .iter()
        .map(|p| {
            let (a, b) = (new[p.i as usize], new[p.j as usize]);
            if a < b {
                PairSlot { i: a, j: b, ..*p }
            } else {
                PairSlot {
                    i: b,
                    j: a,
                    history: -p.history,
                    force: -p.force,
                    tangential: -p.tangential,
                    ..*p
                }
            }
        })
        .collect();
    pairs.sort_unstable_by_key(|p| (p.i, p.j));
    Snapshot {
        kin,
        loads,
        walls,
        pairs,
        reference,
        ..snap.clone()
    }
}

/// `v` with element `k` moved to `new[k]`.
pub fn permuted<T: Copy>(v: &[T], new: &[u32]) -> Vec<T> {
    let mut out = v.to_vec();
    for (old, &x) in v.iter().enumerate() {
        out[new[old] as usize] = x;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cells_are_numbered_row_by_row_from_the_base() {
        let p = [
            Vector3::new(3.5, 0.5, 0.5), // row 0, cell 2
            Vector3::new(0.5, 0.5, 2.0), // row 1, cell 0
            Vector3::new(0.6, 0.5, 0.6), // row 0, cell 0
            Vector3::new(0.4, 0.5, 0.7), // row 0, cell 0, after grain 2
        ];
        assert_eq!(spatial_order(&p, 1.2, 4.0, &[0, 1, 2, 3]), vec![2, 3, 0, 1]);
        // Within a cell the labels decide, not the order held.
        assert_eq!(spatial_order(&p, 1.2, 4.0, &[0, 1, 9, 5]), vec![2, 3, 1, 0]);
    }

    #[test]
    fn a_swapped_pair_is_seen_from_its_other_grain() {
        let slot = |i, j, h: f64| PairSlot {
            i,
            j,
            history: Vector3::new(h, 0.0, 0.0),
            force: Vector3::new(0.0, 0.0, h),
            tangential: Vector3::new(h, 0.0, 0.0),
            torque: Vector3::new(0.0, h, 0.0),
            overlap: 1e-4,
        };
        let kin: Vec<_> = (0..3)
            .map(|k| crate::sim::Kinematics {
                x: Vector3::new(f64::from(k), 0.5, 0.5),
                ..Default::default()
            })
            .collect();
        let snap = Snapshot {
            step: 9,
            drive: crate::sim::Drive::Rest,
            kin: kin.clone(),
            loads: vec![Default::default(); 3],
            walls: vec![Default::default(); 3],
            pairs: vec![slot(0, 1, 1.0), slot(1, 2, 2.0)],
            reference: kin.iter().map(|k| k.x).collect(),
            builds: 1,
        };
        // Reversed labels: pair (0,1) becomes (2,1) → stored as (1,2) seen from the other side.
        let r = relabelled(&snap, &[2, 1, 0]);
        assert_eq!(r.kin[2].x.x, 0.0);
        assert_eq!(r.reference[0].x, 2.0);
        assert_eq!((r.pairs[0].i, r.pairs[0].j), (0, 1));
        assert_eq!(r.pairs[0].history.x, -2.0);
        assert_eq!(r.pairs[0].force.z, -2.0);
        assert_eq!(r.pairs[0].torque.y, 2.0);
        assert_eq!((r.pairs[1].i, r.pairs[1].j, r.pairs[1].history.x), (1, 2, -1.0));
        // Relabelling back restores the snapshot exactly.
        assert_eq!(relabelled(&r, &[2, 1, 0]), snap);
    }
}
