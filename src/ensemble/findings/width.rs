//! F2 (Secs. IV A, VI): φ and Tr Σ do not depend on the width for L ≳ 50 d; F3 (Sec. IV C): fluctuations
//! scaled by √N_a collapse across widths while the unscaled ones do not.

use super::equivalence::{Difference, differences, equivalence};
use super::rules::{self, Outcome};
use super::stats::{bootstrap_indices, quantile};
use super::{Detail, Finding, Q, System, Verdict, combine, group_by, num};

const F2: &str =
    "φ and Tr Σ do not depend on the cell width for L ≳ 50 d at a given height (Figs. 3b–c, 4b–c; Sec. VI)";

fn outcome_word(o: Outcome) -> &'static str {
    match o {
        Outcome::Inside => "equivalent",
        Outcome::Outside => "differ",
        Outcome::Open => "open",
    }
}

/// F2 of the report: every width against the widest and against its neighbour, by equivalence tests
/// ([`equivalence`]); the verdict is taken on the widest pair.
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
        caption: format!(
            "Each width against the widest and its wider neighbour at one height: largest |difference| over the \
             stationary Γ they share, the largest 90 % bound |d| + t se (equivalent when it is below the margin at \
             every Γ: φ ± {}, Tr Σ ± {} %), and the outcome",
            rules::PHI_MARGIN,
            100.0 * rules::TR_MARGIN
        ),
        header: [
            "height",
            "widths",
            "Γ compared",
            "φ: max |d|",
            "φ: 90 % bound",
            "φ",
            "Tr Σ: max |d|",
            "Tr Σ: 90 % bound",
            "Tr Σ",
        ]
        .map(String::from)
        .to_vec(),
        rows: Vec::new(),
    };
    let mut values = Vec::new();
    let mut verdicts = Vec::new();
    let mut numbers = Vec::new();
    for g in &groups {
        let widest = *g.last().expect("two widths");
        let mut pairs: Vec<(&System, &System)> = g[..g.len() - 1].iter().map(|a| (*a, widest)).collect();
        for w in g.windows(2).take(g.len().saturating_sub(2)) {
            pairs.push((w[0], w[1]));
        }
        let mut decisive = (Outcome::Open, Outcome::Open);
        for (a, b) in &pairs {
            let dp = differences(a, b, Q::Phi);
            let dt = differences(a, b, Q::Tr);
            let (op, bp) = equivalence(&dp);
            let (ot, bt) = equivalence(&dt);
            let max = |v: &[Difference]| v.iter().map(|x| x.d.abs()).fold(f64::NAN, f64::max);
            let name = format!("h = {} L = {} vs {}", a.height, a.width, b.width);
            numbers.push((format!("phi bound {name}"), bp, f64::NAN));
            numbers.push((format!("tr bound {name}"), bt, f64::NAN));
            d.rows.push(vec![
                format!("h = {}", a.height),
                format!("{} vs {}", a.width, b.width),
                dp.len().to_string(),
                num(max(&dp), 4),
                num(bp, 4),
                outcome_word(op).into(),
                num(max(&dt), 2),
                num(bt, 2),
                outcome_word(ot).into(),
            ]);
            if std::ptr::eq(*a, g[g.len() - 2]) && std::ptr::eq(*b, widest) {
                decisive = (op, ot);
            }
        }
        let narrower = g[g.len() - 2].width;
        let both_wide = narrower >= rules::WIDE;
        values.push(format!(
            "h = {}: L = {narrower} vs {}: φ {}, Tr Σ {}",
            g[0].height,
            widest.width,
            outcome_word(decisive.0),
            outcome_word(decisive.1)
        ));
        verdicts.push(match decisive {
            (Outcome::Inside, Outcome::Inside) if widest.width >= rules::WIDE => Verdict::Reproduced,
            (Outcome::Inside, Outcome::Inside) => Verdict::NotResolved(format!(
                "the widths agree, but the widest is below {} d, where the paper's bound starts",
                rules::WIDE
            )),
            (Outcome::Outside, _) | (_, Outcome::Outside) if both_wide => Verdict::NotReproduced,
            (Outcome::Outside, _) | (_, Outcome::Outside) => Verdict::NotResolved(format!(
                "L = {narrower} differs from L = {}; the claim is about widths ≳ 50 d, so two widths ≥ {} d are \
                 needed to contradict it",
                widest.width,
                rules::WIDE
            )),
            _ => Verdict::NotResolved(
                "an interval reaches past the margin: more realizations or configurations per Γ".into(),
            ),
        });
    }
    let verdict = combine(
        verdicts,
        Verdict::NotResolved("needs two widths at one height".into()),
    );
    vec![Finding {
        id: "F2",
        section: "IV A, VI",
        claim: F2,
        measured:
            "equivalence (two one-sided tests at every stationary Γ) of φ(Γ) and Tr Σ(Γ) of the two widest \
                   cells at one height; every width against the widest shown"
                .into(),
        value: values.join("; "),
        verdict,
        details: vec![d],
        numbers: std::mem::take(&mut numbers),
        notes: vec![
            format!(
                "Reproduced when the two widest cells are equivalent in φ and Tr Σ (90 % interval of the difference \
                 inside ±{} in φ and ±{} % in Tr Σ at every Γ) and the widest is ≥ {} d; not reproduced when both are \
                 ≥ {} d and some Γ's 95 % interval (Bonferroni over Γ) lies outside the margin; otherwise not resolved.",
                rules::PHI_MARGIN,
                100.0 * rules::TR_MARGIN,
                rules::WIDE,
                rules::WIDE
            ),
            "Errors: the pooled error of each mean (the larger of the realization error and the error the \
             autocorrelation-corrected within-window scatter predicts), Welch degrees of freedom."
                .into(),
        ],
    }]
}

