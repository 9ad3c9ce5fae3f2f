//! Voronoi cell areas of grain centres projected on the x–z plane, for the local packing fraction
//! φ_local = (π d²/4) / A_cell of Gago, Maza & Pugnaloni, PRE 91, 032207 (2015), Sec. III C.
//!
//! The tessellation is the dual of spade's Delaunay triangulation of all projected centres. Pure functions:
//! slices in, one value per input point out (same order); the calling stage adds file and row to errors.
//!
//! Conventions and guarantees:
//! - A cell is [`CellArea::Bounded`] exactly when its site is not on the convex hull of the point set
//!   (every Delaunay face around the site is an inner face). Sites on the hull (including points lying on
//!   a straight piece of the hull) have infinite cells and are [`CellArea::Unbounded`]: their area is never
//!   made up from the circumcentres of thin hull triangles, which can lie arbitrarily far away. The one
//!   exception, an interior site whose cell is numerically infinite, is described at
//!   [`CellArea::Unbounded`].
//! - A Bounded cell is the *true* Voronoi cell. A site just inside a long hull edge (e.g. under a dip of
//!   the free surface) has a bounded but large cell reaching far outside the hull; this is geometry, not an
//!   error, and such grains are excluded by the layer selection (depth and wall distance), not here.
//!   [`hull_clipped_areas`] gives every cell clipped to the hull instead.
//! - Areas are computed in coordinates relative to each cell's own site, so a common offset of the
//!   coordinates (e.g. 1e6) costs no precision beyond the rounding of the input itself.
//! - Exact duplicate centres and non-finite coordinates are errors naming the grain ids (spade would merge
//!   duplicates silently). Coordinates with magnitude below spade's [`spade::MIN_ALLOWED_VALUE`]
//!   (≈ 1.8e-43) are flushed to zero before the duplicate check; magnitudes above
//!   [`spade::MAX_ALLOWED_VALUE`] (≈ 3.2e60) are errors.
//! - Degenerate inputs (0, 1, 2 points, all collinear, co-circular lattices, near-duplicates) give finite
//!   results: every returned area is finite and positive (clipped areas: finite and non-negative).

use std::cmp::Ordering;
use std::f64::consts::PI;

use spade::handles::VertexHandle;
use spade::{DelaunayTriangulation, HasPosition, Point2, Triangulation};

use crate::error::{Error, Result};

/// Area of one grain's Voronoi cell.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CellArea {
    /// Finite cell (site strictly inside the convex hull): its area, in units of d² (always > 0).
    Bounded(f64),
    /// The site lies on the convex hull of the point set: the cell is infinite. Also, exceptionally, a
    /// site strictly inside the hull whose Delaunay triangles are flat to rounding (points collinear to
    /// ~1e-16 relative): a circumcentre is at infinity in f64, so the cell, finite in exact arithmetic
    /// but larger than ~1e15 of its neighbour distances squared, is numerically infinite.
    Unbounded,
}

impl CellArea {
    /// The area of a bounded cell, `None` for an unbounded one.
    pub fn area(self) -> Option<f64> {
        match self {
            CellArea::Bounded(a) => Some(a),
            CellArea::Unbounded => None,
        }
    }

    /// True for [`CellArea::Bounded`].
    pub fn is_bounded(self) -> bool {
        matches!(self, CellArea::Bounded(_))
    }
}

/// Local packing fraction of a grain of diameter d = 1 whose Voronoi cell has area `area`:
/// φ_local = (π/4) / area (paper Sec. III C).
pub fn phi_local(area: f64) -> f64 {
    (PI / 4.0) / area
}

/// A triangulation vertex: position plus the index of the grain in the input slices.
#[derive(Debug, Clone, Copy)]
struct Site {
    pos: Point2<f64>,
    idx: usize,
}

impl HasPosition for Site {
    type Scalar = f64;
    fn position(&self) -> Point2<f64> {
        self.pos
    }
}

type Tri = DelaunayTriangulation<Site>;

