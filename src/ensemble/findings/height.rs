//! F1 (Sec. IV A): φ(Γ) is non-monotonic and its minimum moves to larger Γ for taller columns; F4
//! (Sec. V, Fig. 8): ε of Eq. 2 collapses φ across heights better than Γ, but not Tr Σ at low ε.

use super::stats::{Chi2, Z_RESOLVED, bootstrap_indices, needs, realizations_needed, std_dev};
use super::{Axis, Curve, Detail, Finding, Q, System, Verdict, group_by, num, pm};

/// Bootstrap resamples per estimate.
const BOOTSTRAP: usize = 2000;

/// The vertex of the parabola through three points, clamped to their abscissa range.
fn vertex(p: [(f64, f64); 3]) -> (f64, f64) {
    let [(x0, y0), (x1, y1), (x2, y2)] = p;
    let den = (x1 - x0) * (y1 - y2) - (x1 - x2) * (y1 - y0);
    let lo = x0.min(x2);
    let hi = x0.max(x2);
    if den.abs() < 1e-300 {
        return (x1, y1);
    }
    let xv = x1 - 0.5 * ((x1 - x0).powi(2) * (y1 - y2) - (x1 - x2).powi(2) * (y1 - y0)) / den;
    let xv = xv.clamp(lo, hi);
    // Lagrange form of the parabola at xv.
    let l0 = (xv - x1) * (xv - x2) / ((x0 - x1) * (x0 - x2));
    let l1 = (xv - x0) * (xv - x2) / ((x1 - x0) * (x1 - x2));
    let l2 = (xv - x0) * (xv - x1) / ((x2 - x0) * (x2 - x1));
    (xv, y0 * l0 + y1 * l1 + y2 * l2)
}

/// Γ_min and φ(Γ_min) of the φ(Γ) curve over the realizations `pick`: the lowest point, refined by the
/// parabola through it and its two neighbours; `interior` is false when the lowest point ends the ramp.
fn minimum(s: &System, pick: &[usize]) -> (f64, f64, bool, usize) {
    let c = s.curve(Q::Phi, Axis::Gamma, pick);
    let k = (0..c.y.len())
        .min_by(|&a, &b| c.y[a].total_cmp(&c.y[b]))
        .expect("a ramp");
    if k == 0 || k + 1 == c.y.len() {
        return (c.x[k], c.y[k], false, k);
    }
    let (g, p) = vertex([
        (c.x[k - 1], c.y[k - 1]),
        (c.x[k], c.y[k]),
        (c.x[k + 1], c.y[k + 1]),
    ]);
    (g, p, true, k)
}

/// Γ_min ± error and φ_min ± error per system (errors: standard deviation of the bootstrap over
/// realizations), and whether the minimum is resolved: inside the ramp with both sides higher by at least
/// two standard errors.
struct Minimum {
    gamma: (f64, f64),
    phi: (f64, f64),
    interior: bool,
    rise_high: f64,
    rise_low: f64,
}

fn measure_minimum(s: &System, seed: u64) -> Minimum {
    let all = s.all();
    let (g, p, interior, k) = minimum(s, &all);
    let boots: Vec<(f64, f64)> = bootstrap_indices(s.r(), BOOTSTRAP, seed)
        .iter()
        .map(|pick| {
            let (g, p, _, _) = minimum(s, pick);
            (g, p)
        })
        .collect();
    let gs: Vec<f64> = boots.iter().map(|b| b.0).collect();
    let ps: Vec<f64> = boots.iter().map(|b| b.1).collect();
    let c = s.curve(Q::Phi, Axis::Gamma, &all);
    // The largest rise on each side of the lowest point, in units of the error of the difference.
    let rise = |range: std::ops::Range<usize>| {
        range
            .map(|j| (c.y[j] - c.y[k]) / (c.se[j].powi(2) + c.se[k].powi(2)).sqrt())
            .fold(f64::NAN, f64::max)
    };
    Minimum {
        gamma: (g, std_dev(&gs)),
        phi: (p, std_dev(&ps)),
        interior,
        rise_high: rise(0..k),
        rise_low: rise(k + 1..c.y.len()),
    }
}

const F1A: &str = "φ(Γ) is non-monotonic in every system: it falls to a minimum φ_min at Γ_min and rises again at \
                   higher Γ (Fig. 3a)";
