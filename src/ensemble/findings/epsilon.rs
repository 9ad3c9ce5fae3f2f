//! F4 (Sec. V, Fig. 8): the effective flight ε of Eq. 2 collapses φ of columns of different height better
//! than Γ does (a), but not Tr Σ at low ε, where taller columns give a smaller −Tr Σ (b).
//!
//! (a) is a fit: since ε − 1 = Γ² g / (2 ω² h), curves collapse on ε exactly when they collapse on Γ / h^α
//! with α = 1/2, and on Γ when α = 0; α is the value that best superposes φ of the heights, with a
//! percentile bootstrap interval over realizations. (b) uses the matched pairs of a ramp in steps of
//! √(h_tall / h_short): each Γ of the tall column has the ε of a Γ of the short one, no interpolation.

use super::rules::{self, Outcome};
use super::stats::{bootstrap_indices, quantile, t_quantile};
use super::{Axis, Detail, Finding, Q, System, Verdict, combine, group_by, num, pm};

const F4A: &str = "ε of Eq. 2 collapses φ of columns of different height better than Γ does (Fig. 8a)";
const F4B: &str = "ε does not collapse Tr Σ at low ε: taller columns give a smaller −Tr Σ (Fig. 8b)";

/// The superposition mismatch of φ of the systems on x = Γ / h^α: every point of one curve against the
/// other curves interpolated there (linear in ln x, inside their range), squared in units of the fixed
/// weights `se` (the full sample's pooled errors), per point; infinite with fewer than 3 overlapping points.
fn mismatch(group: &[&System], picks: &[Vec<usize>], se: &[Vec<f64>], alpha: f64) -> f64 {
    let curves: Vec<Vec<(f64, f64, f64)>> = group
        .iter()
        .zip(picks)
        .zip(se)
        .map(|((s, p), e)| {
            let mut c: Vec<(f64, f64, f64)> = (0..s.gammas.len())
                .map(|k| {
                    (
                        (s.gammas[k] / s.height.powf(alpha)).ln(),
                        s.stat(Q::Phi, k, p).0,
                        e[k],
                    )
                })
                .collect();
            c.sort_by(|a, b| a.0.total_cmp(&b.0));
            c
        })
        .collect();
    let (mut sum, mut n) = (0.0, 0usize);
    for (i, a) in curves.iter().enumerate() {
        for (j, b) in curves.iter().enumerate() {
            if i == j || b.len() < 2 {
                continue;
            }
            for &(x, y, e) in a {
                if x < b[0].0 || x > b[b.len() - 1].0 {
                    continue;
                }
                let k = b.partition_point(|p| p.0 < x).clamp(1, b.len() - 1);
                let (p, q) = (b[k - 1], b[k]);
                let t = if q.0 > p.0 { (x - p.0) / (q.0 - p.0) } else { 0.5 };
                let (yb, eb) = (p.1 + t * (q.1 - p.1), p.2 + t * (q.2 - p.2));
                sum += (y - yb).powi(2) / (e * e + eb * eb);
                n += 1;
            }
        }
    }
    if n < 3 { f64::INFINITY } else { sum / n as f64 }
}

/// The α of the grid [`rules::ALPHA_GRID`] with the least mismatch: the grid at 5 steps, then every step
/// within 5 steps of the coarse best (the mismatch is smooth in α at the scale of the coarse grid).
fn best_alpha(group: &[&System], picks: &[Vec<usize>], se: &[Vec<f64>]) -> f64 {
    let (lo, hi, step) = rules::ALPHA_GRID;
    let n = ((hi - lo) / step).round() as i64;
    let at = |i: i64| lo + step * i as f64;
    let best_of = |range: &mut dyn Iterator<Item = i64>| {
        let (mut best, mut arg) = (f64::INFINITY, None);
        for i in range {
            let m = mismatch(group, picks, se, at(i));
            if m < best {
                (best, arg) = (m, Some(i));
            }
        }
        arg
    };
    let Some(coarse) = best_of(&mut (0..=n).step_by(5)) else {
        return f64::NAN;
    };
    best_of(&mut ((coarse - 5).max(0)..=(coarse + 5).min(n))).map_or(f64::NAN, at)
}

/// F4 of the report.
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
    vec![f4a(&groups), f4b(&groups)]
}

