//! The ensemble figures: every file written with its size, labels and legends; the layer each figure
//! reads; pixels of the series, the text and an empty cell; non-finite and degenerate input.

use std::path::{Path, PathBuf};

use plotters::prelude::*;

use super::{png_size, tmp_dir};
use crate::ensemble::rows::Stat;
use crate::plot::figures::labels::*;
use crate::plot::figures::systems::*;
use crate::plot::figures::*;
use crate::plot::render::{
    AXIS_PX, Drawing, GRID_PANEL, MARGIN, PALETTE, Pt, TICK_PX, X_LABEL_AREA, render_rgb,
};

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
                    non_stationary: false,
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
        "fig4_tr_gamma" => MINUS_TR_SIGMA,
        "fig5_fluctuations" => DPHI_NA,
        "fig6_tr_phi" | "fig7_phase" => PHI,
        "fig8_epsilon" => EPS_EQ2_H,
        "fig1_systems" => "h (d)",
        "fig8_epsilon_readings" => EPS_MEASURED,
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
    assert!(has(&xs(fig("fig6_tr_phi"), 0), f0.phi.mean) && !has(&xs(fig("fig6_tr_phi"), 0), m0.phi.mean));
    assert!(has(&ys(fig("fig7_phase"), 0), f0.phi.mean) && has(&xs(fig("fig7_phase"), 0), -f0.tr.mean));
    // Fig. 5 (a): Δφ against φ of the fluctuation layer.
    assert!(has(&xs(fig("fig5_fluctuations"), 0), f0.phi.mean));
    // Figs. 3 and 8 (a): φ of the means.
    assert!(
        has(&ys(fig("fig3_phi_gamma"), 0), m0.phi.mean) && !has(&ys(fig("fig3_phi_gamma"), 0), f0.phi.mean)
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
    assert!(fig8.contains(EPS_EQ2_H) && fig8.contains(EPS_MEASURED) && fig8.contains(GAMMA));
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

#[test]
fn non_stationary_points_are_hollow_in_every_ensemble_figure() {
    // The last Γ of every system flagged: a quarter of the points.
    let mut means = rows();
    for r in means.iter_mut().filter(|r| r.gamma_index == 3) {
        r.non_stationary = true;
    }
    let g = grids(&means, &means, &LAYERS);
    // Fig. 1 draws one marker per system, not per point.
    for (name, grid) in g.iter().filter(|(n, _)| *n != "fig1_systems") {
        let points: Vec<&Pt> = grid
            .panels
            .iter()
            .flat_map(|p| &p.series)
            .flat_map(|s| &s.points)
            .collect();
        let hollow = points.iter().filter(|q| q.hollow).count();
        // Every panel draws one point per row (some add a line of their own, never hollow).
        assert!(
            hollow >= 1 && hollow * 4 <= points.len(),
            "{name}: {hollow} of {}",
            points.len()
        );
    }
}
