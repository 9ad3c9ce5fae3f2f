//! The rules the findings are judged by, in one place and with a version the report prints. They were
//! written on the development campaign (`pipelines/findings-development.toml`, seeds 101–108) and frozen
//! before the confirmation campaign (`pipelines/findings.toml`, seeds 9001–9003) was analysed; a rule
//! changed after that needs a campaign with fresh seeds. docs/findings/rules.md gives each rule in words.
//!
//! Every rule has three outcomes reachable from data: an interval inside the paper's claim (reproduced),
//! an interval that excludes it (not reproduced), or neither (not resolved). Only points that pass the
//! stationarity tests of `ensemble::stationarity` enter.

/// Version of the rules; printed in the report next to every verdict.
pub const VERSION: &str = "findings-rules 2 (2026-12-21)";

/// Two-sided level of every interval (95 %); equivalence tests use two one-sided tests at this level
/// each (a 90 % interval inside the margin).
pub const LEVEL: f64 = 0.05;

/// Bootstrap resamples of the realizations per interval (percentile intervals).
pub const BOOTSTRAP: usize = 4000;

/// F2, F7: equivalence margin of φ between two systems or layers (0.006: a quarter of the fall of φ across
/// the ramp in the paper's Fig. 3, and twice its smallest error bars).
pub const PHI_MARGIN: f64 = 0.006;

/// F2, F7: equivalence margin of Tr Σ, relative to |Tr Σ| (10 %).
pub const TR_MARGIN: f64 = 0.10;

/// F2: widths at which the paper claims independence (L ≳ 50 d); a pair that differs can contradict the
/// claim only when both widths are at least this.
pub const WIDE: f64 = 45.0;

/// F3: the paper's exponent of Δq ∝ N_a^(−β) (√N_a scaling), and the alternative of no scaling.
pub const BETA_PAPER: f64 = 0.5;
/// F3: the alternative β (fluctuations independent of the layer population).
pub const BETA_NONE: f64 = 0.0;

/// F4a: the exponent α of the collapse variable Γ / h^α of Eq. 2 (ε − 1 = Γ² g / (2 ω² h), so ε collapses
/// the heights when α = 1/2), and the alternative that Γ itself does (α = 0).
pub const ALPHA_EPS: f64 = 0.5;
/// F4a: the alternative α.
pub const ALPHA_GAMMA: f64 = 0.0;
/// F4a: the grid of α searched, (low, high, step).
pub const ALPHA_GRID: (f64, f64, f64) = (-0.5, 1.5, 0.01);

/// F4b: the low-ε points are the matched pairs in the lower half of the matched ε range; the difference
/// is negligible when its interval lies above −this fraction of the shorter column's −Tr Σ.
pub const F4B_NEGLIGIBLE: f64 = 0.05;

/// F5: "at least one order of magnitude smaller" (Sec. IV A): Σyy / Σxx and Σyy / Σzz at most 1/10.
pub const SYY_RATIO: f64 = 0.1;

/// F6: linear pressure: the deep-to-near-surface slope ratio within 1 ± this, per system (no pooling).
pub const F6_MARGIN: f64 = 0.10;

/// F7: a thickness sweep centred on one depth; means converge when every layer of at least this
/// thickness is equivalent to the thickest (margins [`PHI_MARGIN`], [`TR_MARGIN`]).
pub const F7_CONVERGED_FROM: f64 = 3.0;
/// F7: fluctuations "need thicker layers": Δφ√N_a of the 3 d layer against the 15 d layer, a ratio
/// outside 1 ± this.
pub const F7_FLUCT_MARGIN: f64 = 0.10;
/// F7: columns tall enough for the sweep (its 15 d layer keeps at least 10 d of bed beneath).
pub const F7_MIN_HEIGHT: f64 = 35.0;

/// F8: extra scatter of the flat layer: the ratio of its ΔTrΣ√N_a to the following layer's, pooled over
/// Γ; no extra scatter when the interval lies inside 1 ± this.
pub const F8_MARGIN: f64 = 0.10;

/// A verdict from an interval [lo, hi] of a quantity the paper says lies inside [a, b]: reproduced when
/// the interval is inside, not reproduced when it is outside (disjoint), else not resolved.
pub fn inside(lo: f64, hi: f64, a: f64, b: f64) -> Outcome {
    if !(lo.is_finite() && hi.is_finite()) {
        Outcome::Open
    } else if lo >= a && hi <= b {
        Outcome::Inside
    } else if hi < a || lo > b {
        Outcome::Outside
    } else {
        Outcome::Open
    }
}

/// Where an interval lies against a claimed range.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// Entirely inside.
    Inside,
    /// Entirely outside.
    Outside,
    /// Straddles an end (or has no finite ends).
    Open,
}

/// A verdict from an exponent's interval: reproduced when it holds `paper` and excludes `alternative`,
/// not reproduced when it excludes `paper`, else not resolved.
pub fn exponent(lo: f64, hi: f64, paper: f64, alternative: f64) -> Outcome {
    let holds = |x: f64| lo <= x && x <= hi;
    if !(lo.is_finite() && hi.is_finite()) {
        Outcome::Open
    } else if !holds(paper) {
        Outcome::Outside
    } else if !holds(alternative) {
        Outcome::Inside
    } else {
        Outcome::Open
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn intervals_reach_all_three_outcomes() {
        assert_eq!(inside(0.95, 1.05, 0.9, 1.1), Outcome::Inside);
        assert_eq!(inside(1.12, 1.3, 0.9, 1.1), Outcome::Outside);
        assert_eq!(inside(1.0, 1.2, 0.9, 1.1), Outcome::Open);
        assert_eq!(inside(f64::NAN, 1.0, 0.9, 1.1), Outcome::Open);
        assert_eq!(exponent(0.34, 0.63, 0.5, 0.0), Outcome::Inside);
        assert_eq!(exponent(-0.1, 0.3, 0.5, 0.0), Outcome::Outside);
        assert_eq!(exponent(-0.2, 0.7, 0.5, 0.0), Outcome::Open);
    }
}