const F3: &str = "Δφ√N_a and ΔTrΣ√N_a collapse across widths (for wide enough cells) while Δφ and ΔTrΣ do not \
                  (Fig. 5b–c, f–g; 15 d layer)";

/// F3 of the report, on the systems of the fluctuation layer: the exponent β of Δq ∝ N_a^(−β) at one
/// height, fitted with one intercept per Γ ([`fit_beta`]), with a percentile bootstrap interval.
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
        caption: "The exponent β of Δq ∝ N_a^(−β) across widths at one height (one intercept per stationary Γ; \
                  variances pooled over realizations before the square root), with its 95 % percentile bootstrap \
                  interval over realizations: √N_a scaling is β = 0.5, no scaling β = 0"
            .into(),
        header: ["height", "widths", "Γ", "quantity", "β", "95 % interval", "outcome", "decides"]
            .map(String::from)
            .to_vec(),
        rows: Vec::new(),
    };
    let mut outcomes = Vec::new();
    let mut values = Vec::new();
    let mut numbers = Vec::new();
    for (gi, g) in groups.iter().enumerate() {
        let mut sets = vec![(g.clone(), true)];
        if g.len() >= 3 {
            sets.push((g[1..].to_vec(), false));
        }
        for (set, decides) in &sets {
            let widths = set
                .iter()
                .map(|s| s.width.to_string())
                .collect::<Vec<_>>()
                .join(", ");
            for (qi, q) in [Q::DPhi, Q::DTr].into_iter().enumerate() {
                let seed = 7000 + 100 * gi as u64 + 10 * qi as u64 + u64::from(!*decides);
                let b = beta_interval(set, q, seed);
                let o = rules::exponent(b.lo, b.hi, rules::BETA_PAPER, rules::BETA_NONE);
                if *decides {
                    outcomes.push(o);
                    values.push(format!(
                        "h = {}: β({}) = {} [{}, {}]",
                        set[0].height,
                        q.symbol(),
                        num(b.beta, 2),
                        num(b.lo, 2),
                        num(b.hi, 2)
                    ));
                    numbers.push((
                        format!("beta {} h = {}", q.symbol(), set[0].height),
                        b.beta,
                        f64::NAN,
                    ));
                    numbers.push((
                        format!("beta lo {} h = {}", q.symbol(), set[0].height),
                        b.lo,
                        f64::NAN,
                    ));
                    numbers.push((
                        format!("beta hi {} h = {}", q.symbol(), set[0].height),
                        b.hi,
                        f64::NAN,
                    ));
                }
                d.rows.push(vec![
                    format!("h = {}", set[0].height),
                    widths.clone(),
                    b.gammas.to_string(),
                    q.symbol().into(),
                    num(b.beta, 3),
                    format!("[{}, {}]", num(b.lo, 3), num(b.hi, 3)),
                    match o {
                        Outcome::Inside => "holds 0.5, excludes 0",
                        Outcome::Outside => "excludes 0.5",
                        Outcome::Open => "holds both",
                    }
                    .into(),
                    if *decides { "yes" } else { "no" }.into(),
                ]);
            }
        }
    }
    let verdict = if outcomes.contains(&Outcome::Outside) {
        Verdict::NotReproduced
    } else if outcomes.iter().all(|o| *o == Outcome::Inside) {
        Verdict::Reproduced
    } else {
        Verdict::NotResolved(
            "an interval holds both β = 0.5 and β = 0: more realizations or a wider span of widths".into(),
        )
    };
    vec![Finding {
        id: "F3",
        section: "IV C",
        claim: F3,
        measured: "exponent β of Δq ∝ N_a^(−β) across widths (Δφ and ΔTrΣ, fluctuation layer)".into(),
        value: values.join("; "),
        verdict,
        details: vec![d],
        numbers: std::mem::take(&mut numbers),
        notes: vec![
            "Reproduced when both intervals hold β = 0.5 and exclude β = 0; not reproduced when one excludes 0.5. \
             The fit over every width of a height decides; without the narrowest it is shown."
                .into(),
            "Δq per system and Γ: √(mean over realizations of Δq_realiz²), the window variances (n − 1) pooled \
             before the square root; its small-sample bias is the same factor for every width (same K), so it \
             cancels in β."
                .into(),
        ],
    }]
}