/// Validates the input (lengths, finiteness, range, exact duplicates) and bulk-loads the triangulation.
fn triangulate(ids: &[u32], points: &[[f64; 2]]) -> Result<Tri> {
    if ids.len() != points.len() {
        return Err(Error::Geometry(format!(
            "{} grain ids but {} points",
            ids.len(),
            points.len()
        )));
    }
    let mut sites = Vec::with_capacity(points.len());
    for (idx, (&id, p)) in ids.iter().zip(points).enumerate() {
        if !(p[0].is_finite() && p[1].is_finite()) {
            return Err(Error::Geometry(format!(
                "grain {id}: non-finite centre (x, z) = ({}, {})",
                p[0], p[1]
            )));
        }
        let pos = inserted_position(p);
        if spade::validate_vertex(&pos).is_err() {
            return Err(Error::Geometry(format!(
                "grain {id}: centre (x, z) = ({}, {}) outside the range the triangulation accepts \
                 (|v| <= {:e})",
                p[0],
                p[1],
                spade::MAX_ALLOWED_VALUE
            )));
        }
        sites.push(Site { pos, idx });
    }
    let n = sites.len();
    let tri = Tri::bulk_load(sites)
        .map_err(|e| Error::Geometry(format!("Delaunay triangulation failed: {e:?}")))?;
    if tri.num_vertices() != n {
        // spade merges exact duplicates silently: only then pay for a sort to name them.
        let pos: Vec<[f64; 2]> = points
            .iter()
            .map(|p| {
                let q = inserted_position(p);
                [q.x, q.y]
            })
            .collect();
        return Err(match find_duplicate(&pos) {
            Some((a, b)) => Error::Geometry(format!(
                "grains {} and {} have the same centre (x, z) = ({}, {})",
                ids[a], ids[b], points[a][0], points[a][1]
            )),
            None => Error::Geometry(format!(
                "Delaunay triangulation kept {} of {n} distinct points",
                tri.num_vertices()
            )),
        });
    }
    Ok(tri)
}

/// A point as inserted into the triangulation: values spade cannot handle (|v| < 2^-142) flushed to 0,
/// and -0.0 as +0.0.
fn inserted_position(p: &[f64; 2]) -> Point2<f64> {
    spade::mitigate_underflow(Point2::new(p[0] + 0.0, p[1] + 0.0))
}

/// The first pair (lower index first) of equal positions in lexicographic order, if any.
fn find_duplicate(pos: &[[f64; 2]]) -> Option<(usize, usize)> {
    let mut order: Vec<usize> = (0..pos.len()).collect();
    order.sort_unstable_by(|&a, &b| {
        let (pa, pb) = (pos[a], pos[b]);
        pa[0]
            .partial_cmp(&pb[0])
            .unwrap_or(Ordering::Equal)
            .then(pa[1].partial_cmp(&pb[1]).unwrap_or(Ordering::Equal))
            .then(a.cmp(&b))
    });
    order
        .windows(2)
        .find(|w| pos[w[0]] == pos[w[1]])
        .map(|w| (w[0], w[1]))
}

/// Circumcentre of the triangle (0, b, c), relative to its vertex at the origin.
#[inline]
fn circumcentre_at_origin(b: [f64; 2], c: [f64; 2]) -> [f64; 2] {
    let d = 2.0 * (b[0] * c[1] - b[1] * c[0]);
    let bb = b[0] * b[0] + b[1] * b[1];
    let cc = c[0] * c[0] + c[1] * c[1];
    [(c[1] * bb - b[1] * cc) / d, (b[0] * cc - c[0] * bb) / d]
}

/// a·d − b·c with a compensated product (Kahan's algorithm: error about 1.5 ulp of the result).
#[inline]
fn det2_accurate(a: f64, b: f64, c: f64, d: f64) -> f64 {
    let w = b * c;
    let e = (-b).mul_add(c, w);
    let f = a.mul_add(d, -w);
    f + e
}

/// Circumcentre of (0, b, c) with compensated 2 × 2 determinants, for nearly flat triangles.
fn circumcentre_at_origin_accurate(b: [f64; 2], c: [f64; 2]) -> [f64; 2] {
    let d = 2.0 * det2_accurate(b[0], b[1], c[0], c[1]);
    let bb = b[0].mul_add(b[0], b[1] * b[1]);
    let cc = c[0].mul_add(c[0], c[1] * c[1]);
    [
        det2_accurate(c[1], b[1], cc, bb) / d,
        det2_accurate(b[0], c[0], bb, cc) / d,
    ]
}

/// Area of the Voronoi cell of a site at the origin whose Delaunay neighbours `nb` (relative to the
/// site) go round counter-clockwise with every face between consecutive ones an inner triangle: the
/// polygon of the circumcentres of (0, nb[i], nb[i + 1]), which also go round counter-clockwise.
fn cell_area_at_origin(nb: &[[f64; 2]], accurate: bool) -> f64 {
    let k = nb.len();
    let cc = |i: usize| {
        if accurate {
            circumcentre_at_origin_accurate(nb[i], nb[(i + 1) % k])
        } else {
            circumcentre_at_origin(nb[i], nb[(i + 1) % k])
        }
    };
    let first = cc(0);
    let mut prev = first;
    let mut twice = 0.0;
    for i in 1..k {
        let u = cc(i);
        twice += if accurate {
            det2_accurate(prev[0], prev[1], u[0], u[1])
        } else {
            prev[0] * u[1] - prev[1] * u[0]
        };
        prev = u;
    }
    twice += if accurate {
        det2_accurate(prev[0], prev[1], first[0], first[1])
    } else {
        prev[0] * first[1] - prev[1] * first[0]
    };
    0.5 * twice
}

