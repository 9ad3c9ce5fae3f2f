//! The statistics the findings are judged with: means and standard errors over realizations, χ² tests of
//! agreement, and a deterministic bootstrap over realizations.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Mean and standard error (standard deviation over the values, n − 1, divided by √n); the error is NaN
/// for fewer than two values.
pub fn mean_se(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    if v.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let m = v.iter().sum::<f64>() / n;
    if v.len() < 2 {
        return (m, f64::NAN);
    }
    let var = v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1.0);
    (m, (var / n).sqrt())
}

/// Standard deviation (n − 1) of `v`; NaN for fewer than two values.
pub fn std_dev(v: &[f64]) -> f64 {
    mean_se(v).1 * (v.len() as f64).sqrt()
}

/// ln Γ(x) for x > 0 (Lanczos, g = 7, 9 terms; relative error below 1e-13).
fn ln_gamma(x: f64) -> f64 {
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let t = x + 7.5;
    let s: f64 = C[0] + (1..9).map(|k| C[k] / (x + k as f64)).sum::<f64>();
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + s.ln()
}

/// The regularised upper incomplete gamma function Q(a, x) (series below a + 1, continued fraction above).
fn gamma_q(a: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 1.0;
    }
    let lead = (-x + a * x.ln() - ln_gamma(a)).exp();
    if x < a + 1.0 {
        let (mut term, mut sum, mut ap) = (1.0 / a, 1.0 / a, a);
        for _ in 0..1000 {
            ap += 1.0;
            term *= x / ap;
            sum += term;
            if term.abs() < sum.abs() * 1e-15 {
                break;
            }
        }
        (1.0 - sum * lead).clamp(0.0, 1.0)
    } else {
        // Lentz's method for the continued fraction of Q.
        let tiny = 1e-300;
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / tiny;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..1000 {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < tiny {
                d = tiny;
            }
            c = b + an / c;
            if c.abs() < tiny {
                c = tiny;
            }
            d = 1.0 / d;
            let del = d * c;
            h *= del;
            if (del - 1.0).abs() < 1e-15 {
                break;
            }
        }
        (lead * h).clamp(0.0, 1.0)
    }
}

/// The continued fraction of the regularised incomplete beta function (modified Lentz).
fn beta_cf(a: f64, b: f64, x: f64) -> f64 {
    let tiny = 1e-300;
    let (qab, qap, qam) = (a + b, a + 1.0, a - 1.0);
    let mut c = 1.0;
    let mut d = 1.0 - qab * x / qap;
    if d.abs() < tiny {
        d = tiny;
    }
    d = 1.0 / d;
    let mut h = d;
    for m in 1..1000 {
        let m = m as f64;
        let m2 = 2.0 * m;
        for aa in [
            m * (b - m) * x / ((qam + m2) * (a + m2)),
            -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2)),
        ] {
            d = 1.0 + aa * d;
            if d.abs() < tiny {
                d = tiny;
            }
            c = 1.0 + aa / c;
            if c.abs() < tiny {
                c = tiny;
            }
            d = 1.0 / d;
            h *= d * c;
        }
        if (d * c - 1.0).abs() < 1e-15 {
            break;
        }
    }
    h
}

/// The regularised incomplete beta function I_x(a, b).
pub fn inc_beta(a: f64, b: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    if x >= 1.0 {
        return 1.0;
    }
    let front = (ln_gamma(a + b) - ln_gamma(a) - ln_gamma(b) + a * x.ln() + b * (1.0 - x).ln()).exp();
    if x < (a + 1.0) / (a + b + 2.0) {
        front * beta_cf(a, b, x) / a
    } else {
        1.0 - front * beta_cf(b, a, 1.0 - x) / b
    }
}

/// P(|T_ν| ≥ |t|) for Student's t with ν degrees of freedom.
pub fn t_two_sided(t: f64, nu: f64) -> f64 {
    inc_beta(0.5 * nu, 0.5, nu / (nu + t * t))
}

/// P(|Z| ≥ |z|) for a standard normal Z.
pub fn normal_two_sided(z: f64) -> f64 {
    if !z.is_finite() {
        return if z.is_nan() { f64::NAN } else { 0.0 };
    }
    gamma_q(0.5, 0.5 * z * z)
}

/// P(F ≥ f) for Fisher's F with (d1, d2) degrees of freedom.
pub fn f_sf(f: f64, d1: f64, d2: f64) -> f64 {
    if !(f.is_finite() && d1 > 0.0 && d2 > 0.0) {
        return f64::NAN;
    }
    if f <= 0.0 {
        return 1.0;
    }
    inc_beta(0.5 * d2, 0.5 * d1, d2 / (d2 + d1 * f))
}

