//! The paper's Fig. 8 (φ and −Tr Σ against ε of Eq. 2 at one width, with the Γ panels of its insets) and
//! the ε readings of Eq. 2 against the measured ε of Eq. 1.

use super::labels::{EPS_EQ2_H, EPS_EQ2_ZCM, EPS_MEASURED, GAMMA, MINUS_TR_SIGMA, PHI, layer_title};
use super::systems::{Systems, fmt_dim, itself, neg, pt, pt_at, same};
use crate::ensemble::rows::{EnsembleRow, Stat};
use crate::plot::render::{Grid, Panel, Pt, Series};

/// The width Fig. 8 shows by default: the widest with two heights or more (None when there is none).
pub fn fig8_default_width(rows: &[EnsembleRow]) -> Option<f64> {
    let sys = Systems::new(rows.iter());
    sys.distinct(|s| s.0)
        .into_iter()
        .filter(|&w| sys.list.iter().filter(|s| same(s.0, w)).count() >= 2)
        .fold(None, |acc: Option<f64>, w| Some(acc.map_or(w, |a| a.max(w))))
}

/// Fig. 8 at width `width`: (a) φ and (b) −Tr Σ against ε of Eq. 2 (h₀ = h, the paper's), (c, d) against
/// Γ (the paper's insets), (e, f) against ε of Eq. 2 with h₀ = z_cm at rest, (g, h) against measured ε.
pub(crate) fn fig8(sys: &Systems, means: &[EnsembleRow], width: f64, layer: &str) -> Grid {
    let at = |w: f64, _: f64| same(w, width);
    let p = |title: &str, x: &str, y: &str, f: &dyn Fn(&EnsembleRow) -> Pt| Panel {
        title: title.into(),
        x_label: x.into(),
        y_label: y.into(),
        series: sys.series(means, itself, f, at),
    };
    Grid::with_cols(
        vec![
            p("(a) φ vs ε (Eq. 2, h₀ = h)", EPS_EQ2_H, PHI, &|r| {
                pt_at(r.eps_eq2, r.phi)
            }),
            p(
                "(b) −Tr Σ vs ε (Eq. 2, h₀ = h)",
                EPS_EQ2_H,
                MINUS_TR_SIGMA,
                &|r| pt_at(r.eps_eq2, neg(r.tr)),
            ),
            p("(c) inset of (a): φ vs Γ", GAMMA, PHI, &|r| {
                pt_at(r.gamma, r.phi)
            }),
            p("(d) inset of (b): −Tr Σ vs Γ", GAMMA, MINUS_TR_SIGMA, &|r| {
                pt_at(r.gamma, neg(r.tr))
            }),
            p("(e) φ vs ε (Eq. 2, h₀ = z_cm)", EPS_EQ2_ZCM, PHI, &|r| {
                pt_at(r.eps_rest(), r.phi)
            }),
            p(
                "(f) −Tr Σ vs ε (Eq. 2, h₀ = z_cm)",
                EPS_EQ2_ZCM,
                MINUS_TR_SIGMA,
                &|r| pt_at(r.eps_rest(), neg(r.tr)),
            ),
            p("(g) φ vs measured ε (Eq. 1)", EPS_MEASURED, PHI, &|r| {
                pt(r.eps_measured, r.phi)
            }),
            p(
                "(h) −Tr Σ vs measured ε (Eq. 1)",
                EPS_MEASURED,
                MINUS_TR_SIGMA,
                &|r| pt(r.eps_measured, neg(r.tr)),
            ),
        ],
        2,
    )
    .titled(layer_title(&format!("Fig. 8, L = {}", fmt_dim(width)), layer))
}

/// Measured ε (Eq. 1) against each reading of Eq. 2, all systems; the line ε_measured = ε_Eq.2 drawn as a
/// series of its own.
pub(crate) fn eps_readings(sys: &Systems, means: &[EnsembleRow]) -> Grid {
    let diagonal = |xs: Vec<f64>| {
        let lo = xs.iter().copied().fold(f64::MAX, f64::min);
        let hi = xs.iter().copied().fold(f64::MIN, f64::max);
        let style = crate::plot::render::style_for(sys.list.len());
        Series::identity(style, "ε measured = ε of Eq. 2", lo, hi)
    };
    let eps = |r: &EnsembleRow| Stat {
        mean: r.eps_measured.mean,
        err: r.eps_measured.err,
    };
    let mut a = sys.series(means, itself, |r| pt_at(r.eps_eq2, eps(r)), |_, _| true);
    a.push(diagonal(means.iter().map(|r| r.eps_eq2).collect()));
    let mut b = sys.series(means, itself, |r| pt_at(r.eps_rest(), eps(r)), |_, _| true);
    b.push(diagonal(means.iter().map(EnsembleRow::eps_rest).collect()));
    Grid::with_cols(
        vec![
            Panel {
                title: "(a) against Eq. 2 with h₀ = h".into(),
                x_label: EPS_EQ2_H.into(),
                y_label: EPS_MEASURED.into(),
                series: a,
            },
            Panel {
                title: "(b) against Eq. 2 with h₀ = z_cm at rest".into(),
                x_label: EPS_EQ2_ZCM.into(),
                y_label: EPS_MEASURED.into(),
                series: b,
            },
        ],
        2,
    )
    .titled("Measured ε (Eq. 1) against the two readings of Eq. 2".into())
}
