//! Findings about the layer of analysis: F5 (Sec. IV A) Σyy is at least an order of magnitude below Σxx
//! and Σzz; F7 (Secs. III D, IV C) means converge for layers ≥ 3 d thick while fluctuations need thicker
//! ones, on a sweep centred on one depth; F8 (Sec. III D) a flat layer gives extra scatter where the
//! surface-following one does not.

use super::equivalence::{Difference, equivalence, margin};
use super::rules::{self, Outcome};
use super::stats::{bootstrap_indices, mean_se, quantile, t_quantile};
use super::{Detail, Finding, Q, System, Verdict, num, pm};

const F5: &str = "Σyy (normal to the cell plane) is at least one order of magnitude smaller than Σxx and Σzz \
                  (Sec. IV A)";

/// F5: Σyy / Σxx and Σyy / Σzz per system, ratios of the layer means summed over the stationary ramp
/// (error: standard error over realizations of each realization's ratio; 95 % Student interval).
pub fn f5_syy(systems: &[System]) -> Vec<Finding> {
    if systems.is_empty() {
        return vec![Finding::unresolved("F5", "IV A", F5, "no systems".into())];
    }
    let mut d = Detail {
        caption: "Σyy against the in-plane diagonal components: ratio of the layer means over the stationary ramp, \
                  95 % interval (range over Γ in brackets)"
            .into(),
        header: ["system", "Σyy/Σxx", "95 % interval", "Σyy/Σzz", "95 % interval", "range of Σyy/Σxx over Γ"]
            .map(String::from)
            .to_vec(),
        rows: Vec::new(),
    };
    let (mut numbers, mut outcomes, mut all) = (Vec::new(), Vec::new(), Vec::new());
    for s in systems {
        let over_ramp = |r: usize, q: Q| (0..s.gammas.len()).map(|k| s.value(r, k, q)).sum::<f64>();
        let ratio = |den: Q| {
            let (m, se) = mean_se(
                &(0..s.r())
                    .map(|r| over_ramp(r, Q::Syy) / over_ramp(r, den))
                    .collect::<Vec<_>>(),
            );
            let t = t_quantile(0.5 * rules::LEVEL, s.r() as f64 - 1.0);
            (m, se, m - t * se, m + t * se)
        };
        let (x, z) = (ratio(Q::Sxx), ratio(Q::Szz));
        for r in [x, z] {
            outcomes.push(rules::inside(r.2, r.3, 0.0, rules::SYY_RATIO));
            all.push(r.0);
        }
        let per_gamma: Vec<f64> = (0..s.gammas.len())
            .map(|k| s.stat(Q::Syy, k, &s.all()).0 / s.stat(Q::Sxx, k, &s.all()).0)
            .collect();
        let lo = per_gamma.iter().copied().fold(f64::MAX, f64::min);
        let hi = per_gamma.iter().copied().fold(f64::MIN, f64::max);
        numbers.push((format!("syy/sxx {}", s.name()), x.0, x.1));
        numbers.push((format!("syy/szz {}", s.name()), z.0, z.1));
        d.rows.push(vec![
            s.name(),
            pm(x.0, x.1),
            format!("[{}, {}]", num(x.2, 3), num(x.3, 3)),
            pm(z.0, z.1),
            format!("[{}, {}]", num(z.2, 3), num(z.3, 3)),
            format!("{}–{}", num(lo, 3), num(hi, 3)),
        ]);
    }
    let verdict = if outcomes.contains(&Outcome::Outside) {
        Verdict::NotReproduced
    } else if outcomes.iter().all(|o| *o == Outcome::Inside) {
        Verdict::Reproduced
    } else {
        Verdict::NotResolved("a ratio's 95 % interval holds 1/10".into())
    };
    let lo = all.iter().copied().fold(f64::MAX, f64::min);
    let hi = all.iter().copied().fold(f64::MIN, f64::max);
    vec![Finding {
        id: "F5",
        section: "IV A",
        claim: F5,
        measured: "Σyy / Σxx and Σyy / Σzz of the layer means over the stationary ramp, per system".into(),
        value: format!(
            "{}–{} (Σyy {:.1}–{:.1}× smaller)",
            num(lo, 3),
            num(hi, 3),
            1.0 / hi,
            1.0 / lo
        ),
        verdict,
        details: vec![d],
        numbers,
        notes: vec![format!(
            "The paper's words: \"at least one order of magnitude smaller\". Reproduced when every ratio's 95 % \
             interval lies at or below {}; not reproduced when one lies above it; otherwise not resolved.",
            rules::SYY_RATIO
        )],
    }]
}