/// The t with P(T_ν ≥ t) = `upper` (one-sided), for 0 < upper < 1/2, by bisection on [`t_two_sided`].
pub fn t_quantile(upper: f64, nu: f64) -> f64 {
    if !(nu > 0.0 && upper > 0.0 && upper < 0.5) {
        return f64::NAN;
    }
    let (mut lo, mut hi) = (0.0_f64, 1.0_f64);
    while t_two_sided(hi, nu) > 2.0 * upper {
        hi *= 2.0;
        if hi > 1e12 {
            return f64::INFINITY;
        }
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if t_two_sided(mid, nu) > 2.0 * upper {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The `q`-quantile (0 ≤ q ≤ 1) of `v` by linear interpolation between order statistics (the percentile
/// bootstrap's interval ends); NaN values are left out.
pub fn quantile(v: &[f64], q: f64) -> f64 {
    let mut s: Vec<f64> = v.iter().copied().filter(|x| !x.is_nan()).collect();
    if s.is_empty() {
        return f64::NAN;
    }
    s.sort_by(f64::total_cmp);
    let pos = q.clamp(0.0, 1.0) * (s.len() - 1) as f64;
    let (k, frac) = (pos.floor() as usize, pos - pos.floor());
    if k + 1 < s.len() {
        s[k] + frac * (s[k + 1] - s[k])
    } else {
        s[k]
    }
}

/// Welch–Satterthwaite degrees of freedom of the difference of two means with standard errors `sa`,
/// `sb` from `ra`, `rb` values.
pub fn welch_dof(sa: f64, ra: usize, sb: f64, rb: usize) -> f64 {
    let (va, vb) = (sa * sa, sb * sb);
    (va + vb).powi(2) / (va * va / (ra as f64 - 1.0) + vb * vb / (rb as f64 - 1.0))
}

/// P(χ²_k ≥ x): the probability that k standard normal deviates give a χ² at least `x`.
pub fn chi2_sf(x: f64, k: usize) -> f64 {
    if k == 0 {
        return f64::NAN;
    }
    gamma_q(0.5 * k as f64, 0.5 * x)
}

/// A χ² test of "these differences are zero": Σ (d/σ)², its degrees of freedom and p-value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Chi2 {
    /// Σ (d/σ)².
    pub chi2: f64,
    /// Number of terms.
    pub dof: usize,
    /// P(χ²_dof ≥ chi2).
    pub p: f64,
}

impl Chi2 {
    /// From (difference, its standard error) pairs; pairs with a non-finite or zero error are skipped.
    pub fn of(terms: impl IntoIterator<Item = (f64, f64)>) -> Chi2 {
        let (mut chi2, mut dof) = (0.0, 0);
        for (d, s) in terms {
            if d.is_finite() && s.is_finite() && s > 0.0 {
                chi2 += (d / s) * (d / s);
                dof += 1;
            }
        }
        Chi2 {
            chi2,
            dof,
            p: chi2_sf(chi2, dof),
        }
    }
    /// From (difference, its standard error, the error's degrees of freedom) triples, for errors estimated
    /// from a few realizations: each term is a Student t test, and the p-value combines their p-values by
    /// Fisher's method (−2 Σ ln p against χ² with 2n degrees of freedom), so a handful of realizations does
    /// not pass noise in the error estimates off as differences. χ² and dof are as in [`Chi2::of`].
    pub fn of_t(terms: impl IntoIterator<Item = (f64, f64, f64)>) -> Chi2 {
        let (mut chi2, mut dof, mut fisher) = (0.0, 0, 0.0);
        for (d, s, nu) in terms {
            if d.is_finite() && s.is_finite() && s > 0.0 && nu.is_finite() && nu > 0.0 {
                let t = d / s;
                chi2 += t * t;
                dof += 1;
                fisher -= 2.0 * t_two_sided(t, nu).max(1e-300).ln();
            }
        }
        Chi2 {
            chi2,
            dof,
            p: chi2_sf(fisher, 2 * dof),
        }
    }
    /// The root-mean-square difference in units of its error, √(χ²/dof).
    pub fn rms_z(&self) -> f64 {
        (self.chi2 / self.dof as f64).sqrt()
    }
    /// `χ²/dof = 1.23 (p = 0.28)`.
    pub fn describe(&self) -> String {
        format!("χ²/dof = {:.2}/{} (p = {})", self.chi2, self.dof, fmt_p(self.p))
    }
}

/// A p-value to two significant figures, or `< 1e-4`.
pub fn fmt_p(p: f64) -> String {
    if !p.is_finite() {
        "–".into()
    } else if p < 1e-4 {
        "< 1e-4".into()
    } else {
        format!("{:.2}", p)
    }
}

/// Significance level below which a χ² test says "these differ".
pub const ALPHA: f64 = 0.05;
/// Standard errors a difference must exceed to count as resolved.
pub const Z_RESOLVED: f64 = 2.0;

/// Bootstrap resamples of `n` realizations (indices drawn with replacement), `b` of them, from a fixed
/// seed so that a report is reproducible bit for bit.
pub fn bootstrap_indices(n: usize, b: usize, seed: u64) -> Vec<Vec<usize>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..b)
        .map(|_| (0..n).map(|_| rng.random_range(0..n)).collect())
        .collect()
}

/// Realizations needed for an effect of z standard errors with `r` realizations to reach [`Z_RESOLVED`]
/// (the error falls as 1/√R).
pub fn realizations_needed(z: f64, r: usize) -> usize {
    if !z.is_finite() || z.abs() < 1e-9 {
        return usize::MAX;
    }
    ((Z_RESOLVED / z.abs()).powi(2) * r as f64).ceil() as usize
}

/// "about 40 realizations per system would resolve …" or, for an effect of no measurable size, what
/// that means.
pub fn needs(z: f64, r: usize, what: &str) -> String {
    match realizations_needed(z, r) {
        n if n == usize::MAX || !z.is_finite() => {
            format!("the measured {what} is zero or has no error estimate: more realizations")
        }
        n => format!(
            "the {what} is {z:.1} σ; about {n} realizations per system would resolve one of this size"
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chi2_survival_matches_tables() {
        // Tabulated quantiles: P(χ²_1 ≥ 3.841) = 0.05, P(χ²_5 ≥ 11.07) = 0.05, P(χ²_10 ≥ 23.21) = 0.01,
        // P(χ²_2 ≥ x) = exp(−x/2) exactly.
        assert!((chi2_sf(3.841_459, 1) - 0.05).abs() < 1e-6);
        assert!((chi2_sf(11.070_50, 5) - 0.05).abs() < 1e-6);
        assert!((chi2_sf(23.209_25, 10) - 0.01).abs() < 1e-6);
        for x in [0.1, 1.0, 4.0, 30.0] {
            assert!((chi2_sf(x, 2) - (-x / 2.0f64).exp()).abs() < 1e-12, "{x}");
        }
        assert_eq!(chi2_sf(0.0, 3), 1.0);
    }

    #[test]
    fn f_t_and_normal_tails_match_tables() {
        // F(1, ν) = t_ν²; tables: F_0.99(2, 30) = 5.390, F_0.95(4, 10) = 3.478.
        assert!((f_sf(5.390, 2.0, 30.0) - 0.01).abs() < 2e-4);
        assert!((f_sf(3.478, 4.0, 10.0) - 0.05).abs() < 2e-4);
        assert!((f_sf(2.5_f64.powi(2), 1.0, 7.0) - t_two_sided(2.5, 7.0)).abs() < 1e-12);
        assert!((normal_two_sided(1.959964) - 0.05).abs() < 1e-6);
        assert!((normal_two_sided(2.575829) - 0.01).abs() < 1e-6);
        // t_0.95: 6.314 (ν = 1), 2.132 (ν = 4), 1.812 (ν = 10).
        assert!((t_quantile(0.05, 1.0) - 6.3138).abs() < 1e-3);
        assert!((t_quantile(0.05, 4.0) - 2.1318).abs() < 1e-3);
        assert!((t_quantile(0.05, 10.0) - 1.8125).abs() < 1e-3);
        assert_eq!(quantile(&[3.0, 1.0, 2.0, f64::NAN], 0.5), 2.0);
        assert_eq!(quantile(&[0.0, 10.0], 0.25), 2.5);
    }

    #[test]
    fn student_t_matches_tables() {
        // Two-sided 5 % points: t = 12.706 (ν = 1), 2.262 (ν = 9), 1.960 (ν → ∞).
        assert!((t_two_sided(12.706_2, 1.0) - 0.05).abs() < 1e-5);
        assert!((t_two_sided(2.262_16, 9.0) - 0.05).abs() < 1e-5);
        assert!((t_two_sided(1.959_96, 1e7) - 0.05).abs() < 1e-5);
        assert_eq!(t_two_sided(0.0, 4.0), 1.0);
        // Equal errors from equal counts: ν = 2 (R − 1).
        assert!((welch_dof(1.0, 5, 1.0, 5) - 8.0).abs() < 1e-12);
        // A single t of 2.262 with 9 dof is p = 0.05 combined alone too.
        let c = Chi2::of_t([(2.262_16, 1.0, 9.0)]);
        assert!((c.p - 0.05).abs() < 1e-5, "{}", c.p);
    }

    #[test]
    fn mean_and_standard_error() {
        let (m, se) = mean_se(&[1.0, 2.0, 3.0, 4.0]);
        assert_eq!(m, 2.5);
        // sd = sqrt(5/3), se = sd / 2.
        assert!((se - (5.0f64 / 3.0).sqrt() / 2.0).abs() < 1e-15);
        assert!(mean_se(&[1.0]).1.is_nan());
    }

    #[test]
    fn realizations_needed_scales_as_z_squared() {
        assert_eq!(realizations_needed(1.0, 4), 16);
        assert_eq!(realizations_needed(2.0, 4), 4);
        assert_eq!(realizations_needed(0.0, 4), usize::MAX);
    }

    #[test]
    fn bootstrap_is_reproducible() {
        let a = bootstrap_indices(4, 50, 7);
        assert_eq!(a, bootstrap_indices(4, 50, 7));
        assert!(a.iter().flatten().all(|&k| k < 4));
    }
}