fn f4a(groups: &[Vec<&System>]) -> Finding {
    let mut d = Detail {
        caption:
            "The exponent α of the collapse variable Γ / h^α that best superposes φ of the heights (α = ½: \
                  ε of Eq. 2; α = 0: Γ), with its 95 % percentile bootstrap interval over realizations"
                .into(),
        header: [
            "width",
            "heights",
            "α",
            "95 % interval",
            "mismatch at α",
            "at ½",
            "at 0",
            "outcome",
        ]
        .map(String::from)
        .to_vec(),
        rows: Vec::new(),
    };
    let (mut outcomes, mut values, mut numbers) = (Vec::new(), Vec::new(), Vec::new());
    for (gi, g) in groups.iter().enumerate() {
        let full: Vec<Vec<usize>> = g.iter().map(|s| s.all()).collect();
        let se: Vec<Vec<f64>> = g
            .iter()
            .map(|s| (0..s.gammas.len()).map(|k| s.pooled(Q::Phi, k).1).collect())
            .collect();
        let alpha = best_alpha(g, &full, &se);
        let boots: Vec<Vec<Vec<usize>>> = g
            .iter()
            .enumerate()
            .map(|(k, s)| bootstrap_indices(s.r(), rules::BOOTSTRAP, 4000 + 100 * gi as u64 + k as u64))
            .collect();
        let bs: Vec<f64> = (0..rules::BOOTSTRAP)
            .map(|b| {
                let picks: Vec<Vec<usize>> = boots.iter().map(|s| s[b].clone()).collect();
                best_alpha(g, &picks, &se)
            })
            .collect();
        let (lo, hi) = (
            quantile(&bs, 0.5 * rules::LEVEL),
            quantile(&bs, 1.0 - 0.5 * rules::LEVEL),
        );
        let o = rules::exponent(lo, hi, rules::ALPHA_EPS, rules::ALPHA_GAMMA);
        outcomes.push(o);
        let w = g[0].width;
        values.push(format!(
            "α = {} [{}, {}] (L = {w})",
            num(alpha, 2),
            num(lo, 2),
            num(hi, 2)
        ));
        numbers.push((format!("alpha L = {w}"), alpha, f64::NAN));
        numbers.push((format!("alpha lo L = {w}"), lo, f64::NAN));
        numbers.push((format!("alpha hi L = {w}"), hi, f64::NAN));
        d.rows.push(vec![
            format!("L = {w}"),
            g.iter()
                .map(|s| s.height.to_string())
                .collect::<Vec<_>>()
                .join(", "),
            num(alpha, 2),
            format!("[{}, {}]", num(lo, 2), num(hi, 2)),
            num(mismatch(g, &full, &se, alpha), 2),
            num(mismatch(g, &full, &se, 0.5), 2),
            num(mismatch(g, &full, &se, 0.0), 2),
            match o {
                Outcome::Inside => "holds ½, excludes 0",
                Outcome::Outside => "excludes ½",
                Outcome::Open => "holds both",
            }
            .into(),
        ]);
    }
    let verdict = if outcomes.contains(&Outcome::Outside) {
        Verdict::NotReproduced
    } else if outcomes.iter().all(|o| *o == Outcome::Inside) {
        Verdict::Reproduced
    } else {
        Verdict::NotResolved(
            "the interval of α holds both ½ and 0: a wider ratio of heights or more realizations".into(),
        )
    };
    Finding {
        id: "F4a",
        section: "V",
        claim: F4A,
        measured: "exponent α of the collapse variable Γ / h^α of φ across heights (ε of Eq. 2 is α = ½)".into(),
        value: values.join("; "),
        verdict,
        details: vec![d],
        numbers,
        notes: vec![
            "Mismatch: χ² per point of each curve against the other interpolated in ln x, with the full sample's \
             pooled errors as fixed weights (errors are not re-estimated in the resamples). Reproduced when the \
             interval holds ½ and excludes 0; not reproduced when it excludes ½."
                .into(),
        ],
    }
}

/// The matched pairs of a short and a tall column: (ε, position in the short, position in the tall).
fn matched(short: &System, tall: &System) -> Vec<(f64, usize, usize)> {
    let all_s = short.all();
    let all_t = tall.all();
    (0..short.gammas.len())
        .filter_map(|k| {
            let e = short.x(Axis::EpsNominal, k, &all_s);
            let j = (0..tall.gammas.len())
                .find(|&j| (tall.x(Axis::EpsNominal, j, &all_t) - e).abs() <= 1e-9 * e)?;
            Some((e, k, j))
        })
        .collect()
}