const F7: &str = "Measured properties converge for layers thicker than 3 d; the fluctuations Δφ, ΔΣ need thicker \
                  layers (15 d) to converge (Secs. III D, IV C)";

/// The paired difference of `q` between layer `a` and the reference layer `b` of the same runs at every
/// stationary Γ both have (mean over realizations of a − b, its standard error, R − 1 degrees of freedom).
fn paired(a: &System, b: &System, q: Q) -> Vec<Difference> {
    (0..a.gammas.len())
        .filter_map(|k| {
            let j = b.gammas.iter().position(|&g| g == a.gammas[k])?;
            let d: Vec<f64> = (0..a.r()).map(|r| a.value(r, k, q) - b.value(r, j, q)).collect();
            let (m, se) = mean_se(&d);
            Some(Difference {
                gamma: a.gammas[k],
                d: m,
                se,
                nu: a.r() as f64 - 1.0,
                margin: margin(q, b.stat(q, j, &b.all()).0),
            })
        })
        .collect()
}

/// The ratio of the pooled scaled fluctuations √(Σ (Δq√N_a)²) of layer `a` over layer `b` across the
/// stationary Γ both have, over the realizations `pick` (the same runs in both layers).
fn scatter_ratio(a: &System, b: &System, q: Q, pick: &[usize]) -> f64 {
    let (mut na, mut nb) = (0.0, 0.0);
    for k in 0..a.gammas.len() {
        let Some(j) = b.gammas.iter().position(|&g| g == a.gammas[k]) else {
            continue;
        };
        for &r in pick {
            na += a.value(r, k, q).powi(2);
            nb += b.value(r, j, q).powi(2);
        }
    }
    (na / nb).sqrt()
}

/// `scatter_ratio` with its 95 % percentile bootstrap interval over realizations (paired).
fn ratio_interval(a: &System, b: &System, q: Q, seed: u64) -> (f64, f64, f64) {
    let r = scatter_ratio(a, b, q, &a.all());
    let bs: Vec<f64> = bootstrap_indices(a.r(), rules::BOOTSTRAP, seed)
        .iter()
        .map(|p| scatter_ratio(a, b, q, p))
        .collect();
    (
        r,
        quantile(&bs, 0.5 * rules::LEVEL),
        quantile(&bs, 1.0 - 0.5 * rules::LEVEL),
    )
}

fn same_runs<'a>(layer: &'a [System], s: &System) -> Option<&'a System> {
    layer
        .iter()
        .find(|t| t.width == s.width && t.height == s.height && t.realizations == s.realizations)
}

