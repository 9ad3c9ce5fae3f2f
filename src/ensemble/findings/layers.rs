//! Findings about the layer of analysis: F5 (Sec. III C) Σyy is small against Σxx and Σzz; F7 (Sec. III D)
//! means converge for layers ≥ 3 d thick while fluctuations need thicker ones; F8 (Sec. III D) a flat
//! layer gives inconsistent results where the surface-following one does not.

use super::stats::{ALPHA, Chi2, mean_se};
use super::width::across_chi2;
use super::{Detail, Finding, Q, System, Verdict, group_by, num, pm};

const F5: &str = "Σyy (normal to the cell plane) is at least ten times smaller than Σxx and Σzz (Sec. III C)";

/// F5: the ratio Σyy / min(|Σxx|, |Σzz|) per system, over the ramp.
pub fn f5_syy(systems: &[System]) -> Vec<Finding> {
    if systems.is_empty() {
        return vec![Finding::unresolved("F5", "III C", F5, "no systems".into())];
    }
    let mut d = Detail {
        caption:
            "Σyy against the in-plane diagonal components (layer means; range over the ramp, error: standard \
                  error over realizations of the per-realization ratio)"
                .into(),
        header: ["system", "Σyy/Σxx", "Σyy/Σzz", "largest Σyy / min(Σxx, Σzz)"]
            .map(String::from)
            .to_vec(),
        rows: Vec::new(),
    };
    let mut worst = (f64::MIN, 0.0);
    let mut numbers = Vec::new();
    for s in systems {
        let ratio = |k: usize, r: usize, den: Q| s.value(r, k, Q::Syy) / s.value(r, k, den);
        let (mut xs, mut zs) = (Vec::new(), Vec::new());
        let mut largest = (f64::MIN, 0.0);
        for k in 0..s.gammas.len() {
            let per = |den: Q| mean_se(&(0..s.r()).map(|r| ratio(k, r, den)).collect::<Vec<_>>());
            let (x, z) = (per(Q::Sxx), per(Q::Szz));
            xs.push(x.0);
            zs.push(z.0);
            let big = if x.0 > z.0 { x } else { z };
            if big.0 > largest.0 {
                largest = big;
            }
        }
        let range = |v: &[f64]| {
            let lo = v.iter().copied().fold(f64::MAX, f64::min);
            let hi = v.iter().copied().fold(f64::MIN, f64::max);
            format!("{}–{}", num(lo, 3), num(hi, 3))
        };
        if largest.0 > worst.0 {
            worst = largest;
        }
        numbers.push((format!("syy ratio {}", s.name()), largest.0, largest.1));
        d.rows
            .push(vec![s.name(), range(&xs), range(&zs), pm(largest.0, largest.1)]);
    }
    let verdict = if worst.0 + 2.0 * worst.1 <= 0.1 {
        Verdict::Reproduced
    } else if worst.0 - 2.0 * worst.1 > 0.1 {
        Verdict::NotReproduced
    } else {
        Verdict::NotResolved("the largest ratio is within two standard errors of 0.1".into())
    };
    vec![Finding {
        id: "F5",
        section: "III C",
        claim: F5,
        measured: "Σyy / min(|Σxx|, |Σzz|) of the layer, largest over systems and Γ".into(),
        value: format!("{} (1/{:.0})", pm(worst.0, worst.1), 1.0 / worst.0),
        verdict,
        details: vec![d],
        numbers: std::mem::take(&mut numbers),
        notes: vec!["All three components are compressive (negative), so the ratios are positive.".into()],
    }]
}

/// Paired differences of `q` between two layers of the same runs: χ² over systems and Γ of the mean over
/// realizations of (a − b) against its standard error, and the mean difference.
fn paired(a: &[System], b: &[System], q: Q) -> (Chi2, f64) {
    let mut terms = Vec::new();
    for s in a {
        let Some(t) = b
            .iter()
            .find(|t| t.width == s.width && t.height == s.height && t.realizations == s.realizations)
        else {
            continue;
        };
        for k in 0..s.gammas.len().min(t.gammas.len()) {
            let d: Vec<f64> = (0..s.r()).map(|r| s.value(r, k, q) - t.value(r, k, q)).collect();
            let (m, se) = mean_se(&d);
            terms.push((m, se, s.r() as f64 - 1.0));
        }
    }
    let mean = mean_se(&terms.iter().map(|t| t.0).collect::<Vec<_>>()).0;
    (Chi2::of_t(terms), mean)
}

/// The mean over systems and Γ of a ratio of `q` between two layers.
fn mean_ratio(a: &[System], b: &[System], q: Q) -> f64 {
    let mut v = Vec::new();
    for s in a {
        if let Some(t) = b.iter().find(|t| t.width == s.width && t.height == s.height) {
            for k in 0..s.gammas.len().min(t.gammas.len()) {
                v.push(s.stat(q, k, &s.all()).0 / t.stat(q, k, &t.all()).0);
            }
        }
    }
    mean_se(&v).0
}