/// Shoelace area of a polygon (positive when counter-clockwise).
fn polygon_area(poly: &[[f64; 2]]) -> f64 {
    let k = poly.len();
    let mut s = 0.0;
    for i in 0..k {
        let (p, q) = (poly[i], poly[(i + 1) % k]);
        s += p[0] * q[1] - p[1] * q[0];
    }
    0.5 * s
}

/// Voronoi cell area of every point, in input order (`ids[i]` names `points[i]` in errors).
///
/// Each bounded cell is the polygon of the circumcentres of the Delaunay triangles around its site, taken
/// in counter-clockwise order and computed relative to the site. See the module doc for which cells are
/// bounded and for the handling of degenerate input.
///
/// Errors: `ids` and `points` of different lengths, a non-finite or out-of-range coordinate (naming the
/// grain), two grains with the same centre (naming both).
pub fn cell_areas(ids: &[u32], points: &[[f64; 2]]) -> Result<Vec<CellArea>> {
    let tri = triangulate(ids, points)?;
    let mut out = vec![CellArea::Unbounded; points.len()];
    if tri.num_inner_faces() == 0 {
        return Ok(out); // fewer than 3 points or all collinear: every site is on the hull
    }
    let mut on_hull = vec![false; tri.num_vertices()];
    for e in tri.convex_hull() {
        on_hull[e.from().fix().index()] = true;
    }
    // Each circumcentre once per triangle (a vertex has ~6 triangles, a triangle 3 vertices), relative to
    // the triangle's first vertex; a cell shifts it to its own site by the exact difference of two nearby
    // sites, so areas stay relative to the site (accurate far from the origin).
    let mut centre = vec![([0.0f64; 2], [0.0f64; 2]); tri.num_all_faces()];
    for f in tri.inner_faces() {
        let [a, b, c] = f.vertices().map(|v| v.position());
        centre[f.fix().index()] = (
            circumcentre_at_origin([b.x - a.x, b.y - a.y], [c.x - a.x, c.y - a.y]),
            [a.x, a.y],
        );
    }
    let mut nb = Vec::with_capacity(16);
    for v in tri.vertices() {
        if on_hull[v.fix().index()] {
            continue;
        }
        let s = v.position();
        let at_site = |e: spade::handles::DirectedEdgeHandle<'_, Site, (), (), ()>| {
            let (cc, a) = centre[e.face().fix().index()];
            [cc[0] + (a[0] - s.x), cc[1] + (a[1] - s.y)]
        };
        let mut edges = v.out_edges();
        let Some(e0) = edges.next() else { continue };
        let first = at_site(e0);
        let (mut prev, mut twice) = (first, 0.0);
        for e in edges {
            let u = at_site(e);
            twice += prev[0] * u[1] - prev[1] * u[0];
            prev = u;
        }
        twice += prev[0] * first[1] - prev[1] * first[0];
        let area = 0.5 * twice;
        out[v.data().idx] = if area.is_finite() && area > 0.0 {
            CellArea::Bounded(area)
        } else {
            interior_cell(v, &mut nb)
        };
    }
    Ok(out)
}

/// The cell of a vertex that is not on the hull (so every face around it is an inner triangle); `nb` is
/// scratch space for its neighbours relative to the site.
fn interior_cell(v: VertexHandle<'_, Site>, nb: &mut Vec<[f64; 2]>) -> CellArea {
    let s = v.position();
    nb.clear();
    nb.extend(v.out_edges().map(|e| {
        let p = e.to().position();
        [p.x - s.x, p.y - s.y]
    }));
    let mut area = cell_area_at_origin(nb, false);
    if !(area.is_finite() && area > 0.0) {
        // Nearly flat Delaunay triangles (collinear to rounding): redo with compensated products.
        area = cell_area_at_origin(nb, true);
    }
    if area.is_finite() && area > 0.0 {
        CellArea::Bounded(area)
    } else {
        // A circumcentre at infinity in f64: numerically an infinite cell (see `CellArea`).
        CellArea::Unbounded
    }
}

