//! Drawing machinery shared by the figures: a backend-independent panel model (series of points with
//! error bars), its rendering with plotters, the grid layout, and atomic SVG + PNG output.

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::coord::ranged1d::Ranged;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// Pixel coordinate (plotters' backend coordinate).
type BackendCoord = (i32, i32);

use crate::error::{Error, Result};

/// Font family name the embedded DejaVu Sans is registered under.
pub(crate) const FONT: &str = "sans-serif";
/// Panel titles (px).
pub(crate) const TITLE_PX: u32 = 40;
/// Axis descriptions (px); the brief asks ≥ 28 at 1600×1200.
pub(crate) const AXIS_PX: u32 = 38;
/// Tick labels (px); the brief asks ≥ 22.
pub(crate) const TICK_PX: u32 = 32;
/// Legend entries (px).
pub(crate) const LEGEND_PX: u32 = 28;
/// One panel of a multi-panel grid (px). Fonts are absolute, so they are relatively larger here than in
/// a single 1600×1200 panel, which keeps a grid readable when scaled down to a slide.
pub(crate) const GRID_PANEL: (u32, u32) = (1200, 900);
/// A figure with a single panel (px).
pub(crate) const SINGLE_PANEL: (u32, u32) = (1600, 1200);

/// Requested number of tick labels per axis (plotters picks "nice" values up to this many).
const TICKS: usize = 6;
/// Height of a grid's title band (px).
const TITLE_BAND: u32 = 80;
/// Height of the x label area: tick labels plus the axis description (px).
pub(crate) const X_LABEL_AREA: u32 = TICK_PX + AXIS_PX + 45;
/// Chart margin on every side (px).
pub(crate) const MARGIN: u32 = 20;
/// Extra right margin so the last x tick label is not clipped (px).
const MARGIN_RIGHT: u32 = 45;
/// Marker radius (px).
const MARKER_PX: i32 = 10;
/// Error-bar cap width (px).
const CAP_PX: u32 = 16;

/// Marker shapes, cycled with the colours so neighbouring systems differ in both.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Shape {
    /// Filled disc.
    Circle,
    /// Filled square.
    Square,
    /// Filled triangle, apex up.
    TriangleUp,
    /// Filled diamond.
    Diamond,
    /// Filled triangle, apex down.
    TriangleDown,
    /// Diagonal cross.
    Cross,
}

/// Colour and marker of one system, fixed across all figures.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct SeriesStyle {
    /// Line, marker and error-bar colour.
    pub color: RGBColor,
    /// Marker shape.
    pub shape: Shape,
}

/// Colour-blind-friendly palette (Tableau 10), saturated enough for thin lines on white.
pub(crate) const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];
const SHAPES: [Shape; 6] = [
    Shape::Circle,
    Shape::Square,
    Shape::TriangleUp,
    Shape::Diamond,
    Shape::TriangleDown,
    Shape::Cross,
];

/// The style of the `index`-th system: 10 colours × 6 shapes give 30 distinct combinations.
pub(crate) fn style_for(index: usize) -> SeriesStyle {
    SeriesStyle {
        color: PALETTE[index % PALETTE.len()],
        shape: SHAPES[index % SHAPES.len()],
    }
}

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
}

