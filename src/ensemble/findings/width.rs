//! F2 (Secs. IV A, VI): φ and Tr Σ do not depend on the width for L ≳ 50 d; F3 (Sec. IV C): fluctuations
//! scaled by √N_a collapse across widths while the unscaled ones do not.

use super::stats::{ALPHA, Chi2, mean_se, welch_dof};
use super::{Detail, Finding, Q, System, Verdict, group_by, num};

/// The difference of `q` between two systems at each ramp position with the same Γ: (a − b, its
/// standard error, Welch's degrees of freedom).
fn common_gamma_differences(a: &System, b: &System, q: Q) -> Vec<(f64, f64, f64)> {
    (0..a.gammas.len())
        .filter_map(|k| {
            let j = b.gammas.iter().position(|&g| g == a.gammas[k])?;
            let (ma, sa) = a.stat(q, k, &a.all());
            let (mb, sb) = b.stat(q, j, &b.all());
            Some((
                ma - mb,
                (sa * sa + sb * sb).sqrt(),
                welch_dof(sa, a.r(), sb, b.r()),
            ))
        })
        .collect()
}

/// χ² of the difference of `q` between two systems over the ramp positions with the same Γ.
fn pair_chi2(a: &System, b: &System, q: Q) -> Chi2 {
    Chi2::of_t(common_gamma_differences(a, b, q))
}

/// The smallest difference the pair resolves at two standard errors, as the mean over Γ of 2 σ_diff.
fn resolution(a: &System, b: &System, q: Q) -> f64 {
    let v: Vec<f64> = common_gamma_differences(a, b, q)
        .iter()
        .map(|&(_, sigma, _)| 2.0 * sigma)
        .collect();
    mean_se(&v).0
}

const F2: &str =
    "φ and Tr Σ do not depend on the cell width for L ≳ 50 d at a given height (Figs. 3b–c, 4b–c; Sec. VI)";

/// F2 of the report.
pub fn f2_width(systems: &[System]) -> Vec<Finding> {
    let groups: Vec<Vec<&System>> = group_by(systems, true)
        .into_iter()
        .filter(|g| g.len() >= 2)
        .collect();
    if groups.is_empty() {
        return vec![Finding::unresolved(
            "F2",
            "IV A",
            F2,
            "needs two widths at one height".into(),
        )];
    }
    let mut d = Detail {
        caption:
            "Successive widths at one height: the difference over the ramp as χ² against the standard errors"
                .into(),
        header: [
            "height",
            "widths",
            "φ: √(χ²/dof)",
            "φ: p",
            "φ: 2σ resolution",
            "Tr Σ: √(χ²/dof)",
            "Tr Σ: p",
            "Tr Σ: 2σ resolution",
        ]
        .map(String::from)
        .to_vec(),
        rows: Vec::new(),
    };
    let mut values = Vec::new();
    let mut verdicts = Vec::new();
    let mut numbers = Vec::new();
    for g in &groups {
        // Pairs of successive widths; agreement from the widest pair down.
        let pairs: Vec<(&System, &System, Chi2, Chi2)> = g
            .windows(2)
            .map(|p| {
                (
                    p[0],
                    p[1],
                    pair_chi2(p[0], p[1], Q::Phi),
                    pair_chi2(p[0], p[1], Q::Tr),
                )
            })
            .collect();
        for (a, b, cp, ct) in &pairs {
            let name = format!("h = {} L = {} vs {}", a.height, a.width, b.width);
            numbers.push((format!("p phi {name}"), cp.p, f64::NAN));
            numbers.push((format!("p tr {name}"), ct.p, f64::NAN));
            d.rows.push(vec![
                format!("h = {}", a.height),
                format!("{} vs {}", a.width, b.width),
                num(cp.rms_z(), 2),
                super::stats::fmt_p(cp.p),
                num(resolution(a, b, Q::Phi), 4),
                num(ct.rms_z(), 2),
                super::stats::fmt_p(ct.p),
                num(resolution(a, b, Q::Tr), 2),
            ]);
        }
        let agree = |c: &(&System, &System, Chi2, Chi2)| c.2.p >= ALPHA && c.3.p >= ALPHA;
        let mut above = None;
        for c in pairs.iter().rev() {
            if agree(c) {
                above = Some(c.0.width);
            } else {
                break;
            }
        }
        let widest = pairs.last().expect("a pair");
        let narrow_differs = pairs.iter().any(|c| !agree(c));
        values.push(match above {
            Some(w) => format!("h = {}: widths agree from L = {w} up", g[0].height),
            None => format!("h = {}: the widest pair differs", g[0].height),
        });
        verdicts.push(if !agree(widest) {
            Verdict::NotReproduced
        } else if narrow_differs || widest.0.width >= 45.0 {
            Verdict::Reproduced
        } else {
            Verdict::NotResolved(
                "all widths agree within the errors: to see the width effect and the L ≳ 50 d bound, two \
                 widths ≥ 50 d and more realizations (resolution in the table)"
                    .into(),
            )
        });
    }
    let verdict = if verdicts.contains(&Verdict::NotReproduced) {
        Verdict::NotReproduced
    } else if verdicts.iter().all(|v| *v == Verdict::Reproduced) {
        Verdict::Reproduced
    } else {
        verdicts
            .into_iter()
            .find(|v| matches!(v, Verdict::NotResolved(_)))
            .expect("one unresolved")
    };
    vec![Finding {
        id: "F2",
        section: "IV A, VI",
        claim: F2,
        measured: "difference of φ(Γ) and Tr Σ(Γ) between successive widths at one height, in units of its error".into(),
        value: values.join("; "),
        verdict,
        details: vec![d],
        numbers: std::mem::take(&mut numbers),
        notes: vec![
            "Two widths agree when both the φ and the Tr Σ χ² tests give p ≥ 0.05; reproduced when the widest \
             pair agrees and either a narrower pair differs or the widest pair is at L ≥ 45 d."
                .into(),
        ],
    }]
}