/// Clips the convex polygon `poly` to the half-plane a·x ≤ c (Sutherland–Hodgman step) into `out`.
fn clip_half_plane(poly: &[[f64; 2]], a: [f64; 2], c: f64, out: &mut Vec<[f64; 2]>) {
    out.clear();
    let k = poly.len();
    for i in 0..k {
        let (p, q) = (poly[i], poly[(i + 1) % k]);
        let dp = a[0] * p[0] + a[1] * p[1] - c;
        let dq = a[0] * q[0] + a[1] * q[1] - c;
        if dp <= 0.0 {
            out.push(p);
        }
        if (dp < 0.0 && dq > 0.0) || (dp > 0.0 && dq < 0.0) {
            let t = dp / (dp - dq);
            out.push([p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])]);
        }
    }
}

/// Area of every Voronoi cell intersected with the convex counter-clockwise polygon `clip`, in input
/// order. The cell of a site s is the intersection of the half-planes closer to s than to each Delaunay
/// neighbour, so `clip` (relative to s) is cut by the perpendicular bisector of each Delaunay edge at s.
fn clipped_areas(tri: &Tri, n: usize, clip: &[[f64; 2]]) -> Vec<f64> {
    let mut out = vec![0.0; n];
    let (mut cur, mut next) = (Vec::with_capacity(clip.len() + 8), Vec::new());
    for v in tri.vertices() {
        let s = v.position();
        cur.clear();
        cur.extend(clip.iter().map(|p| [p[0] - s.x, p[1] - s.y]));
        for e in v.out_edges() {
            let p = e.to().position();
            let a = [p.x - s.x, p.y - s.y];
            let c = 0.5 * (a[0] * a[0] + a[1] * a[1]);
            clip_half_plane(&cur, a, c, &mut next);
            std::mem::swap(&mut cur, &mut next);
            if cur.is_empty() {
                break;
            }
        }
        out[v.data().idx] = polygon_area(&cur).max(0.0);
    }
    out
}

/// Every Voronoi cell clipped to the convex hull of the points, in input order (0 where the hull has no
/// area: fewer than 3 points or all collinear). The areas sum to the hull area.
///
/// Method: for each site the hull polygon (spade's hull, counter-clockwise, relative to the site) is
/// clipped Sutherland–Hodgman style by the perpendicular bisector of every Delaunay edge at the site;
/// the result is the cell ∩ hull for bounded and unbounded cells alike, without far-away points. This
/// does not use the circumcentres, so it is an independent check of [`cell_areas`]: for a bounded cell
/// lying inside the hull both agree; a bounded cell reaching outside the hull is larger than its clip.
/// Cost O(n · hull size · neighbours).
///
/// Errors: as [`cell_areas`].
pub fn hull_clipped_areas(ids: &[u32], points: &[[f64; 2]]) -> Result<Vec<f64>> {
    let tri = triangulate(ids, points)?;
    if tri.num_inner_faces() == 0 {
        return Ok(vec![0.0; points.len()]);
    }
    let mut hull: Vec<[f64; 2]> = tri
        .convex_hull()
        .map(|e| {
            let p = e.from().position();
            [p.x, p.y]
        })
        .collect();
    if polygon_area(&hull) < 0.0 {
        hull.reverse();
    }
    Ok(clipped_areas(&tri, points.len(), &hull))
}