const F1B: &str = "Γ_min moves to larger Γ for taller columns at the same width (Fig. 3d)";

/// F1 of the report: (a) the non-monotonic φ(Γ), (b) Γ_min(h) per width.
pub fn f1_minimum(systems: &[System]) -> Vec<Finding> {
    if systems.is_empty() {
        let why = "no systems".to_string();
        return vec![
            Finding::unresolved("F1a", "IV A", F1A, why.clone()),
            Finding::unresolved("F1b", "IV A", F1B, why),
        ];
    }
    let mins: Vec<Minimum> = systems
        .iter()
        .enumerate()
        .map(|(i, s)| measure_minimum(s, 1000 + i as u64))
        .collect();
    let mut numbers = Vec::new();
    let mut d = Detail {
        caption: "Minimum of φ(Γ) per system (bootstrap over realizations); rises in units of their error"
            .into(),
        header: [
            "system",
            "R",
            "Γ range",
            "Γ_min",
            "φ_min",
            "rise above Γ_min",
            "rise below Γ_min",
        ]
        .map(String::from)
        .to_vec(),
        rows: Vec::new(),
    };
    let mut resolved = 0;
    let mut ends = Vec::new();
    for (s, m) in systems.iter().zip(&mins) {
        let ok = m.interior && m.rise_high >= Z_RESOLVED && m.rise_low >= Z_RESOLVED;
        resolved += usize::from(ok);
        if !m.interior {
            ends.push(s.name());
        }
        let gmin = s.gammas.iter().copied().fold(f64::MAX, f64::min);
        let gmax = s.gammas.iter().copied().fold(f64::MIN, f64::max);
        numbers.push((format!("gamma_min {}", s.name()), m.gamma.0, m.gamma.1));
        numbers.push((format!("phi_min {}", s.name()), m.phi.0, m.phi.1));
        d.rows.push(vec![
            s.name(),
            s.r().to_string(),
            format!("{gmin}–{gmax}"),
            if m.interior {
                pm(m.gamma.0, m.gamma.1)
            } else {
                format!("at the ramp's end ({})", m.gamma.0)
            },
            pm(m.phi.0, m.phi.1),
            format!("{} σ", num(m.rise_high, 1)),
            format!("{} σ", num(m.rise_low, 1)),
        ]);
    }
    let n = systems.len();
    let verdict_a = if resolved == n {
        Verdict::Reproduced
    } else if !ends.is_empty() {
        Verdict::NotResolved(format!(
            "the minimum ends the ramp for {}: extend the ramp past it",
            ends.join("; ")
        ))
    } else {
        let r = systems.iter().map(System::r).min().unwrap_or(0);
        let worst = mins
            .iter()
            .map(|m| m.rise_high.min(m.rise_low))
            .fold(f64::MAX, f64::min);
        Verdict::NotResolved(format!(
            "a rise is below 2σ; about {} realizations per system would resolve the smallest",
            realizations_needed(worst, r)
        ))
    };
    let f1a = Finding {
        id: "F1a",
        section: "IV A",
        claim: F1A,
        measured: "lowest point of φ(Γ), refined by a parabola through its neighbours; rises on both sides"
            .into(),
        value: format!("minimum inside the ramp and resolved on both sides in {resolved} of {n} systems"),
        verdict: verdict_a,
        details: vec![d],
        numbers: std::mem::take(&mut numbers),
        notes: vec![format!(
            "Γ_min and φ_min errors: standard deviation of {BOOTSTRAP} bootstrap resamples of the realizations."
        )],
    };

    let mut d = Detail {
        caption: "Γ_min of the taller minus the shorter column at each width".into(),
        header: ["width", "heights", "Γ_min (short → tall)", "ΔΓ_min", "z"]
            .map(String::from)
            .to_vec(),
        rows: Vec::new(),
    };
    let mut zs = Vec::new();
    let mut r_min = usize::MAX;
    for group in group_by(systems, false) {
        if group.len() < 2 {
            continue;
        }
        let idx = |s: &System| systems.iter().position(|t| std::ptr::eq(t, s)).expect("member");
        for pair in group.windows(2) {
            let (a, b) = (&mins[idx(pair[0])], &mins[idx(pair[1])]);
            let diff = b.gamma.0 - a.gamma.0;
            let err = (a.gamma.1.powi(2) + b.gamma.1.powi(2)).sqrt();
            let z = if a.interior && b.interior {
                diff / err
            } else {
                f64::NAN
            };
            r_min = r_min.min(pair[0].r().min(pair[1].r()));
            zs.push(z);
            numbers.push((format!("delta_gamma_min L = {}", pair[0].width), diff, err));
            d.rows.push(vec![
                format!("L = {}", pair[0].width),
                format!("{} → {}", pair[0].height, pair[1].height),
                format!("{} → {}", num(a.gamma.0, 2), num(b.gamma.0, 2)),
                pm(diff, err),
                num(z, 1),
            ]);
        }
    }
    let verdict_b = if zs.is_empty() {
        Verdict::NotResolved("needs two heights at one width".into())
    } else if zs.iter().any(|z| z.is_nan()) {
        Verdict::NotResolved("a minimum ends the ramp: extend the ramp".into())
    } else if zs.iter().all(|&z| z >= Z_RESOLVED) {
        Verdict::Reproduced
    } else if zs.iter().any(|&z| z <= -Z_RESOLVED) {
        Verdict::NotReproduced
    } else {
        let z = zs.iter().copied().fold(f64::MAX, f64::min);
        Verdict::NotResolved(needs(z, r_min, "shift"))
    };
    let headline = d
        .rows
        .iter()
        .map(|r| format!("ΔΓ_min = {} ({})", r[3], r[0]))
        .collect::<Vec<_>>();
    let f1b = Finding {
        id: "F1b",
        section: "IV A",
        claim: F1B,
        measured: "Γ_min(tall) − Γ_min(short) at one width".into(),
        value: if headline.is_empty() {
            "–".into()
        } else {
            headline.join("; ")
        },
        verdict: verdict_b,
        details: vec![d],
        numbers: std::mem::take(&mut numbers),
        notes: Vec::new(),
    };
    vec![f1a, f1b]
}

