//! Findings about the layer of analysis: F5 (Sec. III C) Σyy is small against Σxx and Σzz; F7 (Sec. III D)
//! means converge for layers ≥ 3 d thick while fluctuations need thicker ones; F8 (Sec. III D) a flat
//! layer gives inconsistent results where the surface-following one does not.

use super::stats::{ALPHA, mean_se};
use super::width::across_chi2;
use super::{Detail, Finding, Q, System, Verdict, group_by, num, pm};

const F5: &str =
    "Σyy (normal to the cell plane) is about one order of magnitude smaller than Σxx and Σzz (Sec. III C)";

/// F5: Σyy / Σxx and Σyy / Σzz per system: ratios of the layer means over all realizations and Γ of the
/// ramp (error: standard error over realizations of each realization's ratio).
pub fn f5_syy(systems: &[System]) -> Vec<Finding> {
    if systems.is_empty() {
        return vec![Finding::unresolved("F5", "III C", F5, "no systems".into())];
    }
    let mut d = Detail {
        caption: "Σyy against the in-plane diagonal components: ratio of the layer means over the ramp (range over Γ \
                  in brackets)"
            .into(),
        header: ["system", "Σyy/Σxx", "Σyy/Σzz", "range of Σyy/Σxx over Γ"].map(String::from).to_vec(),
        rows: Vec::new(),
    };
    let mut numbers = Vec::new();
    let mut all = Vec::new();
    for s in systems {
        let over_ramp = |r: usize, q: Q| (0..s.gammas.len()).map(|k| s.value(r, k, q)).sum::<f64>();
        let ratio = |den: Q| {
            mean_se(
                &(0..s.r())
                    .map(|r| over_ramp(r, Q::Syy) / over_ramp(r, den))
                    .collect::<Vec<_>>(),
            )
        };
        let (x, z) = (ratio(Q::Sxx), ratio(Q::Szz));
        let per_gamma: Vec<f64> = (0..s.gammas.len())
            .map(|k| s.stat(Q::Syy, k, &s.all()).0 / s.stat(Q::Sxx, k, &s.all()).0)
            .collect();
        let lo = per_gamma.iter().copied().fold(f64::MAX, f64::min);
        let hi = per_gamma.iter().copied().fold(f64::MIN, f64::max);
        numbers.push((format!("syy/sxx {}", s.name()), x.0, x.1));
        numbers.push((format!("syy/szz {}", s.name()), z.0, z.1));
        all.extend([x, z]);
        d.rows.push(vec![
            s.name(),
            pm(x.0, x.1),
            pm(z.0, z.1),
            format!("{}–{}", num(lo, 3), num(hi, 3)),
        ]);
    }
    // One order of magnitude: every ratio between 1/20 and 1/5 (10× within a factor of 2), at two standard
    // errors; outside that band at two standard errors is a contradiction.
    let inside = all.iter().all(|(m, e)| m - 2.0 * e >= 0.05 && m + 2.0 * e <= 0.2);
    let outside = all.iter().any(|(m, e)| m + 2.0 * e < 0.05 || m - 2.0 * e > 0.2);
    let verdict = if inside {
        Verdict::Reproduced
    } else if outside {
        Verdict::NotReproduced
    } else {
        Verdict::NotResolved("a ratio's two-standard-error range crosses 1/20 or 1/5".into())
    };
    let lo = all.iter().map(|a| a.0).fold(f64::MAX, f64::min);
    let hi = all.iter().map(|a| a.0).fold(f64::MIN, f64::max);
    vec![Finding {
        id: "F5",
        section: "III C",
        claim: F5,
        measured: "Σyy / Σxx and Σyy / Σzz of the layer means, per system".into(),
        value: format!("{}–{} (Σyy {:.0}–{:.0}× smaller)", num(lo, 3), num(hi, 3), 1.0 / hi, 1.0 / lo),
        verdict,
        details: vec![d],
        numbers: std::mem::take(&mut numbers),
        notes: vec![
            "All three components are compressive (negative), so the ratios are positive. Reproduced when every \
             ratio lies within a factor of 2 of 1/10 (1/20 to 1/5) at two standard errors."
                .into(),
        ],
    }]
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

/// Between two layers of the same runs: the mean over systems and Γ of |mean over realizations of
/// (a − b)|, and the least shift that counts: the larger of the mean standard error of `q` in layer `b`
/// (the error bar of its figure) and two standard errors of the paired shift (its noise).
fn shift_and_error(a: &[System], b: &[System], q: Q) -> (f64, f64) {
    let (mut shift, mut err, mut noise) = (Vec::new(), Vec::new(), Vec::new());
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
            shift.push(m.abs());
            noise.push(2.0 * se);
            err.push(t.stat(q, k, &t.all()).1);
        }
    }
    (mean_se(&shift).0, mean_se(&err).0.max(mean_se(&noise).0))
}