fn f4b(groups: &[Vec<&System>]) -> Finding {
    let mut d = Detail {
        caption:
            "−Tr Σ of the taller minus the shorter column at every stationary matched ε (Eq. 2, h₀ = h); \
                  the low-ε points (lower half of the matched range) decide"
                .into(),
        header: [
            "width",
            "heights",
            "ε",
            "−Tr Σ (short)",
            "−Tr Σ (tall)",
            "difference",
            "low ε",
        ]
        .map(String::from)
        .to_vec(),
        rows: Vec::new(),
    };
    let (mut verdicts, mut values, mut numbers) = (Vec::new(), Vec::new(), Vec::new());
    for g in groups {
        for pair in g.windows(2) {
            let (short, tall) = (pair[0], pair[1]);
            let m = matched(short, tall);
            if m.is_empty() {
                continue;
            }
            let mut eps: Vec<f64> = m.iter().map(|x| x.0).collect();
            eps.sort_by(f64::total_cmp);
            let median = quantile(&eps, 0.5);
            let (mut wsum, mut wd, mut nu, mut base) = (0.0, 0.0, f64::INFINITY, 0.0);
            for &(e, k, j) in &m {
                let (ms, ss, ns) = short.pooled(Q::Tr, k);
                let (mt, st, nt) = tall.pooled(Q::Tr, j);
                let (diff, se) = (ms - mt, (ss * ss + st * st).sqrt());
                let low = e <= median;
                if low {
                    wsum += 1.0 / (se * se);
                    wd += diff / (se * se);
                    nu = nu.min(se.powi(4) / (ss.powi(4) / ns + st.powi(4) / nt));
                    base += -ms;
                }
                d.rows.push(vec![
                    format!("L = {}", short.width),
                    format!("{} → {}", short.height, tall.height),
                    num(e, 3),
                    pm(-ms, ss),
                    pm(-mt, st),
                    pm(diff, se),
                    if low { "yes" } else { "no" }.into(),
                ]);
            }
            let n_low = m.iter().filter(|x| x.0 <= median).count() as f64;
            let (mean, se) = (wd / wsum, wsum.sqrt().recip());
            let t = t_quantile(0.5 * rules::LEVEL, nu);
            let (lo, hi) = (mean - t * se, mean + t * se);
            let negligible = -rules::F4B_NEGLIGIBLE * base / n_low;
            numbers.push((format!("delta_mtr L = {}", short.width), mean, se));
            values.push(format!(
                "Δ(−Tr Σ) = {} over {} low-ε pairs, 95 % [{}, {}] (L = {})",
                pm(mean, se),
                n_low,
                num(lo, 2),
                num(hi, 2),
                short.width
            ));
            verdicts.push(if hi < 0.0 {
                Verdict::Reproduced
            } else if lo > negligible {
                Verdict::NotReproduced
            } else {
                Verdict::NotResolved(
                    "the interval holds 0 and a non-negligible fall: more realizations".into(),
                )
            });
        }
    }
    let verdict = combine(
        verdicts,
        Verdict::NotResolved(
            "no matched ε: the ramp's Γ steps must be in ratio √(h_tall / h_short) (pipelines/findings.toml)"
                .into(),
        ),
    );
    Finding {
        id: "F4b",
        section: "V",
        claim: F4B,
        measured: "−Tr Σ(tall) − (−Tr Σ(short)) over the stationary matched-ε pairs at low ε (inverse-variance mean)"
            .into(),
        value: values.join("; "),
        verdict,
        details: vec![d],
        numbers,
        notes: vec![format!(
            "Reproduced when the 95 % interval of the mean difference lies below 0; not reproduced when it lies \
             above −{} % of the shorter column's −Tr Σ (no fall, or a negligible one); otherwise not resolved.",
            100.0 * rules::F4B_NEGLIGIBLE
        )],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ensemble::findings::curves::synthetic;

    const OMEGA: f64 = 2.0934;

    /// Heights 20 and 40 at L = 27.3 on a ramp in steps of √2, φ a function of Γ / h^α_true, −Tr Σ lower
    /// by `fall` in the tall column.
    fn pair(alpha_true: f64, fall: f64, r: usize) -> Vec<System> {
        let g: Vec<f64> = (0..5).map(|k| 20.0 / 2f64.sqrt().powi(k)).collect();
        [20.0, 40.0]
            .iter()
            .map(|&h| {
                let aw: Vec<f64> = g.iter().map(|&x| x / OMEGA).collect();
                let gg = g.clone();
                synthetic(27.3, h, &g, &aw, r, move |q, i, k| {
                    let x = gg[k] / f64::powf(h, alpha_true);
                    let noise = 0.0006 * (((i * 5 + k * 3) % 4) as f64 - 1.5);
                    match q {
                        Q::Phi => 0.80 + 0.01 * (x.ln() - 1.0).powi(2) + noise,
                        Q::DPhi => 0.003,
                        Q::Tr => -(20.0 - if h > 30.0 { fall } else { 0.0 }) + 100.0 * noise,
                        Q::DTr => 2.0,
                        Q::TauPhi | Q::TauTr => 0.5,
                        _ => 1.0,
                    }
                })
            })
            .collect()
    }

    #[test]
    fn alpha_fit_tells_epsilon_from_gamma() {
        let f = f4_epsilon(&pair(0.5, 3.0, 4));
        let a = f[0].number("alpha L = 27.3").unwrap().0;
        assert!((a - 0.5).abs() < 0.05, "{a}");
        assert_eq!(f[0].verdict, Verdict::Reproduced);
        let f = f4_epsilon(&pair(0.0, 3.0, 4));
        assert!(f[0].number("alpha L = 27.3").unwrap().0.abs() < 0.05);
        assert_eq!(f[0].verdict, Verdict::NotReproduced);
    }

    #[test]
    fn matched_pairs_give_the_three_outcomes_of_the_stress_fall() {
        // ε − 1 ∝ Γ² / h: the tall column's Γ_k matches the short column's Γ_{k+1}: 4 pairs.
        let s = pair(0.5, 3.0, 4);
        assert_eq!(matched(&s[0], &s[1]).len(), 4);
        assert_eq!(f4_epsilon(&s)[1].verdict, Verdict::Reproduced);
        assert_eq!(f4_epsilon(&pair(0.5, -3.0, 4))[1].verdict, Verdict::NotReproduced);
        assert!(matches!(
            f4_epsilon(&pair(0.5, 0.5, 2))[1].verdict,
            Verdict::NotResolved(_)
        ));
    }
}
