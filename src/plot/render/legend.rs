//! The legend: its box laid out in one to three columns, the corner where it hides the fewest data, and
//! its drawing.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::fonts::{FONT, LEGEND_PX};
use super::model::Series;
use super::style::{MARKER_PX, SeriesStyle, marker_outline};

/// Where the legend box goes inside the plotting area.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Corner {
    UpperRight,
    UpperLeft,
    LowerRight,
    LowerLeft,
}

/// Legend geometry in pixels.
pub(super) struct LegendLayout {
    /// (label, style) of each entry.
    pub(super) entries: Vec<(String, SeriesStyle)>,
    nrows: usize,
    col_w: u32,
    row_h: u32,
    w: u32,
    pub(super) h: u32,
}

const LEGEND_PAD: u32 = 12;
const LEGEND_SAMPLE: u32 = 56;
const LEGEND_INSET: i32 = 14;

impl LegendLayout {
    /// The legend of `series` in `ncols` columns (`None` when no series has a label and a point).
    pub(super) fn new<DB: DrawingBackend>(
        area: &DrawingArea<DB, Shift>,
        series: &[Series],
        ncols: usize,
    ) -> std::result::Result<Option<Self>, String> {
        let entries: Vec<_> = series
            .iter()
            .filter(|s| !s.label.is_empty() && s.finite_points().next().is_some())
            .map(|s| (s.label.clone(), s.style))
            .collect();
        if entries.is_empty() {
            return Ok(None);
        }
        let font = (FONT, LEGEND_PX).into_text_style(area);
        let mut text_w = 0;
        for (label, _) in &entries {
            text_w = text_w.max(
                area.estimate_text_size(label, &font)
                    .map_err(|e| e.to_string())?
                    .0,
            );
        }
        let row_h = LEGEND_PX * 14 / 10;
        let col_w = LEGEND_SAMPLE + 10 + text_w + LEGEND_PAD;
        let ncols = ncols.clamp(1, entries.len());
        let nrows = entries.len().div_ceil(ncols);
        Ok(Some(LegendLayout {
            nrows,
            col_w,
            row_h,
            w: ncols as u32 * col_w + LEGEND_PAD,
            h: nrows as u32 * row_h + 2 * LEGEND_PAD,
            entries,
        }))
    }

    /// The box size as fractions of the plotting area, with the inset and a marker's overhang.
    pub(super) fn fraction(&self, plot: (u32, u32)) -> (f64, f64) {
        let extra = (LEGEND_INSET + MARKER_PX) as f64;
        (
            (self.w as f64 + extra) / plot.0 as f64,
            (self.h as f64 + extra) / plot.1 as f64,
        )
    }

    /// Top-left corner of the box inside a plotting area of `dim` pixels.
    fn origin(&self, corner: Corner, dim: (u32, u32)) -> (i32, i32) {
        let right = dim.0 as i32 - self.w as i32 - LEGEND_INSET;
        let bottom = dim.1 as i32 - self.h as i32 - LEGEND_INSET;
        match corner {
            Corner::UpperRight => (right, LEGEND_INSET),
            Corner::UpperLeft => (LEGEND_INSET, LEGEND_INSET),
            Corner::LowerRight => (right, bottom),
            Corner::LowerLeft => (LEGEND_INSET, bottom),
        }
    }

    pub(super) fn draw<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        corner: Corner,
    ) -> std::result::Result<(), String> {
        let (x0, y0) = self.origin(corner, area.dim_in_pixel());
        let err = |e: plotters::drawing::DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        let (x1, y1) = (x0 + self.w as i32, y0 + self.h as i32);
        area.draw(&Rectangle::new([(x0, y0), (x1, y1)], WHITE.filled()))
            .map_err(err)?;
        area.draw(&Rectangle::new(
            [(x0, y0), (x1, y1)],
            BLACK.mix(0.5).stroke_width(2),
        ))
        .map_err(err)?;
        let font = (FONT, LEGEND_PX)
            .into_text_style(area)
            .pos(Pos::new(HPos::Left, VPos::Center));
        for (i, (label, style)) in self.entries.iter().enumerate() {
            // Column-major, like reading a multi-column list.
            let (c, r) = (i / self.nrows, i % self.nrows);
            let cx = x0 + (LEGEND_PAD + c as u32 * self.col_w) as i32;
            let cy = y0 + (LEGEND_PAD + r as u32 * self.row_h + self.row_h / 2) as i32;
            // A short line with the marker on it.
            let h = LEGEND_SAMPLE as i32 / 2;
            let sample = EmptyElement::at((cx + h, cy))
                + PathElement::new(vec![(-h, 0), (h, 0)], style.color.stroke_width(3))
                + Polygon::new(marker_outline(style.shape, MARKER_PX), style.color.filled());
            area.draw(&sample).map_err(err)?;
            area.draw_text(label, &font, (cx + LEGEND_SAMPLE as i32 + 10, cy))
                .map_err(err)?;
        }
        Ok(())
    }
}

