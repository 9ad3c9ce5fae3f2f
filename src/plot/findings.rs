//! Figures of the findings that have no figure in the paper: −Tr Σ against depth (F6), φ_conf and
//! Δφ√N_a against the layer thickness (F7), and the surface-following against the flat layer (F8).

use std::path::{Path, PathBuf};

use super::figures::{MINUS_TR_SIGMA, PHI, fmt_dim, register_fonts};
use super::render::{Grid, Panel, Pt, Series, style_for, write_svg_png};
use crate::ensemble::findings::stats::mean_se;
use crate::ensemble::findings::{DepthProfile, Q, System};
use crate::error::{Error, Result};

fn label(w: f64, h: f64) -> String {
    format!("L = {}, h = {}", fmt_dim(w), fmt_dim(h))
}

fn point(x: f64, v: &[f64]) -> Pt {
    let (m, se) = mean_se(v);
    Pt {
        x,
        y: m,
        xerr: 0.0,
        yerr: se,
        hollow: false,
    }
}

/// F6: −Tr Σ and −Σzz per grain against depth (bins of 1 d), mean ± standard error over realizations;
/// the line −Σzz = depth is the weight of the grains above when the bed carries all of it.
fn pressure_depth(profiles: &[DepthProfile]) -> Grid {
    let series = |c: usize| -> Vec<Series> {
        let mut out: Vec<Series> = profiles
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let bins = p.per_run.iter().map(Vec::len).min().unwrap_or(0);
                Series {
                    style: style_for(i),
                    label: label(p.width, p.height),
                    points: (0..bins)
                        .map(|b| {
                            let v: Vec<f64> = p
                                .per_run
                                .iter()
                                .map(|r| if c == 0 { r[b].0 } else { r[b].1 })
                                .collect();
                            point(b as f64 + 0.5, &v)
                        })
                        .collect(),
                }
            })
            .collect();
        if c == 1 {
            let deepest = profiles
                .iter()
                .flat_map(|p| p.per_run.iter().map(Vec::len))
                .max()
                .unwrap_or(1) as f64;
            out.push(Series::identity(
                style_for(profiles.len()),
                "weight of the grains above (slope 1)",
                0.0,
                deepest,
            ));
        }
        out
    };
    Grid::with_cols(
        vec![
            Panel {
                title: "(a) −Tr Σ per grain vs depth".into(),
                x_label: "depth below the free surface (d)".into(),
                y_label: MINUS_TR_SIGMA.into(),
                series: series(0),
            },
            Panel {
                title: "(b) −Σzz per grain vs depth".into(),
                x_label: "depth below the free surface (d)".into(),
                y_label: "−Σzz (m g d)".into(),
                series: series(1),
            },
        ],
        2,
    )
    .titled(
        "Pressure against depth (F6): grains ≥ 2 d from the side walls, averaging windows of every Γ".into(),
    )
}

/// The ramp average of `q` per realization of `s`.
fn ramp_average(s: &System, q: Q) -> Vec<f64> {
    (0..s.r())
        .map(|r| (0..s.gammas.len()).map(|k| s.value(r, k, q)).sum::<f64>() / s.gammas.len() as f64)
        .collect()
}

/// F7: φ_conf and Δφ√N_a (each averaged over the ramp) against the thickness T of the layer.
fn thickness_sweep(sweep: &[(f64, Vec<System>)]) -> Grid {
    let first = &sweep[0].1;
    let series = |q: Q| -> Vec<Series> {
        first
            .iter()
            .enumerate()
            .map(|(i, s)| Series {
                style: style_for(i),
                label: label(s.width, s.height),
                points: sweep
                    .iter()
                    .filter_map(|(t, systems)| {
                        let m = systems
                            .iter()
                            .find(|m| m.width == s.width && m.height == s.height)?;
                        Some(point(*t, &ramp_average(m, q)))
                    })
                    .collect(),
            })
            .collect()
    };
    Grid::with_cols(
        vec![
            Panel {
                title: "(a) φ_conf vs T".into(),
                x_label: "layer thickness T (d)".into(),
                y_label: PHI.into(),
                series: series(Q::Phi),
            },
            Panel {
                title: "(b) Δφ √N_a vs T".into(),
                x_label: "layer thickness T (d)".into(),
                y_label: "Δφ √N_a".into(),
                series: series(Q::DPhiScaled),
            },
        ],
        2,
    )
    .titled(
        "Thickness sweep at a fixed depth (F7): ramp averages, error bars: standard error over realizations"
            .into(),
    )
}

/// F8: −Tr Σ against Γ in the surface-following and in the flat layer.
fn flat_layer(follow: &[System], flat: &[System]) -> Grid {
    let series = |systems: &[System]| -> Vec<Series> {
        systems
            .iter()
            .enumerate()
            .map(|(i, s)| Series {
                style: style_for(i),
                label: label(s.width, s.height),
                points: (0..s.gammas.len())
                    .map(|k| {
                        let v: Vec<f64> = (0..s.r()).map(|r| -s.value(r, k, Q::Tr)).collect();
                        point(s.gammas[k], &v)
                    })
                    .collect(),
            })
            .collect()
    };
    Grid::with_cols(
        vec![
            Panel {
                title: "(a) following the free surface".into(),
                x_label: "Γ".into(),
                y_label: MINUS_TR_SIGMA.into(),
                series: series(follow),
            },
            Panel {
                title: "(b) flat: below the mean surface height".into(),
                x_label: "Γ".into(),
                y_label: MINUS_TR_SIGMA.into(),
                series: series(flat),
            },
        ],
        2,
    )
    .titled("−Tr Σ in the surface-following and the flat layer (F8); error bars: standard error".into())
}

/// Writes the figures of the findings whose inputs are present (`pressure_depth`, `thickness_sweep`,
/// `flat_layer`) into `out_dir`; returns the paths written.
pub fn findings_figures(
    profiles: &[DepthProfile],
    sweep: &[(f64, Vec<System>)],
    follow: &[System],
    flat: &[System],
    out_dir: &Path,
) -> Result<Vec<PathBuf>> {
    register_fonts();
    std::fs::create_dir_all(out_dir).map_err(|e| Error::io(out_dir, e))?;
    let mut written = Vec::new();
    if !profiles.is_empty() {
        written.extend(write_svg_png(
            &pressure_depth(profiles),
            out_dir,
            "pressure_depth",
        )?);
    }
    if !sweep.is_empty() {
        written.extend(write_svg_png(
            &thickness_sweep(sweep),
            out_dir,
            "thickness_sweep",
        )?);
    }
    if !flat.is_empty() {
        written.extend(write_svg_png(&flat_layer(follow, flat), out_dir, "flat_layer")?);
    }
    Ok(written)
}
