//! φ_conf and Tr Σ of a configuration from the dump files alone: Voronoi cells by half-plane clipping,
//! force moments by contact sums (only the layer membership comes from tapas).

use std::collections::HashMap;
use std::path::Path;

use super::*;

/// Area of the Voronoi cell of `p` among `others` in the x–z plane: a square clipped by the bisector of
/// every neighbour within 4 d (the cells of grains 3 d below the surface are closed well inside that).
pub(super) fn voronoi_area(p: [f64; 2], others: &[[f64; 2]]) -> f64 {
    let mut poly = vec![
        [p[0] - 5.0, p[1] - 5.0],
        [p[0] + 5.0, p[1] - 5.0],
        [p[0] + 5.0, p[1] + 5.0],
        [p[0] - 5.0, p[1] + 5.0],
    ];
    for q in others {
        let d = [q[0] - p[0], q[1] - p[1]];
        if d == [0.0, 0.0] || d[0].hypot(d[1]) > 4.0 {
            continue;
        }
        let m = [(p[0] + q[0]) / 2.0, (p[1] + q[1]) / 2.0];
        let side = |v: [f64; 2]| (v[0] - m[0]) * d[0] + (v[1] - m[1]) * d[1];
        let mut out = Vec::new();
        for k in 0..poly.len() {
            let (a, b) = (poly[k], poly[(k + 1) % poly.len()]);
            let (sa, sb) = (side(a), side(b));
            if sa <= 0.0 {
                out.push(a);
            }
            if (sa < 0.0) != (sb < 0.0) && sa != sb {
                let t = sa / (sa - sb);
                out.push([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
            }
        }
        poly = out;
    }
    let n = poly.len();
    (0..n)
        .map(|k| poly[k][0] * poly[(k + 1) % n][1] - poly[(k + 1) % n][0] * poly[k][1])
        .sum::<f64>()
        .abs()
        / 2.0
}

/// φ_conf and the layer mean of Tr Σ of one configuration from its dumps: `members` are atom ids,
/// `total_force` gives the force on atom 1 of a contact row.
pub(super) fn independent(
    cfg: &Path,
    pairs: &Path,
    members: &[u64],
    total_force: &dyn Fn(&[f64]) -> [f64; 3],
) -> (f64, f64) {
    let pos = positions(cfg);
    let pts: Vec<[f64; 2]> = pos.values().map(|p| [p[0], p[2]]).collect();
    let phi: f64 = members
        .iter()
        .map(|m| std::f64::consts::FRAC_PI_4 / voronoi_area([pos[m][0], pos[m][2]], &pts))
        .sum::<f64>()
        / members.len() as f64;
    let mut trace: HashMap<u64, f64> = HashMap::new();
    for r in read_dump(pairs).1 {
        let (a, b) = (r[0] as u64, r[1] as u64);
        let (xa, xb) = (pos[&a], pos[&b]);
        let d = [xa[0] - xb[0], xa[1] - xb[1], xa[2] - xb[2]];
        let dist = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        if dist >= 1.0 {
            continue;
        }
        // The contact point sits at d/2 − δ/2 from each centre along the line of centres.
        let arm = 0.5 - 0.5 * (1.0 - dist);
        let f = total_force(&r);
        let n = d.map(|v| v / dist);
        *trace.entry(a).or_default() += -n[0] * arm * f[0] - n[2] * arm * f[2];
        *trace.entry(b).or_default() += n[0] * arm * -f[0] + n[2] * arm * -f[2];
    }
    let tr = members
        .iter()
        .map(|m| trace.get(m).copied().unwrap_or(0.0))
        .sum::<f64>()
        / members.len() as f64;
    (phi, tr)
}
