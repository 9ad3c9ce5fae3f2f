//! The stationarity tests of the ensemble stage on its frames: per realization and Γ the window statistics
//! (τ_int, drift) of φ_conf and Tr Σ; per system and Γ the ergodicity and drift tests and the stationary
//! flag; and the relaxation after each change of Γ (the statistics are in [`super::stationarity`]).

use std::collections::BTreeMap;
use std::path::Path;

use polars::prelude::*;

use crate::ensemble::stationarity::{self, Window};
use crate::ensemble::statistics::{f64_values as f64s, polars_err};
use crate::error::Result;
use crate::io::schema::{ColumnData, campaign_col, hive, run_col};

/// (L, h, Γ index) of a row, ordered as the tables are.
type Point = (u64, u64, u32);

/// Per point: Γ, and per realization (its bits) the (tap in Γ, row) of its taps.
type TapsOfPoint = (f64, BTreeMap<u64, Vec<(usize, usize)>>);

/// The window statistics per realization and Γ of the window frame `win` (columns L, h, realization,
/// Γ index, tap and the [`campaign_col::STATIONARITY`] quantities, sorted by tap within each group): a
/// frame keyed by L, h, realization (Int64), Γ index (UInt32) with the realization table's window columns.
pub(super) fn realization_windows(win: &DataFrame, tree: &Path) -> Result<DataFrame> {
    let (w, h) = (f64s(win, hive::WIDTH, tree)?, f64s(win, hive::HEIGHT, tree)?);
    let (r, gi) = (
        f64s(win, hive::REALIZATION, tree)?,
        f64s(win, run_col::GAMMA_INDEX, tree)?,
    );
    let qs: Vec<Vec<f64>> = campaign_col::STATIONARITY
        .iter()
        .map(|q| f64s(win, q, tree))
        .collect::<Result<_>>()?;
    let key = |k: usize| (w[k].to_bits(), h[k].to_bits(), r[k].to_bits(), gi[k].to_bits());
    let (mut kw, mut kh, mut kr, mut kg) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut out: Vec<Vec<f64>> = vec![Vec::new(); 3 * qs.len()];
    let mut start = 0;
    for k in 1..=w.len() {
        if k < w.len() && key(k) == key(start) {
            continue;
        }
        kw.push(w[start]);
        kh.push(h[start]);
        kr.push(r[start] as i64);
        kg.push(gi[start] as u32);
        for (j, q) in qs.iter().enumerate() {
            let s = stationarity::window(&q[start..k]);
            out[3 * j].push(s.tau);
            out[3 * j + 1].push(s.slope_se);
            out[3 * j + 2].push(s.slope);
        }
        start = k;
    }
    let mut cols = vec![
        Column::new(hive::WIDTH.into(), kw),
        Column::new(hive::HEIGHT.into(), kh),
        Column::new(hive::REALIZATION.into(), kr),
        Column::new(run_col::GAMMA_INDEX.into(), kg),
    ];
    for (name, v) in crate::io::schema::realization_window_columns().iter().zip(out) {
        cols.push(Column::new(name.as_str().into(), v));
    }
    DataFrame::new_infer_height(cols).map_err(polars_err(tree))
}

/// The ergodicity and drift tests per system and Γ from the realization table `real`: a frame keyed by
/// L, h, Γ index (UInt32) with the ergodicity ratio and drift z of each quantity and the stationary flag.
pub(super) fn point_tests(real: &DataFrame, tree: &Path) -> Result<DataFrame> {
    let (w, h, gi) = (
        f64s(real, hive::WIDTH, tree)?,
        f64s(real, hive::HEIGHT, tree)?,
        f64s(real, run_col::GAMMA_INDEX, tree)?,
    );
    let n = f64s(real, campaign_col::CONFIGS, tree)?;
    let mut windows: Vec<BTreeMap<Point, Vec<Window>>> = Vec::new();
    for q in campaign_col::STATIONARITY {
        let d = campaign_col::drift(q);
        let (mean, sd) = (
            f64s(real, &campaign_col::mean(q), tree)?,
            f64s(real, &campaign_col::fluct(q), tree)?,
        );
        let (tau, slope) = (
            f64s(real, &campaign_col::tau_int(q), tree)?,
            f64s(real, &d, tree)?,
        );
        let slope_se = f64s(real, &campaign_col::err(&d), tree)?;
        let mut by: BTreeMap<Point, Vec<Window>> = BTreeMap::new();
        for k in 0..w.len() {
            by.entry((w[k].to_bits(), h[k].to_bits(), gi[k] as u32))
                .or_default()
                .push(Window {
                    n: n[k] as usize,
                    mean: mean[k],
                    var: sd[k] * sd[k],
                    tau: tau[k],
                    slope: slope[k],
                    slope_se: slope_se[k],
                });
        }
        windows.push(by);
    }
    let points: Vec<Point> = windows[0].keys().copied().collect();
    let mut cols = vec![
        Column::new(
            hive::WIDTH.into(),
            points.iter().map(|p| f64::from_bits(p.0)).collect::<Vec<_>>(),
        ),
        Column::new(
            hive::HEIGHT.into(),
            points.iter().map(|p| f64::from_bits(p.1)).collect::<Vec<_>>(),
        ),
        Column::new(
            run_col::GAMMA_INDEX.into(),
            points.iter().map(|p| p.2).collect::<Vec<_>>(),
        ),
    ];
    let mut p_values: Vec<Vec<f64>> = vec![Vec::new(); points.len()];
    for (q, by) in campaign_col::STATIONARITY.iter().zip(&windows) {
        let (mut f, mut z) = (Vec::new(), Vec::new());
        for (k, p) in points.iter().enumerate() {
            let (fr, fp) = stationarity::ergodicity(&by[p]);
            let (dz, dp) = stationarity::drift(&by[p]);
            f.push(fr);
            z.push(dz);
            p_values[k].extend([fp, dp]);
        }
        cols.push(Column::new(campaign_col::ergodicity(q).as_str().into(), f));
        cols.push(Column::new(campaign_col::drift_z(q).as_str().into(), z));
    }
    let flag: Vec<u32> = p_values
        .iter()
        .map(|p| u32::from(stationarity::stationary(p)))
        .collect();
    cols.push(Column::new(campaign_col::STATIONARY.into(), flag));
    DataFrame::new_infer_height(cols).map_err(polars_err(tree))
}

