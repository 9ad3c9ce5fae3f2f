//! The paper's figures (Gago, Maza & Pugnaloni 2015, Figs. 2–8) drawn from the ensemble rows and one
//! configuration picture, each written as SVG and PNG.
//!
//! Tr Σ is stored with its literal sign (negative under compression); the figures plot −Tr Σ so the
//! curves are positive, and say so on the axis.

use std::path::{Path, PathBuf};
use std::sync::Once;

use super::data::ConfigPicture;
use super::paper;
use super::picture::Picture;
use super::render::{Grid, Panel, Pt, Series, SeriesStyle, style_for, write_svg_png};
use crate::ensemble::rows::{EnsembleRow, Stat};
use crate::error::{Error, Result};

/// Axis descriptions, in reduced units (d, m, g).
pub(crate) const GAMMA: &str = "Γ";
pub(crate) const PHI: &str = "φ";
pub(crate) const MTR: &str = "−Tr Σ (m g d)";
pub(crate) const DPHI: &str = "Δφ";
pub(crate) const DPHI_NA: &str = "Δφ √N_a";
pub(crate) const DTR: &str = "ΔTr Σ (m g d)";
pub(crate) const DTR_NA: &str = "ΔTr Σ √N_a (m g d)";
pub(crate) const EPS1: &str = "measured ε = h_max/h_0";
/// ε of Eq. 2 with h₀ = h, as the paper reads it.
#[cfg(test)]
const EPS2: &str = "ε = 1 + (Aω)²/(2gh)";

/// Registers the embedded DejaVu Sans font with plotters once (idempotent; call before drawing).
///
/// Plotters is built without font-kit, so without this every text fails with `FontUnavailable`.
pub fn register_fonts() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The embedded font is a valid TrueType file, so this cannot fail in practice; were it to, the
        // first text drawn reports the missing font as a figure error naming the file.
        let _ = plotters::style::register_font(
            "sans-serif",
            plotters::style::FontStyle::Normal,
            dejavu::sans::regular(),
        );
    });
}

/// The layers the figures are drawn from, and the width of Fig. 8.
#[derive(Debug, Clone, Copy)]
pub struct FigureLayers<'a> {
    /// Layer of the means (the paper: D10_T3); Figs. 3, 4 and 8.
    pub means: &'a str,
    /// Layer of the fluctuations (the paper: D10_T15); Figs. 5, 6 and 7, as the paper's.
    pub fluct: &'a str,
    /// Width of Fig. 8; default: the widest with two heights or more (else the widest).
    pub fig8_width: Option<f64>,
}

/// Writes all ensemble figures into `out_dir` (created if missing), each as `<name>.svg` and
/// `<name>.png`: `fig1_systems`, `fig3_phi_gamma`, `fig4_tr_gamma`, `fig5_fluctuations`, `fig6_tr_phi`,
/// `fig7_phase`, `fig8_epsilon`, `fig8_epsilon_readings`.
///
/// `means` is the ensemble of the thin layer (φ, Tr Σ; Figs. 3, 4, 8); `fluct` the ensemble of the thick
/// layer (Figs. 5–7, as the paper's; may be the same slice). Each figure names its layer in its title.
/// Every figure plots −Tr Σ (Tr Σ is negative under compression). Each system (L, h) keeps one colour and
/// marker in all figures; points are joined in ramp order and non-finite values are skipped. Returns the
/// paths written, sorted.
pub fn ensemble_figures(
    means: &[EnsembleRow],
    fluct: &[EnsembleRow],
    layers: &FigureLayers,
    out_dir: &Path,
) -> Result<Vec<PathBuf>> {
    if means.is_empty() && fluct.is_empty() {
        return Err(Error::Format {
            path: out_dir.to_path_buf(),
            what: "no ensemble rows: nothing to plot".into(),
        });
    }
    register_fonts();
    std::fs::create_dir_all(out_dir).map_err(|e| Error::io(out_dir, e))?;
    let mut written = vec![];
    for (name, grid) in &grids(means, fluct, layers) {
        written.extend(write_svg_png(grid, out_dir, name)?);
    }
    written.sort();
    Ok(written)
}

