//! One panel drawn: axes and ticks, error bars, lines, markers, the legend, or "no data".

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::axes::{TICKS, extents, fmt_tick, padded, tick_decimals, y_label_area};
use super::fonts::{AXIS_PX, FONT, TICK_PX, TITLE_PX};
use super::legend::{Corner, LegendLayout, legend_corner};
use super::model::{Panel, Pt};
use super::style::{MARKER_PX, marker_outline};

/// Height of the x label area: tick labels plus the axis description (px).
pub(crate) const X_LABEL_AREA: u32 = TICK_PX + AXIS_PX + 45;
/// Chart margin on every side (px).
pub(crate) const MARGIN: u32 = 20;
/// Extra right margin so the last x tick label is not clipped (px).
const MARGIN_RIGHT: u32 = 45;

/// Error-bar cap width (px).
const CAP_PX: u32 = 16;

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
            .draw_series(s.finite_points().filter(|p| !p.hollow).map(|p| {
                EmptyElement::at((p.x, p.y))
                    + Polygon::new(marker_outline(s.style.shape, MARKER_PX), s.style.color.filled())
            }))
            .map_err(err)?;
        chart
            .draw_series(s.finite_points().filter(|p| p.hollow).map(|p| {
                let outline = marker_outline(s.style.shape, MARKER_PX);
                let mut closed = outline.clone();
                closed.extend(outline.first().copied());
                EmptyElement::at((p.x, p.y))
                    + Polygon::new(outline, WHITE.filled())
                    + PathElement::new(closed, s.style.color.stroke_width(2))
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
