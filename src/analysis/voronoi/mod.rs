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

mod geometry;
mod hull_clip;
mod points;
#[cfg(test)]
mod tests;

pub use hull_clip::hull_clipped_areas;
pub use points::{bench_points, delaunay_only};

use std::cmp::Ordering;
use std::f64::consts::PI;

use spade::handles::VertexHandle;
use spade::{DelaunayTriangulation, HasPosition, Point2, Triangulation};

use crate::error::{Error, Result};

use geometry::{cell_area_at_origin, circumcentre_at_origin};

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