/// F7: a sweep of layers centred on one depth (ascending T, the thickest the reference): every layer of
/// T ≥ 3 d equivalent to the thickest in φ and Tr Σ, and Δφ√N_a of the 3 d layer apart from the thickest's.
pub fn f7_thickness(sweep: &[(f64, Vec<System>)]) -> Vec<Finding> {
    let Some((t_ref, reference)) = sweep.last().filter(|_| sweep.len() >= 3) else {
        return vec![Finding::unresolved(
            "F7",
            "III D",
            F7,
            "needs a thickness sweep of at least 3 layers centred on one depth".into(),
        )];
    };
    let tall: Vec<&System> = reference
        .iter()
        .filter(|s| s.height >= rules::F7_MIN_HEIGHT)
        .collect();
    if tall.is_empty() {
        return vec![Finding::unresolved(
            "F7",
            "III D",
            F7,
            format!(
                "needs columns of h ≥ {} (bed beneath the thickest layer)",
                rules::F7_MIN_HEIGHT
            ),
        )];
    }
    let mut d = Detail {
        caption: format!(
            "Each thickness against the thickest ({t_ref} d), layers centred on one depth, paired per realization \
             at every stationary Γ: largest 90 % bound of |difference| in φ and Tr Σ (equivalent below ±{} and \
             ±{} %), and the ratio of Δφ√N_a to the thickest layer's with its 95 % bootstrap interval",
            rules::PHI_MARGIN,
            100.0 * rules::TR_MARGIN
        ),
        header: [
            "system",
            "T",
            "φ: 90 % bound",
            "φ",
            "Tr Σ: 90 % bound",
            "Tr Σ",
            "Δφ√N_a ratio",
            "95 % interval",
        ]
        .map(String::from)
        .to_vec(),
        rows: Vec::new(),
    };
    let word = |o: Outcome| match o {
        Outcome::Inside => "equivalent",
        Outcome::Outside => "differ",
        Outcome::Open => "open",
    };
    let (mut means, mut fluct, mut numbers) = (Vec::new(), Vec::new(), Vec::new());
    for (si, s) in tall.iter().enumerate() {
        for (t, layer) in &sweep[..sweep.len() - 1] {
            let Some(a) = same_runs(layer, s) else { continue };
            let (op, bp) = equivalence(&paired(a, s, Q::Phi));
            let (ot, bt) = equivalence(&paired(a, s, Q::Tr));
            let (ratio, lo, hi) = ratio_interval(a, s, Q::DPhiScaled, 9000 + 10 * si as u64 + *t as u64);
            if *t >= rules::F7_CONVERGED_FROM {
                means.extend([op, ot]);
            }
            if (*t - rules::F7_CONVERGED_FROM).abs() < 1e-9 {
                fluct.push(rules::inside(
                    lo,
                    hi,
                    1.0 - rules::F7_FLUCT_MARGIN,
                    1.0 + rules::F7_FLUCT_MARGIN,
                ));
                numbers.push((format!("fluct ratio T = {t} {}", s.name()), ratio, f64::NAN));
            }
            d.rows.push(vec![
                s.name(),
                format!("{t}"),
                num(bp, 4),
                word(op).into(),
                num(bt, 2),
                word(ot).into(),
                num(ratio, 3),
                format!("[{}, {}]", num(lo, 3), num(hi, 3)),
            ]);
        }
    }
    // Means converged (equivalent) and fluctuations not (the 3 d ratio outside 1 ± margin): the claim.
    let verdict = if means.contains(&Outcome::Outside) || fluct.contains(&Outcome::Inside) {
        Verdict::NotReproduced
    } else if !means.is_empty()
        && means.iter().all(|o| *o == Outcome::Inside)
        && !fluct.is_empty()
        && fluct.iter().all(|o| *o == Outcome::Outside)
    {
        Verdict::Reproduced
    } else {
        Verdict::NotResolved("an interval reaches past its margin: more realizations".into())
    };
    let n_eq = means.iter().filter(|o| **o == Outcome::Inside).count();
    let n_apart = fluct.iter().filter(|o| **o == Outcome::Outside).count();
    vec![Finding {
        id: "F7",
        section: "III D",
        claim: F7,
        measured: format!("φ, Tr Σ and Δφ√N_a of layers centred on one depth against the {t_ref} d layer"),
        value: format!(
            "means of T ≥ {} d equivalent to the {t_ref} d layer in {n_eq} of {} tests; Δφ√N_a of the {} d layer \
             apart from it in {n_apart} of {} systems",
            rules::F7_CONVERGED_FROM,
            means.len(),
            rules::F7_CONVERGED_FROM,
            fluct.len()
        ),
        verdict,
        details: vec![d],
        numbers,
        notes: vec![format!(
            "Reproduced when every layer of T ≥ {} d is equivalent to the thickest in φ and Tr Σ and the {} d layer's \
             Δφ√N_a differs from the thickest's by more than {} % (95 % interval outside 1 ± {}); not reproduced \
             when a mean differs beyond its margin or the thin layer's Δφ√N_a is equivalent; otherwise not \
             resolved. Columns of h ≥ {} only.",
            rules::F7_CONVERGED_FROM,
            rules::F7_CONVERGED_FROM,
            100.0 * rules::F7_FLUCT_MARGIN,
            rules::F7_FLUCT_MARGIN,
            rules::F7_MIN_HEIGHT
        )],
    }]
}

