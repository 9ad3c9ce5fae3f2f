//! The paper's Figs. 5–7 with all their panels, from the fluctuation layer as the paper's: the scaled
//! fluctuations against φ and −Tr Σ per group of systems, Tr Σ against φ, and the phase diagram.

use super::labels::{DPHI, DPHI_NA, DTR, DTR_NA, MINUS_TR_SIGMA, PHI, layer_title};
use super::systems::{Systems, fmt_dim, itself, letter, neg, pt, same};
use crate::ensemble::rows::EnsembleRow;
use crate::plot::render::{Grid, Panel};

/// Groups of systems a panel can show: every distinct h and every distinct L that holds two systems or more.
enum Group {
    All,
    Height(f64),
    Width(f64),
}

fn groups(sys: &Systems) -> Vec<Group> {
    let mut out = Vec::new();
    for h in sys.distinct(|s| s.1) {
        if sys.list.iter().filter(|s| same(s.1, h)).count() >= 2 {
            out.push(Group::Height(h));
        }
    }
    for w in sys.distinct(|s| s.0) {
        if sys.list.iter().filter(|s| same(s.0, w)).count() >= 2 {
            out.push(Group::Width(w));
        }
    }
    if out.is_empty() {
        out.push(Group::All);
    }
    out
}

fn keep(g: &Group, w: f64, h: f64) -> bool {
    match g {
        Group::All => true,
        Group::Height(v) => same(h, *v),
        Group::Width(v) => same(w, *v),
    }
}

fn group_name(g: &Group) -> String {
    match g {
        Group::All => "all systems".into(),
        Group::Height(h) => format!("h = {}", fmt_dim(*h)),
        Group::Width(w) => format!("L = {}", fmt_dim(*w)),
    }
}

/// Fig. 5 (a–h as the paper): Δφ against φ for all systems, Δφ√N_a against φ per group of systems
/// (each h and each L with two systems or more), then the same for Tr Σ; all from the fluctuation layer.
pub(crate) fn fig5(sys: &Systems, fluct: &[EnsembleRow], layer: &str) -> Grid {
    let gs = groups(sys);
    let mut panels = Vec::new();
    let mut k = 0;
    let mut next = || {
        k += 1;
        letter(k - 1)
    };
    panels.push(Panel {
        title: format!("{} Δφ vs φ, all systems", next()),
        x_label: PHI.into(),
        y_label: DPHI.into(),
        series: sys.series(fluct, itself, |r| pt(r.phi, r.dphi), |_, _| true),
    });
    for g in &gs {
        panels.push(Panel {
            title: format!("{} Δφ √N_a vs φ, {}", next(), group_name(g)),
            x_label: PHI.into(),
            y_label: DPHI_NA.into(),
            series: sys.series(fluct, itself, |r| pt(r.phi, r.dphi_sqrt_na), |w, h| keep(g, w, h)),
        });
    }
    panels.push(Panel {
        title: format!("{} ΔTr Σ vs −Tr Σ, all systems", next()),
        x_label: MINUS_TR_SIGMA.into(),
        y_label: DTR.into(),
        series: sys.series(fluct, itself, |r| pt(neg(r.tr), r.dtr), |_, _| true),
    });
    for g in &gs {
        panels.push(Panel {
            title: format!("{} ΔTr Σ √N_a vs −Tr Σ, {}", next(), group_name(g)),
            x_label: MINUS_TR_SIGMA.into(),
            y_label: DTR_NA.into(),
            series: sys.series(
                fluct,
                itself,
                |r| pt(neg(r.tr), r.dtr_sqrt_na),
                |w, h| keep(g, w, h),
            ),
        });
    }
    let cols = gs.len() + 1;
    Grid::with_cols(panels, cols).titled(layer_title("Fig. 5", layer))
}

/// Fig. 6: −Tr Σ against φ per height (systems of the same h together), from the fluctuation layer.
pub(crate) fn fig6(sys: &Systems, fluct: &[EnsembleRow], layer: &str) -> Grid {
    let mut panels = vec![Panel {
        title: "(a) −Tr Σ vs φ, all systems".into(),
        x_label: PHI.into(),
        y_label: MINUS_TR_SIGMA.into(),
        series: sys.series(fluct, itself, |r| pt(r.phi, neg(r.tr)), |_, _| true),
    }];
    for (i, h) in sys.distinct(|s| s.1).into_iter().enumerate() {
        if sys.list.iter().filter(|s| same(s.1, h)).count() < 2 {
            continue;
        }
        panels.push(Panel {
            title: format!("{} −Tr Σ vs φ, h = {}", letter(i + 1), fmt_dim(h)),
            x_label: PHI.into(),
            y_label: MINUS_TR_SIGMA.into(),
            series: sys.series(fluct, itself, |r| pt(r.phi, neg(r.tr)), |_, hh| same(hh, h)),
        });
    }
    let n = panels.len();
    Grid::with_cols(panels, n.min(3)).titled(layer_title("Fig. 6", layer))
}

/// Fig. 7: the phase diagram — φ against −Tr Σ, φ against Δφ√N_a, ΔTr Σ√N_a against −Tr Σ — all from the
/// fluctuation layer, as the paper's.
pub(crate) fn fig7(sys: &Systems, fluct: &[EnsembleRow], layer: &str) -> Grid {
    let all = |_: f64, _: f64| true;
    Grid::with_cols(
        vec![
            Panel {
                title: "(a) φ vs −Tr Σ".into(),
                x_label: MINUS_TR_SIGMA.into(),
                y_label: PHI.into(),
                series: sys.series(fluct, itself, |r| pt(neg(r.tr), r.phi), all),
            },
            Panel {
                title: "(b) φ vs Δφ √N_a".into(),
                x_label: DPHI_NA.into(),
                y_label: PHI.into(),
                series: sys.series(fluct, itself, |r| pt(r.dphi_sqrt_na, r.phi), all),
            },
            Panel {
                title: "(c) ΔTr Σ √N_a vs −Tr Σ".into(),
                x_label: MINUS_TR_SIGMA.into(),
                y_label: DTR_NA.into(),
                series: sys.series(fluct, itself, |r| pt(neg(r.tr), r.dtr_sqrt_na), all),
            },
        ],
        3,
    )
    .titled(layer_title("Fig. 7", layer))
}