/// F7: φ_conf and Δφ√N_a against the layer thickness, each T against the next (same runs, same taps): a
/// quantity has converged from T on when every later step moves it by less than its error bar.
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
        caption: "Each thickness against the next: mean |shift| over systems and Γ (paired per realization) \
                  against the least shift that counts (the error bar of the thicker layer, or two standard errors \
                  of the shift if larger)"
            .into(),
        header: ["T → T'", "φ: |shift|", "φ: least", "Δφ√N_a: ratio T/T'", "Δφ√N_a: |shift|", "Δφ√N_a: least"]
            .map(String::from)
            .to_vec(),
        rows: Vec::new(),
    };
    let mut numbers = Vec::new();
    let (mut phi_from, mut fl_from) = (None, None);
    for w in sweep.windows(2) {
        let ((ta, a), (tb, b)) = (&w[0], &w[1]);
        let (sp, ep) = shift_and_error(a, b, Q::Phi);
        let (sf, ef) = shift_and_error(a, b, Q::DPhiScaled);
        numbers.push((format!("phi shift T = {ta} vs {tb}"), sp, ep));
        numbers.push((format!("dphi_sqrt_na shift T = {ta} vs {tb}"), sf, ef));
        d.rows.push(vec![
            format!("{ta} → {tb}"),
            num(sp, 5),
            num(ep, 5),
            num(mean_ratio(a, b, Q::DPhiScaled), 3),
            num(sf, 4),
            num(ef, 4),
        ]);
        phi_from = if sp < ep { phi_from.or(Some(*ta)) } else { None };
        fl_from = if sf < ef { fl_from.or(Some(*ta)) } else { None };
    }
    let last = sweep.last().expect("a sweep").0;
    let name = |f: Option<f64>| f.map_or(format!("not by {last} d"), |t| format!("from T = {t} d"));
    let ratios: Vec<f64> = sweep
        .windows(2)
        .map(|w| mean_ratio(&w[0].1, &w[1].1, Q::DPhiScaled))
        .collect();
    let verdict = match (phi_from, fl_from) {
        (Some(p), Some(f)) if p <= 3.0 && f > 3.0 => Verdict::Reproduced,
        (Some(p), None) if p <= 3.0 => Verdict::Reproduced,
        (Some(p), Some(f)) if p <= 3.0 => Verdict::NotResolved(format!(
            "φ converges from {p} d as the paper says, but Δφ√N_a moves by less than its error bar from {f} d on, \
             so the thicker layer the fluctuations need is not resolved; the ratios T/T' run {}–{}",
            num(ratios.iter().copied().fold(f64::MAX, f64::min), 2),
            num(ratios.iter().copied().fold(f64::MIN, f64::max), 2)
        )),
        (Some(_), _) => Verdict::NotReproduced,
        (None, _) => Verdict::NotResolved(format!(
            "φ still moves by more than its error bar between the two thickest layers (up to {last} d); at a fixed \
             top depth a thicker layer also reaches deeper, where the bed is denser, so a sweep centred on one \
             depth would tell thickness from depth"
        )),
    };
    vec![Finding {
        id: "F7",
        section: "III D",
        claim: F7,
        measured: "φ_conf and Δφ√N_a against the layer thickness T at a fixed depth".into(),
        value: format!("φ converges {}; Δφ√N_a converges {}", name(phi_from), name(fl_from)),
        verdict,
        details: vec![d],
        numbers: std::mem::take(&mut numbers),
        notes: vec![
            "Converged from T: every later thickness step shifts the quantity by less than the error bar of its \
             ensemble value (less than the figures can show) or by less than two standard errors of the shift \
             itself. Layers of one depth are nested, so shifts are taken per realization (paired)."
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