const F8: &str = "A flat (horizontal) layer gives inconsistent results where the free surface is modulated; a \
                  layer that follows the surface does not (Sec. III D)";

/// F8: the scatter of Tr Σ in the flat layer against the surface-following one at the same depth and
/// thickness (ratio of ΔTrΣ√N_a pooled over Γ), decided on the widest system.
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
        caption: "Per system: the scatter of the flat layer over the surface-following one (ratio of ΔTrΣ√N_a and \
                  Δφ√N_a pooled over the stationary Γ, paired per realization, 95 % bootstrap interval), and the \
                  surface roughness"
            .into(),
        header: ["system", "roughness (d)", "ΔTrΣ√N_a ratio", "95 % interval", "Δφ√N_a ratio", "95 % interval"]
            .map(String::from)
            .to_vec(),
        rows: Vec::new(),
    };
    let mut decisive = None;
    let mut numbers = Vec::new();
    let mut systems: Vec<&System> = follow.iter().collect();
    systems.sort_by(|a, b| a.width.total_cmp(&b.width).then(a.height.total_cmp(&b.height)));
    for (si, s) in systems.iter().enumerate() {
        let Some(f) = same_runs(flat, s) else { continue };
        let tr = ratio_interval(f, s, Q::DTrScaled, 8000 + si as u64);
        let ph = ratio_interval(f, s, Q::DPhiScaled, 8500 + si as u64);
        let rough = roughness
            .iter()
            .find(|r| r.0 == s.width && r.1 == s.height)
            .map_or(f64::NAN, |r| r.2);
        numbers.push((format!("tr ratio {}", s.name()), tr.0, f64::NAN));
        d.rows.push(vec![
            s.name(),
            num(rough, 2),
            num(tr.0, 3),
            format!("[{}, {}]", num(tr.1, 3), num(tr.2, 3)),
            num(ph.0, 3),
            format!("[{}, {}]", num(ph.1, 3), num(ph.2, 3)),
        ]);
        decisive = Some((s.name(), tr));
    }
    let Some((name, (ratio, lo, hi))) = decisive else {
        return vec![Finding::unresolved(
            "F8",
            "III D",
            F8,
            "no system has both layers".into(),
        )];
    };
    let m = rules::F8_MARGIN;
    let verdict = if lo > 1.0 {
        Verdict::Reproduced
    } else if hi < 1.0 || rules::inside(lo, hi, 1.0 / (1.0 + m), 1.0 + m) == Outcome::Inside {
        Verdict::NotReproduced
    } else {
        Verdict::NotResolved("the interval holds both 1 and an extra scatter of more than 10 %".into())
    };
    vec![Finding {
        id: "F8",
        section: "III D",
        claim: F8,
        measured: "ratio of the flat to the following layer's ΔTrΣ√N_a in the widest cell".into(),
        value: format!("{} [{}, {}] ({name})", num(ratio, 3), num(lo, 3), num(hi, 3)),
        verdict,
        details: vec![d],
        numbers,
        notes: vec![format!(
            "Reproduced when the widest cell's 95 % interval lies above 1 (extra scatter in the flat layer); not \
             reproduced when it lies below 1 or inside 1/(1 + {m}) … 1 + {m} (no extra scatter); otherwise not \
             resolved."
        )],
    }]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ensemble::findings::curves::synthetic;

    fn layer(width: f64, phi: f64, dtr: f64, dphi: f64, r: usize) -> System {
        let g = [20.0, 14.0, 10.0, 7.0, 5.0];
        synthetic(width, 40.0, &g, &[1.0; 5], r, move |q, i, k| {
            let wobble = 0.02 * (((i * 3 + k) % 3) as f64 - 1.0);
            match q {
                Q::Phi => phi + 0.0003 * wobble * 50.0,
                Q::Tr => -20.0 + wobble * 10.0,
                Q::DTrScaled => dtr * (1.0 + wobble),
                Q::DPhiScaled => dphi * (1.0 + wobble),
                Q::Syy => -1.0,
                Q::Sxx => -20.0 * (1.0 + wobble),
                Q::Szz => -30.0,
                _ => 1.0,
            }
        })
    }

    #[test]
    fn flat_layer_scatter_reaches_each_outcome() {
        let follow = vec![layer(55.3, 0.82, 10.0, 0.1, 4)];
        let v = |dtr: f64, r: usize| {
            let follow = vec![layer(55.3, 0.82, 10.0, 0.1, r)];
            f8_flat(&follow, &[layer(55.3, 0.82, dtr, 0.1, r)], &[])
                .remove(0)
                .verdict
        };
        assert_eq!(v(19.0, 4), Verdict::Reproduced);
        assert_eq!(v(10.0, 4), Verdict::NotReproduced);
        assert!(matches!(
            f8_flat(&follow, &[], &[])[0].verdict,
            Verdict::NotResolved(_)
        ));
        // Two realizations whose flat-layer scatter is 0.8 and 1.4 times the following one's: open.
        let g = [20.0, 14.0];
        let f = |scale: [f64; 2]| {
            synthetic(55.3, 40.0, &g, &[1.0; 2], 2, move |q, i, _| match q {
                Q::DTrScaled => 10.0 * scale[i],
                _ => 1.0,
            })
        };
        let open = f8_flat(&[f([1.0, 1.0])], &[f([0.8, 1.4])], &[]).remove(0).verdict;
        assert!(matches!(open, Verdict::NotResolved(_)), "{open:?}");
    }

    #[test]
    fn syy_against_the_order_of_magnitude() {
        // Σyy / Σxx = 1/20 (reproduced), ≈ 1/8 (not reproduced).
        assert_eq!(
            f5_syy(&[layer(27.3, 0.82, 1.0, 1.0, 4)])[0].verdict,
            Verdict::Reproduced
        );
        let g = [20.0, 14.0];
        let s = synthetic(27.3, 40.0, &g, &[1.0; 2], 4, |q, i, _| match q {
            Q::Syy => -2.5 - 0.01 * i as f64,
            Q::Sxx | Q::Szz => -20.0,
            _ => 1.0,
        });
        assert_eq!(f5_syy(&[s])[0].verdict, Verdict::NotReproduced);
    }

    #[test]
    fn thickness_sweep_reaches_each_outcome() {
        let sweep = |thin_dphi: f64, thick_phi_shift: f64| {
            vec![
                (1.0, vec![layer(27.3, 0.82, 10.0, thin_dphi, 4)]),
                (3.0, vec![layer(27.3, 0.82, 10.0, thin_dphi, 4)]),
                (9.0, vec![layer(27.3, 0.82, 10.0, 0.1, 4)]),
                (15.0, vec![layer(27.3, 0.82 + thick_phi_shift, 10.0, 0.1, 4)]),
            ]
        };
        assert_eq!(f7_thickness(&sweep(0.06, 0.0))[0].verdict, Verdict::Reproduced);
        // Thin layers with the converged fluctuation: the claim that they need 15 d fails.
        assert_eq!(f7_thickness(&sweep(0.1, 0.0))[0].verdict, Verdict::NotReproduced);
        // The thickest layer's φ 0.03 away: the means do not converge.
        assert_eq!(
            f7_thickness(&sweep(0.06, 0.03))[0].verdict,
            Verdict::NotReproduced
        );
        assert!(matches!(
            f7_thickness(&sweep(0.06, 0.0)[..2])[0].verdict,
            Verdict::NotResolved(_)
        ));
    }
}
