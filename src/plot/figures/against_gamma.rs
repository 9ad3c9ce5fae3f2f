//! Figs. 3 and 4: φ and −Tr Σ against Γ, for all systems and then per h and per L.

use super::labels::{GAMMA, MINUS_TR_SIGMA, PHI};
use super::systems::{Systems, fmt_dim, itself, letter, neg, pt_at, same};
use crate::ensemble::rows::EnsembleRow;
use crate::plot::render::{Grid, Panel, Pt};

/// Figs. 3 and 4: (a) all systems, then one panel per distinct h and one per distinct L (each only when
/// there is more than one such value; with one it would repeat panel (a)).
fn by_system_panels(
    sys: &Systems,
    rows: &[EnsembleRow],
    x_label: &str,
    y_label: &str,
    f: impl Fn(&EnsembleRow) -> Pt + Copy,
) -> Vec<Panel> {
    /// Which systems a panel shows.
    enum Group {
        All,
        Height(f64),
        Width(f64),
    }
    let mut groups = vec![Group::All];
    let heights = sys.distinct(|s| s.1);
    if heights.len() > 1 {
        groups.extend(heights.into_iter().map(Group::Height));
    }
    let widths = sys.distinct(|s| s.0);
    if widths.len() > 1 {
        groups.extend(widths.into_iter().map(Group::Width));
    }
    groups
        .into_iter()
        .enumerate()
        .map(|(i, g)| {
            let what = match g {
                Group::All => "all systems".to_string(),
                Group::Height(h) => format!("h = {}", fmt_dim(h)),
                Group::Width(w) => format!("L = {}", fmt_dim(w)),
            };
            let keep = |w: f64, h: f64| match g {
                Group::All => true,
                Group::Height(v) => same(h, v),
                Group::Width(v) => same(w, v),
            };
            Panel {
                title: format!("{} {what}", letter(i)),
                x_label: x_label.into(),
                y_label: y_label.into(),
                series: sys.series(rows, itself, f, keep),
            }
        })
        .collect()
}

/// Fig. 3: φ vs Γ.
pub(super) fn fig3(sys: &Systems, rows: &[EnsembleRow]) -> Grid {
    Grid::auto(by_system_panels(sys, rows, GAMMA, PHI, |r| pt_at(r.gamma, r.phi)))
}

/// Fig. 4: −Tr Σ vs Γ.
pub(super) fn fig4(sys: &Systems, rows: &[EnsembleRow]) -> Grid {
    Grid::auto(by_system_panels(sys, rows, GAMMA, MINUS_TR_SIGMA, |r| {
        pt_at(r.gamma, neg(r.tr))
    }))
}
