//! The data behind every figure: the distinct systems (L, h) with their fixed styles and series, and
//! the points, labels and panel letters made from ensemble statistics; and Fig. 1, the systems themselves.

use crate::ensemble::rows::{EnsembleRow, Stat};
use crate::plot::render::{Grid, Panel, Pt, Series, SeriesStyle, style_for};

/// Whether two system dimensions are the same (they come from a table, possibly recomputed as N / L).
pub(crate) fn same(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1.0)
}

/// A dimension in a label: integers without decimals, otherwise one decimal ("13.3").
pub(crate) fn fmt_dim(v: f64) -> String {
    if (v - v.round()).abs() < 1e-9 {
        format!("{}", v.round())
    } else {
        format!("{v:.1}")
    }
}

/// The distinct systems (L, h), sorted by h then L; the index gives each system its style everywhere.
pub(crate) struct Systems {
    pub(crate) list: Vec<(f64, f64)>,
}

impl Systems {
    pub(crate) fn new<'a>(rows: impl Iterator<Item = &'a EnsembleRow>) -> Self {
        let mut list: Vec<(f64, f64)> = vec![];
        for r in rows {
            if r.width.is_finite()
                && r.height.is_finite()
                && !list.iter().any(|&(w, h)| same(w, r.width) && same(h, r.height))
            {
                list.push((r.width, r.height));
            }
        }
        list.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.total_cmp(&b.0)));
        Systems { list }
    }

    pub(crate) fn style(&self, i: usize) -> SeriesStyle {
        style_for(i)
    }

    /// Distinct values of one dimension, sorted.
    pub(crate) fn distinct(&self, dim: impl Fn(&(f64, f64)) -> f64) -> Vec<f64> {
        let mut v: Vec<f64> = vec![];
        for s in &self.list {
            let x = dim(s);
            if !v.iter().any(|&y| same(x, y)) {
                v.push(x);
            }
        }
        v.sort_by(f64::total_cmp);
        v
    }

    /// One series per system accepted by `keep`, from the items of that system in ramp order.
    pub(crate) fn series<T>(
        &self,
        items: &[T],
        row: impl Fn(&T) -> &EnsembleRow,
        pt: impl Fn(&T) -> Pt,
        keep: impl Fn(f64, f64) -> bool,
    ) -> Vec<Series> {
        let mut out = vec![];
        for (i, &(w, h)) in self.list.iter().enumerate() {
            if !keep(w, h) {
                continue;
            }
            let mut mine: Vec<&T> = items
                .iter()
                .filter(|t| same(row(t).width, w) && same(row(t).height, h))
                .collect();
            if mine.is_empty() {
                continue;
            }
            mine.sort_by(|a, b| {
                let (a, b) = (row(a), row(b));
                a.gamma_index
                    .cmp(&b.gamma_index)
                    .then(b.gamma.total_cmp(&a.gamma))
            });
            out.push(Series {
                style: self.style(i),
                label: format!("L = {}, h = {}", fmt_dim(w), fmt_dim(h)),
                points: mine
                    .into_iter()
                    .map(|t| Pt {
                        hollow: row(t).non_stationary,
                        ..pt(t)
                    })
                    .collect(),
            });
        }
        out
    }
}

/// The row of a row (for [`Systems::series`] over plain rows).
pub(crate) fn itself(r: &EnsembleRow) -> &EnsembleRow {
    r
}

/// A point from two statistics (error bars in both directions).
pub(crate) fn pt(x: Stat, y: Stat) -> Pt {
    Pt {
        x: x.mean,
        y: y.mean,
        xerr: x.err,
        yerr: y.err,
        hollow: false,
    }
}

/// A point at an exact abscissa.
pub(crate) fn pt_at(x: f64, y: Stat) -> Pt {
    Pt {
        x,
        y: y.mean,
        xerr: 0.0,
        yerr: y.err,
        hollow: false,
    }
}

/// −Tr Σ with the same error bar.
pub(crate) fn neg(s: Stat) -> Stat {
    Stat {
        mean: -s.mean,
        err: s.err,
    }
}

/// Panel letter: (a), (b), …
pub(crate) fn letter(i: usize) -> String {
    match u8::try_from(i).ok().filter(|&i| i < 26) {
        Some(i) => format!("({})", (b'a' + i) as char),
        None => format!("({})", i + 1),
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
