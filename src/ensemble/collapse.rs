//! A collapse metric for "the curves of different h fall on one curve" (the paper's Sec. V, Fig. 8): for
//! each width L, the h-curves of φ (or Tr Σ) are interpolated linearly on their common abscissa range and
//! the mean of (max − min) across curves is compared with the mean error bar there.

use std::collections::BTreeMap;

use crate::ensemble::rows::{EnsembleRow, Stat};

/// Abscissae on which the collapse is measured.
pub const AXES: [&str; 3] = ["gamma", "eps_eq2", "eps_measured"];
/// Observables compared.
pub const OBSERVABLES: [&str; 2] = ["phi", "tr_sigma"];

/// One collapse measurement.
#[derive(Debug, Clone, PartialEq)]
pub struct CollapseRow {
    /// Width L (d) of the systems compared.
    pub width: f64,
    /// `phi` or `tr_sigma`.
    pub observable: &'static str,
    /// One of [`AXES`].
    pub axis: &'static str,
    /// Number of h-curves.
    pub curves: u32,
    /// Common abscissa range.
    pub x_lo: f64,
    /// Common abscissa range.
    pub x_hi: f64,
    /// Mean over the common range of (max − min) across the curves.
    pub spread: f64,
    /// Mean interpolated error bar over the curves and the range.
    pub mean_err: f64,
}

fn abscissa(r: &EnsembleRow, axis: &str) -> f64 {
    match axis {
        "gamma" => r.gamma,
        "eps_eq2" => r.eps_eq2,
        _ => r.eps_measured.mean,
    }
}

fn ordinate(r: &EnsembleRow, observable: &str) -> Stat {
    if observable == "phi" { r.phi } else { r.tr }
}

/// Linear interpolation of (x, y, err) points sorted by x at `x` inside their range.
fn interpolate(pts: &[(f64, f64, f64)], x: f64) -> (f64, f64) {
    let k = pts.partition_point(|p| p.0 < x).clamp(1, pts.len() - 1);
    let (a, b) = (pts[k - 1], pts[k]);
    if b.0 == a.0 {
        return (0.5 * (a.1 + b.1), 0.5 * (a.2 + b.2));
    }
    let t = ((x - a.0) / (b.0 - a.0)).clamp(0.0, 1.0);
    (a.1 + t * (b.1 - a.1), a.2 + t * (b.2 - a.2))
}

