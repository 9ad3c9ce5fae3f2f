//! The findings on synthetic campaigns whose answers are known: a φ(Γ) with a known minimum that moves
//! with h, a φ that is one function of ε, fluctuations that scale as 1/√N_a, a Tr Σ that ε does not
//! collapse, and the opposite cases, each verdict and value asserted.

use tapas::ensemble::findings::curves::synthetic;
use tapas::ensemble::findings::{Finding, Inputs, Q, System, Verdict, findings};

/// A dense descending ramp, 20 → 4 in 16 geometric steps, so that linear interpolation between ramp
/// points is well inside the synthetic errors.
fn gammas() -> Vec<f64> {
    (0..16).map(|k| 20.0 * (0.2f64).powf(k as f64 / 15.0)).collect()
}
/// A ω per Γ for ω = 2.0934, A = 0.22818 Γ (d_phys = 1 mm, 33 Hz).
fn a_omega() -> Vec<f64> {
    gammas().iter().map(|g| 0.22818 * g * 2.0934).collect()
}
const R: usize = 8;

/// The synthetic noise stream (any fixed value: a test of a 5 % test fails for 1 stream in 20).
const SEED: u64 = 3;

/// Deterministic noise in [−1, 1] per (system, realization, position, quantity).
fn noise(s: usize, r: usize, k: usize, q: usize) -> f64 {
    // splitmix64 of the key: independent-looking values, the same on every run.
    let mut z = ((s as u64) << 48 | (r as u64) << 32 | (k as u64) << 16 | q as u64)
        .wrapping_add(0x9E37_79B9_7F4A_7C15 ^ SEED);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
}

/// Gamma at which φ is lowest for h = 30 (ε of Eq. 2 at that Γ is the same minimum for every h).
const GAMMA_MIN_30: f64 = 8.0;

fn eps(h: f64, k: usize) -> f64 {
    let aw = a_omega()[k];
    1.0 + aw * aw / (2.0 * h)
}

/// A campaign where φ = f(ε) exactly (a V with its tip at ε_min, so linear interpolation on ε is exact
/// away from the tip) (so ε collapses φ and Γ does not), −Tr Σ is smaller by 1 for the
/// taller column at equal ε, Δφ = 0.1/√N_a, and the narrowest width sits 0.01 above the others in φ when
/// `narrow_offset`.
fn campaign(narrow_offset: bool, scaled_fluct: bool) -> Vec<System> {
    let aw = a_omega();
    let eps_min = 1.0 + (0.22818 * GAMMA_MIN_30 * 2.0934f64).powi(2) / 60.0;
    let systems = [(13.3, 30.0), (27.3, 30.0), (55.3, 30.0), (13.3, 45.0)];
    systems
        .iter()
        .enumerate()
        .map(|(si, &(w, h))| {
            let n_a = 1.1 * (w - 4.0) * 15.0;
            synthetic(w, h, &gammas(), &aw, R, |q, r, k| {
                let e = eps(h, k);
                let n = |amp: f64| amp * noise(si, r, k, q as usize);
                let tr = -(20.0 + 5.0 * (e - 1.0) - (h - 30.0) / 15.0);
                let dphi = if scaled_fluct { 0.1 / n_a.sqrt() } else { 0.004 };
                match q {
                    Q::Phi => {
                        0.80 + 0.03 * (e - eps_min).abs()
                            + if narrow_offset && w < 20.0 { 0.01 } else { 0.0 }
                            + n(5e-4)
                    }
                    Q::DPhi => dphi * (1.0 + n(0.02)),
                    Q::DPhiScaled => dphi * n_a.sqrt() * (1.0 + n(0.02)),
                    Q::Tr => tr + n(0.05),
                    Q::DTr => 2.0 / n_a.sqrt() * (1.0 + n(0.02)),
                    Q::DTrScaled => 2.0 * (1.0 + n(0.02)),
                    Q::Sxx => 0.4 * tr,
                    Q::Syy => 0.04 * tr * (1.0 + n(0.05)),
                    Q::Szz => 0.6 * tr,
                    Q::Zcm => 0.48 * h,
                    Q::EpsMeasured => 1.0 + 0.8 * (e - 1.0),
                    Q::NA => n_a,
                }
            })
        })
        .collect()
}

