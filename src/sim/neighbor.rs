//! Neighbour search: a cell list in the x–z plane feeding a Verlet pair list with a skin, and the
//! per-pair contact state (tangential history, last forces) carried across rebuilds.
//!
//! Pairs are stored in CSR order (by i, then by j > i), so carrying histories from the old list to the new
//! one is a linear merge per grain, and every reduction over pairs runs in a fixed order (determinism).
//! A rebuild is due when some grain has moved more than skin/2 since the last build: then no pair closer
//! than d can be missing from the list. Buffers keep their capacity: after warm-up a rebuild allocates nothing.

use nalgebra::Vector3;

/// State of one listed pair (i < j): its tangential history and the forces of the last evaluation.
///
/// `repr(C)` and 64-byte aligned so that what every step reads of every listed pair — the ids, the overlap
/// (the distance test) and the force and torque (each grain's sum) — is one cache line, and the fields only a
/// touching pair needs (`history`, `tangential`) the next; the AVX2 kernel of `sim::engine::pair_lanes`
/// relies on this order.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C, align(64))]
pub struct PairSlot {
    /// First grain (smaller id).
    pub i: u32,
    /// Second grain.
    pub j: u32,
    /// Total contact force on i (on j it is the opposite).
    pub force: Vector3<f64>,
    /// Torque on i from this contact; for equal radii the torque on j is the same.
    pub torque: Vector3<f64>,
    /// Overlap δ (0 when not in contact).
    pub overlap: f64,
    /// Tangential history ξ seen from i (zero when not in contact).
    pub history: Vector3<f64>,
    /// Tangential part of `force`.
    pub tangential: Vector3<f64>,
}

impl PairSlot {
    fn new(i: u32, j: u32, history: Vector3<f64>) -> Self {
        PairSlot {
            i,
            j,
            history,
            force: Vector3::zeros(),
            tangential: Vector3::zeros(),
            torque: Vector3::zeros(),
            overlap: 0.0,
        }
    }

    /// The pair does not touch this step: a contact that was open drops its history and forces. A slot
    /// already at rest is not written, so the step dirties only the cache lines of pairs that changed.
    #[inline(always)]
    pub fn separate(&mut self) {
        if self.overlap > 0.0 {
            *self = PairSlot::new(self.i, self.j, Vector3::zeros());
        } else if self.overlap.to_bits() != 0 {
            self.overlap = 0.0;
        }
    }
}

/// Verlet list with cell-list construction.
#[derive(Debug, Clone, Default)]
pub struct NeighborList {
    /// Listing distance d + skin.
    pub cutoff: f64,
    /// Positions at the last build.
    pub reference: Vec<Vector3<f64>>,
    /// Listed pairs in CSR order.
    pub pairs: Vec<PairSlot>,
    /// `pairs[row_start[i]..row_start[i+1]]` are the pairs whose first grain is i.
    pub row_start: Vec<u32>,
    /// `rev_pairs[rev_start[j]..rev_start[j+1]]` index the pairs whose second grain is j, ascending.
    pub rev_start: Vec<u32>,
    /// See `rev_start`.
    pub rev_pairs: Vec<u32>,
    /// Number of builds so far (diagnostics and benchmarks).
    pub builds: u64,
    old_pairs: Vec<PairSlot>,
    old_row_start: Vec<u32>,
    bin_start: Vec<u32>,
    bin_items: Vec<u32>,
    grain_bin: Vec<u32>,
    row: Vec<u32>,
}

impl NeighborList {
    /// An empty list with listing distance `cutoff`.
    pub fn new(cutoff: f64) -> Self {
        NeighborList {
            cutoff,
            ..Default::default()
        }
    }

