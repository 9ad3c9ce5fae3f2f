//! What a figure hands to the renderer: points with error bars, series of them, and panels.

use super::style::SeriesStyle;

/// One data point with its error bars (0 or non-finite = no bar).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Pt {
    /// Abscissa.
    pub x: f64,
    /// Ordinate.
    pub y: f64,
    /// Horizontal error bar half-length.
    pub xerr: f64,
    /// Vertical error bar half-length.
    pub yerr: f64,
    /// Drawn as an outline only: a point that failed a stationarity test and decides no verdict.
    pub hollow: bool,
}

impl Pt {
    /// Whether the point can be drawn at all (non-finite points are skipped and break the line).
    pub fn finite(&self) -> bool {
        self.x.is_finite() && self.y.is_finite()
    }
    pub(super) fn xe(&self) -> f64 {
        bar(self.xerr)
    }
    pub(super) fn ye(&self) -> f64 {
        bar(self.yerr)
    }
}

fn bar(e: f64) -> f64 {
    if e.is_finite() && e > 0.0 { e } else { 0.0 }
}

/// One system in one panel: points in ramp order, joined by lines.
#[derive(Debug, Clone)]
pub(crate) struct Series {
    /// Colour and marker.
    pub style: SeriesStyle,
    /// Legend text.
    pub label: String,
    /// Points in the order they are joined; non-finite ones are skipped and break the line.
    pub points: Vec<Pt>,
}

impl Series {
    /// The line y = x from `lo` to `hi`, without error bars: a reference a figure draws beside its data.
    pub fn identity(style: SeriesStyle, label: &str, lo: f64, hi: f64) -> Series {
        let at = |x| Pt {
            x,
            y: x,
            xerr: 0.0,
            yerr: 0.0,
            hollow: false,
        };
        Series {
            style,
            label: label.into(),
            points: vec![at(lo), at(hi)],
        }
    }

    pub(super) fn finite_points(&self) -> impl Iterator<Item = &Pt> + '_ {
        self.points.iter().filter(|p| p.finite())
    }
    /// Runs of consecutive finite points, each drawn as one polyline.
    pub(super) fn segments(&self) -> Vec<Vec<(f64, f64)>> {
        let mut out = vec![];
        let mut cur = vec![];
        for p in &self.points {
            if p.finite() {
                cur.push((p.x, p.y));
            } else if !cur.is_empty() {
                out.push(std::mem::take(&mut cur));
            }
        }
        if !cur.is_empty() {
            out.push(cur);
        }
        out
    }
}

/// One x–y chart.
#[derive(Debug, Clone)]
pub(crate) struct Panel {
    /// Caption above the chart.
    pub title: String,
    /// x axis description.
    pub x_label: String,
    /// y axis description.
    pub y_label: String,
    /// The systems shown.
    pub series: Vec<Series>,
}
