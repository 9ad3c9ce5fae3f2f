//! The configuration picture (the paper's Fig. 2): grains as circles of diameter d at equal aspect ratio,
//! the layer of analysis highlighted, the free surface and the layer bounds drawn over them.

use plotters::coord::Shift;
use plotters::coord::ranged1d::Ranged;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::data::ConfigPicture;
use super::render::{AXIS_PX, Drawing, FONT, LEGEND_PX, TICK_PX, TITLE_PX, fmt_tick, tick_decimals};

/// Highlight of the layer grains (orange fill, dark outline).
pub(crate) const LAYER_FILL: RGBColor = RGBColor(245, 130, 32);
const LAYER_EDGE: RGBColor = RGBColor(140, 60, 0);
/// Outline of the other grains.
pub(crate) const GRAIN_EDGE: RGBColor = RGBColor(160, 160, 160);
/// Free surface and layer bounds.
const SURFACE: RGBColor = RGBColor(20, 60, 160);

/// Largest plotting area (px); the scale is the largest that fits both at equal aspect.
const MAX_PLOT: (f64, f64) = (1600.0, 2000.0);
/// Smallest image width, so the title and the legend line fit.
const MIN_WIDTH: u32 = 1000;
const HEADER_H: u32 = 24 + TITLE_PX + 18 + LEGEND_PX + 24;
const X_LABEL_AREA: u32 = TICK_PX + AXIS_PX + 45;
const MARGIN_TOP: u32 = 10;
const MARGIN_LEFT: u32 = 20;
const MARGIN_RIGHT: u32 = 45;
const MARGIN_BOTTOM: u32 = 20;
const TICKS: usize = 6;
const LEGEND_SAMPLE: i32 = 50;
const LEGEND_GAP: i32 = 44;

/// A validated picture with its pixel geometry.
pub(crate) struct Picture<'a> {
    pic: &'a ConfigPicture,
    /// Vertical range shown (d).
    zr: (f64, f64),
    /// Plotting area (px).
    plot: (u32, u32),
    y_label_area: u32,
    /// Legend entries under the title, with their text widths (px).
    legend: Vec<(LegendKind, String, u32)>,
    width: u32,
}

#[derive(Debug, Clone, Copy)]
enum LegendKind {
    Layer,
    Other,
    Surface,
    Bounds,
}

impl<'a> Picture<'a> {
    /// Checks the picture and lays it out; the error says what is wrong (no grains, ragged columns).
    /// Fonts must be registered (text is measured here).
    pub fn new(pic: &'a ConfigPicture) -> Result<Self, String> {
        let n = pic.x.len();
        if pic.z.len() != n || pic.in_layer.len() != n {
            return Err(format!(
                "configuration picture has {} x, {} z and {} in_layer values; they must be equal",
                n,
                pic.z.len(),
                pic.in_layer.len()
            ));
        }
        if pic.profile_x.len() != pic.profile_z.len() {
            return Err(format!(
                "surface profile has {} abscissae and {} heights; they must be equal",
                pic.profile_x.len(),
                pic.profile_z.len()
            ));
        }
        if !(pic.width.is_finite() && pic.width > 0.0) {
            return Err(format!("cell width {} is not a positive number", pic.width));
        }
        let grains: Vec<f64> = pic
            .x
            .iter()
            .zip(&pic.z)
            .filter(|(x, z)| x.is_finite() && z.is_finite())
            .map(|(_, z)| *z)
            .collect();
        if grains.is_empty() {
            return Err("configuration picture has no grains: nothing to plot".into());
        }
        // z from the floor (or the lowest grain/bound) to just above the highest grain or surface point.
        let mut lo = grains.iter().fold(0.0f64, |a, &z| a.min(z - 0.5));
        let mut hi = grains.iter().fold(f64::NEG_INFINITY, |a, &z| a.max(z + 0.5));
        for (_, z) in Self::lines(pic) {
            for &(_, zz) in &z {
                lo = lo.min(zz);
                hi = hi.max(zz);
            }
        }
        let zr = (lo, hi + 0.5);
        let scale = (MAX_PLOT.0 / pic.width).min(MAX_PLOT.1 / (zr.1 - zr.0));
        let plot = (
            (pic.width * scale).round() as u32,
            ((zr.1 - zr.0) * scale).round() as u32,
        );

        let measure = |text: &str, px: u32| -> Result<u32, String> {
            (FONT, px)
                .into_font()
                .box_size(text)
                .map(|(w, _)| w)
                .map_err(|e| format!("font: {e:?}"))
        };
        let dec = tick_decimals(zr);
        let mut tick_w = 0;
        for v in RangedCoordf64::from(zr.0..zr.1).key_points(TICKS) {
            tick_w = tick_w.max(measure(&fmt_tick(v, dec), TICK_PX)?);
        }
        let y_label_area = tick_w + AXIS_PX + 40;

        let n_layer = pic.in_layer.iter().filter(|&&b| b).count();
        let [d0, d1] = pic.layer_depths;
        let mut legend = vec![];
        for (kind, text) in [
            (LegendKind::Layer, format!("layer grains ({n_layer})")),
            (LegendKind::Other, "other grains".to_string()),
            (LegendKind::Surface, "free surface".to_string()),
            (
                LegendKind::Bounds,
                format!("layer bounds, {}–{} d below it", fmt_depth(d0), fmt_depth(d1)),
            ),
        ] {
            let w = measure(&text, LEGEND_PX)?;
            legend.push((kind, text, w));
        }
        let legend_w: u32 = legend
            .iter()
            .map(|(_, _, w)| w + (LEGEND_SAMPLE + 10 + LEGEND_GAP) as u32)
            .sum();
        let chart_w = MARGIN_LEFT + y_label_area + plot.0 + MARGIN_RIGHT;
        let width = chart_w
            .max(legend_w + 40)
            .max(if pic.title.is_empty() {
                0
            } else {
                measure(&pic.title, TITLE_PX)? + 60
            })
            .max(MIN_WIDTH);
        Ok(Picture {
            pic,
            zr,
            plot,
            y_label_area,
            legend,
            width,
        })
    }