/// The ensemble figures as drawings, by file stem (what [`ensemble_figures`] writes).
pub(crate) fn grids(
    means: &[EnsembleRow],
    fluct: &[EnsembleRow],
    layers: &FigureLayers,
) -> Vec<(&'static str, Grid)> {
    let systems = Systems::new(means.iter().chain(fluct));
    let width = layers
        .fig8_width
        .or_else(|| paper::fig8_default_width(means))
        .or_else(|| systems.distinct(|s| s.0).last().copied())
        .unwrap_or(f64::NAN);
    [
        ("fig1_systems", paper::fig1(&systems, means)),
        (
            "fig3_phi_gamma",
            fig3(&systems, means).titled(paper::layer_title("Fig. 3", layers.means)),
        ),
        (
            "fig4_tr_gamma",
            fig4(&systems, means).titled(paper::layer_title("Fig. 4", layers.means)),
        ),
        ("fig5_fluctuations", paper::fig5(&systems, fluct, layers.fluct)),
        ("fig6_tr_phi", paper::fig6(&systems, fluct, layers.fluct)),
        ("fig7_phase", paper::fig7(&systems, fluct, layers.fluct)),
        ("fig8_epsilon", paper::fig8(&systems, means, width, layers.means)),
        ("fig8_epsilon_readings", paper::eps_readings(&systems, means)),
    ]
    .into()
}

/// Writes the configuration picture (paper Fig. 2 analogue) as `<name>.svg` and `<name>.png`: grains as
/// circles of diameter d at equal aspect ratio, layer grains highlighted, the free surface and the two
/// layer bounds (the surface shifted down by `layer_depths`) drawn as lines. Returns the paths, sorted.
pub fn configuration_figure(pic: &ConfigPicture, out_dir: &Path, name: &str) -> Result<Vec<PathBuf>> {
    register_fonts();
    let svg = out_dir.join(format!("{name}.svg"));
    let picture = Picture::new(pic).map_err(|what| Error::Format { path: svg, what })?;
    std::fs::create_dir_all(out_dir).map_err(|e| Error::io(out_dir, e))?;
    let mut written = write_svg_png(&picture, out_dir, name)?;
    written.sort();
    Ok(written)
}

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
                points: mine.into_iter().map(&pt).collect(),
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
    }
}