fn get<'a>(f: &'a [Finding], id: &str) -> &'a Finding {
    f.iter()
        .find(|x| x.id == id)
        .unwrap_or_else(|| panic!("{id} missing"))
}

#[test]
fn a_known_campaign_reproduces_f1_to_f5() {
    let systems = campaign(true, true);
    let f = findings(&Inputs {
        means: systems.clone(),
        fluct: systems,
        ..Default::default()
    });
    let f1a = get(&f, "F1a");
    assert_eq!(f1a.verdict, Verdict::Reproduced, "{f1a:?}");
    // The minimum of φ = 0.80 + 0.03 |ε − ε_min|: at Γ = 8 for h = 30, at 8 √1.5 = 9.80 for h = 45; the
    // parabola through the three lowest ramp points finds it to within the ramp's coarseness.
    let (g30, e30) = f1a.number("gamma_min L = 27.3, h = 30").unwrap();
    let (g45, _) = f1a.number("gamma_min L = 13.3, h = 45").unwrap();
    assert!((g30 - 8.0).abs() < 0.4, "{g30}");
    assert!((g45 - 9.80).abs() < 0.4, "{g45}");
    assert!(e30 < 0.2, "bootstrap error {e30}");
    let (phi_min, _) = f1a.number("phi_min L = 27.3, h = 30").unwrap();
    assert!((phi_min - 0.80).abs() < 1e-3, "{phi_min}");
    let f1b = get(&f, "F1b");
    assert_eq!(f1b.verdict, Verdict::Reproduced, "{f1b:?}");
    let (dg, _) = f1b.number("delta_gamma_min L = 13.3").unwrap();
    assert!((dg - 1.8).abs() < 0.5, "{dg}");

    // F2: the narrow width is 0.01 off in φ, the two wide ones agree.
    let f2 = get(&f, "F2");
    assert_eq!(f2.verdict, Verdict::Reproduced, "{f2:?}");
    assert!(f2.number("p phi h = 30 L = 13.3 vs 27.3").unwrap().0 < 1e-4);
    assert!(f2.number("p phi h = 30 L = 27.3 vs 55.3").unwrap().0 > 0.05);
    assert!(f2.value.contains("agree from L = 27.3"), "{}", f2.value);

    // F3: Δφ = 0.1/√N_a: the scaled curves collapse, the unscaled do not.
    let f3 = get(&f, "F3");
    assert_eq!(f3.verdict, Verdict::Reproduced, "{f3:?}");

    // F4: φ = f(ε) collapses on ε (metric ≈ 0) and not on Γ; −Tr Σ of the taller column is lower by 1 at
    // equal ε.
    let f4a = get(&f, "F4a");
    assert_eq!(f4a.verdict, Verdict::Reproduced, "{f4a:?}");
    let (on_eps, _) = f4a.number("metric φ eps_h L = 13.3").unwrap();
    let (on_gamma, _) = f4a.number("metric φ gamma L = 13.3").unwrap();
    assert!(on_eps < 5.0 && on_gamma > 100.0, "{on_eps} {on_gamma}");
    let f4b = get(&f, "F4b");
    assert_eq!(f4b.verdict, Verdict::Reproduced, "{f4b:?}");
    let (d, _) = f4b.number("delta_mtr L = 13.3").unwrap();
    assert!((d + 1.0).abs() < 0.1, "{d}");

    // F5: Σyy = 0.04 Tr Σ against Σxx = 0.4 Tr Σ and Σzz = 0.6 Tr Σ: ratios 0.1 and 0.067.
    let f5 = get(&f, "F5");
    assert_eq!(f5.verdict, Verdict::Reproduced, "{f5:?}");
    let (ratio, _) = f5.number("syy/sxx L = 13.3, h = 30").unwrap();
    assert!((ratio - 0.1).abs() < 0.003, "{ratio}");
    let (ratio, _) = f5.number("syy/szz L = 13.3, h = 30").unwrap();
    assert!((ratio - 0.0667).abs() < 0.002, "{ratio}");
}