const F7: &str = "Measured properties converge for layers thicker than 3 d; the fluctuations Δφ, ΔΣ need thicker \
                  layers (15 d) to converge (Secs. III D, IV C)";

/// F7: φ_conf and Δφ√N_a against the layer thickness, each T paired with the next (same runs, same taps).
pub fn f7_thickness(sweep: &[(f64, Vec<System>)]) -> Vec<Finding> {
    if sweep.len() < 3 {
        return vec![Finding::unresolved(
            "F7",
            "III D",
            F7,
            "needs the thickness sweep (layers of T = 1 … 15 at one depth)".into(),
        )];
    }
    let mut d = Detail {
        caption: "Each thickness against the next (paired per realization over systems and Γ)".into(),
        header: [
            "T → T'",
            "φ: mean difference",
            "φ: χ²/dof",
            "φ: p",
            "Δφ√N_a: ratio",
            "Δφ√N_a: χ²/dof",
            "Δφ√N_a: p",
        ]
        .map(String::from)
        .to_vec(),
        rows: Vec::new(),
    };
    let mut means_converge_from = None;
    let mut numbers = Vec::new();
    let mut fluct_last = None;
    for w in sweep.windows(2) {
        let ((ta, a), (tb, b)) = (&w[0], &w[1]);
        let (cp, mp) = paired(a, b, Q::Phi);
        let (cf, _) = paired(a, b, Q::DPhiScaled);
        let ratio = mean_ratio(a, b, Q::DPhiScaled);
        d.rows.push(vec![
            format!("{ta} → {tb}"),
            num(mp, 5),
            format!("{:.1}/{}", cp.chi2, cp.dof),
            super::stats::fmt_p(cp.p),
            num(ratio, 3),
            format!("{:.1}/{}", cf.chi2, cf.dof),
            super::stats::fmt_p(cf.p),
        ]);
        numbers.push((format!("p phi T = {ta} vs {tb}"), cp.p, f64::NAN));
        numbers.push((format!("p dphi_sqrt_na T = {ta} vs {tb}"), cf.p, f64::NAN));
        if cp.p >= ALPHA {
            means_converge_from.get_or_insert(*ta);
        } else {
            means_converge_from = None;
        }
        fluct_last = Some((*ta, *tb, cf.p));
    }
    let (t8, t15, p_fluct) = fluct_last.expect("a pair");
    let verdict = match means_converge_from {
        Some(t) if t <= 3.0 && p_fluct < ALPHA => Verdict::Reproduced,
        Some(t) if t <= 3.0 => Verdict::NotResolved(format!(
            "φ converges from 3 d, but Δφ√N_a at {t8} d and {t15} d agree within errors: the need for 15 d is not \
             resolved"
        )),
        Some(t) if t > 3.0 => Verdict::NotReproduced,
        _ => Verdict::NotReproduced,
    };
    vec![Finding {
        id: "F7",
        section: "III D",
        claim: F7,
        measured: "φ_conf and Δφ√N_a against the layer thickness T at a fixed depth".into(),
        value: match means_converge_from {
            Some(t) => format!("φ converges from T = {t} d; Δφ√N_a({t8} d) vs ({t15} d): p = {}", super::stats::fmt_p(p_fluct)),
            None => format!("φ still changes between the two thickest layers; Δφ√N_a p = {}", super::stats::fmt_p(p_fluct)),
        },
        verdict,
        details: vec![d],
        numbers: std::mem::take(&mut numbers),
        notes: vec![
            "\"Converges from T\": every pair from T on agrees (χ² p ≥ 0.05). Layers of one depth are nested, so \
             each pair is compared per realization (paired), which removes their common part."
                .into(),
        ],
    }]
}

const F8: &str = "A flat (horizontal) layer gives inconsistent results where the free surface is modulated; a \
                  layer that follows the surface does not (Sec. III D)";