/// Counts data features (markers, error-bar ends, samples along the lines) inside each candidate
/// legend box, in fractions of the axis ranges, to put the legend where it hides nothing.
pub(super) fn legend_corner(
    series: &[Series],
    xr: (f64, f64),
    yr: (f64, f64),
    frac: (f64, f64),
) -> (Corner, usize) {
    let mut samples = vec![];
    for s in series {
        for p in s.finite_points() {
            samples.extend([
                (p.x, p.y),
                (p.x - p.xe(), p.y),
                (p.x + p.xe(), p.y),
                (p.x, p.y - p.ye()),
                (p.x, p.y + p.ye()),
            ]);
        }
        for seg in s.segments() {
            for w in seg.windows(2) {
                for k in 1..20 {
                    let t = k as f64 / 20.0;
                    samples.push((w[0].0 + t * (w[1].0 - w[0].0), w[0].1 + t * (w[1].1 - w[0].1)));
                }
            }
        }
    }
    let (fw, fh) = frac;
    let inside = |c: Corner, (x, y): (f64, f64)| {
        let fx = (x - xr.0) / (xr.1 - xr.0);
        let fy = (y - yr.0) / (yr.1 - yr.0);
        let in_x = match c {
            Corner::UpperRight | Corner::LowerRight => fx >= 1.0 - fw,
            _ => fx <= fw,
        };
        let in_y = match c {
            Corner::UpperRight | Corner::UpperLeft => fy >= 1.0 - fh,
            _ => fy <= fh,
        };
        in_x && in_y
    };
    [
        Corner::UpperRight,
        Corner::UpperLeft,
        Corner::LowerRight,
        Corner::LowerLeft,
    ]
    .into_iter()
    .map(|c| (c, samples.iter().filter(|&&p| inside(c, p)).count()))
    .min_by_key(|&(_, n)| n)
    .unwrap_or((Corner::UpperRight, 0))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plot::render::model::Pt;
    use crate::plot::render::style::style_for;

    #[test]
    fn legend_goes_to_a_free_corner() {
        let diagonal = |style| Series {
            style,
            label: "s".into(),
            points: (0..=10)
                .map(|i| Pt {
                    x: i as f64,
                    y: i as f64,
                    xerr: 0.0,
                    yerr: 0.0,
                    hollow: false,
                })
                .collect(),
        };
        // Data along the rising diagonal: the upper-left corner is free.
        let (c, hits) = legend_corner(&[diagonal(style_for(0))], (0.0, 10.0), (0.0, 10.0), (0.3, 0.3));
        assert_eq!((c, hits), (Corner::UpperLeft, 0));
        // A line along the top edge blocks both upper corners.
        let top = Series {
            style: style_for(1),
            label: "t".into(),
            points: vec![
                Pt {
                    x: 0.0,
                    y: 9.5,
                    xerr: 0.0,
                    yerr: 0.0,
                    hollow: false,
                },
                Pt {
                    x: 10.0,
                    y: 9.5,
                    xerr: 0.0,
                    yerr: 0.0,
                    hollow: false,
                },
            ],
        };
        let (c, hits) = legend_corner(
            &[diagonal(style_for(0)), top],
            (0.0, 10.0),
            (0.0, 10.0),
            (0.3, 0.3),
        );
        assert_eq!((c, hits), (Corner::LowerRight, 0));
    }
}
