//! The figure of `tapas bench-sizes`: particle-steps per second against the number of grains, one series
//! per code, phase and thread count, bars spanning the range over the repetitions.

use std::path::{Path, PathBuf};

use crate::error::Result;
use crate::plot::render::{Grid, Panel, Pt, Series, register_fonts, style_for, write_svg_png};

/// One series: its label and, per pack, (N, lowest, highest) particle-steps per second.
#[derive(Debug, Clone)]
pub struct RateSeries {
    /// Legend text.
    pub label: String,
    /// (grains, lowest rate, highest rate), in order of N.
    pub points: Vec<(usize, f64, f64)>,
}

/// The panel: x = log₁₀ N, y = 10⁶ particle-steps per second, each point at the middle of its range.
pub(crate) fn scaling_panel(series: &[RateSeries]) -> Panel {
    Panel {
        title: "Speed against size (bars: range over repetitions)".into(),
        x_label: "log₁₀ N (grains)".into(),
        y_label: "10⁶ particle-steps per second".into(),
        series: series
            .iter()
            .enumerate()
            .map(|(k, s)| Series {
                style: style_for(k),
                label: s.label.clone(),
                points: s
                    .points
                    .iter()
                    .map(|&(n, lo, hi)| Pt {
                        x: (n as f64).log10(),
                        y: 0.5 * (lo + hi) / 1e6,
                        xerr: 0.0,
                        yerr: 0.5 * (hi - lo) / 1e6,
                        hollow: false,
                    })
                    .collect(),
            })
            .collect(),
    }
}

/// Writes `<name>.svg` and `<name>.png` into `out_dir`.
pub fn scaling_figure(series: &[RateSeries], out_dir: &Path, name: &str) -> Result<Vec<PathBuf>> {
    register_fonts();
    std::fs::create_dir_all(out_dir).map_err(|e| crate::Error::io(out_dir, e))?;
    write_svg_png(&Grid::with_cols(vec![scaling_panel(series)], 1), out_dir, name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn points_sit_mid_range_on_a_log_axis() {
        let s = RateSeries {
            label: "tapas".into(),
            points: vec![(1000, 1.0e7, 1.4e7), (100_000, 0.8e7, 0.8e7)],
        };
        let p = scaling_panel(&[s]);
        let pts = &p.series[0].points;
        assert!((pts[0].x - 3.0).abs() < 1e-12 && (pts[1].x - 5.0).abs() < 1e-12);
        assert!((pts[0].y - 12.0).abs() < 1e-12 && (pts[0].yerr - 2.0).abs() < 1e-12);
        assert_eq!(pts[1].yerr, 0.0);
    }
}
