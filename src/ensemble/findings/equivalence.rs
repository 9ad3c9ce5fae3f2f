//! Equivalence of two systems by two one-sided tests (TOST), the intersection–union way: two systems are
//! equivalent in φ (or Tr Σ) when at every Γ both share, the 90 % interval of their difference lies inside
//! ±margin; they differ beyond the margin when, at some Γ, the 95 % interval (Bonferroni over the Γ) lies
//! entirely outside it. Used by F2 (widths).

use super::rules::{self, Outcome};
use super::stats::t_quantile;
use super::{Q, System};

/// The difference of `q` between `a` and `b` at one Γ.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Difference {
    /// Γ.
    pub gamma: f64,
    /// a − b.
    pub d: f64,
    /// Its standard error (pooled errors of each side, [`System::pooled`]).
    pub se: f64,
    /// Welch–Satterthwaite degrees of freedom.
    pub nu: f64,
    /// The margin at this Γ.
    pub margin: f64,
}

/// The margin of `q` at a value `v` of it: [`rules::PHI_MARGIN`] for φ, [`rules::TR_MARGIN`] |v| for Tr Σ.
pub fn margin(q: Q, v: f64) -> f64 {
    match q {
        Q::Tr => rules::TR_MARGIN * v.abs(),
        _ => rules::PHI_MARGIN,
    }
}

/// The differences of `q` (φ or Tr Σ) at every Γ that `a` and `b` share; the margin from `b`'s value.
pub fn differences(a: &System, b: &System, q: Q) -> Vec<Difference> {
    (0..a.gammas.len())
        .filter_map(|k| {
            let j = b.gammas.iter().position(|&g| g == a.gammas[k])?;
            let (ma, sa, na) = a.pooled(q, k);
            let (mb, sb, nb) = b.pooled(q, j);
            let se = (sa * sa + sb * sb).sqrt();
            let nu = se.powi(4) / (sa.powi(4) / na + sb.powi(4) / nb);
            Some(Difference {
                gamma: a.gammas[k],
                d: ma - mb,
                se,
                nu,
                margin: margin(q, mb),
            })
        })
        .collect()
}

/// The equivalence test over a set of differences: `Inside` (equivalent within the margin), `Outside`
/// (differ beyond it), `Open`; and the largest |d| + t₀.₉₅ se over Γ (the margin the data could certify).
pub fn equivalence(ds: &[Difference]) -> (Outcome, f64) {
    if ds.is_empty() {
        return (Outcome::Open, f64::NAN);
    }
    let tost = |x: &Difference| t_quantile(rules::LEVEL, x.nu);
    let beyond = |x: &Difference| t_quantile(0.5 * rules::LEVEL / ds.len() as f64, x.nu);
    let bound = ds
        .iter()
        .map(|x| x.d.abs() + tost(x) * x.se)
        .fold(f64::MIN, f64::max);
    let all_inside = ds.iter().all(|x| x.d.abs() + tost(x) * x.se <= x.margin);
    let some_outside = ds.iter().any(|x| x.d.abs() - beyond(x) * x.se > x.margin);
    let outcome = if all_inside {
        Outcome::Inside
    } else if some_outside {
        Outcome::Outside
    } else {
        Outcome::Open
    };
    (outcome, bound)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ensemble::findings::curves::synthetic;

    /// A system whose φ is `phi(k)` with realization offsets of ±`spread` and within-window sd `sd`.
    fn sys(width: f64, r: usize, phi: impl Fn(usize) -> f64, spread: f64, sd: f64) -> System {
        let g = [20.0, 14.0, 10.0, 7.0, 5.0];
        synthetic(width, 40.0, &g, &[1.0; 5], r, |q, i, k| match q {
            Q::Phi => phi(k) + spread * (i as f64 - 0.5 * (r as f64 - 1.0)),
            Q::DPhi => sd,
            Q::TauPhi | Q::TauTr => 0.5,
            Q::Tr => -20.0,
            _ => 1.0,
        })
    }

    #[test]
    fn equivalent_different_and_open_widths() {
        let base = |k: usize| 0.82 - 0.002 * k as f64;
        let wide = sys(55.3, 3, base, 0.0005, 0.004);
        // Same curve: equivalent within 0.006.
        let same = sys(27.3, 3, base, 0.0005, 0.004);
        let (o, bound) = equivalence(&differences(&same, &wide, Q::Phi));
        assert_eq!(o, Outcome::Inside, "{bound}");
        assert!(bound < 0.006);
        // 0.02 apart: beyond the margin.
        let off = sys(27.3, 3, |k| base(k) + 0.02, 0.0005, 0.004);
        assert_eq!(equivalence(&differences(&off, &wide, Q::Phi)).0, Outcome::Outside);
        // 0.006 apart with errors of ~0.003: neither.
        let near = sys(27.3, 3, |k| base(k) + 0.006, 0.003, 0.004);
        assert_eq!(equivalence(&differences(&near, &wide, Q::Phi)).0, Outcome::Open);
    }

    #[test]
    fn pooled_error_is_the_larger_of_the_two_estimates() {
        // Within-window sd 0.004, K = 16, τ = 0.5, R = 3: se_K = 0.004 / √48 = 5.77e-4; realization spread
        // ±0.0005 around the mean: s_R = 0.0005, se_R = 2.89e-4 < se_K.
        let s = sys(27.3, 3, |_| 0.82, 0.0005, 0.004);
        let (m, se, nu) = s.pooled(Q::Phi, 0);
        assert!((m - 0.82).abs() < 1e-12);
        assert!((se - 0.004 / 48f64.sqrt()).abs() < 1e-12, "{se}");
        assert!((nu - 45.0).abs() < 1e-9, "{nu}");
        // Spread ±0.005: the realization error wins, with R − 1 degrees of freedom.
        let s = sys(27.3, 3, |_| 0.82, 0.005, 0.004);
        let (_, se, nu) = s.pooled(Q::Phi, 0);
        assert!((se - 0.005 / 3f64.sqrt()).abs() < 1e-12, "{se}");
        assert_eq!(nu, 2.0);
    }
}