/// β with its interval.
struct Beta {
    beta: f64,
    lo: f64,
    hi: f64,
    gammas: usize,
}

/// The least-squares β of ln Δq = c_Γ − β ln N_a over the Γ every system of `set` has, from the
/// realizations `picks[i]` of system i.
fn fit_beta(set: &[&System], picks: &[Vec<usize>], q: Q) -> (f64, usize) {
    let first = set[0];
    let (mut sxy, mut sxx, mut n) = (0.0, 0.0, 0);
    for k in 0..first.gammas.len() {
        let at: Option<Vec<(f64, f64)>> = set
            .iter()
            .zip(picks)
            .map(|(s, p)| {
                let j = s.gammas.iter().position(|&g| g == first.gammas[k])?;
                let var = p.iter().map(|&r| s.value(r, j, q).powi(2)).sum::<f64>() / p.len() as f64;
                let na = p.iter().map(|&r| s.value(r, j, Q::NA)).sum::<f64>() / p.len() as f64;
                Some((na.ln(), 0.5 * var.ln()))
            })
            .collect();
        let Some(at) = at else { continue };
        let xm = at.iter().map(|v| v.0).sum::<f64>() / at.len() as f64;
        let ym = at.iter().map(|v| v.1).sum::<f64>() / at.len() as f64;
        for (x, y) in &at {
            sxy += (x - xm) * (y - ym);
            sxx += (x - xm) * (x - xm);
        }
        n += 1;
    }
    (if sxx > 0.0 { -sxy / sxx } else { f64::NAN }, n)
}