    /// Rebuilds the list for `positions` in a cell of width `width`, carrying each pair's history over.
    pub fn build(&mut self, positions: &[Vector3<f64>], width: f64) {
        let n = positions.len();
        self.builds += 1;
        let c = self.cutoff;
        // Bins at least `cutoff` wide: two grains closer than the cutoff are in the same or adjacent bins.
        // Indices are clamped, which keeps that property (clamping is monotone) for grains far off the grid.
        let nx = ((width / c).floor() as usize).max(1);
        let bx = width / nx as f64;
        let (mut zmin, mut zmax) = (f64::INFINITY, f64::NEG_INFINITY);
        for p in positions {
            zmin = zmin.min(p.z);
            zmax = zmax.max(p.z);
        }
        if n == 0 {
            zmin = 0.0;
            zmax = 0.0;
        }
        // A grain flung far away must not blow up the grid: cap the number of rows.
        let nz = (((zmax - zmin) / c).floor() as usize + 1).min(4 * n + 4);
        let nbins = nx * nz;
        let bin_of = |p: &Vector3<f64>| -> (usize, usize) {
            let ix = ((p.x / bx).floor().max(0.0) as usize).min(nx - 1);
            let iz = (((p.z - zmin) / c).floor().max(0.0) as usize).min(nz - 1);
            (ix, iz)
        };

        // Counting sort of grains into bins.
        self.bin_start.clear();
        self.bin_start.resize(nbins + 1, 0);
        self.grain_bin.clear();
        for p in positions {
            let (ix, iz) = bin_of(p);
            let b = iz * nx + ix;
            self.grain_bin.push(b as u32);
            self.bin_start[b + 1] += 1;
        }
        for b in 0..nbins {
            self.bin_start[b + 1] += self.bin_start[b];
        }
        self.bin_items.clear();
        self.bin_items.resize(n, 0);
        {
            // Fill using the start array as a cursor, then restore it.
            for g in 0..n {
                let b = self.grain_bin[g] as usize;
                let slot = self.bin_start[b] as usize;
                self.bin_items[slot] = g as u32;
                self.bin_start[b] += 1;
            }
            for b in (1..=nbins).rev() {
                self.bin_start[b] = self.bin_start[b - 1];
            }
            self.bin_start[0] = 0;
        }

        std::mem::swap(&mut self.pairs, &mut self.old_pairs);
        std::mem::swap(&mut self.row_start, &mut self.old_row_start);
        let had_old = self.old_row_start.len() == n + 1;
        self.pairs.clear();
        self.row_start.clear();
        self.row_start.push(0);
        let c2 = c * c;
        for i in 0..n {
            let pi = positions[i];
            let b = self.grain_bin[i] as usize;
            let (ix, iz) = (b % nx, b / nx);
            self.row.clear();
            for jz in iz.saturating_sub(1)..=(iz + 1).min(nz - 1) {
                for jx in ix.saturating_sub(1)..=(ix + 1).min(nx - 1) {
                    let bb = jz * nx + jx;
                    for &j in &self.bin_items[self.bin_start[bb] as usize..self.bin_start[bb + 1] as usize] {
                        if (j as usize) > i && (positions[j as usize] - pi).norm_squared() < c2 {
                            self.row.push(j);
                        }
                    }
                }
            }
            self.row.sort_unstable();
            // Carry histories: merge this row with the old row of i (both ascending in j).
            let (mut k, kend) = if had_old {
                (self.old_row_start[i] as usize, self.old_row_start[i + 1] as usize)
            } else {
                (0, 0)
            };
            for &j in &self.row {
                while k < kend && self.old_pairs[k].j < j {
                    k += 1;
                }
                let history = if k < kend && self.old_pairs[k].j == j {
                    self.old_pairs[k].history
                } else {
                    Vector3::zeros()
                };
                self.pairs.push(PairSlot::new(i as u32, j, history));
            }
            self.row_start.push(self.pairs.len() as u32);
        }

        self.index_reverse(n);
        self.reference.clear();
        self.reference.extend_from_slice(positions);
    }

