//! Means and standard errors of the levers report: per series corrected for the correlation of successive
//! taps, plain for paired differences, and pooled over independent seeds.

/// Stationary mean and error from independent repetitions of one series: each repetition's `mean_se_autocorrelated`,
/// pooled.
pub(super) fn pooled_mean_se(series: impl Iterator<Item = Vec<f64>>) -> (f64, f64) {
    pooled(&series.map(|x| mean_se_autocorrelated(&x)).collect::<Vec<_>>())
}

/// Mean and standard error pooled over independent repetitions, each given as its own (mean, SE): the
/// mean of the means, with SE = sqrt(Σ SE_k²)/K.
pub fn pooled(per_seed: &[(f64, f64)]) -> (f64, f64) {
    let k = per_seed.len() as f64;
    let m = per_seed.iter().map(|x| x.0).sum::<f64>() / k;
    let se = per_seed.iter().map(|x| x.1 * x.1).sum::<f64>().sqrt() / k;
    (m, se)
}

/// Mean and standard error of `x`, the error inflated by the lag-1 autocorrelation ρ of the sequence as
/// sqrt((1 + ρ)/(1 − ρ)) (ρ clamped to [0, 0.9]): successive taps are not independent.
pub fn mean_se_autocorrelated(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    if x.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let m = x.iter().sum::<f64>() / n;
    if x.len() < 2 {
        return (m, f64::NAN);
    }
    let var = x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (n - 1.0);
    let c1 = x.windows(2).map(|w| (w[0] - m) * (w[1] - m)).sum::<f64>() / (n - 1.0);
    let rho = if var > 0.0 {
        (c1 / var).clamp(0.0, 0.9)
    } else {
        0.0
    };
    (m, (var / n).sqrt() * ((1.0 + rho) / (1.0 - rho)).sqrt())
}

/// Mean and plain standard error (independent samples, e.g. paired differences).
pub fn mean_se_indep(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let m = x.iter().sum::<f64>() / n;
    let var = x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
    (m, (var / n).sqrt())
}

pub(super) fn mean(x: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = x.fold((0.0, 0usize), |(s, n), v| (s + v, n + 1));
    s / n as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_and_standard_errors() {
        let (m, se) = mean_se_indep(&[1.0, 2.0, 3.0, 4.0]);
        assert_eq!(m, 2.5);
        // s² = 5/3, SE = sqrt(5/12).
        assert!((se - (5.0f64 / 12.0).sqrt()).abs() < 1e-15);
        // An alternating sequence has ρ < 0, clamped to 0: the plain error.
        let x = [1.0, -1.0, 1.0, -1.0, 1.0, -1.0];
        assert_eq!(mean_se_autocorrelated(&x).1, mean_se_indep(&x).1);
        // A slowly drifting sequence is correlated: its error is inflated.
        let y: Vec<f64> = (0..20).map(|k| (k as f64 * 0.2).sin()).collect();
        assert!(mean_se_autocorrelated(&y).1 > 1.5 * mean_se_indep(&y).1);
    }

    #[test]
    fn pooled_repetitions() {
        // Four repetitions with equal errors: the pooled error is half of one.
        let (m, se) = pooled(&[(1.0, 0.2), (2.0, 0.2), (3.0, 0.2), (4.0, 0.2)]);
        assert_eq!(m, 2.5);
        assert!((se - 0.1).abs() < 1e-15);
        // One repetition is itself.
        assert_eq!(pooled(&[(0.7, 0.03)]), (0.7, 0.03));
    }
}