/// F8: the surface-following layer against the flat one at the same depth and thickness.
pub fn f8_flat(follow: &[System], flat: &[System], roughness: &[(f64, f64, f64)]) -> Vec<Finding> {
    if flat.is_empty() {
        return vec![Finding::unresolved(
            "F8",
            "III D",
            F8,
            "needs the flat layer (`tapas layer --flat`)".into(),
        )];
    }
    let mut d = Detail {
        caption: "Across widths at one height, at equal Γ: χ² of one common value, following vs flat layer"
            .into(),
        header: [
            "height",
            "widths",
            "quantity",
            "following: χ²/dof (p)",
            "flat: χ²/dof (p)",
        ]
        .map(String::from)
        .to_vec(),
        rows: Vec::new(),
    };
    let (mut inconsistent_flat, mut inconsistent_follow) = (false, false);
    let mut numbers = Vec::new();
    for (gf, gl) in group_by(follow, true).iter().zip(group_by(flat, true).iter()) {
        if gf.len() < 2 || gl.len() != gf.len() {
            continue;
        }
        // Without the narrowest width when there are three or more, as in F3 (narrow cells differ anyway).
        let skip = usize::from(gf.len() >= 3);
        let (gf, gl) = (&gf[skip..], &gl[skip..]);
        for q in [Q::Phi, Q::Tr] {
            let (cf, _) = across_chi2(gf, q);
            let (cl, _) = across_chi2(gl, q);
            numbers.push((
                format!("p following {} h = {}", q.symbol(), gf[0].height),
                cf.p,
                f64::NAN,
            ));
            numbers.push((
                format!("p flat {} h = {}", q.symbol(), gf[0].height),
                cl.p,
                f64::NAN,
            ));
            inconsistent_follow |= cf.p < ALPHA;
            inconsistent_flat |= cl.p < ALPHA;
            d.rows.push(vec![
                format!("h = {}", gf[0].height),
                gf.iter()
                    .map(|s| s.width.to_string())
                    .collect::<Vec<_>>()
                    .join(", "),
                q.symbol().into(),
                format!("{:.1}/{} ({})", cf.chi2, cf.dof, super::stats::fmt_p(cf.p)),
                format!("{:.1}/{} ({})", cl.chi2, cl.dof, super::stats::fmt_p(cl.p)),
            ]);
        }
    }
    let mut e = Detail {
        caption: "Per system: flat minus following layer (paired per realization), and the surface roughness"
            .into(),
        header: [
            "system",
            "roughness (d)",
            "Δφ (flat − following)",
            "Δ(−Tr Σ)",
            "spread of Tr Σ over realizations, flat / following",
        ]
        .map(String::from)
        .to_vec(),
        rows: Vec::new(),
    };
    for s in follow {
        let Some(t) = flat.iter().find(|t| t.width == s.width && t.height == s.height) else {
            continue;
        };
        let diff = |q: Q| {
            let per: Vec<(f64, f64)> = (0..s.gammas.len())
                .map(|k| {
                    mean_se(
                        &(0..s.r())
                            .map(|r| t.value(r, k, q) - s.value(r, k, q))
                            .collect::<Vec<_>>(),
                    )
                })
                .collect();
            let m = mean_se(&per.iter().map(|p| p.0).collect::<Vec<_>>()).0;
            let se = (per.iter().map(|p| p.1 * p.1).sum::<f64>()).sqrt() / per.len() as f64;
            (m, se)
        };
        let sd_ratio = {
            let v: Vec<f64> = (0..s.gammas.len())
                .map(|k| {
                    let sd = |x: &System| x.stat(Q::Tr, k, &x.all()).1;
                    sd(t) / sd(s)
                })
                .collect();
            mean_se(&v).0
        };
        let rough = roughness
            .iter()
            .find(|r| r.0 == s.width && r.1 == s.height)
            .map_or(f64::NAN, |r| r.2);
        let (dp, dt) = (diff(Q::Phi), diff(Q::Tr));
        e.rows.push(vec![
            s.name(),
            num(rough, 2),
            pm(dp.0, dp.1),
            pm(-dt.0, dt.1),
            num(sd_ratio, 2),
        ]);
    }
    let verdict = match (inconsistent_flat, inconsistent_follow) {
        (true, false) => Verdict::Reproduced,
        (_, true) => Verdict::NotResolved(
            "the following layer itself differs across these widths (see F2), so the comparison does not isolate \
             the layer's shape"
                .into(),
        ),
        (false, false) => Verdict::NotResolved(
            "both layers agree across widths within errors: the surface modulations at these widths are too small \
             for the flat layer to stray (roughness in the table); wider cells or more realizations"
                .into(),
        ),
    };
    vec![Finding {
        id: "F8",
        section: "III D",
        claim: F8,
        measured: "agreement across widths of φ and Tr Σ, surface-following against flat layer".into(),
        value: format!(
            "across widths: following layer {}, flat layer {}",
            if inconsistent_follow {
                "inconsistent"
            } else {
                "consistent"
            },
            if inconsistent_flat {
                "inconsistent"
            } else {
                "consistent"
            }
        ),
        verdict,
        details: vec![d, e],
        numbers: std::mem::take(&mut numbers),
        notes: vec![
            "The flat layer holds the grains whose depth below the configuration's mean surface height is in \
             [D, D + T] (`tapas layer --flat`); the following layer measures depth from the local surface."
                .into(),
        ],
    }]
}
