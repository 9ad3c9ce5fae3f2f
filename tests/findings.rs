//! The findings on synthetic campaigns shaped as the confirmation campaign (h = 40 at three widths, h = 20
//! at one, a ramp whose steps match ε between the heights) with known answers: a φ that is one function
//! of ε with a minimum, fluctuations that scale as 1/√N_a, a taller column with a smaller −Tr Σ at equal ε;
//! and the opposite campaign. Each verdict and value is asserted; a non-stationary point changes nothing.

use tapas::ensemble::findings::curves::synthetic;
use tapas::ensemble::findings::stationary::only_stationary;
use tapas::ensemble::findings::{Finding, Inputs, Q, System, Verdict, findings};

const OMEGA: f64 = 2.0934;
const R: usize = 4;

/// 20 → 4.2 in steps of 2^(1/4): two steps are √2, so the tall column's Γ_k has the ε of the short
/// column's Γ_(k+2).
fn gammas() -> Vec<f64> {
    (0..10).map(|k| 20.0 * 2f64.powf(-(k as f64) / 4.0)).collect()
}

/// The noise stream (any fixed value: a 95 % interval misses the truth for about 1 stream in 20).
const SEED: u64 = 5;

/// Deterministic noise in [−1, 1] per (system, realization, position, quantity) (splitmix64).
fn noise(s: usize, r: usize, k: usize, q: usize) -> f64 {
    let mut z = ((s as u64) << 48 | (r as u64) << 32 | (k as u64) << 16 | q as u64)
        .wrapping_add(0x9E37_79B9_7F4A_7C15 ^ SEED);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
}

/// The paper's campaign when `paper`, else the opposite: φ a function of Γ (not ε) with its minimum at a
/// smaller Γ in the taller column, fluctuations independent of N_a, the taller column's −Tr Σ larger.
fn campaign(paper: bool) -> Vec<System> {
    let g = gammas();
    let aw: Vec<f64> = g.iter().map(|x| x / OMEGA).collect();
    let eps = |h: f64, k: usize| 1.0 + aw[k] * aw[k] / (2.0 * h);
    // The tip of the V at Γ = 8 for h = 20 (in ε), or at Γ = 8 for every h (in Γ).
    let eps_min = 1.0 + (8.0 / OMEGA).powi(2) / 40.0;
    [(13.3, 40.0), (27.3, 40.0), (55.3, 40.0), (27.3, 20.0)]
        .iter()
        .enumerate()
        .map(|(si, &(w, h))| {
            let n_a = 15.0 * (w - 4.0);
            let g = g.clone();
            synthetic(w, h, &g, &aw, R, |q, r, k| {
                let n = |amp: f64| amp * noise(si, r, k, q as usize);
                // The opposite: φ a function of Γ, its minimum at a smaller Γ for the taller column.
                let tip = if h > 30.0 { 6.0 } else { 8.0 };
                let x = if paper {
                    eps(h, k) - eps_min
                } else {
                    (g[k] / tip).ln()
                };
                let taller = if h > 30.0 { 1.0 } else { 0.0 };
                let tr = -(20.0 + 5.0 * (eps(h, k) - 1.0)) + if paper { taller } else { -taller };
                let dphi = if paper { 0.1 / n_a.sqrt() } else { 0.006 };
                match q {
                    Q::Phi => 0.80 + 0.03 * x.abs() + n(4e-4),
                    Q::DPhi => dphi * (1.0 + n(0.1)),
                    Q::DPhiScaled => dphi * n_a.sqrt() * (1.0 + n(0.1)),
                    Q::Tr => tr + n(0.05),
                    Q::DTr => (if paper { 20.0 / n_a.sqrt() } else { 1.5 }) * (1.0 + n(0.1)),
                    Q::DTrScaled => 20.0 * (1.0 + n(0.02)),
                    Q::Sxx => 0.4 * tr,
                    Q::Syy => (if paper { 0.03 } else { 0.06 }) * tr * (1.0 + n(0.02)),
                    Q::Szz => 0.6 * tr,
                    Q::Zcm => 0.48 * h,
                    Q::EpsMeasured => 1.0 + 0.8 * (eps(h, k) - 1.0),
                    Q::NA => n_a,
                    Q::TauPhi | Q::TauTr => 0.5,
                }
            })
        })
        .collect()
}