/// The collapse metric of every width with at least two heights, on every axis, from `samples` (≥ 2)
/// evenly spaced abscissae of the common range. Widths whose curves do not overlap on an axis are left
/// out and named in the returned notes.
pub fn collapse(rows: &[EnsembleRow], samples: usize) -> (Vec<CollapseRow>, Vec<String>) {
    let samples = samples.max(2);
    let mut by_width: BTreeMap<u64, Vec<&EnsembleRow>> = BTreeMap::new();
    for r in rows {
        by_width.entry(r.width.to_bits()).or_default().push(r);
    }
    let (mut out, mut notes) = (Vec::new(), Vec::new());
    for rs in by_width.values() {
        let width = rs[0].width;
        for observable in OBSERVABLES {
            for axis in AXES {
                let mut curves: BTreeMap<u64, Vec<(f64, f64, f64)>> = BTreeMap::new();
                for r in rs {
                    let (x, y) = (abscissa(r, axis), ordinate(r, observable));
                    if x.is_finite() && y.mean.is_finite() && y.err.is_finite() {
                        curves
                            .entry(r.height.to_bits())
                            .or_default()
                            .push((x, y.mean, y.err));
                    }
                }
                curves.retain(|_, c| c.len() >= 2);
                if curves.len() < 2 {
                    continue;
                }
                for c in curves.values_mut() {
                    c.sort_by(|a, b| a.0.total_cmp(&b.0));
                }
                let lo = curves.values().map(|c| c[0].0).fold(f64::MIN, f64::max);
                let hi = curves.values().map(|c| c[c.len() - 1].0).fold(f64::MAX, f64::min);
                if lo >= hi {
                    notes.push(format!(
                        "L = {width}: the h-curves of {observable} do not overlap on the {axis} axis"
                    ));
                    continue;
                }
                let (mut spread, mut err) = (0.0, 0.0);
                for s in 0..samples {
                    let x = lo + (hi - lo) * s as f64 / (samples - 1) as f64;
                    let at: Vec<(f64, f64)> = curves.values().map(|c| interpolate(c, x)).collect();
                    let max = at.iter().map(|v| v.0).fold(f64::MIN, f64::max);
                    let min = at.iter().map(|v| v.0).fold(f64::MAX, f64::min);
                    spread += max - min;
                    err += at.iter().map(|v| v.1).sum::<f64>() / at.len() as f64;
                }
                out.push(CollapseRow {
                    width,
                    observable,
                    axis,
                    curves: curves.len() as u32,
                    x_lo: lo,
                    x_hi: hi,
                    spread: spread / samples as f64,
                    mean_err: err / samples as f64,
                });
            }
        }
    }
    (out, notes)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(width: f64, height: f64, gamma: f64, phi: f64, err: f64) -> EnsembleRow {
        EnsembleRow {
            width,
            height,
            gamma,
            eps_eq2: 1.0 + gamma / height,
            eps_measured: Stat {
                mean: 2.0 + gamma / height,
                err: 0.1,
            },
            phi: Stat { mean: phi, err },
            ..Default::default()
        }
    }

    #[test]
    fn identical_curves_have_zero_spread_and_shifted_curves_the_shift() {
        let mut rows = Vec::new();
        for g in [4.0, 6.0, 10.0, 16.0] {
            rows.push(row(20.0, 15.0, g, 0.80 + 0.001 * g, 0.002));
            rows.push(row(20.0, 18.0, g, 0.80 + 0.001 * g + 0.01, 0.004));
        }
        let (c, notes) = collapse(&rows, 50);
        assert!(notes.is_empty());
        let on_gamma = c
            .iter()
            .find(|r| r.axis == "gamma" && r.observable == "phi")
            .unwrap();
        assert_eq!(on_gamma.curves, 2);
        assert!((on_gamma.spread - 0.01).abs() < 1e-12, "{}", on_gamma.spread);
        assert!((on_gamma.mean_err - 0.003).abs() < 1e-12);
        assert_eq!((on_gamma.x_lo, on_gamma.x_hi), (4.0, 16.0));
    }

    #[test]
    fn curves_that_are_one_function_of_epsilon_collapse_exactly_on_epsilon() {
        // φ = f(ε) for both heights, with ε = 1 + Γ/h: on the Γ axis they differ, on the ε axis they
        // coincide (linear f, so interpolation is exact).
        let mut rows = Vec::new();
        for h in [15.0, 18.0] {
            for g in [4.0, 6.0, 10.0, 16.0] {
                let eps: f64 = 1.0 + g / h;
                rows.push(row(20.0, h, g, 0.9 - 0.05 * eps, 0.001));
            }
        }
        let (c, _) = collapse(&rows, 40);
        let get = |axis: &str| {
            c.iter()
                .find(|r| r.axis == axis && r.observable == "phi")
                .unwrap()
                .spread
        };
        assert!(get("eps_eq2") < 1e-12, "{}", get("eps_eq2"));
        assert!(get("gamma") > 1e-3);
    }

    #[test]
    fn disjoint_ranges_and_single_curves_are_left_out() {
        let rows = vec![
            row(20.0, 15.0, 4.0, 0.8, 0.0),
            row(20.0, 15.0, 5.0, 0.8, 0.0),
            row(20.0, 18.0, 6.0, 0.8, 0.0),
            row(20.0, 18.0, 7.0, 0.8, 0.0),
            row(30.0, 15.0, 4.0, 0.8, 0.0),
            row(30.0, 15.0, 5.0, 0.8, 0.0),
        ];
        let (c, notes) = collapse(&rows, 10);
        assert!(c.iter().all(|r| r.axis != "gamma"));
        assert!(
            notes.iter().any(|n| n.contains("L = 20") && n.contains("gamma")),
            "{notes:?}"
        );
        assert!(c.iter().all(|r| r.width == 20.0));
    }
}