/// χ² of the deviations of `q` from the error-weighted mean across `systems` at each Γ they share.
pub(super) fn across_chi2(systems: &[&System], q: Q) -> (Chi2, f64) {
    let first = systems[0];
    let (mut terms, mut spreads) = (Vec::new(), Vec::new());
    for k in 0..first.gammas.len() {
        let at: Vec<(f64, f64, f64)> = systems
            .iter()
            .filter_map(|s| {
                let j = s.gammas.iter().position(|&g| g == first.gammas[k])?;
                let (m, se) = s.stat(q, j, &s.all());
                Some((m, se, s.r() as f64 - 1.0))
            })
            .filter(|(_, se, _)| se.is_finite() && *se > 0.0)
            .collect();
        if at.len() < 2 {
            continue;
        }
        let wsum: f64 = at.iter().map(|(_, s, _)| 1.0 / (s * s)).sum();
        let mean: f64 = at.iter().map(|(m, s, _)| m / (s * s)).sum::<f64>() / wsum;
        // n − 1 degrees of freedom per Γ: drop one term's worth by scaling (exact for equal errors).
        let n = at.len() as f64;
        let scale = ((n - 1.0) / n).sqrt();
        for (m, s, nu) in &at {
            terms.push(((m - mean) * scale, *s, *nu));
        }
        let max = at.iter().map(|v| v.0).fold(f64::MIN, f64::max);
        let min = at.iter().map(|v| v.0).fold(f64::MAX, f64::min);
        let mean_err = at.iter().map(|v| v.1).sum::<f64>() / n;
        spreads.push((max - min) / mean_err);
    }
    (Chi2::of_t(terms), mean_se(&spreads).0)
}

const F3: &str = "Δφ√N_a and ΔTrΣ√N_a collapse across widths (for wide enough cells) while Δφ and ΔTrΣ do not \
                  (Fig. 5b–c, f–g; 15 d layer)";

/// F3 of the report, on the systems of the fluctuation layer.
pub fn f3_scaling(systems: &[System]) -> Vec<Finding> {
    let groups: Vec<Vec<&System>> = group_by(systems, true)
        .into_iter()
        .filter(|g| g.len() >= 2)
        .collect();
    if groups.is_empty() {
        return vec![Finding::unresolved(
            "F3",
            "IV C",
            F3,
            "needs two widths at one height".into(),
        )];
    }
    let mut d = Detail {
        caption:
            "Across widths at one height and equal Γ: spread (max − min over widths) in units of the mean \
                  standard error, and the χ² test of one common value"
                .into(),
        header: [
            "height",
            "widths",
            "quantity",
            "spread / σ",
            "χ²/dof",
            "p",
            "collapses",
        ]
        .map(String::from)
        .to_vec(),
        rows: Vec::new(),
    };
    let mut verdicts = Vec::new();
    let mut values = Vec::new();
    let mut numbers = Vec::new();
    for g in &groups {
        // All widths, then without the narrowest (the paper leaves narrow cells out of Fig. 5b–c).
        let mut sets = vec![g.clone()];
        if g.len() >= 3 {
            sets.push(g[1..].to_vec());
        }
        for set in &sets {
            let widths = set
                .iter()
                .map(|s| s.width.to_string())
                .collect::<Vec<_>>()
                .join(", ");
            let mut collapses = std::collections::BTreeMap::new();
            for q in [Q::DPhi, Q::DPhiScaled, Q::DTr, Q::DTrScaled] {
                let (c, spread) = across_chi2(set, q);
                let ok = c.p >= ALPHA;
                collapses.insert(q.symbol(), ok);
                numbers.push((
                    format!("p {} h = {} L = {widths}", q.symbol(), set[0].height),
                    c.p,
                    f64::NAN,
                ));
                d.rows.push(vec![
                    format!("h = {}", set[0].height),
                    widths.clone(),
                    q.symbol().into(),
                    num(spread, 2),
                    format!("{:.1}/{}", c.chi2, c.dof),
                    super::stats::fmt_p(c.p),
                    if ok { "yes" } else { "no" }.into(),
                ]);
            }
            let scaled = collapses["Δφ√N_a"] && collapses["ΔTrΣ√N_a"];
            let unscaled = collapses["Δφ"] || collapses["ΔTrΣ"];
            values.push(format!(
                "h = {}, L = {widths}: scaled {}, unscaled {}",
                set[0].height,
                if scaled { "collapse" } else { "do not collapse" },
                if unscaled { "collapse (in part)" } else { "do not" }
            ));
            verdicts.push((scaled, unscaled));
        }
    }
    // The verdict on the widest set of each height (the last one listed per group).
    let (scaled, unscaled) = *verdicts.last().expect("a set");
    let verdict = match (scaled, unscaled) {
        (true, false) => Verdict::Reproduced,
        (false, _) => Verdict::NotReproduced,
        (true, true) => Verdict::NotResolved(
            "the unscaled fluctuations also agree within errors: more realizations or a wider span of widths"
                .into(),
        ),
    };
    vec![Finding {
        id: "F3",
        section: "IV C",
        claim: F3,
        measured: "agreement across widths of Δq and Δq√N_a at equal Γ (χ² of one common value)".into(),
        value: values.join("; "),
        verdict,
        details: vec![d],
        numbers: std::mem::take(&mut numbers),
        notes: vec![
            "Fluctuations from the fluctuation layer (the paper: 10 d below the surface, 15 d thick). The verdict \
             is taken on the last set listed (without the narrowest width when there are three or more)."
                .into(),
        ],
    }]
}
