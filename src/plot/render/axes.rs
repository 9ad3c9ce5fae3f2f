//! Axis ranges and ticks: the data extent with its margin, tick precision and labels, and the width of
//! the y label area.

use plotters::coord::Shift;
use plotters::coord::ranged1d::Ranged;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use super::fonts::{AXIS_PX, FONT, TICK_PX};
use super::model::Series;

/// Requested number of tick labels per axis (plotters picks "nice" values up to this many).
pub(super) const TICKS: usize = 6;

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
pub(super) fn extents(series: &[Series]) -> Option<((f64, f64), (f64, f64))> {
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

/// Width of the y label area: the widest tick label plus the rotated axis description.
pub(super) fn y_label_area<DB: DrawingBackend>(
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
}