#[test]
fn the_opposite_campaign_is_not_reproduced_or_not_resolved() {
    // Same widths in φ (no narrow offset): F2 cannot see the width effect. Unscaled fluctuations equal:
    // the scaled ones differ across widths, so F3 is not reproduced.
    let systems = campaign(false, false);
    let f = findings(&Inputs {
        means: systems.clone(),
        fluct: systems.clone(),
        ..Default::default()
    });
    assert!(
        matches!(get(&f, "F2").verdict, Verdict::NotResolved(_)),
        "{:?}",
        get(&f, "F2")
    );
    assert_eq!(get(&f, "F3").verdict, Verdict::NotReproduced);
    // The taller column made higher in −Tr Σ instead: F4b is not reproduced.
    let flipped: Vec<System> = campaign(false, true)
        .into_iter()
        .map(|s| {
            let (w, h) = (s.width, s.height);
            synthetic(w, h, &gammas(), &a_omega(), R, |q, r, k| {
                let v = s.value(r, k, q);
                if q == Q::Tr {
                    v - 2.0 * (h - 30.0) / 15.0
                } else {
                    v
                }
            })
        })
        .collect();
    let f = findings(&Inputs {
        means: flipped.clone(),
        fluct: flipped,
        ..Default::default()
    });
    assert_eq!(
        get(&f, "F4b").verdict,
        Verdict::NotReproduced,
        "{:?}",
        get(&f, "F4b")
    );
    // Without the sweep, the flat layer or the depth profiles, F6–F8 say what they need.
    for id in ["F6", "F7", "F8"] {
        assert!(matches!(get(&f, id).verdict, Verdict::NotResolved(_)), "{id}");
    }
}

#[test]
fn a_monotonic_ramp_does_not_resolve_the_minimum() {
    let aw = a_omega();
    let s: Vec<System> = [(13.3, 30.0), (13.3, 45.0)]
        .iter()
        .map(|&(w, h)| {
            synthetic(w, h, &gammas(), &aw, R, |q, r, k| match q {
                Q::Phi => 0.80 + 0.001 * gammas()[k] + 1e-5 * noise(0, r, k, 0),
                Q::Tr => -20.0,
                _ => 1.0,
            })
        })
        .collect();
    let f = findings(&Inputs {
        means: s.clone(),
        fluct: s,
        ..Default::default()
    });
    let f1a = get(&f, "F1a");
    match &f1a.verdict {
        Verdict::NotResolved(why) => assert!(why.contains("ends the ramp"), "{why}"),
        v => panic!("{v:?}"),
    }
    assert!(matches!(get(&f, "F1b").verdict, Verdict::NotResolved(_)));
}

#[test]
fn a_thickness_sweep_whose_means_settle_at_3_d_and_fluctuations_at_8_d_reproduces_f7() {
    let aw = a_omega();
    let thicknesses = [1.0, 2.0, 3.0, 5.0, 8.0, 15.0];
    let sweep: Vec<(f64, Vec<System>)> = thicknesses
        .iter()
        .enumerate()
        .map(|(ti, &t)| {
            // φ off by 0.01 below 3 d, then flat; Δφ√N_a grows by 20 % per step up to 8 d, then flat.
            let phi = 0.82 + if t < 3.0 { 0.01 } else { 0.0 };
            let fl = 0.1 * 1.2f64.powi(ti.min(4) as i32);
            let s = synthetic(13.3, 30.0, &gammas(), &aw, R, |q, r, k| match q {
                Q::Phi => phi + 1e-3 * noise(ti, r, k, 0),
                Q::DPhiScaled => fl * (1.0 + 0.01 * noise(ti, r, k, 1)),
                _ => 1.0,
            });
            (t, vec![s])
        })
        .collect();
    let f = findings(&Inputs {
        thickness: sweep,
        ..Default::default()
    });
    let f7 = get(&f, "F7");
    assert_eq!(f7.verdict, Verdict::Reproduced, "{f7:?}");
    assert!(
        f7.value.contains("φ converges from T = 3 d") && f7.value.contains("Δφ√N_a converges from T = 8 d"),
        "{}",
        f7.value
    );
    let (shift, _) = f7.number("phi shift T = 2 vs 3").unwrap();
    assert!((shift - 0.01).abs() < 1e-3, "{shift}");
}
