//! Is the averaged window stationary and ergodic? Per realization and Γ: the integrated autocorrelation
//! time and the drift (trend) of φ_conf and Tr Σ across the window; per system and Γ: the ergodicity ratio
//! F (scatter of the realization means against the within-window noise) and the drift z. The paper stops
//! its ramp before "independent realizations yield different (distinguishable) stationary states"
//! (Secs. III A, IV A; its Refs. [22, 23]); points that fail here are excluded from every verdict.
//!
//! Each test is at [`ALPHA_STATIONARITY`] (1 %); a point is tested on φ and Tr Σ by both tests, four tests
//! in all. The false-alarm rate of the flag on stationary AR(1) series is measured in the tests below.

use crate::ensemble::findings::stats::{f_sf, normal_two_sided};

/// Level of each stationarity test (ergodicity F, drift z), per quantity.
pub const ALPHA_STATIONARITY: f64 = 0.01;

/// Statistics of one realization's window of a quantity (the last K configurations at one Γ).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Window {
    /// Configurations K.
    pub n: usize,
    /// Mean over the window.
    pub mean: f64,
    /// Variance over the window (n − 1).
    pub var: f64,
    /// Integrated autocorrelation time τ_int (1/2 for independent configurations).
    pub tau: f64,
    /// Least-squares slope against the tap index (per tap).
    pub slope: f64,
    /// Its standard error, inflated by √(2 τ_int) for correlated residuals.
    pub slope_se: f64,
}

/// τ_int = 1/2 + Σ ρ̂(t), the sum over the initial positive sequence of the autocorrelation estimates
/// ρ̂(t) = c(t)/c(0) (stopped at the first ρ̂ ≤ 0, and at t = n/3); at least 1/2.
pub fn tau_int(x: &[f64]) -> f64 {
    let n = x.len();
    if n < 3 {
        return 0.5;
    }
    let m = x.iter().sum::<f64>() / n as f64;
    let c = |t: usize| (0..n - t).map(|i| (x[i] - m) * (x[i + t] - m)).sum::<f64>() / n as f64;
    let c0 = c(0);
    if c0 <= 0.0 {
        return 0.5;
    }
    let mut tau = 0.5;
    for t in 1..=n / 3 {
        let rho = c(t) / c0;
        if rho <= 0.0 {
            break;
        }
        tau += rho;
    }
    tau
}

/// The window statistics of `x` (ordered by tap).
pub fn window(x: &[f64]) -> Window {
    let n = x.len();
    let nf = n as f64;
    let mean = x.iter().sum::<f64>() / nf;
    let var = if n > 1 {
        x.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / (nf - 1.0)
    } else {
        f64::NAN
    };
    let tau = tau_int(x);
    let (slope, slope_se) = if n > 2 {
        let tm = 0.5 * (nf - 1.0);
        let sxx: f64 = (0..n).map(|i| (i as f64 - tm).powi(2)).sum();
        let slope = (0..n).map(|i| (i as f64 - tm) * (x[i] - mean)).sum::<f64>() / sxx;
        let rss: f64 = (0..n)
            .map(|i| (x[i] - mean - slope * (i as f64 - tm)).powi(2))
            .sum();
        (slope, (rss / (nf - 2.0) / sxx * 2.0 * tau).sqrt())
    } else {
        // Two configurations define no trend with an error: none is reported (0 ± 0).
        (0.0, 0.0)
    };
    Window {
        n,
        mean,
        var,
        tau,
        slope,
        slope_se,
    }
}

/// The ergodicity ratio F = K var(realization means) / (2 τ̄ · mean within-window variance), with τ̄ the
/// mean τ_int over realizations, and its p-value against Fisher's F(R − 1, R (K − 1) / 2τ̄): ≈ 1 when the
/// realizations sample one stationary state, large when they sit in distinguishable states. Untestable
/// (one realization, or windows without scatter and means that agree): (0, 1), no evidence against
/// stationarity; means apart with windows without scatter: (f64::MAX, 0). Always finite.
pub fn ergodicity(w: &[Window]) -> (f64, f64) {
    let r = w.len();
    if r < 2 {
        return (0.0, 1.0);
    }
    let rf = r as f64;
    let k = w.iter().map(|x| x.n as f64).sum::<f64>() / rf;
    let m = w.iter().map(|x| x.mean).sum::<f64>() / rf;
    let between = w.iter().map(|x| (x.mean - m).powi(2)).sum::<f64>() / (rf - 1.0);
    let within = w.iter().map(|x| x.var).sum::<f64>() / rf;
    let g = 2.0 * w.iter().map(|x| x.tau).sum::<f64>() / rf;
    if within.is_nan() || within <= 0.0 {
        return if between > 0.0 {
            (f64::MAX, 0.0)
        } else {
            (0.0, 1.0)
        };
    }
    let f = k * between / (g * within);
    (f, f_sf(f, rf - 1.0, rf * (k - 1.0) / g))
}

/// The drift over the window pooled over realizations: the inverse-variance mean slope in units of its
/// error, and its two-sided p-value; (0, 1) when no window has a slope error (untestable).
pub fn drift(w: &[Window]) -> (f64, f64) {
    let (mut num, mut den) = (0.0, 0.0);
    for x in w {
        if x.slope_se.is_finite() && x.slope_se > 0.0 {
            num += x.slope / (x.slope_se * x.slope_se);
            den += 1.0 / (x.slope_se * x.slope_se);
        }
    }
    if den == 0.0 {
        return (0.0, 1.0);
    }
    let z = num / den.sqrt();
    (z, normal_two_sided(z))
}

/// Stationary: no test rejects at [`ALPHA_STATIONARITY`].
pub fn stationary(p_values: &[f64]) -> bool {
    // A NaN p-value (no test possible) rejects nothing.
    p_values.iter().all(|p| p.is_nan() || *p >= ALPHA_STATIONARITY)
}

