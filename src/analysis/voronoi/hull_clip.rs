//! Every Voronoi cell clipped to the convex hull of the points: an independent check of `cell_areas`
//! that never uses circumcentres.

use spade::Triangulation;

use super::geometry::{clip_half_plane, polygon_area};
use super::{Tri, triangulate};
use crate::error::Result;

/// Area of every Voronoi cell intersected with the convex counter-clockwise polygon `clip`, in input
/// order. The cell of a site s is the intersection of the half-planes closer to s than to each Delaunay
/// neighbour, so `clip` (relative to s) is cut by the perpendicular bisector of each Delaunay edge at s.
pub(super) fn clipped_areas(tri: &Tri, n: usize, clip: &[[f64; 2]]) -> Vec<f64> {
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