/// The relaxation table (columns of [`crate::io::schema::relaxation_schema`]) from the frame `all` of every
/// tap of the ramp (L, h, realization, Γ index, Γ, tap in Γ and the quantities) and the window length.
pub(super) fn relaxation(all: &DataFrame, k_avg: u32, tree: &Path) -> Result<Vec<ColumnData>> {
    let (w, h) = (f64s(all, hive::WIDTH, tree)?, f64s(all, hive::HEIGHT, tree)?);
    let (r, gi) = (
        f64s(all, hive::REALIZATION, tree)?,
        f64s(all, run_col::GAMMA_INDEX, tree)?,
    );
    let (g, t) = (
        f64s(all, run_col::GAMMA, tree)?,
        f64s(all, run_col::TAP_IN_GAMMA, tree)?,
    );
    let qs: Vec<Vec<f64>> = campaign_col::STATIONARITY
        .iter()
        .map(|q| f64s(all, q, tree))
        .collect::<Result<_>>()?;
    // Per point: Γ and, per realization, (tap in Γ, row).
    let mut by: BTreeMap<Point, TapsOfPoint> = BTreeMap::new();
    for k in 0..w.len() {
        by.entry((w[k].to_bits(), h[k].to_bits(), gi[k] as u32))
            .or_insert((g[k], BTreeMap::new()))
            .1
            .entry(r[k].to_bits())
            .or_default()
            .push((t[k] as usize, k));
    }
    let mut c: Vec<Vec<f64>> = vec![Vec::new(); 4];
    let mut u: Vec<Vec<u32>> = vec![Vec::new(); 4 + qs.len()];
    for (p, (gamma, reals)) in &by {
        let taps = reals
            .values()
            .flat_map(|v| v.iter().map(|x| x.0 + 1))
            .max()
            .unwrap_or(0);
        let start = taps.saturating_sub(k_avg as usize);
        c[0].push(f64::from_bits(p.0));
        c[1].push(f64::from_bits(p.1));
        c[2].push(*gamma);
        u[0].push(p.2);
        u[1].push(reals.len() as u32);
        u[2].push(taps as u32);
        u[3].push(start as u32);
        for (j, q) in qs.iter().enumerate() {
            let mut sum = vec![0.0; taps];
            let mut cnt = vec![0usize; taps];
            let (mut wsum, mut wn, mut var) = (0.0, 0usize, 0.0);
            for rows in reals.values() {
                let win: Vec<f64> = rows.iter().filter(|x| x.0 >= start).map(|x| q[x.1]).collect();
                for &(tt, k) in rows {
                    sum[tt] += q[k];
                    cnt[tt] += 1;
                }
                wsum += win.iter().sum::<f64>();
                wn += win.len();
                var += stationarity::window(&win).var;
            }
            let series: Vec<f64> = sum.iter().zip(&cnt).map(|(s, &n)| s / n.max(1) as f64).collect();
            let sigma = (var / reals.len() as f64).sqrt();
            u[4 + j].push(stationarity::relaxation_taps(
                &series,
                start,
                wsum / wn.max(1) as f64,
                sigma,
                reals.len(),
            ));
        }
    }
    let mut cols = vec![
        ColumnData::F64(std::mem::take(&mut c[0])),
        ColumnData::F64(std::mem::take(&mut c[1])),
        ColumnData::U32(std::mem::take(&mut u[0])),
        ColumnData::F64(std::mem::take(&mut c[2])),
    ];
    cols.extend(u.into_iter().skip(1).map(ColumnData::U32));
    Ok(cols)
}