fn beta_interval(set: &[&System], q: Q, seed: u64) -> Beta {
    let all: Vec<Vec<usize>> = set.iter().map(|s| s.all()).collect();
    let (beta, gammas) = fit_beta(set, &all, q);
    let boots: Vec<Vec<Vec<usize>>> = set
        .iter()
        .enumerate()
        .map(|(i, s)| bootstrap_indices(s.r(), rules::BOOTSTRAP, seed * 31 + i as u64))
        .collect();
    let bs: Vec<f64> = (0..rules::BOOTSTRAP)
        .map(|b| {
            let picks: Vec<Vec<usize>> = boots.iter().map(|s| s[b].clone()).collect();
            fit_beta(set, &picks, q).0
        })
        .collect();
    Beta {
        beta,
        lo: quantile(&bs, 0.5 * rules::LEVEL),
        hi: quantile(&bs, 1.0 - 0.5 * rules::LEVEL),
        gammas,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ensemble::findings::curves::synthetic;

    /// Widths 13.3, 27.3, 55.3 at h = 40 whose fluctuations scale as N_a^(−β), with realization scatter.
    fn widths(beta: f64, r: usize) -> Vec<System> {
        let g = [20.0, 14.0, 10.0, 7.0, 5.0];
        [13.3, 27.3, 55.3]
            .iter()
            .map(|&w| {
                let na = 15.0 * (w - 4.0);
                synthetic(w, 40.0, &g, &[1.0; 5], r, move |q, i, k| {
                    let noise = 1.0 + 0.08 * ((i * 7 + k * 3) % 5) as f64 / 4.0 - 0.04;
                    match q {
                        Q::NA => na,
                        Q::DPhi => 0.1 * (1.0 + 0.1 * k as f64) * na.powf(-beta) * noise,
                        Q::DTr => 30.0 * (1.0 + 0.05 * k as f64) * na.powf(-beta) * noise,
                        _ => 1.0,
                    }
                })
            })
            .collect()
    }

    /// Two widths at h = 40 with φ apart by `offset`, realization scatter ±`spread`, window sd 0.004.
    fn pair(narrow: f64, offset: f64, spread: f64) -> Vec<System> {
        let g = [14.0, 10.0, 7.0, 5.0];
        [(narrow, offset), (55.3, 0.0)]
            .iter()
            .map(|&(w, off)| {
                synthetic(w, 40.0, &g, &[1.0; 4], 3, move |q, i, k| match q {
                    Q::Phi => 0.82 - 0.002 * k as f64 + off + spread * (i as f64 - 1.0),
                    Q::DPhi => 0.004,
                    Q::Tr => -20.0,
                    Q::DTr => 1.0,
                    Q::TauPhi | Q::TauTr => 0.5,
                    _ => 1.0,
                })
            })
            .collect()
    }

    #[test]
    fn widths_reach_each_outcome() {
        let v = |s: Vec<System>| f2_width(&s).remove(0).verdict;
        assert_eq!(v(pair(27.3, 0.0, 0.0005)), Verdict::Reproduced);
        // Both widths ≥ 45 d and 0.03 apart: the claim fails.
        assert_eq!(v(pair(45.3, 0.03, 0.0005)), Verdict::NotReproduced);
        // The same gap below 45 d cannot contradict a claim about L ≳ 50 d.
        assert!(matches!(v(pair(27.3, 0.03, 0.0005)), Verdict::NotResolved(_)));
        // Realizations scattered by ±0.01: the intervals reach past the margin.
        assert!(matches!(v(pair(45.3, 0.0, 0.01)), Verdict::NotResolved(_)));
    }

    #[test]
    fn beta_of_scaled_and_unscaled_fluctuations() {
        let f = f3_scaling(&widths(0.5, 4));
        let b = f[0].number("beta Δφ h = 40").unwrap().0;
        assert!((b - 0.5).abs() < 0.03, "{b}");
        assert_eq!(f[0].verdict, Verdict::Reproduced);
        let f = f3_scaling(&widths(0.0, 4));
        assert!(f[0].number("beta Δφ h = 40").unwrap().0.abs() < 0.03);
        assert_eq!(f[0].verdict, Verdict::NotReproduced);
    }

    #[test]
    fn beta_with_too_few_realizations_is_not_resolved() {
        // Realization scatter of ±60 % with two realizations: the interval holds both values.
        let g = [20.0, 14.0];
        let sys: Vec<System> = [13.3, 17.3]
            .iter()
            .map(|&w| {
                let na = 15.0 * (w - 4.0);
                synthetic(w, 40.0, &g, &[1.0; 2], 2, move |q, i, _| match q {
                    Q::NA => na,
                    Q::DPhi | Q::DTr => na.powf(-0.25) * if i == 0 { 0.4 } else { 1.6 },
                    _ => 1.0,
                })
            })
            .collect();
        assert!(matches!(f3_scaling(&sys)[0].verdict, Verdict::NotResolved(_)));
    }
}