    /// Pixels per grain diameter.
    #[cfg(test)]
    pub fn scale(&self) -> f64 {
        self.plot.0 as f64 / self.pic.width
    }

    /// The plotting area (px): `width × scale` by `z range × scale`.
    #[cfg(test)]
    pub fn plot_size(&self) -> (u32, u32) {
        self.plot
    }

    /// Surface and layer-bound polylines (style index 0 = surface, 1 = bound), split at non-finite values.
    fn lines(pic: &ConfigPicture) -> Vec<(usize, Vec<(f64, f64)>)> {
        let mut out = vec![];
        for (kind, shift) in [(0, 0.0), (1, pic.layer_depths[0]), (1, pic.layer_depths[1])] {
            if !shift.is_finite() {
                continue;
            }
            let mut cur = vec![];
            for (&x, &z) in pic.profile_x.iter().zip(&pic.profile_z) {
                let z = z - shift;
                if x.is_finite() && z.is_finite() {
                    cur.push((x, z));
                } else if !cur.is_empty() {
                    out.push((kind, std::mem::take(&mut cur)));
                }
            }
            if !cur.is_empty() {
                out.push((kind, cur));
            }
        }
        out
    }

    fn chart_size(&self) -> (u32, u32) {
        (
            MARGIN_LEFT + self.y_label_area + self.plot.0 + MARGIN_RIGHT,
            MARGIN_TOP + self.plot.1 + X_LABEL_AREA + MARGIN_BOTTOM,
        )
    }

    fn draw_header<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let err = |e: plotters::drawing::DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        let (w, _) = area.dim_in_pixel();
        let title = (FONT, TITLE_PX)
            .into_text_style(area)
            .pos(Pos::new(HPos::Center, VPos::Top));
        if !self.pic.title.is_empty() {
            area.draw_text(&self.pic.title, &title, (w as i32 / 2, 24))
                .map_err(err)?;
        }
        let font = (FONT, LEGEND_PX)
            .into_text_style(area)
            .pos(Pos::new(HPos::Left, VPos::Center));
        let total: i32 = self
            .legend
            .iter()
            .map(|(_, _, tw)| *tw as i32 + LEGEND_SAMPLE + 10 + LEGEND_GAP)
            .sum();
        let y = 24 + TITLE_PX as i32 + 18 + LEGEND_PX as i32 / 2;
        let mut x = ((w as i32 - total + LEGEND_GAP) / 2).max(10);
        let r = (LEGEND_PX as i32 * 4 / 10).max(4);
        for (kind, text, tw) in &self.legend {
            let c = (x + LEGEND_SAMPLE / 2, y);
            match kind {
                LegendKind::Layer => {
                    area.draw(&Circle::new(c, r, LAYER_FILL.filled())).map_err(err)?;
                    area.draw(&Circle::new(c, r, LAYER_EDGE.stroke_width(2)))
                        .map_err(err)?;
                }
                LegendKind::Other => area
                    .draw(&Circle::new(c, r, GRAIN_EDGE.stroke_width(2)))
                    .map_err(err)?,
                LegendKind::Surface => area
                    .draw(&PathElement::new(
                        vec![(x, y), (x + LEGEND_SAMPLE, y)],
                        SURFACE.stroke_width(4),
                    ))
                    .map_err(err)?,
                LegendKind::Bounds => {
                    for k in 0..3 {
                        let x0 = x + k * 20;
                        area.draw(&PathElement::new(
                            vec![(x0, y), (x0 + 12, y)],
                            SURFACE.stroke_width(3),
                        ))
                        .map_err(err)?;
                    }
                }
            }
            area.draw_text(text, &font, (x + LEGEND_SAMPLE + 10, y))
                .map_err(err)?;
            x += LEGEND_SAMPLE + 10 + *tw as i32 + LEGEND_GAP;
        }
        Ok(())
    }
}