/// Taps the bed takes to relax after a change of Γ: 1 + the last tap before the window whose mean over
/// the R realizations lies farther than 2.576 σ/√R from the window mean (σ: the pooled within-window
/// standard deviation of one configuration); 0 when none does. `series[t]` is the mean at tap t of the Γ.
pub fn relaxation_taps(series: &[f64], window_start: usize, window_mean: f64, sigma: f64, r: usize) -> u32 {
    let tol = 2.575_829 * sigma / (r as f64).sqrt();
    series[..window_start.min(series.len())]
        .iter()
        .rposition(|m| (m - window_mean).abs() > tol)
        .map_or(0, |t| t as u32 + 1)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// An AR(1) series x_t = ρ x_{t−1} + √(1 − ρ²) ξ_t (unit variance, τ_int = 1/2 + ρ/(1 − ρ)) plus a
    /// drift and an offset.
    fn ar1(rng: &mut ChaCha8Rng, n: usize, rho: f64, drift: f64, offset: f64) -> Vec<f64> {
        let mut x = 0.0;
        (0..n)
            .map(|t| {
                let xi: f64 = (0..12).map(|_| rng.random::<f64>()).sum::<f64>() - 6.0;
                x = rho * x + (1.0 - rho * rho).sqrt() * xi;
                x + drift * t as f64 + offset
            })
            .collect()
    }

    /// Fraction of `trials` campaigns (R realizations of K taps) whose point is flagged.
    fn flag_rate(r: usize, k: usize, rho: f64, trend: f64, offset_sd: f64, trials: usize) -> f64 {
        let mut rng = ChaCha8Rng::seed_from_u64(42);
        let mut flagged = 0;
        for _ in 0..trials {
            let w: Vec<Window> = (0..r)
                .map(|_| {
                    let off = offset_sd * ((0..12).map(|_| rng.random::<f64>()).sum::<f64>() - 6.0);
                    window(&ar1(&mut rng, k, rho, trend, off))
                })
                .collect();
            if !stationary(&[ergodicity(&w).1, drift(&w).1]) {
                flagged += 1;
            }
        }
        flagged as f64 / trials as f64
    }

    #[test]
    fn tau_int_of_known_series() {
        // Alternating series: ρ(1) < 0, so τ = 1/2; a constant-increment ramp is strongly correlated.
        let alt: Vec<f64> = (0..16).map(|i| if i % 2 == 0 { 1.0 } else { -1.0 }).collect();
        assert_eq!(tau_int(&alt), 0.5);
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        // Long AR(1) with ρ = 0.6: τ_int = 0.5 + 0.6 / 0.4 = 2.0.
        let x = ar1(&mut rng, 200_000, 0.6, 0.0, 0.0);
        assert!((tau_int(&x[..]) - 2.0).abs() < 0.1, "{}", tau_int(&x));
    }

    #[test]
    fn drift_slope_and_error_of_a_ramp() {
        let x: Vec<f64> = (0..16).map(|i| 0.8 + 0.001 * i as f64).collect();
        let w = window(&x);
        assert!((w.slope - 0.001).abs() < 1e-12);
        assert!(w.slope_se < 1e-12);
        assert!((w.mean - 0.8075).abs() < 1e-12);
    }

    #[test]
    fn flag_fires_at_its_stated_rate_on_stationary_series_and_not_otherwise() {
        // Stationary and ergodic, R = 3, K = 16: independent and AR(1) ρ = 0.3 configurations. Two tests
        // at 1 % on one quantity: a rate near 2 %, and below 5 % even with the short-window τ bias.
        for rho in [0.0, 0.3] {
            let rate = flag_rate(3, 16, rho, 0.0, 0.0, 4000);
            eprintln!("false-alarm rate at ρ = {rho}: {rate}");
            assert!(rate < 0.05, "false alarms at ρ = {rho}: {rate}");
            assert!(rate > 0.003, "a test that never fires at ρ = {rho}: {rate}");
        }
        // A drift of 0.25 σ per tap (4 σ across the window) is flagged nearly always; 0.15 σ mostly.
        let (strong, weak) = (
            flag_rate(3, 16, 0.3, 0.25, 0.0, 1000),
            flag_rate(3, 16, 0.3, 0.15, 0.0, 1000),
        );
        eprintln!("drift flagged: {strong} at 0.25 σ/tap, {weak} at 0.15 σ/tap");
        assert!(strong > 0.95 && weak > 0.6, "{strong} {weak}");
        // Realizations in distinguishable states (offsets of sd 1 σ and 2 σ between realizations): with
        // R − 1 = 2 degrees of freedom for their scatter, P(χ²₂ > 5.1/8) = 0.73 and P(χ²₂ > 5.1/32) = 0.92.
        let (apart, far) = (
            flag_rate(3, 16, 0.0, 0.0, 1.0, 1000),
            flag_rate(3, 16, 0.0, 0.0, 2.0, 1000),
        );
        eprintln!("realizations apart flagged: {apart} (1 σ), {far} (2 σ)");
        assert!(apart > 0.6 && far > 0.85, "{apart} {far}");
    }

    #[test]
    fn relaxation_counts_the_last_tap_off_the_window_mean() {
        let s = [0.80, 0.805, 0.818, 0.8205, 0.8198, 0.8202];
        // σ = 0.004, R = 4: tolerance 0.00515; taps 0 and 1 are off, tap 2 is within.
        assert_eq!(relaxation_taps(&s, 4, 0.820, 0.004, 4), 2);
        assert_eq!(relaxation_taps(&s[2..], 2, 0.820, 0.004, 4), 0);
    }
}