/// SplitMix64 step: a small deterministic generator for benchmark and test points.
fn splitmix64(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Uniform in [0, 1) with 53 random bits.
fn unit(state: &mut u64) -> f64 {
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

#[cfg(test)]
mod tests {
    use super::*;

    fn ids(n: usize) -> Vec<u32> {
        (0..n as u32).collect()
    }

    fn geometry_msg(r: Result<impl std::fmt::Debug>) -> String {
        match r {
            Err(Error::Geometry(m)) => m,
            other => panic!("expected a geometry error, got {other:?}"),
        }
    }

    /// Hexagonal patch: `nx` × `ny` sites, odd rows shifted by a/2; returns points and (i, j).
    fn hex_lattice(nx: usize, ny: usize, a: f64, off: [f64; 2]) -> (Vec<[f64; 2]>, Vec<(usize, usize)>) {
        let mut p = Vec::new();
        let mut ij = Vec::new();
        for j in 0..ny {
            for i in 0..nx {
                let x = i as f64 * a + if j % 2 == 1 { 0.5 * a } else { 0.0 };
                let y = j as f64 * a * 3f64.sqrt() / 2.0;
                p.push([x + off[0], y + off[1]]);
                ij.push((i, j));
            }
        }
        (p, ij)
    }

    fn square_lattice(nx: usize, ny: usize, a: f64) -> (Vec<[f64; 2]>, Vec<(usize, usize)>) {
        let mut p = Vec::new();
        let mut ij = Vec::new();
        for j in 0..ny {
            for i in 0..nx {
                p.push([i as f64 * a, j as f64 * a]);
                ij.push((i, j));
            }
        }
        (p, ij)
    }

    fn is_interior(ij: (usize, usize), nx: usize, ny: usize) -> bool {
        ij.0 > 0 && ij.0 + 1 < nx && ij.1 > 0 && ij.1 + 1 < ny
    }

    /// Random points on a 2^-20 grid in [0, w)², plus the four corners of [0, w]²: translating them by a
    /// multiple of 2^-20 below 2^20 is exact, and the hull is the square.
    fn grid_pack(n: usize, w: f64, seed: u64, off: [f64; 2]) -> Vec<[f64; 2]> {
        let q = (1u64 << 20) as f64;
        let mut st = seed;
        let mut p: Vec<[f64; 2]> = (0..n)
            .map(|_| {
                [
                    (unit(&mut st) * w * q).floor() / q,
                    (unit(&mut st) * w * q).floor() / q,
                ]
            })
            .collect();
        p.extend([[0.0, 0.0], [w, 0.0], [w, w], [0.0, w]]);
        p.iter().map(|v| [v[0] + off[0], v[1] + off[1]]).collect()
    }

    fn rel(a: f64, b: f64) -> f64 {
        (a - b).abs() / b.abs()
    }

    #[test]
    fn phi_local_of_unit_area_is_pi_over_4() {
        assert_eq!(phi_local(1.0), PI / 4.0);
        assert!((phi_local(3f64.sqrt() / 2.0) - PI / (2.0 * 3f64.sqrt())).abs() < 1e-15);
    }

    #[test]
    fn hexagonal_lattice_interior_phi() {
        for a in [1.0, 1.05] {
            let (nx, ny) = (12, 13);
            let (p, ij) = hex_lattice(nx, ny, a, [0.0, 0.0]);
            let cells = cell_areas(&ids(p.len()), &p).unwrap();
            let want = PI / (2.0 * 3f64.sqrt()) / (a * a);
            let mut n_interior = 0;
            for (c, &k) in cells.iter().zip(&ij) {
                if is_interior(k, nx, ny) {
                    let area = c.area().expect("interior cell bounded");
                    assert!((phi_local(area) - want).abs() < 1e-12, "a = {a}, {k:?}: {area}");
                    n_interior += 1;
                } else if k.1 == 0 || k.1 + 1 == ny || (k.0 == 0 && k.1 % 2 == 0) {
                    // Bottom and top rows and the unshifted left column lie on the hull.
                    assert_eq!(*c, CellArea::Unbounded, "a = {a}, {k:?}");
                }
                if !c.is_bounded() {
                    assert!(!is_interior(k, nx, ny));
                }
            }
            assert_eq!(n_interior, (nx - 2) * (ny - 2));
        }
    }

    #[test]
    fn square_lattice_interior_phi_and_border_unbounded() {
        // Co-circular quadruples everywhere: the Delaunay triangulation is degenerate.
        for a in [1.0, 1.05] {
            let (nx, ny) = (15, 11);
            let (p, ij) = square_lattice(nx, ny, a);
            let cells = cell_areas(&ids(p.len()), &p).unwrap();
            for (c, &k) in cells.iter().zip(&ij) {
                if is_interior(k, nx, ny) {
                    let area = c.area().expect("interior cell bounded");
                    assert!(
                        (phi_local(area) - PI / 4.0 / (a * a)).abs() < 1e-12,
                        "{k:?}: {area}"
                    );
                } else {
                    assert_eq!(*c, CellArea::Unbounded, "border site {k:?} is on the hull");
                }
            }
            let clipped = hull_clipped_areas(&ids(p.len()), &p).unwrap();
            let sum: f64 = clipped.iter().sum();
            let hull = (nx - 1) as f64 * a * (ny - 1) as f64 * a;
            assert!(rel(sum, hull) < 1e-12, "{sum} vs {hull}");
            // Corner cell clipped to the hull: a quarter of a², edge cell: half.
            assert!(rel(clipped[0], 0.25 * a * a) < 1e-12);
            assert!(rel(clipped[1], 0.5 * a * a) < 1e-12);
        }
    }

    #[test]
    fn offset_1e6_keeps_areas_to_1e9_relative() {
        let a = 1.05;
        let (nx, ny) = (10, 9);
        let (p, ij) = hex_lattice(nx, ny, a, [1e6, -1e6]);
        let cells = cell_areas(&ids(p.len()), &p).unwrap();
        let want = 3f64.sqrt() / 2.0 * a * a;
        for (c, &k) in cells.iter().zip(&ij) {
            if is_interior(k, nx, ny) {
                let area = c.area().unwrap();
                assert!(rel(area, want) < 1e-9, "{k:?}: {area} vs {want}");
            }
        }
        // Random pack exactly translated by (1e6, 1e6): same areas, bounded or clipped.
        let base = grid_pack(2000, 45.0, 7, [0.0, 0.0]);
        let moved = grid_pack(2000, 45.0, 7, [1e6, 1e6]);
        let id = ids(base.len());
        let (c0, c1) = (cell_areas(&id, &base).unwrap(), cell_areas(&id, &moved).unwrap());
        let mut worst: f64 = 0.0;
        for (x, y) in c0.iter().zip(&c1) {
            assert_eq!(x.is_bounded(), y.is_bounded());
            if let (Some(x), Some(y)) = (x.area(), y.area()) {
                worst = worst.max(rel(y, x));
            }
        }
        assert!(worst < 1e-9, "worst relative change {worst:e}");
        let h1 = hull_clipped_areas(&id, &moved).unwrap();
        let sum: f64 = h1.iter().sum();
        assert!(rel(sum, 45.0 * 45.0) < 1e-9, "{sum}");
    }

    #[test]
    fn random_pack_cells_partition_the_hull() {
        let w = 45.0;
        let p = grid_pack(2000, w, 1, [0.0, 0.0]);
        let id = ids(p.len());
        let cells = cell_areas(&id, &p).unwrap();
        let clipped = hull_clipped_areas(&id, &p).unwrap();
        let hull_area = w * w;
        let total: f64 = clipped.iter().sum();
        assert!(
            rel(total, hull_area) < 1e-9,
            "clipped cells sum {total} vs hull {hull_area}"
        );
        // Bounded cells inside the hull keep their area when clipped; the rest are clipped.
        let (mut inside, mut protruding, mut sum) = (0, 0, 0.0);
        for (c, &h) in cells.iter().zip(&clipped) {
            assert!(h.is_finite() && h > 0.0);
            match c {
                CellArea::Bounded(a) => {
                    assert!(a.is_finite() && *a > 0.0);
                    assert!(h <= a * (1.0 + 1e-12), "clip {h} larger than cell {a}");
                    if rel(h, *a) < 1e-12 {
                        inside += 1;
                        sum += a;
                    } else {
                        protruding += 1;
                        sum += h;
                    }
                }
                CellArea::Unbounded => sum += h,
            }
        }
        assert!(rel(sum, hull_area) < 1e-9, "{sum}");
        assert!(inside > 1800, "inside {inside}, protruding {protruding}");
        // The four corners and the pack's hull sites are all unbounded, and nothing else is.
        let tri = triangulate(&id, &p).unwrap();
        let mut on_hull = vec![false; p.len()];
        for e in tri.convex_hull() {
            on_hull[e.from().data().idx] = true;
        }
        for (c, h) in cells.iter().zip(&on_hull) {
            assert_eq!(c.is_bounded(), !h);
        }
        assert!(on_hull[2000..].iter().all(|&h| h));
    }

    #[test]
    fn bounded_cells_match_half_plane_clip_of_a_large_box() {
        // Independent construction: a box containing every circumcentre, cut by the bisectors.
        let p = bench_points(2000, 3);
        let id = ids(p.len());
        let cells = cell_areas(&id, &p).unwrap();
        let tri = triangulate(&id, &p).unwrap();
        let far = tri
            .inner_faces()
            .map(|f| {
                let c = f.circumcenter();
                c.x.abs().max(c.y.abs())
            })
            .fold(0.0, f64::max);
        let h = 2.0 * far;
        let boxed = clipped_areas(&tri, p.len(), &[[-h, -h], [h, -h], [h, h], [-h, h]]);
        let mut n_bounded = 0;
        for (c, b) in cells.iter().zip(&boxed) {
            if let Some(a) = c.area() {
                assert!(rel(*b, a) < 1e-9, "{a} vs box clip {b}");
                n_bounded += 1;
            }
        }
        assert!(n_bounded > 1800, "{n_bounded}");
    }

    #[test]
    fn site_near_hull_edge_has_its_true_large_cell() {
        // s = (0, δ) just above the hull edge A–B: circumcentre of (A, B, s) at z ≈ −1/(2δ).
        let d = 1e-3;
        let p = [[-1.0, 0.0], [1.0, 0.0], [0.0, 10.0], [0.0, d]];
        let cells = cell_areas(&[1, 2, 3, 4], &p).unwrap();
        assert_eq!(&cells[..3], &[CellArea::Unbounded; 3]);
        let cc = |a: [f64; 2], b: [f64; 2], c: [f64; 2]| {
            let u = circumcentre_at_origin([b[0] - a[0], b[1] - a[1]], [c[0] - a[0], c[1] - a[1]]);
            [u[0] + a[0], u[1] + a[1]]
        };
        let tri = [cc(p[0], p[1], p[3]), cc(p[1], p[2], p[3]), cc(p[2], p[0], p[3])];
        assert!((tri[0][1] - (d * d - 1.0) / (2.0 * d)).abs() < 1e-9);
        let want = polygon_area(&tri);
        let got = cells[3].area().unwrap();
        assert!(rel(got, want) < 1e-12, "{got} vs {want}");
        assert!(got > 100.0);
        let clipped = hull_clipped_areas(&[1, 2, 3, 4], &p).unwrap();
        assert!(clipped[3] < 10.0);
        assert!(rel(clipped.iter().sum::<f64>(), 10.0) < 1e-12);
    }

    #[test]
    fn cocircular_ring_centre_cell() {
        // 8 sites on a unit circle around a centre: the centre's cell is the regular octagon of apothem 1/2.
        let mut p: Vec<[f64; 2]> = (0..8)
            .map(|k| {
                let t = 2.0 * PI * k as f64 / 8.0;
                [t.cos(), t.sin()]
            })
            .collect();
        p.push([0.0, 0.0]);
        let cells = cell_areas(&ids(9), &p).unwrap();
        let want = 8.0 * 0.25 * (PI / 8.0).tan();
        assert!(rel(cells[8].area().unwrap(), want) < 1e-12);
        assert!(cells[..8].iter().all(|c| !c.is_bounded()));
    }

    #[test]
    fn duplicate_centres_name_both_grains() {
        let p = [[0.0, 0.0], [1.5, 2.0], [3.0, 0.0], [1.5, 2.0], [1.0, 1.0]];
        let m = geometry_msg(cell_areas(&[10, 20, 30, 40, 50], &p));
        assert!(m.contains("20") && m.contains("40"), "{m}");
        let m = geometry_msg(hull_clipped_areas(&[10, 20, 30, 40, 50], &p));
        assert!(m.contains("grains 20 and 40"), "{m}");
        // Duplicates among collinear points, and a pair of two.
        let m = geometry_msg(cell_areas(&[1, 2, 3], &[[0.0, 0.0], [1.0, 0.0], [0.0, 0.0]]));
        assert!(m.contains("grains 1 and 3"), "{m}");
        let m = geometry_msg(cell_areas(&[4, 5], &[[1.0, 1.0], [1.0, 1.0]]));
        assert!(m.contains("grains 4 and 5"), "{m}");
        // -0.0 and 0.0 are the same point.
        let m = geometry_msg(cell_areas(&[7, 8, 9], &[[0.0, 1.0], [-0.0, 1.0], [2.0, 3.0]]));
        assert!(m.contains("grains 7 and 8"), "{m}");
    }

    #[test]
    fn non_finite_and_mismatched_input_are_errors() {
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let p = [[0.0, 0.0], [1.0, bad], [2.0, 0.5]];
            let m = geometry_msg(cell_areas(&[5, 6, 7], &p));
            assert!(m.contains("grain 6") && m.contains("non-finite"), "{m}");
        }
        let m = geometry_msg(cell_areas(&[5, 6, 7], &[[0.0, 0.0], [1e61, 0.0], [0.0, 1.0]]));
        assert!(m.contains("grain 6"), "{m}");
        let m = geometry_msg(cell_areas(&[1, 2], &[[0.0, 0.0]]));
        assert!(m.contains("2 grain ids but 1 points"), "{m}");
    }

    #[test]
    fn near_duplicates_give_finite_positive_areas() {
        let (nx, ny) = (9, 9);
        let (mut p, _) = square_lattice(nx, ny, 1.0);
        p.push([4.0 + 1e-9, 4.0 + 0.3e-9]); // next to site (4, 4) = index 40
        p.push([2.0, 6.0 + 1e-9]); // next to site (2, 6) = index 56
        let cells = cell_areas(&ids(p.len()), &p).unwrap();
        for c in &cells {
            if let Some(a) = c.area() {
                assert!(a.is_finite() && a > 0.0, "{a}");
            }
        }
        let pair = cells[40].area().unwrap() + cells[81].area().unwrap();
        assert!((pair - 1.0).abs() < 1e-6, "{pair}");
        let pair = cells[56].area().unwrap() + cells[82].area().unwrap();
        assert!((pair - 1.0).abs() < 1e-6, "{pair}");
        assert!(cells[81].area().unwrap() > 1e-12 && cells[81].area().unwrap() < 1.0);
        let clipped = hull_clipped_areas(&ids(p.len()), &p).unwrap();
        assert!(clipped.iter().all(|h| h.is_finite() && *h >= 0.0));
        assert!(rel(clipped.iter().sum::<f64>(), 64.0) < 1e-12);
        // Tiny coordinates are flushed to zero, so they collide with the origin.
        let m = geometry_msg(cell_areas(&[1, 2, 3], &[[0.0, 0.0], [1e-50, 0.0], [1.0, 1.0]]));
        assert!(m.contains("grains 1 and 2"), "{m}");
    }

    #[test]
    fn collinear_points_are_all_unbounded() {
        let lines: [Vec<[f64; 2]>; 2] = [
            (0..10).map(|i| [i as f64 * 0.5, 3.0]).collect(),
            (0..10).map(|i| [i as f64, 2.0 * i as f64 - 1.0]).collect(),
        ];
        for p in &lines {
            let cells = cell_areas(&ids(p.len()), p).unwrap();
            assert_eq!(cells, vec![CellArea::Unbounded; p.len()]);
            assert_eq!(hull_clipped_areas(&ids(p.len()), p).unwrap(), vec![0.0; p.len()]);
        }
        // Nearly collinear (not exactly representable): finite, positive areas where bounded.
        let p: Vec<[f64; 2]> = (0..50).map(|i| [i as f64 * 0.1, i as f64 * 0.3]).collect();
        let cells = cell_areas(&ids(p.len()), &p).unwrap();
        let mut n_bounded = 0;
        for c in &cells {
            if let Some(a) = c.area() {
                assert!(a.is_finite() && a > 0.0, "{a}");
                n_bounded += 1;
            }
        }
        // Every hull site is unbounded; interior ones are bounded (huge cells) unless a circumcentre
        // overflows to infinity in f64 (here: one site).
        let tri = triangulate(&ids(p.len()), &p).unwrap();
        let mut on_hull = vec![false; p.len()];
        for e in tri.convex_hull() {
            on_hull[e.from().data().idx] = true;
        }
        let n_interior = on_hull.iter().filter(|&&h| !h).count();
        for (c, h) in cells.iter().zip(&on_hull) {
            assert!(!(c.is_bounded() && *h));
        }
        assert!(
            n_interior >= 30 && n_bounded + 3 >= n_interior,
            "{n_bounded} of {n_interior}"
        );
        eprintln!("nearly collinear: {n_bounded} of {n_interior} interior cells bounded");
        let clipped = hull_clipped_areas(&ids(p.len()), &p).unwrap();
        assert!(clipped.iter().all(|h| h.is_finite() && *h >= 0.0));
    }

    #[test]
    fn zero_one_two_three_points() {
        assert!(cell_areas(&[], &[]).unwrap().is_empty());
        assert!(hull_clipped_areas(&[], &[]).unwrap().is_empty());
        assert_eq!(
            cell_areas(&[3], &[[1.0, 2.0]]).unwrap(),
            vec![CellArea::Unbounded]
        );
        assert_eq!(hull_clipped_areas(&[3], &[[1.0, 2.0]]).unwrap(), vec![0.0]);
        let two = [[0.0, 0.0], [1.0, 1.0]];
        assert_eq!(cell_areas(&[1, 2], &two).unwrap(), vec![CellArea::Unbounded; 2]);
        assert_eq!(hull_clipped_areas(&[1, 2], &two).unwrap(), vec![0.0; 2]);
        let three = [[0.0, 0.0], [2.0, 0.0], [0.0, 2.0]];
        assert_eq!(
            cell_areas(&[1, 2, 3], &three).unwrap(),
            vec![CellArea::Unbounded; 3]
        );
        let h = hull_clipped_areas(&[1, 2, 3], &three).unwrap();
        // Right angle at the origin: its cell ∩ triangle is the unit square; the others 1/2 each.
        assert!(rel(h[0], 1.0) < 1e-15 && rel(h[1], 0.5) < 1e-15 && rel(h[2], 0.5) < 1e-15);
    }

    #[test]
    fn bench_points_are_deterministic_and_in_the_box() {
        let p = bench_points(1000, 42);
        assert_eq!(p, bench_points(1000, 42));
        assert_ne!(p, bench_points(1000, 43));
        let side = 1000f64.sqrt();
        assert!(
            p.iter()
                .all(|v| (0.0..side).contains(&v[0]) && (0.0..side).contains(&v[1]))
        );
        let cells = cell_areas(&ids(p.len()), &p).unwrap();
        let mut bounded: Vec<f64> = cells.iter().filter_map(|c| c.area()).collect();
        assert!(bounded.len() > 900, "{}", bounded.len());
        bounded.sort_by(f64::total_cmp);
        // Density 1: typical cells have unit area; a few sites just inside long hull edges have huge
        // (true) cells, which is why the mean is useless here.
        let median = bounded[bounded.len() / 2];
        assert!((0.8..1.2).contains(&median), "median cell area {median}");
        eprintln!(
            "bench_points(1000): largest bounded cell {:.3e}",
            bounded.last().unwrap()
        );
    }
}