/// A depth in the legend: integers without decimals.
fn fmt_depth(v: f64) -> String {
    if (v - v.round()).abs() < 1e-9 {
        format!("{}", v.round())
    } else {
        format!("{v:.1}")
    }
}

impl Drawing for Picture<'_> {
    fn size(&self) -> (u32, u32) {
        (self.width, HEADER_H + self.chart_size().1)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let err = |e: plotters::drawing::DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        root.fill(&WHITE).map_err(err)?;
        let (header, rest) = root.split_vertically(HEADER_H);
        self.draw_header(&header)?;
        let (cw, ch) = self.chart_size();
        let area = rest.shrink(((self.width - cw) / 2, 0), (cw, ch));
        let (zr, dec) = (self.zr, tick_decimals(self.zr));
        let xdec = tick_decimals((0.0, self.pic.width));
        let fx = move |v: &f64| fmt_tick(*v, xdec);
        let fy = move |v: &f64| fmt_tick(*v, dec);
        let mut chart = ChartBuilder::on(&area)
            .margin_top(MARGIN_TOP)
            .margin_left(MARGIN_LEFT)
            .margin_right(MARGIN_RIGHT)
            .margin_bottom(MARGIN_BOTTOM)
            .x_label_area_size(X_LABEL_AREA)
            .y_label_area_size(self.y_label_area)
            .build_cartesian_2d(0.0..self.pic.width, zr.0..zr.1)
            .map_err(err)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc("x (d)")
            .y_desc("z (d)")
            .axis_desc_style((FONT, AXIS_PX))
            .label_style((FONT, TICK_PX))
            .x_labels(TICKS)
            .y_labels(TICKS)
            .x_label_formatter(&fx)
            .y_label_formatter(&fy)
            .axis_style(BLACK.stroke_width(2))
            .draw()
            .map_err(err)?;

        // Radius of a grain of diameter 1 in this chart's own pixel mapping.
        let (p0, p1) = (
            chart.backend_coord(&(0.0, zr.0)),
            chart.backend_coord(&(1.0, zr.0)),
        );
        let r = (((p1.0 - p0.0) as f64) / 2.0).round().max(1.0) as i32;
        let edge = if r >= 8 { 2 } else { 1 };
        let grains = || {
            self.pic
                .x
                .iter()
                .zip(&self.pic.z)
                .zip(&self.pic.in_layer)
                .filter(|((x, z), _)| x.is_finite() && z.is_finite())
                .map(|((&x, &z), &l)| (x, z, l))
        };
        chart
            .draw_series(
                grains()
                    .filter(|g| !g.2)
                    .map(|(x, z, _)| Circle::new((x, z), r, GRAIN_EDGE.stroke_width(edge))),
            )
            .map_err(err)?;
        chart
            .draw_series(
                grains()
                    .filter(|g| g.2)
                    .map(|(x, z, _)| Circle::new((x, z), r, LAYER_FILL.filled())),
            )
            .map_err(err)?;
        chart
            .draw_series(
                grains()
                    .filter(|g| g.2)
                    .map(|(x, z, _)| Circle::new((x, z), r, LAYER_EDGE.stroke_width(edge))),
            )
            .map_err(err)?;
        // The cell walls.
        for x in [0.0, self.pic.width] {
            chart
                .draw_series(LineSeries::new([(x, zr.0), (x, zr.1)], BLACK.stroke_width(2)))
                .map_err(err)?;
        }
        for (kind, seg) in Self::lines(self.pic) {
            if kind == 0 {
                chart
                    .draw_series(LineSeries::new(seg, SURFACE.stroke_width(4)))
                    .map_err(err)?;
            } else {
                chart
                    .draw_series(DashedLineSeries::new(seg, 12, 8, SURFACE.stroke_width(3)))
                    .map_err(err)?;
            }
        }
        Ok(())
    }
}