/// Linear interpolation of a curve (points sorted by x) at `x` inside its range: (value, error).
fn interpolate(pts: &[(f64, f64, f64)], x: f64) -> Option<(f64, f64)> {
    let (lo, hi) = (pts.first()?.0, pts.last()?.0);
    if !(lo..=hi).contains(&x) {
        return None;
    }
    let k = pts.partition_point(|p| p.0 < x).clamp(1, pts.len() - 1);
    let (a, b) = (pts[k - 1], pts[k]);
    if b.0 == a.0 {
        return Some((0.5 * (a.1 + b.1), 0.5 * (a.2 + b.2)));
    }
    let t = (x - a.0) / (b.0 - a.0);
    Some((a.1 + t * (b.1 - a.1), a.2 + t * (b.2 - a.2)))
}

fn sorted(c: &Curve) -> Vec<(f64, f64, f64)> {
    let mut p: Vec<(f64, f64, f64)> = (0..c.x.len()).map(|k| (c.x[k], c.y[k], c.se[k])).collect();
    p.sort_by(|a, b| a.0.total_cmp(&b.0));
    p
}

/// The collapse metric of curves on one axis: χ² per point of every curve's points against every other
/// curve interpolated there (inside its range), in units of the combined standard error. About 1 when the
/// curves are one curve within their errors; larger the more they are apart.
pub fn collapse_metric(curves: &[Curve]) -> Chi2 {
    let pts: Vec<Vec<(f64, f64, f64)>> = curves.iter().map(sorted).collect();
    let mut terms = Vec::new();
    for (i, a) in pts.iter().enumerate() {
        for (j, b) in pts.iter().enumerate() {
            if i == j {
                continue;
            }
            for &(x, y, se) in a {
                if let Some((yb, seb)) = interpolate(b, x) {
                    terms.push((y - yb, (se * se + seb * seb).sqrt()));
                }
            }
        }
    }
    Chi2::of(terms)
}

/// χ²/dof of the collapse metric of `q` on `axis` for the systems with the realizations `picks[i]`.
fn metric(group: &[&System], picks: &[Vec<usize>], q: Q, axis: Axis) -> f64 {
    let curves: Vec<Curve> = group
        .iter()
        .zip(picks)
        .map(|(s, p)| s.curve(q, axis, p))
        .collect();
    let c = collapse_metric(&curves);
    c.chi2 / c.dof as f64
}