impl Pt {
    /// Whether the point can be drawn at all (non-finite points are skipped and break the line).
    pub fn finite(&self) -> bool {
        self.x.is_finite() && self.y.is_finite()
    }
    fn xe(&self) -> f64 {
        bar(self.xerr)
    }
    fn ye(&self) -> f64 {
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
    fn finite_points(&self) -> impl Iterator<Item = &Pt> + '_ {
        self.points.iter().filter(|p| p.finite())
    }
    /// Runs of consecutive finite points, each drawn as one polyline.
    fn segments(&self) -> Vec<Vec<(f64, f64)>> {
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

/// Something drawable on any plotters backend, at a fixed pixel size.
pub(crate) trait Drawing {
    /// Image size (px).
    fn size(&self) -> (u32, u32);
    /// Draws the whole image onto `root` (which has `size()`).
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> std::result::Result<(), String>;
}

/// Panels laid out row by row in a grid of equal cells.
#[derive(Debug, Clone)]
pub(crate) struct Grid {
    /// Panels, row-major.
    pub panels: Vec<Panel>,
    /// Columns of the grid.
    pub cols: usize,
    /// A line above the panels (what the figure is, which layer it reads).
    pub title: Option<String>,
}

impl Grid {
    /// A grid with a column count that keeps the image roughly landscape: up to 3 panels in one row,
    /// then ⌈√n⌉ columns.
    pub fn auto(panels: Vec<Panel>) -> Self {
        let n = panels.len().max(1);
        let cols = if n <= 3 {
            n
        } else {
            (n as f64).sqrt().ceil() as usize
        };
        Grid {
            panels,
            cols,
            title: None,
        }
    }
    /// A grid with a fixed number of columns.
    pub fn with_cols(panels: Vec<Panel>, cols: usize) -> Self {
        Grid {
            panels,
            cols: cols.max(1),
            title: None,
        }
    }
    /// The grid with a title line above its panels.
    pub fn titled(mut self, title: String) -> Self {
        self.title = Some(title);
        self
    }
    fn rows(&self) -> usize {
        self.panels.len().max(1).div_ceil(self.cols)
    }
    fn panel_size(&self) -> (u32, u32) {
        if self.panels.len() <= 1 {
            SINGLE_PANEL
        } else {
            GRID_PANEL
        }
    }
}

impl Drawing for Grid {
    fn size(&self) -> (u32, u32) {
        let (w, h) = self.panel_size();
        let band = if self.title.is_some() { TITLE_BAND } else { 0 };
        (w * self.cols as u32, h * self.rows() as u32 + band)
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> std::result::Result<(), String> {
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let body = match &self.title {
            Some(t) => {
                let (top, body) = root.split_vertically(TITLE_BAND);
                let (w, _) = top.dim_in_pixel();
                let style = TextStyle::from((FONT, TITLE_PX + 6).into_font())
                    .pos(Pos::new(HPos::Center, VPos::Center));
                top.draw_text(t, &style, (w as i32 / 2, TITLE_BAND as i32 / 2))
                    .map_err(|e| e.to_string())?;
                body
            }
            None => root.clone(),
        };
        let cells = body.split_evenly((self.rows(), self.cols));
        for (panel, cell) in self.panels.iter().zip(cells.iter()) {
            draw_panel(cell, panel)?;
        }
        Ok(())
    }
}

/// The axis range covering `[lo, hi]` with a 5% margin each side; a zero-width range (one point, or all
/// points equal) is padded by 5% of its value (1 at zero) so plotters gets a proper interval.
pub(crate) fn padded(lo: f64, hi: f64) -> (f64, f64) {
    if !(lo.is_finite() && hi.is_finite()) || lo > hi {
        return (0.0, 1.0);
    }
    let span = hi - lo;
    let scale = lo.abs().max(hi.abs());
    if span <= 1e-12 * scale.max(1e-300) {
        let pad = if scale > 0.0 { 0.05 * scale } else { 1.0 };
        (lo - pad, hi + pad)
    } else {
        (lo - 0.05 * span, hi + 0.05 * span)
    }
}

/// Decimals that show the tick step plotters will choose for `range` (its steps are 1, 2 or 5 × 10^k),
/// so all tick labels of an axis have the same precision and no float noise.
pub(crate) fn tick_decimals(range: (f64, f64)) -> usize {
    let kp = RangedCoordf64::from(range.0..range.1).key_points(TICKS);
    let step = if kp.len() >= 2 {
        (kp[1] - kp[0]).abs()
    } else {
        (range.1 - range.0).abs()
    };
    if !(step.is_finite() && step > 0.0) {
        return 2;
    }
    (-step.log10() - 1e-6).ceil().clamp(0.0, 8.0) as usize
}

/// A tick label with `dec` decimals; rounds −0 to 0.
pub(crate) fn fmt_tick(v: f64, dec: usize) -> String {
    let s = format!("{v:.dec$}");
    if s.starts_with('-') && s[1..].chars().all(|c| c == '0' || c == '.') {
        s[1..].to_string()
    } else {
        s
    }
}

/// Extent of the finite points and their error bars, per axis.
fn extents(series: &[Series]) -> Option<((f64, f64), (f64, f64))> {
    let mut x = (f64::INFINITY, f64::NEG_INFINITY);
    let mut y = (f64::INFINITY, f64::NEG_INFINITY);
    let mut any = false;
    for p in series.iter().flat_map(|s| s.finite_points()) {
        any = true;
        x = (x.0.min(p.x - p.xe()), x.1.max(p.x + p.xe()));
        y = (y.0.min(p.y - p.ye()), y.1.max(p.y + p.ye()));
    }
    any.then_some((x, y))
}

/// Where the legend box goes inside the plotting area.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Corner {
    UpperRight,
    UpperLeft,
    LowerRight,
    LowerLeft,
}

/// Legend geometry in pixels.
struct LegendLayout {
    /// (label, style) of each entry.
    entries: Vec<(String, SeriesStyle)>,
    nrows: usize,
    col_w: u32,
    row_h: u32,
    w: u32,
    h: u32,
}

const LEGEND_PAD: u32 = 12;
const LEGEND_SAMPLE: u32 = 56;
const LEGEND_INSET: i32 = 14;

impl LegendLayout {
    /// The legend of `series` in `ncols` columns (`None` when no series has a label and a point).
    fn new<DB: DrawingBackend>(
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
    fn fraction(&self, plot: (u32, u32)) -> (f64, f64) {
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

    fn draw<DB: DrawingBackend>(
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
fn legend_corner(series: &[Series], xr: (f64, f64), yr: (f64, f64), frac: (f64, f64)) -> (Corner, usize) {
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

/// Width of the y label area: the widest tick label plus the rotated axis description.
fn y_label_area<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    yr: (f64, f64),
) -> std::result::Result<u32, String> {
    let dec = tick_decimals(yr);
    let font = (FONT, TICK_PX).into_text_style(area);
    let mut w = 0;
    for v in RangedCoordf64::from(yr.0..yr.1).key_points(TICKS) {
        w = w.max(
            area.estimate_text_size(&fmt_tick(v, dec), &font)
                .map_err(|e| e.to_string())?
                .0,
        );
    }
    Ok(w + AXIS_PX + 40)
}

/// Draws one panel into `area`: caption, axes with ticks, error bars, lines, markers and legend.
pub(crate) fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
) -> std::result::Result<(), String> {
    let err = |e: plotters::drawing::DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let ext = extents(&panel.series);
    let (xr, mut yr) = match ext {
        Some((x, y)) => (padded(x.0, x.1), padded(y.0, y.1)),
        None => ((0.0, 1.0), (0.0, 1.0)),
    };
    let (aw, ah) = area.dim_in_pixel();
    // Plotting-area size as plotters will lay it out (caption ≈ its text height plus 10 px padding).
    let ylab = y_label_area(area, yr)? + 10;
    let plot_w = aw.saturating_sub(ylab + MARGIN + MARGIN_RIGHT).max(1);
    let plot_h = ah
        .saturating_sub(TITLE_PX + 12 + X_LABEL_AREA + 2 * MARGIN)
        .max(1);

    // Legend: the first of 1, 2, 3 columns that fits in a corner without hiding data; failing that, the
    // most compact one, with the y range raised so the data sit below it.
    let mut legend = None;
    let mut corner = Corner::UpperRight;
    let mut fallback: Option<LegendLayout> = None;
    for ncols in 1..=3 {
        let Some(lg) = LegendLayout::new(area, &panel.series, ncols)? else {
            break;
        };
        let frac = lg.fraction((plot_w, plot_h));
        if ncols > 1 && (frac.0 > 0.9 || lg.entries.len() < ncols) {
            break;
        }
        let (c, hits) = legend_corner(&panel.series, xr, yr, frac);
        if hits == 0 {
            corner = c;
            legend = Some(lg);
            break;
        }
        if fallback.as_ref().is_none_or(|f| lg.h < f.h) {
            fallback = Some(lg);
        }
    }
    if legend.is_none()
        && let Some(lg) = fallback
    {
        let frac = lg.fraction((plot_w, plot_h));
        if frac.1 < 0.8 {
            yr.1 = yr.0 + (yr.1 - yr.0) / (1.0 - frac.1);
        }
        corner = legend_corner(&panel.series, xr, yr, frac).0;
        legend = Some(lg);
    }

    let (xdec, ydec) = (tick_decimals(xr), tick_decimals(yr));
    let fx = move |v: &f64| fmt_tick(*v, xdec);
    let fy = move |v: &f64| fmt_tick(*v, ydec);
    let mut chart = ChartBuilder::on(area)
        .caption(&panel.title, (FONT, TITLE_PX))
        .margin(MARGIN)
        .margin_right(MARGIN_RIGHT)
        .x_label_area_size(X_LABEL_AREA)
        .y_label_area_size(y_label_area(area, yr)?)
        .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc(&panel.x_label)
        .y_desc(&panel.y_label)
        .axis_desc_style((FONT, AXIS_PX))
        .label_style((FONT, TICK_PX))
        .x_labels(TICKS)
        .y_labels(TICKS)
        .x_label_formatter(&fx)
        .y_label_formatter(&fy)
        .bold_line_style(BLACK.mix(0.12))
        .light_line_style(TRANSPARENT)
        .axis_style(BLACK.stroke_width(2))
        .draw()
        .map_err(err)?;

    for s in &panel.series {
        let bar_style = s.style.color.stroke_width(2);
        // Error bars: the bar in data coordinates, the caps as fixed-width pixel segments at its ends.
        let cap = CAP_PX as i32 / 2;
        let vbars: Vec<&Pt> = s.finite_points().filter(|p| p.ye() > 0.0).collect();
        let hbars: Vec<&Pt> = s.finite_points().filter(|p| p.xe() > 0.0).collect();
        chart
            .draw_series(
                vbars
                    .iter()
                    .map(|p| PathElement::new(vec![(p.x, p.y - p.ye()), (p.x, p.y + p.ye())], bar_style)),
            )
            .map_err(err)?;
        chart
            .draw_series(
                vbars
                    .iter()
                    .flat_map(|p| [(p.x, p.y - p.ye()), (p.x, p.y + p.ye())])
                    .map(|c| EmptyElement::at(c) + PathElement::new(vec![(-cap, 0), (cap, 0)], bar_style)),
            )
            .map_err(err)?;
        chart
            .draw_series(
                hbars
                    .iter()
                    .map(|p| PathElement::new(vec![(p.x - p.xe(), p.y), (p.x + p.xe(), p.y)], bar_style)),
            )
            .map_err(err)?;
        chart
            .draw_series(
                hbars
                    .iter()
                    .flat_map(|p| [(p.x - p.xe(), p.y), (p.x + p.xe(), p.y)])
                    .map(|c| EmptyElement::at(c) + PathElement::new(vec![(0, -cap), (0, cap)], bar_style)),
            )
            .map_err(err)?;
        for seg in s.segments().into_iter().filter(|seg| seg.len() >= 2) {
            chart
                .draw_series(LineSeries::new(seg, s.style.color.stroke_width(3)))
                .map_err(err)?;
        }
        chart
            .draw_series(s.finite_points().map(|p| {
                EmptyElement::at((p.x, p.y))
                    + Polygon::new(marker_outline(s.style.shape, MARKER_PX), s.style.color.filled())
            }))
            .map_err(err)?;
    }

    let plot = chart.plotting_area().strip_coord_spec();
    if ext.is_none() {
        let style = (FONT, AXIS_PX)
            .into_text_style(&plot)
            .pos(Pos::new(HPos::Center, VPos::Center));
        let (w, h) = plot.dim_in_pixel();
        plot.draw_text("no data", &style, (w as i32 / 2, h as i32 / 2))
            .map_err(err)?;
    }
    if let Some(lg) = &legend {
        lg.draw(&plot, corner)?;
    }
    Ok(())
}

/// Outline of a marker as pixel offsets from its centre. Every shape is a polygon (the disc a 20-gon, the
/// cross a 12-gon) so all markers are one element type and go through the same `draw_series` call.
pub(crate) fn marker_outline(shape: Shape, r: i32) -> Vec<BackendCoord> {
    let unit: Vec<(f64, f64)> = match shape {
        Shape::Circle => (0..20)
            .map(|k| {
                let a = k as f64 * std::f64::consts::TAU / 20.0;
                (a.cos(), a.sin())
            })
            .collect(),
        Shape::Square => vec![(-0.85, -0.85), (0.85, -0.85), (0.85, 0.85), (-0.85, 0.85)],
        Shape::TriangleUp => vec![(0.0, -1.2), (1.1, 0.8), (-1.1, 0.8)],
        Shape::TriangleDown => vec![(0.0, 1.2), (1.1, -0.8), (-1.1, -0.8)],
        Shape::Diamond => vec![(0.0, -1.25), (1.1, 0.0), (0.0, 1.25), (-1.1, 0.0)],
        Shape::Cross => {
            // An X of arms 0.35 r wide.
            let (a, b) = (1.0, 0.25);
            vec![
                (-a, -a + b),
                (-a + b, -a),
                (0.0, -b),
                (a - b, -a),
                (a, -a + b),
                (b, 0.0),
                (a, a - b),
                (a - b, a),
                (0.0, b),
                (-a + b, a),
                (-a, a - b),
                (-b, 0.0),
            ]
        }
    };
    unit.into_iter()
        .map(|(dx, dy)| ((dx * r as f64).round() as i32, (dy * r as f64).round() as i32))
        .collect()
}

/// Renders `fig` as `<name>.svg` and `<name>.png` in `out_dir`, each written under a temporary name
/// and renamed into place so a reader never sees a half-written figure.
pub(crate) fn write_svg_png<F: Drawing>(fig: &F, out_dir: &Path, name: &str) -> Result<Vec<PathBuf>> {
    let size = fig.size();
    let svg_path = out_dir.join(format!("{name}.svg"));
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        let drawn = fig
            .draw(&root)
            .and_then(|()| root.present().map_err(|e| e.to_string()));
        drawn.map_err(|what| format_err(&svg_path, what))?;
    }
    crate::io::run_dir::atomic_write(&svg_path, svg.as_bytes())?;

    // The bitmap encoder picks the format from the extension, so the temporary keeps `.png` last.
    let png_path = out_dir.join(format!("{name}.png"));
    let tmp = out_dir.join(format!("{name}.tmp.png"));
    let drawn = (|| {
        let root = BitMapBackend::new(&tmp, size).into_drawing_area();
        fig.draw(&root)?;
        root.present().map_err(|e| e.to_string())
    })();
    let result = match drawn {
        Ok(()) => std::fs::rename(&tmp, &png_path).map_err(|e| Error::io(&png_path, e)),
        Err(what) => Err(format_err(&png_path, what)),
    };
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result?;
    Ok(vec![svg_path, png_path])
}

/// Renders `fig` into an RGB buffer (3 bytes per pixel, row-major), for pixel-level tests.
#[cfg(test)]
pub(crate) fn render_rgb<F: Drawing>(fig: &F) -> std::result::Result<Vec<u8>, String> {
    let (w, h) = fig.size();
    let mut buf = vec![0u8; w as usize * h as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        fig.draw(&root)?;
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(buf)
}

fn format_err(path: &Path, what: String) -> Error {
    Error::Format {
        path: path.to_path_buf(),
        what: format!("drawing the figure failed: {what}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_get_a_five_percent_margin_and_single_points_are_padded() {
        assert_eq!(padded(0.0, 10.0), (-0.5, 10.5));
        let (lo, hi) = padded(0.8, 0.8);
        assert!((lo - 0.76).abs() < 1e-12 && (hi - 0.84).abs() < 1e-12);
        assert_eq!(padded(0.0, 0.0), (-1.0, 1.0));
        assert_eq!(padded(f64::NAN, 1.0), (0.0, 1.0));
    }

    #[test]
    fn tick_labels_have_the_precision_of_the_step() {
        assert_eq!(tick_decimals((0.78, 0.83)), 2);
        assert_eq!(tick_decimals((0.0, 10.0)), 0);
        assert_eq!(tick_decimals((1.0, 1.5)), 1);
        assert_eq!(fmt_tick(-0.0001, 2), "0.00");
        assert_eq!(fmt_tick(-1.5, 1), "-1.5");
    }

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
                },
                Pt {
                    x: 10.0,
                    y: 9.5,
                    xerr: 0.0,
                    yerr: 0.0,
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
