//! Deterministic random points for the Voronoi benchmark and tests, and spade's triangulation alone (the
//! benchmark's baseline).

use spade::Triangulation;

use super::triangulate;
use crate::error::Result;

/// SplitMix64 step: a small deterministic generator for benchmark and test points.
fn splitmix64(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Uniform in [0, 1) with 53 random bits.
pub(super) fn unit(state: &mut u64) -> f64 {
    (splitmix64(state) >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// Spade's bulk Delaunay alone, with this module's input checks (the benchmark's baseline): the number of
/// triangles.
pub fn delaunay_only(ids: &[u32], points: &[[f64; 2]]) -> Result<usize> {
    Ok(triangulate(ids, points)?.num_inner_faces())
}

/// `n` uniformly random points in the square [0, √n)² (density 1, like grains of d = 1), from `seed`
/// (SplitMix64), for benchmarks of [`cell_areas`]. Exact duplicates are possible in principle (53-bit
/// coordinates) but not for any practical `n`.
pub fn bench_points(n: usize, seed: u64) -> Vec<[f64; 2]> {
    let side = (n as f64).sqrt();
    let mut st = seed;
    (0..n)
        .map(|_| [side * unit(&mut st), side * unit(&mut st)])
        .collect()
}