const F4A: &str = "ε of Eq. 2 collapses φ of columns of different height better than Γ does (Fig. 8a)";
const F4B: &str = "ε does not collapse Tr Σ at low ε: taller columns give a smaller −Tr Σ (Fig. 8b)";

const EPS_AXES: [Axis; 3] = [Axis::EpsNominal, Axis::EpsRest, Axis::EpsMeasured];

/// F4 of the report: (a) the collapse of φ on ε against Γ, (b) the sign of the Tr Σ difference at the
/// lowest common ε.
pub fn f4_epsilon(systems: &[System]) -> Vec<Finding> {
    let groups: Vec<Vec<&System>> = group_by(systems, false)
        .into_iter()
        .filter(|g| g.len() >= 2)
        .collect();
    if groups.is_empty() {
        let why = "needs two heights at one width".to_string();
        return vec![
            Finding::unresolved("F4a", "V", F4A, why.clone()),
            Finding::unresolved("F4b", "V", F4B, why),
        ];
    }
    let mut d = Detail {
        caption:
            "Collapse metric χ²/point of the h-curves (≈ 1: one curve within errors), bootstrap errors; \
                  gain = metric on Γ − metric on ε (paired bootstrap)"
                .into(),
        header: [
            "width",
            "heights",
            "observable",
            "on Γ",
            "ε (h₀ = h)",
            "ε (h₀ = z_cm)",
            "ε measured",
            "gain (h₀ = h)",
        ]
        .map(String::from)
        .to_vec(),
        rows: Vec::new(),
    };
    let mut gains_phi = Vec::new();
    let mut numbers = Vec::new();
    let mut r_min = usize::MAX;
    for (gi, group) in groups.iter().enumerate() {
        let full: Vec<Vec<usize>> = group.iter().map(|s| s.all()).collect();
        r_min = r_min.min(group.iter().map(|s| s.r()).min().unwrap_or(0));
        let boots: Vec<Vec<Vec<usize>>> = group
            .iter()
            .enumerate()
            .map(|(k, s)| bootstrap_indices(s.r(), BOOTSTRAP, 4000 + 100 * gi as u64 + k as u64))
            .collect();
        for q in [Q::Phi, Q::Tr] {
            let mut cells = vec![
                format!("L = {}", group[0].width),
                group
                    .iter()
                    .map(|s| s.height.to_string())
                    .collect::<Vec<_>>()
                    .join(", "),
                q.symbol().to_string(),
            ];
            let mut per_axis = Vec::new();
            for axis in [Axis::Gamma].into_iter().chain(EPS_AXES) {
                let m = metric(group, &full, q, axis);
                let bs: Vec<f64> = (0..BOOTSTRAP)
                    .map(|b| {
                        let picks: Vec<Vec<usize>> = boots.iter().map(|s| s[b].clone()).collect();
                        metric(group, &picks, q, axis)
                    })
                    .collect();
                per_axis.push((m, bs));
            }
            for ((m, bs), axis) in per_axis.iter().zip(["gamma", "eps_h", "eps_zcm", "eps_measured"]) {
                cells.push(pm(*m, std_dev(bs)));
                let name = format!("metric {} {axis} L = {}", q.symbol(), group[0].width);
                numbers.push((name, *m, std_dev(bs)));
            }
            let gain: Vec<f64> = per_axis[0]
                .1
                .iter()
                .zip(&per_axis[1].1)
                .map(|(g, e)| g - e)
                .collect();
            let (gm, ge) = (per_axis[0].0 - per_axis[1].0, std_dev(&gain));
            cells.push(pm(gm, ge));
            if q == Q::Phi {
                gains_phi.push((gm, ge));
            }
            numbers.push((format!("gain {} L = {}", q.symbol(), group[0].width), gm, ge));
            d.rows.push(cells);
        }
    }
    let z: Vec<f64> = gains_phi
        .iter()
        .map(|(g, e)| if *e > 0.0 { g / e } else { f64::NAN })
        .collect();
    let verdict_a = if z.iter().any(|z| !z.is_finite()) {
        Verdict::NotResolved("too few realizations for a bootstrap error of the collapse metric".into())
    } else if z.iter().all(|&z| z >= Z_RESOLVED) {
        Verdict::Reproduced
    } else if z.iter().any(|&z| z <= -Z_RESOLVED) {
        Verdict::NotReproduced
    } else {
        let zmin = z.iter().copied().fold(f64::MAX, f64::min);
        Verdict::NotResolved(needs(zmin, r_min, "gain"))
    };
    let f4a = Finding {
        id: "F4a",
        section: "V",
        claim: F4A,
        measured: "collapse metric of φ across heights on Γ minus on ε (Eq. 2, h₀ = h)".into(),
        value: gains_phi.iter().map(|(g, e)| format!("gain {}", pm(*g, *e))).collect::<Vec<_>>().join("; "),
        verdict: verdict_a,
        details: vec![d],
        numbers: std::mem::take(&mut numbers),
        notes: vec![
            "The metric compares each curve's points with every other curve linearly interpolated there, \
             inside its range; its error is the standard deviation of a bootstrap over realizations."
                .into(),
            "Verdicts use ε of Eq. 2 with h₀ = the nominal h (the paper's reading); the other readings are shown."
                .into(),
        ],
    };

    // (b) the sign of −Tr Σ(tall) + Tr Σ(short) at the lowest ε both curves reach.
    let mut d = Detail {
        caption: "−Tr Σ at the lowest common ε (Eq. 2, h₀ = h), taller minus shorter".into(),
        header: [
            "width",
            "heights",
            "ε",
            "−Tr Σ (short)",
            "−Tr Σ (tall)",
            "difference",
            "z",
        ]
        .map(String::from)
        .to_vec(),
        rows: Vec::new(),
    };
    let mut zs = Vec::new();
    for group in &groups {
        for pair in group.windows(2) {
            let c: Vec<Vec<(f64, f64, f64)>> = pair
                .iter()
                .map(|s| sorted(&s.curve(Q::Tr, Axis::EpsNominal, &s.all())))
                .collect();
            let lo = c.iter().map(|p| p[0].0).fold(f64::MIN, f64::max);
            let (Some(a), Some(b)) = (interpolate(&c[0], lo), interpolate(&c[1], lo)) else {
                continue;
            };
            // −Tr Σ: the compressive magnitude the paper plots.
            let diff = -b.0 + a.0;
            let err = (a.1 * a.1 + b.1 * b.1).sqrt();
            zs.push(diff / err);
            numbers.push((format!("delta_mtr L = {}", pair[0].width), diff, err));
            d.rows.push(vec![
                format!("L = {}", pair[0].width),
                format!("{} → {}", pair[0].height, pair[1].height),
                num(lo, 4),
                pm(-a.0, a.1),
                pm(-b.0, b.1),
                pm(diff, err),
                num(diff / err, 1),
            ]);
        }
    }
    let verdict_b = if zs.is_empty() {
        Verdict::NotResolved("the curves do not overlap in ε".into())
    } else if zs.iter().all(|&z| z <= -Z_RESOLVED) {
        Verdict::Reproduced
    } else if zs.iter().any(|&z| z >= Z_RESOLVED) {
        Verdict::NotReproduced
    } else {
        let z = zs.iter().copied().fold(f64::MIN, f64::max);
        Verdict::NotResolved(needs(z, r_min, "difference"))
    };
    let value = d
        .rows
        .iter()
        .map(|r| format!("Δ(−Tr Σ) = {} (z = {})", r[5], r[6]))
        .collect::<Vec<_>>();
    let f4b = Finding {
        id: "F4b",
        section: "V",
        claim: F4B,
        measured: "−Tr Σ(tall) − (−Tr Σ(short)) at the lowest common ε".into(),
        value: value.join("; "),
        verdict: verdict_b,
        details: vec![d],
        numbers: std::mem::take(&mut numbers),
        notes: Vec::new(),
    };
    vec![f4a, f4b]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vertex_of_an_exact_parabola() {
        let f = |x: f64| 0.8 + 0.002 * (x - 7.3) * (x - 7.3);
        let (x, y) = vertex([(6.0, f(6.0)), (8.0, f(8.0)), (11.0, f(11.0))]);
        assert!((x - 7.3).abs() < 1e-9 && (y - 0.8).abs() < 1e-12, "{x} {y}");
    }

    #[test]
    fn identical_curves_have_zero_metric() {
        let c = Curve {
            x: vec![1.0, 2.0, 3.0],
            y: vec![0.8, 0.81, 0.83],
            se: vec![0.001; 3],
        };
        assert_eq!(collapse_metric(&[c.clone(), c]).chi2, 0.0);
    }
}