/// A point at an exact abscissa.
pub(crate) fn pt_at(x: f64, y: Stat) -> Pt {
    Pt {
        x,
        y: y.mean,
        xerr: 0.0,
        yerr: y.err,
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
fn fig3(sys: &Systems, rows: &[EnsembleRow]) -> Grid {
    Grid::auto(by_system_panels(sys, rows, GAMMA, PHI, |r| pt_at(r.gamma, r.phi)))
}

/// Fig. 4: −Tr Σ vs Γ.
fn fig4(sys: &Systems, rows: &[EnsembleRow]) -> Grid {
    Grid::auto(by_system_panels(sys, rows, GAMMA, MTR, |r| {
        pt_at(r.gamma, neg(r.tr))
    }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plot::picture::{GRAIN_EDGE, LAYER_FILL};
    use crate::plot::render::{
        AXIS_PX, Drawing, GRID_PANEL, MARGIN, PALETTE, TICK_PX, X_LABEL_AREA, render_rgb,
    };
    use plotters::prelude::*;

    /// A fresh directory under the system temp dir, unique per test and process.
    fn tmp_dir(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("tapas-plot-test-{}-{tag}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    fn stat(mean: f64, err: f64) -> Stat {
        Stat { mean, err }
    }

    /// 2 widths × 2 heights × 4 Γ (ramp going down from Γ = 8), with trends like the paper's.
    fn rows() -> Vec<EnsembleRow> {
        let mut out = vec![];
        for &h in &[15.0, 30.0] {
            for &w in &[13.3, 26.6] {
                for gi in 0..4u32 {
                    let gamma = 8.0 - 2.0 * gi as f64;
                    let omega = 2.0;
                    let amplitude = gamma / (omega * omega);
                    let n_a = 5.0 * w;
                    let phi = 0.80 + 0.004 * gi as f64 - 0.01 * h / 15.0 + 0.001 * w / 13.3;
                    let tr = -(0.5 * h + gamma);
                    out.push(EnsembleRow {
                        width: w,
                        height: h,
                        n_grains: (w * h).round() as u32,
                        gamma_index: gi,
                        gamma,
                        amplitude,
                        omega,
                        realizations: 20,
                        configs: 1000,
                        n_a,
                        phi: stat(phi, 0.002),
                        dphi: stat(0.01 - 0.001 * gi as f64, 0.0005),
                        dphi_sqrt_na: stat((0.01 - 0.001 * gi as f64) * n_a.sqrt(), 0.004),
                        tr: stat(tr, 0.3),
                        dtr: stat(0.4 + 0.02 * gamma, 0.05),
                        dtr_sqrt_na: stat((0.4 + 0.02 * gamma) * n_a.sqrt(), 0.3),
                        eps_eq2: 1.0 + (amplitude * omega).powi(2) / (2.0 * h),
                        eps_measured: stat(1.0 + 0.8 * (amplitude * omega).powi(2) / (2.0 * h), 0.01),
                        zcm: stat(0.48 * h, 0.01),
                    });
                }
            }
        }
        out
    }

    const LAYERS: FigureLayers = FigureLayers {
        means: "D10_T3_M2",
        fluct: "D10_T15_M2",
        fig8_width: None,
    };

    const NAMES: [&str; 8] = [
        "fig1_systems",
        "fig3_phi_gamma",
        "fig4_tr_gamma",
        "fig5_fluctuations",
        "fig6_tr_phi",
        "fig7_phase",
        "fig8_epsilon",
        "fig8_epsilon_readings",
    ];

    /// Expected image sizes (grid panels 1200×900, an 80 px title band on titled figures): Figs. 3–4 five
    /// panels in 3 × 2; Fig. 5 all systems plus four groups (h = 15, 30; L = 13.3, 26.6) for each of φ and
    /// Tr Σ, 5 × 2; Fig. 6 all and per h, 3 × 1; Fig. 7 3 × 1; Fig. 8 eight panels in 2 × 4; the ε readings
    /// 2 × 1; Fig. 1 one untitled 1600×1200 panel.
    fn expected_size(name: &str) -> (u32, u32) {
        let (w, h) = GRID_PANEL;
        let band = 80;
        match name {
            "fig1_systems" => (1600, 1200),
            "fig3_phi_gamma" | "fig4_tr_gamma" => (3 * w, 2 * h + band),
            "fig5_fluctuations" => (5 * w, 2 * h + band),
            "fig6_tr_phi" | "fig7_phase" => (3 * w, h + band),
            "fig8_epsilon" => (2 * w, 4 * h + band),
            "fig8_epsilon_readings" => (2 * w, h + band),
            _ => unreachable!(),
        }
    }

    fn png_size(bytes: &[u8]) -> (u32, u32) {
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "PNG signature");
        assert_eq!(&bytes[12..16], b"IHDR");
        let be = |b: &[u8]| u32::from_be_bytes([b[0], b[1], b[2], b[3]]);
        (be(&bytes[16..20]), be(&bytes[20..24]))
    }

    /// Size of a PNG of the same dimensions with nothing drawn (white), from the same encoder.
    fn blank_png_len(dir: &Path, size: (u32, u32)) -> u64 {
        let path = dir.join(format!("blank_{}x{}.png", size.0, size.1));
        {
            let root = BitMapBackend::new(&path, size).into_drawing_area();
            root.fill(&WHITE).unwrap();
            root.present().unwrap();
        }
        let n = std::fs::metadata(&path).unwrap().len();
        std::fs::remove_file(&path).unwrap();
        n
    }

    /// An axis description each figure must carry.
    fn axis_label(name: &str) -> &'static str {
        match name {
            "fig3_phi_gamma" => GAMMA,
            "fig4_tr_gamma" => MTR,
            "fig5_fluctuations" => DPHI_NA,
            "fig6_tr_phi" | "fig7_phase" => PHI,
            "fig8_epsilon" => EPS2,
            "fig1_systems" => "h (d)",
            "fig8_epsilon_readings" => EPS1,
            _ => unreachable!(),
        }
    }

    /// The contents of all `<text>` elements, trimmed.
    fn svg_texts(svg: &str) -> Vec<String> {
        svg.split("<text")
            .skip(1)
            .filter_map(|t| {
                let body = &t[t.find('>')? + 1..];
                Some(body[..body.find("</text>")?].trim().to_string())
            })
            .collect()
    }

    fn assert_svg_ok(svg: &str, name: &str) {
        let t = svg.trim();
        assert!(
            t.starts_with("<svg") || t.starts_with("<?xml"),
            "{name}: SVG header"
        );
        assert!(t.ends_with("</svg>"), "{name}: SVG end");
        assert!(!svg.contains("NaN"), "{name}: NaN in SVG");
        let label = axis_label(name);
        assert!(
            svg_texts(svg).iter().any(|t| t == label),
            "{name}: axis label {label} missing"
        );
    }

    #[test]
    fn figures_5_to_7_read_the_fluctuation_layer_and_3_4_8_the_means() {
        let means = rows();
        // The fluctuation layer: every φ shifted by +0.05 and every Tr Σ by −3, so each figure's data
        // tells which layer it was drawn from.
        let fluct: Vec<EnsembleRow> = means
            .iter()
            .map(|r| EnsembleRow {
                phi: stat(r.phi.mean + 0.05, r.phi.err),
                tr: stat(r.tr.mean - 3.0, r.tr.err),
                ..r.clone()
            })
            .collect();
        let g = grids(&means, &fluct, &LAYERS);
        let fig = |name: &str| &g.iter().find(|(n, _)| *n == name).unwrap().1;
        let xs = |grid: &Grid, p: usize| -> Vec<f64> {
            grid.panels[p]
                .series
                .iter()
                .flat_map(|s| s.points.iter().map(|q| q.x))
                .collect()
        };
        let ys = |grid: &Grid, p: usize| -> Vec<f64> {
            grid.panels[p]
                .series
                .iter()
                .flat_map(|s| s.points.iter().map(|q| q.y))
                .collect()
        };
        let has = |v: &[f64], want: f64| v.iter().any(|&x| (x - want).abs() < 1e-12);
        let (m0, f0) = (&means[0], &fluct[0]);
        // Fig. 6: x = φ of the fluctuation layer; Fig. 7 (a): y = φ, x = −Tr Σ of that layer.
        assert!(
            has(&xs(fig("fig6_tr_phi"), 0), f0.phi.mean) && !has(&xs(fig("fig6_tr_phi"), 0), m0.phi.mean)
        );
        assert!(has(&ys(fig("fig7_phase"), 0), f0.phi.mean) && has(&xs(fig("fig7_phase"), 0), -f0.tr.mean));
        // Fig. 5 (a): Δφ against φ of the fluctuation layer.
        assert!(has(&xs(fig("fig5_fluctuations"), 0), f0.phi.mean));
        // Figs. 3 and 8 (a): φ of the means.
        assert!(
            has(&ys(fig("fig3_phi_gamma"), 0), m0.phi.mean)
                && !has(&ys(fig("fig3_phi_gamma"), 0), f0.phi.mean)
        );
        assert!(has(
            &ys(fig("fig8_epsilon"), 0),
            means.iter().find(|r| r.width == 26.6).unwrap().phi.mean
        ));
        // Each figure says its layer.
        assert!(
            fig("fig6_tr_phi")
                .title
                .as_deref()
                .unwrap()
                .contains("D10_T15_M2")
        );
        assert!(
            fig("fig3_phi_gamma")
                .title
                .as_deref()
                .unwrap()
                .contains("D10_T3_M2")
        );
        // Fig. 8 shows one width only: the widest with two heights (26.6 here).
        assert!(
            fig("fig8_epsilon").panels[0]
                .series
                .iter()
                .all(|s| s.label.starts_with("L = 26.6"))
        );
    }

    #[test]
    fn ensemble_figures_write_every_file_with_labels_and_sizes() {
        let dir = tmp_dir("all");
        let rows = rows();
        let paths = ensemble_figures(&rows, &rows, &LAYERS, &dir).unwrap();
        let mut expected: Vec<PathBuf> = NAMES
            .iter()
            .flat_map(|n| [dir.join(format!("{n}.svg")), dir.join(format!("{n}.png"))])
            .collect();
        expected.sort();
        assert_eq!(paths, expected);
        // No temporaries are left behind.
        let leftovers: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .filter(|n| n.contains(".tmp"))
            .collect();
        assert!(leftovers.is_empty(), "{leftovers:?}");
        for name in NAMES {
            let svg = std::fs::read_to_string(dir.join(format!("{name}.svg"))).unwrap();
            assert_svg_ok(&svg, name);
            // Every system appears in the legends.
            for label in [
                "L = 13.3, h = 15",
                "L = 26.6, h = 15",
                "L = 13.3, h = 30",
                "L = 26.6, h = 30",
            ] {
                // Fig. 8 shows one width (the widest with two heights, 26.6).
                if name == "fig8_epsilon" && label.starts_with("L = 13.3") {
                    assert!(!svg.contains(label), "{name}: legend {label}");
                    continue;
                }
                assert!(svg.contains(label), "{name}: legend {label}");
            }
            let png = std::fs::read(dir.join(format!("{name}.png"))).unwrap();
            let size = expected_size(name);
            assert_eq!(png_size(&png), size, "{name}: PNG size");
            let blank = blank_png_len(&dir, size);
            // Fig. 1 holds one marker per system: less ink than the curves of the others.
            let factor = if name == "fig1_systems" { 2 } else { 3 };
            assert!(
                png.len() as u64 > factor * blank,
                "{name}: PNG {} B vs blank {blank} B",
                png.len()
            );
        }
        let svg = |n: &str| std::fs::read_to_string(dir.join(format!("{n}.svg"))).unwrap();
        let fig3 = svg("fig3_phi_gamma");
        for title in [
            "(a) all systems",
            "(b) h = 15",
            "(c) h = 30",
            "(d) L = 13.3",
            "(e) L = 26.6",
        ] {
            assert!(fig3.contains(title), "fig3 panel {title}");
        }
        assert!(!fig3.contains("(f)"), "fig3 has exactly 5 panels");
        assert!(fig3.contains(GAMMA));
        assert!(svg("fig4_tr_gamma").contains("−Tr Σ (m g d)"));
        assert!(svg("fig5_fluctuations").contains(DPHI_NA));
        assert!(svg("fig7_phase").contains(DTR_NA));
        let fig8 = svg("fig8_epsilon");
        assert!(fig8.contains(EPS2) && fig8.contains(EPS1) && fig8.contains(GAMMA));
        // −Tr Σ is plotted: tick labels are positive (Tr Σ ∈ [−23.5, −9.5] here), none negative.
        let fig6 = svg("fig6_tr_phi");
        let ticks: Vec<f64> = svg_texts(&fig6).iter().filter_map(|t| t.parse().ok()).collect();
        assert!(ticks.contains(&20.0), "−Tr Σ tick 20 in {ticks:?}");
        assert!(ticks.iter().all(|&t| t > 0.0), "no negative tick: {ticks:?}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn png_pixels_show_series_colours_text_and_an_empty_cell() {
        register_fonts();
        let rows = rows();
        let grid = fig3(&Systems::new(rows.iter()), &rows);
        let (w, h) = grid.size();
        let buf = render_rgb(&grid).unwrap();
        let px = |x: u32, y: u32| {
            let i = 3 * (y as usize * w as usize + x as usize);
            (buf[i], buf[i + 1], buf[i + 2])
        };
        // Each of the four systems' colours is on the image (markers are filled with it exactly).
        for c in &PALETTE[..4] {
            let n = buf
                .chunks(3)
                .filter(|p| (p[0], p[1], p[2]) == (c.0, c.1, c.2))
                .count();
            assert!(n > 500, "colour {c:?}: {n} pixels");
        }
        let dark = |x0: u32, x1: u32, y0: u32, y1: u32| {
            (y0..y1)
                .flat_map(|y| (x0..x1).map(move |x| (x, y)))
                .filter(|&(x, y)| {
                    let (r, g, b) = px(x, y);
                    (r as u32 + g as u32 + b as u32) < 250
                })
                .count()
        };
        let (pw, ph) = GRID_PANEL;
        // Panel (a): the title strip, the x tick labels under the axis and the "Γ" below them carry text.
        assert!(dark(0, pw, 0, 60) > 300, "title text");
        let axis_y = ph - MARGIN - X_LABEL_AREA;
        assert!(
            dark(250, pw - 50, axis_y + 10, axis_y + 10 + TICK_PX) > 150,
            "x tick labels"
        );
        assert!(
            dark(250, pw - 50, ph - MARGIN - AXIS_PX - 10, ph - MARGIN) > 50,
            "x axis label"
        );
        // The y label strip carries the rotated "φ" and the tick labels.
        assert!(dark(0, 170, 100, ph - 150) > 300, "y tick labels and axis label");
        // The sixth grid cell is unused: all white.
        assert_eq!((w, h), (3 * pw, 2 * ph));
        assert_eq!(dark(2 * pw, 3 * pw, ph, 2 * ph), 0);
        assert!((ph..2 * ph).all(|y| (2 * pw..3 * pw).step_by(7).all(|x| px(x, y) == (255, 255, 255))));
    }

    #[test]
    fn nan_values_are_skipped() {
        let dir = tmp_dir("nan");
        let mut rows = rows();
        rows[1].phi.mean = f64::NAN;
        rows[2].tr.err = f64::NAN;
        rows[3].eps_measured = stat(f64::INFINITY, f64::NAN);
        // One system has no finite φ at all: it must vanish from the φ–Γ legend but stay in Tr Σ–Γ.
        for r in rows.iter_mut().filter(|r| r.width == 26.6 && r.height == 30.0) {
            r.phi = stat(f64::NAN, f64::NAN);
        }
        ensemble_figures(&rows, &rows, &LAYERS, &dir).unwrap();
        for name in NAMES {
            let svg = std::fs::read_to_string(dir.join(format!("{name}.svg"))).unwrap();
            assert_svg_ok(&svg, name);
            assert!(!svg.contains("inf"), "{name}: infinity in SVG");
        }
        let fig3 = std::fs::read_to_string(dir.join("fig3_phi_gamma.svg")).unwrap();
        let fig4 = std::fs::read_to_string(dir.join("fig4_tr_gamma.svg")).unwrap();
        assert!(!fig3.contains("L = 26.6, h = 30"));
        assert!(fig3.contains("L = 13.3, h = 30"));
        assert!(fig4.contains("L = 26.6, h = 30"));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn single_point_and_all_nan_panels_still_draw() {
        let dir = tmp_dir("single");
        let one = vec![rows().remove(0)];
        ensemble_figures(&one, &one, &LAYERS, &dir).unwrap();
        let fig3 = std::fs::read_to_string(dir.join("fig3_phi_gamma.svg")).unwrap();
        assert_svg_ok(&fig3, "fig3_phi_gamma");
        // One system: only panel (a), no repeated per-h / per-L panels.
        assert!(fig3.contains("(a) all systems") && !fig3.contains("(b)"));
        let mut nan = rows();
        for r in &mut nan {
            r.phi.mean = f64::NAN;
        }
        ensemble_figures(&nan, &nan, &LAYERS, &dir).unwrap();
        let fig3 = std::fs::read_to_string(dir.join("fig3_phi_gamma.svg")).unwrap();
        assert!(fig3.contains("no data") && !fig3.contains("NaN"));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn empty_input_is_an_error_naming_the_directory() {
        let dir = tmp_dir("empty");
        match ensemble_figures(&[], &[], &LAYERS, &dir) {
            Err(Error::Format { path, what }) => {
                assert_eq!(path, dir);
                assert!(what.contains("nothing to plot"), "{what}");
            }
            other => panic!("expected a format error, got {other:?}"),
        }
        assert!(!dir.exists(), "nothing is created for empty input");
    }

    /// A hexagonal pack of 105 grains in a cell of width 10, with a flat surface and a layer 2–4 d deep.
    fn picture() -> ConfigPicture {
        let (mut x, mut z) = (vec![], vec![]);
        for j in 0..11 {
            let odd = j % 2 == 1;
            for i in 0..(if odd { 9 } else { 10 }) {
                x.push(0.5 + i as f64 + if odd { 0.5 } else { 0.0 });
                z.push(0.5 + j as f64 * 3f64.sqrt() / 2.0);
            }
        }
        let top = z.iter().cloned().fold(f64::NEG_INFINITY, f64::max) + 0.5;
        let in_layer = z.iter().map(|&zz| (2.0..=4.0).contains(&(top - zz))).collect();
        let profile_x: Vec<f64> = (0..=20).map(|k| k as f64 * 0.5).collect();
        let profile_z = profile_x.iter().map(|_| top).collect();
        ConfigPicture {
            title: "L = 10, h = 10, realization 0, tap 100, Γ = 4".into(),
            width: 10.0,
            x,
            z,
            in_layer,
            profile_x,
            profile_z,
            layer_depths: [2.0, 4.0],
        }
    }

    #[test]
    fn configuration_picture_has_equal_aspect_and_unit_diameter_grains() {
        register_fonts();
        let dir = tmp_dir("config");
        let pic = picture();
        assert_eq!(pic.x.len(), 105);
        let n_layer = pic.in_layer.iter().filter(|&&b| b).count();
        assert!(n_layer > 10 && n_layer < 50, "{n_layer}");
        let paths = configuration_figure(&pic, &dir, "fig2_config").unwrap();
        assert_eq!(
            paths,
            vec![dir.join("fig2_config.png"), dir.join("fig2_config.svg")]
        );
        let svg = std::fs::read_to_string(&paths[1]).unwrap();
        let t = svg.trim();
        assert!(t.starts_with("<svg") && t.ends_with("</svg>"));
        assert!(svg.contains("Γ = 4") && svg.contains("x (d)") && svg.contains("z (d)"));
        assert!(!svg.contains("NaN"));
        // Every grain is a circle; layer grains get a fill and an outline.
        assert!(svg.matches("<circle").count() >= 105 + n_layer, "circles");

        let p = Picture::new(&pic).unwrap();
        let png = std::fs::read(&paths[0]).unwrap();
        assert_eq!(png_size(&png), p.size());
        // Equal aspect: pixels per d are the same along x (width 10) and z.
        let (pw, ph) = p.plot_size();
        let zrange = ph as f64 / p.scale();
        assert!((pw as f64 / p.scale() - 10.0).abs() < 0.01);
        let top = pic.profile_z[0];
        assert!(
            zrange > top && zrange < top + 1.5,
            "z range {zrange} vs surface {top}"
        );

        // Grain diameter 1 d: the exact highlight colour covers about n_layer · π r² pixels, r = scale/2.
        let buf = render_rgb(&p).unwrap();
        let count = |c: RGBColor| {
            buf.chunks(3)
                .filter(|q| (q[0], q[1], q[2]) == (c.0, c.1, c.2))
                .count()
        };
        let r = p.scale() / 2.0;
        let expect = n_layer as f64 * std::f64::consts::PI * r * r;
        let got = count(LAYER_FILL) as f64;
        assert!(
            got > 0.6 * expect && got < 1.1 * expect,
            "layer fill {got} px vs {expect}"
        );
        assert!(count(GRAIN_EDGE) > 105 - n_layer, "grey outlines drawn");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn configuration_picture_rejects_bad_input() {
        let dir = tmp_dir("config-bad");
        let mut pic = picture();
        pic.in_layer.pop();
        match configuration_figure(&pic, &dir, "bad") {
            Err(Error::Format { path, what }) => {
                assert_eq!(path, dir.join("bad.svg"));
                assert!(what.contains("in_layer"), "{what}");
            }
            other => panic!("expected a format error, got {other:?}"),
        }
        let empty = ConfigPicture {
            width: 10.0,
            ..Default::default()
        };
        // An untitled picture still draws.
        let mut untitled = picture();
        untitled.title.clear();
        let paths = configuration_figure(&untitled, &dir, "untitled").unwrap();
        assert_eq!(paths.len(), 2);
        std::fs::remove_dir_all(&dir).unwrap();
        let e = configuration_figure(&empty, &dir, "empty").unwrap_err();
        assert!(e.to_string().contains("nothing to plot"), "{e}");
        assert!(!dir.exists());
    }
}
