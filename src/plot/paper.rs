//! The paper's Figs. 1 and 5–8 with all their panels, each from the layer the paper uses for it (means:
//! the thin layer; Figs. 5–7: the fluctuation layer), and the ε readings of Eq. 2 against Eq. 1.

use super::figures::{
    DPHI, DPHI_NA, DTR, DTR_NA, EPS_MEASURED, GAMMA, MINUS_TR_SIGMA, PHI, Systems, fmt_dim, itself, letter,
    neg, pt, pt_at, same,
};
use super::render::{Grid, Panel, Pt, Series};
use crate::ensemble::rows::{EnsembleRow, Stat};

const EPS_EQ2_H: &str = "ε = 1 + (Aω)²/(2gh)";
const EPS_EQ2_ZCM: &str = "ε = 1 + (Aω)²/(2g z_cm)";

/// "layer D10_T15_M2: 10 d below the surface, 15 d thick" for a figure's title.
pub(crate) fn layer_title(what: &str, layer: &str) -> String {
    match crate::analysis::layer::LayerParams::from_name(layer) {
        Some(p) => format!(
            "{what} — layer {layer}: {} d below the {} surface, {} d thick",
            p.depth,
            if p.flat { "mean (flat)" } else { "free" },
            p.thickness
        ),
        None => format!("{what} — layer {layer}"),
    }
}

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

/// Fig. 1: the systems — nominal height h against width L, one marker per system, N in the legend.
pub(crate) fn fig1(sys: &Systems, rows: &[EnsembleRow]) -> Grid {
    let series = sys
        .list
        .iter()
        .enumerate()
        .filter_map(|(i, &(w, h))| {
            let n = rows
                .iter()
                .find(|r| same(r.width, w) && same(r.height, h))?
                .n_grains;
            Some(Series {
                style: sys.style(i),
                label: format!("L = {}, h = {}: N = {n}", fmt_dim(w), fmt_dim(h)),
                points: vec![Pt {
                    x: w,
                    y: h,
                    xerr: 0.0,
                    yerr: 0.0,
                    hollow: false,
                }],
            })
        })
        .collect();
    Grid::with_cols(
        vec![Panel {
            title: "Fig. 1 — the systems: width L, nominal height h = int(N/L)".into(),
            x_label: "L (d)".into(),
            y_label: "h (d)".into(),
            series,
        }],
        1,
    )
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
        Series {
            style: super::render::style_for(sys.list.len()),
            label: "ε measured = ε of Eq. 2".into(),
            points: [lo, hi]
                .into_iter()
                .map(|x| Pt {
                    x,
                    y: x,
                    xerr: 0.0,
                    yerr: 0.0,
                    hollow: false,
                })
                .collect(),
        }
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
