//! F1 (Sec. IV A): φ(Γ) is non-monotonic and its minimum moves to larger Γ for taller columns.

use super::rules::LEVEL;
use super::stats::{Z_RESOLVED, bootstrap_indices, needs, quantile, realizations_needed, std_dev};
use super::{Axis, Detail, Finding, Q, System, Verdict, group_by, num, pm};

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
    /// Γ_min of each bootstrap resample (for percentile intervals of differences).
    boot_gamma: Vec<f64>,
    /// Every consecutive step of φ(Γ) resolved (≥ 2σ) and of one sign: a monotonic curve.
    monotonic: bool,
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
    let steps: Vec<f64> = (1..c.y.len())
        .map(|j| (c.y[j] - c.y[j - 1]) / (c.se[j].powi(2) + c.se[j - 1].powi(2)).sqrt())
        .collect();
    let monotonic = steps.len() >= 2
        && (steps.iter().all(|&z| z >= Z_RESOLVED) || steps.iter().all(|&z| z <= -Z_RESOLVED));
    Minimum {
        boot_gamma: gs.clone(),
        monotonic,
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
            format!("{}–{}", num(gmin, 2), num(gmax, 2)),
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
    let monotonic: Vec<String> = systems
        .iter()
        .zip(&mins)
        .filter(|(_, m)| m.monotonic)
        .map(|(s, _)| s.name())
        .collect();
    let verdict_a = if resolved == n {
        Verdict::Reproduced
    } else if !monotonic.is_empty() {
        Verdict::NotReproduced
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
        notes: vec![
            format!(
                "Γ_min and φ_min errors: standard deviation of {BOOTSTRAP} bootstrap resamples of the realizations."
            ),
            "Reproduced when every system has its lowest stationary point inside the ramp with both sides higher \
             by ≥ 2 standard errors; not reproduced when some system's φ(Γ) is monotonic with every step resolved \
             (≥ 2σ); otherwise not resolved."
                .into(),
        ],
    };

    let mut d = Detail {
        caption: "Γ_min of the taller minus the shorter column at each width".into(),
        header: [
            "width",
            "heights",
            "Γ_min (short → tall)",
            "ΔΓ_min",
            "z",
            "95 % interval",
        ]
        .map(String::from)
        .to_vec(),
        rows: Vec::new(),
    };
    let mut zs = Vec::new();
    let mut intervals: Vec<(f64, f64)> = Vec::new();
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
            let boots: Vec<f64> = a
                .boot_gamma
                .iter()
                .zip(&b.boot_gamma)
                .map(|(x, y)| y - x)
                .collect();
            let (lo, hi) = if a.interior && b.interior {
                (quantile(&boots, 0.5 * LEVEL), quantile(&boots, 1.0 - 0.5 * LEVEL))
            } else {
                (f64::NAN, f64::NAN)
            };
            let z = if a.interior && b.interior {
                diff / err
            } else {
                f64::NAN
            };
            intervals.push((lo, hi));
            r_min = r_min.min(pair[0].r().min(pair[1].r()));
            zs.push(z);
            numbers.push((format!("delta_gamma_min L = {}", pair[0].width), diff, err));
            d.rows.push(vec![
                format!("L = {}", pair[0].width),
                format!("{} → {}", pair[0].height, pair[1].height),
                format!("{} → {}", num(a.gamma.0, 2), num(b.gamma.0, 2)),
                pm(diff, err),
                num(z, 1),
                format!("[{}, {}]", num(lo, 2), num(hi, 2)),
            ]);
        }
    }
    let verdict_b = if zs.is_empty() {
        Verdict::NotResolved("needs two heights at one width".into())
    } else if zs.iter().any(|z| z.is_nan()) {
        Verdict::NotResolved("a minimum ends the stationary ramp: extend the ramp".into())
    } else if intervals.iter().all(|&(lo, _)| lo > 0.0) {
        Verdict::Reproduced
    } else if intervals.iter().any(|&(_, hi)| hi < 0.0) {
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
        notes: vec![
            "Reproduced when the 95 % percentile bootstrap interval of ΔΓ_min lies above 0 at every width; not \
             reproduced when it lies below 0 at one; otherwise not resolved."
                .into(),
        ],
    };
    vec![f1a, f1b]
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

    /// A system whose φ at ramp position k is `phi(k)` plus a realization offset of ±`spread`.
    fn system(height: f64, phi: impl Fn(usize) -> f64, spread: f64) -> System {
        let g = [14.0, 10.0, 7.0, 5.0, 3.5];
        crate::ensemble::findings::curves::synthetic(27.3, height, &g, &[1.0; 5], 4, |q, i, k| match q {
            Q::Phi => phi(k) + spread * (i as f64 - 1.5),
            _ => 1.0,
        })
    }

    #[test]
    fn the_minimum_reaches_each_outcome() {
        let v = |s: Vec<System>| f1_minimum(&s);
        // A V with its tip inside the ramp, and a taller column whose tip is at larger Γ.
        let f = v(vec![
            system(20.0, |k| 0.80 + 0.01 * (k as f64 - 3.0).abs(), 0.0002),
            system(40.0, |k| 0.80 + 0.01 * (k as f64 - 2.0).abs(), 0.0002),
        ]);
        assert_eq!(f[0].verdict, Verdict::Reproduced);
        assert_eq!(f[1].verdict, Verdict::Reproduced);
        // Tips the other way round: Γ_min falls with height.
        let f = v(vec![
            system(20.0, |k| 0.80 + 0.01 * (k as f64 - 2.0).abs(), 0.0002),
            system(40.0, |k| 0.80 + 0.01 * (k as f64 - 3.0).abs(), 0.0002),
        ]);
        assert_eq!(f[1].verdict, Verdict::NotReproduced);
        // Monotonic with every step resolved: not non-monotonic.
        let f = v(vec![system(20.0, |k| 0.80 + 0.01 * k as f64, 0.0002)]);
        assert_eq!(f[0].verdict, Verdict::NotReproduced);
        // A shallow tip lost in the realization scatter: neither.
        let f = v(vec![system(
            20.0,
            |k| 0.80 + 0.0005 * (k as f64 - 2.0).abs(),
            0.004,
        )]);
        assert!(
            matches!(f[0].verdict, Verdict::NotResolved(_)),
            "{:?}",
            f[0].verdict
        );
    }
}