    /// Transposed index: for each j, the pairs (ascending) in which it is the second grain.
    fn index_reverse(&mut self, n: usize) {
        offsets(self.pairs.iter().map(|p| p.j as usize), n, &mut self.rev_start);
        self.rev_pairs.clear();
        self.rev_pairs.resize(self.pairs.len(), 0);
        self.grain_bin.clear();
        self.grain_bin.extend_from_slice(&self.rev_start[..n]);
        for (k, p) in self.pairs.iter().enumerate() {
            let cursor = &mut self.grain_bin[p.j as usize];
            self.rev_pairs[*cursor as usize] = k as u32;
            *cursor += 1;
        }
    }

    /// Restores a list saved with its pairs (CSR order) and build positions, rebuilding the row indices.
    pub fn restore(&mut self, pairs: Vec<PairSlot>, reference: Vec<Vector3<f64>>, builds: u64) {
        let n = reference.len();
        self.pairs = pairs;
        self.reference = reference;
        self.builds = builds;
        offsets(self.pairs.iter().map(|p| p.i as usize), n, &mut self.row_start);
        self.index_reverse(n);
    }

    /// Largest squared displacement of any grain since the last build.
    pub fn max_displacement_sq(&self, positions: &[Vector3<f64>]) -> f64 {
        positions
            .iter()
            .zip(&self.reference)
            .map(|(p, r)| (p - r).norm_squared())
            .fold(0.0, f64::max)
    }

    /// Whether a displacement of `max_disp_sq` (squared) requires a rebuild.
    pub fn needs_rebuild(&self, max_disp_sq: f64) -> bool {
        let half_skin = 0.5 * (self.cutoff - super::params::DIAMETER);
        max_disp_sq > half_skin * half_skin
    }
}

/// CSR offsets: `out[g]..out[g+1]` is the range of key g among `keys` (which need not be sorted).
fn offsets(keys: impl Iterator<Item = usize>, n: usize, out: &mut Vec<u32>) {
    out.clear();
    out.resize(n + 1, 0);
    for k in keys {
        out[k + 1] += 1;
    }
    for g in 0..n {
        out[g + 1] += out[g];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn list_matches_brute_force_and_keeps_history() {
        // A jittered lattice: list equals all pairs closer than the cutoff.
        let mut pos = Vec::new();
        let mut s = 12345u64;
        let mut rnd = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        for a in 0..20 {
            for b in 0..15 {
                pos.push(Vector3::new(
                    0.6 + a as f64 * 1.02 + 0.1 * rnd(),
                    0.55,
                    0.6 + b as f64 * 1.02 + 0.1 * rnd(),
                ));
            }
        }
        let mut nl = NeighborList::new(1.2);
        nl.build(&pos, 21.5);
        let mut brute = Vec::new();
        for i in 0..pos.len() {
            for j in i + 1..pos.len() {
                if (pos[i] - pos[j]).norm_squared() < 1.44 {
                    brute.push((i as u32, j as u32));
                }
            }
        }
        let listed: Vec<_> = nl.pairs.iter().map(|p| (p.i, p.j)).collect();
        assert_eq!(listed, brute);
        nl.pairs[7].history = Vector3::new(1.0, 2.0, 3.0);
        let key = (nl.pairs[7].i, nl.pairs[7].j);
        nl.build(&pos, 21.5);
        let carried = nl.pairs.iter().find(|p| (p.i, p.j) == key).unwrap();
        assert_eq!(carried.history, Vector3::new(1.0, 2.0, 3.0));
        assert_eq!(
            nl.pairs.iter().filter(|p| p.history != Vector3::zeros()).count(),
            1
        );
        for (k, &pk) in nl.rev_pairs.iter().enumerate() {
            let j = nl.pairs[pk as usize].j as usize;
            assert!(nl.rev_start[j] as usize <= k && k < nl.rev_start[j + 1] as usize);
        }
    }
}