fn run(systems: Vec<System>) -> Vec<Finding> {
    findings(&Inputs {
        fluct: systems.clone(),
        means: systems,
        ..Default::default()
    })
}

fn get<'a>(f: &'a [Finding], id: &str) -> &'a Finding {
    f.iter()
        .find(|x| x.id == id)
        .unwrap_or_else(|| panic!("{id} missing"))
}

#[test]
fn the_papers_campaign_is_reproduced() {
    let f = run(campaign(true));
    for id in ["F1a", "F1b", "F2", "F3", "F4a", "F4b", "F5"] {
        assert_eq!(get(&f, id).verdict, Verdict::Reproduced, "{:?}", get(&f, id));
    }
    // Γ_min: 8 for h = 20 in ε, hence 8√2 = 11.3 for h = 40.
    let g20 = get(&f, "F1a").number("gamma_min L = 27.3, h = 20").unwrap().0;
    let g40 = get(&f, "F1a").number("gamma_min L = 27.3, h = 40").unwrap().0;
    assert!(
        (g20 - 8.0).abs() < 0.8 && (g40 - 11.31).abs() < 1.0,
        "{g20} {g40}"
    );
    let beta = get(&f, "F3").number("beta Δφ h = 40").unwrap().0;
    assert!((beta - 0.5).abs() < 0.03, "{beta}");
    let alpha = get(&f, "F4a").number("alpha L = 27.3").unwrap().0;
    assert!((alpha - 0.5).abs() < 0.05, "{alpha}");
    let d = get(&f, "F4b").number("delta_mtr L = 27.3").unwrap().0;
    assert!((d + 1.0).abs() < 0.1, "{d}");
    let ratio = get(&f, "F5").number("syy/sxx L = 27.3, h = 40").unwrap().0;
    assert!((ratio - 0.075).abs() < 0.002, "{ratio}");
}

#[test]
fn the_opposite_campaign_is_not_reproduced() {
    let f = run(campaign(false));
    for id in ["F1b", "F3", "F4a", "F4b", "F5"] {
        assert_eq!(get(&f, id).verdict, Verdict::NotReproduced, "{:?}", get(&f, id));
    }
    assert!(get(&f, "F3").number("beta Δφ h = 40").unwrap().0.abs() < 0.03);
    // Tips at Γ = 8 (h = 20) and 6 (h = 40) superpose on Γ / h^α when 2^α = 6/8: α = −0.415.
    let alpha = get(&f, "F4a").number("alpha L = 27.3").unwrap().0;
    assert!((alpha + 0.415).abs() < 0.05, "{alpha}");
}

#[test]
fn a_non_stationary_point_decides_nothing() {
    let clean = run(campaign(true));
    let mut systems = campaign(true);
    // The last point of every system flagged, as the ensemble stage flags a non-ergodic one.
    for s in &mut systems {
        let last = s.gammas.len() - 1;
        s.stationary[last] = false;
    }
    let (kept, dropped) = only_stationary(&systems);
    assert!(
        dropped
            .iter()
            .all(|d| d.2.len() == 1 && (d.2[0] - gammas()[9]).abs() < 1e-12)
    );
    assert!(kept.iter().all(|s| s.gammas.len() == 9));
    let f = run(kept);
    for id in ["F1a", "F1b", "F2", "F3", "F4a", "F4b", "F5"] {
        assert_eq!(
            get(&f, id).verdict,
            get(&clean, id).verdict,
            "{id}: {}",
            get(&f, id).value
        );
    }
}
