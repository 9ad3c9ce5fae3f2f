//! Plane geometry of the Voronoi cells: circumcentres (plain and compensated), the cell polygon's area
//! around a site at the origin, the shoelace area, and the half-plane clip.

/// Circumcentre of the triangle (0, b, c), relative to its vertex at the origin.
#[inline]
pub(super) fn circumcentre_at_origin(b: [f64; 2], c: [f64; 2]) -> [f64; 2] {
    let d = 2.0 * (b[0] * c[1] - b[1] * c[0]);
    let bb = b[0] * b[0] + b[1] * b[1];
    let cc = c[0] * c[0] + c[1] * c[1];
    [(c[1] * bb - b[1] * cc) / d, (b[0] * cc - c[0] * bb) / d]
}

/// a·d − b·c with a compensated product (Kahan's algorithm: error about 1.5 ulp of the result).
#[inline]
pub(super) fn det2_accurate(a: f64, b: f64, c: f64, d: f64) -> f64 {
    let w = b * c;
    let e = (-b).mul_add(c, w);
    let f = a.mul_add(d, -w);
    f + e
}

/// Circumcentre of (0, b, c) with compensated 2 × 2 determinants, for nearly flat triangles.
pub(super) fn circumcentre_at_origin_accurate(b: [f64; 2], c: [f64; 2]) -> [f64; 2] {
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
pub(super) fn cell_area_at_origin(nb: &[[f64; 2]], accurate: bool) -> f64 {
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
pub(super) fn polygon_area(poly: &[[f64; 2]]) -> f64 {
    let k = poly.len();
    let mut s = 0.0;
    for i in 0..k {
        let (p, q) = (poly[i], poly[(i + 1) % k]);
        s += p[0] * q[1] - p[1] * q[0];
    }
    0.5 * s
}

/// Clips the convex polygon `poly` to the half-plane a·x ≤ c (Sutherland–Hodgman step) into `out`.
pub(super) fn clip_half_plane(poly: &[[f64; 2]], a: [f64; 2], c: f64, out: &mut Vec<[f64; 2]>) {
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
