//! F6 (Sec. III D): the pressure is still linear in depth at the layer's 10 d. Per-grain −Tr Σ and −Σzz
//! binned by depth below the free surface (bins of 1 d over the whole column) from the stored stress and
//! surface tables, and the per-run scans the findings need (surface roughness).

use std::path::Path;

use crate::error::Result;
use crate::io::run_dir::hive_keys;
use crate::io::schema::{self, run_col, stage_col};
use crate::io::table::Table;

use super::rules::{self, Outcome};
use super::stats::{mean_se, realizations_needed, t_quantile};
use super::{Detail, Finding, Verdict, num, pm};

/// Depth bins of one run: (mean −Tr Σ, mean −Σzz, grains) per bin of 1 d.
pub type Bins = Vec<(f64, f64, u64)>;

/// −Tr Σ and −Σzz of the grains of one system against depth, per realization.
#[derive(Debug, Clone, PartialEq)]
pub struct DepthProfile {
    /// Width L (d).
    pub width: f64,
    /// Nominal height h (d).
    pub height: f64,
    /// per_run[r][b] = (mean −Tr Σ, mean −Σzz, grains) of depth bin b = [b, b + 1) d, realization r.
    pub per_run: Vec<Vec<(f64, f64, u64)>>,
}

/// The hive keys (L, h) of a run directory `…/L=…/h=…/realization=…/`.
pub fn hive_system(dir: &Path) -> Result<(f64, f64)> {
    hive_keys(dir).map(|k| (k.width, k.height))
}

/// Depth bins of one run: −Tr Σ and −Σzz per grain in the averaging windows (the last `k_avg` taps of each
/// Γ), grains at least `wall_margin` from the side walls.
fn run_profile(
    dir: &Path,
    width: f64,
    k_avg: u32,
    wall_margin: f64,
    excluded: &[f64],
) -> Result<Vec<(f64, f64, u64)>> {
    let read = |f: &str, s| Table::read(&dir.join(f), &s);
    let taps = read(schema::TAPS_FILE, schema::taps_schema())?;
    let configs = read(schema::CONFIGS_FILE, schema::configs_schema())?;
    let surface = read(schema::SURFACE_FILE, schema::surface_schema())?;
    let stress = read(schema::STRESS_FILE, schema::stress_schema())?;
    let (tap, gi, tig) = (
        taps.u32(run_col::TAP)?,
        taps.u32(run_col::GAMMA_INDEX)?,
        taps.u32(run_col::TAP_IN_GAMMA)?,
    );
    let cycle = taps.u64(run_col::CYCLE_STEPS)?;
    let gamma = taps.f64(run_col::GAMMA)?;
    let last = |g: u32| {
        (0..tap.len())
            .filter(|&k| gi[k] == g)
            .map(|k| tig[k])
            .max()
            .unwrap_or(0)
    };
    let in_window: std::collections::HashSet<u32> = (0..tap.len())
        .filter(|&k| cycle[k] > 0 && tig[k] + k_avg > last(gi[k]) && !excluded.contains(&gamma[k]))
        .map(|k| tap[k])
        .collect();
    for (t, name) in [(&surface, "surface"), (&stress, "stress")] {
        if t.len() != configs.len() {
            return Err(t.error(&format!(
                "{} rows against {} in {}: rerun `tapas {name}`",
                t.len(),
                configs.len(),
                configs.path().display()
            )));
        }
    }
    let (x, depth) = (configs.f64(run_col::X)?, surface.f64(stage_col::DEPTH)?);
    let (sxx, szz) = (
        stress.f64(stage_col::SIGMA[0][0])?,
        stress.f64(stage_col::SIGMA[2][2])?,
    );
    let (ctap, stap) = (configs.u32(run_col::TAP)?, stress.u32(run_col::TAP)?);
    let mut bins: Vec<(f64, f64, u64)> = Vec::new();
    for k in 0..configs.len() {
        if stap[k] != ctap[k] {
            return Err(stress.error(&format!(
                "row {k}: tap {} where configs.parquet has {}",
                stap[k], ctap[k]
            )));
        }
        if !in_window.contains(&ctap[k]) || depth[k] < 0.0 || x[k] < wall_margin || x[k] > width - wall_margin
        {
            continue;
        }
        let b = depth[k].floor() as usize;
        if bins.len() <= b {
            bins.resize(b + 1, (0.0, 0.0, 0));
        }
        bins[b].0 -= sxx[k] + szz[k];
        bins[b].1 -= szz[k];
        bins[b].2 += 1;
    }
    Ok(bins
        .into_iter()
        .map(|(t, z, n)| {
            if n > 0 {
                (t / n as f64, z / n as f64, n)
            } else {
                (f64::NAN, f64::NAN, 0)
            }
        })
        .collect())
}

/// The depth profiles of every system of the tree whose runs have stress and surface tables, over the
/// windows of the Γ that `excluded(L, h)` does not list (the non-stationary points).
pub fn read_depth_profiles(
    runs: &[std::path::PathBuf],
    k_avg: u32,
    wall_margin: f64,
    excluded: &dyn Fn(f64, f64) -> Vec<f64>,
) -> Result<Vec<DepthProfile>> {
    let mut out: Vec<DepthProfile> = Vec::new();
    for dir in runs {
        let (width, height) = hive_system(dir)?;
        if !dir.join(schema::STRESS_FILE).is_file() || !dir.join(schema::SURFACE_FILE).is_file() {
            continue;
        }
        let p = run_profile(dir, width, k_avg, wall_margin, &excluded(width, height))?;
        match out.iter_mut().find(|d| d.width == width && d.height == height) {
            Some(d) => d.per_run.push(p),
            None => out.push(DepthProfile {
                width,
                height,
                per_run: vec![p],
            }),
        }
    }
    out.sort_by(|a, b| {
        (a.height, a.width)
            .partial_cmp(&(b.height, b.width))
            .expect("finite")
    });
    Ok(out)
}

/// Mean surface roughness per system over every configuration of the layer's observables files.
pub fn read_roughness(runs: &[std::path::PathBuf], layer: &str) -> Result<Vec<(f64, f64, f64)>> {
    let mut acc: Vec<(f64, f64, f64, usize)> = Vec::new();
    for dir in runs {
        let (w, h) = hive_system(dir)?;
        let f = dir.join(schema::observables_file(layer));
        if !f.is_file() {
            continue;
        }
        let t = Table::read(&f, &schema::observables_schema())?;
        let r = t.f64(stage_col::ROUGHNESS)?;
        let s: f64 = r.iter().sum();
        match acc.iter_mut().find(|a| a.0 == w && a.1 == h) {
            Some(a) => {
                a.2 += s;
                a.3 += r.len();
            }
            None => acc.push((w, h, s, r.len())),
        }
    }
    Ok(acc
        .into_iter()
        .map(|(w, h, s, n)| (w, h, s / n.max(1) as f64))
        .collect())
}

/// Least-squares line through (x, y): (intercept, slope, rms residual).
fn line(pts: &[(f64, f64)]) -> (f64, f64, f64) {
    let n = pts.len() as f64;
    let (mx, my) = (
        pts.iter().map(|p| p.0).sum::<f64>() / n,
        pts.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx) * (p.0 - mx)).sum();
    let b = sxy / sxx;
    let a = my - b * mx;
    let rms = (pts.iter().map(|p| (p.1 - a - b * p.0).powi(2)).sum::<f64>() / n).sqrt();
    (a, b, rms)
}

/// Bin centres of depths [lo, hi) with their values of column `c` (0: −Tr Σ, 1: −Σzz).
fn points(bins: &[(f64, f64, u64)], lo: usize, hi: usize, c: usize) -> Vec<(f64, f64)> {
    (lo..hi.min(bins.len()))
        .filter(|&b| bins[b].2 > 0)
        .map(|b| (b as f64 + 0.5, if c == 0 { bins[b].0 } else { bins[b].1 }))
        .collect()
}

const F6: &str = "Pressure is still linear in depth at the layer's 10 d (Sec. III D)";
/// Depth bins of the near-surface fit, [1, 7) d, and of the deep one, [7, 14) d (the 3 d layer at 10 d
/// sits in the latter).
const TOP: (usize, usize) = (1, 7);
const DEEP: (usize, usize) = (7, 14);
/// Bed beneath the deep bins a column must have, so the base does not bend the profile (d).
const BED: usize = 5;

/// F6 of the report.
pub fn f6_pressure(profiles: &[DepthProfile]) -> Vec<Finding> {
    let usable: Vec<&DepthProfile> = profiles
        .iter()
        .filter(|p| p.per_run.iter().all(|r| r.len() >= DEEP.1 + BED))
        .collect();
    if usable.is_empty() {
        return vec![Finding::unresolved(
            "F6",
            "III D",
            F6,
            format!(
                "needs columns deeper than {} d with stress and surface tables",
                DEEP.1 + BED
            ),
        )];
    }
    let mut d = Detail {
        caption:
            "−Tr Σ and −Σzz per grain against depth below the surface, per-realization fits (mean ± standard \
                  error over realizations)"
                .into(),
        header: [
            "system",
            "−Tr Σ at 10–11 d",
            "slope of −Tr Σ, 1–14 d",
            "rms residual",
            "slope of −Σzz, 1–14 d (weight of grains above: 1)",
            "slope 7–14 d / slope 1–7 d (−Tr Σ)",
        ]
        .map(String::from)
        .to_vec(),
        rows: Vec::new(),
    };
    let mut ratios = Vec::new();
    let mut numbers = Vec::new();
    for p in &usable {
        let per = |f: &dyn Fn(&Bins) -> f64| mean_se(&p.per_run.iter().map(f).collect::<Vec<_>>());
        let at10 = per(&|r| r[10].0);
        let all = per(&|r| line(&points(r, TOP.0, DEEP.1, 0)).1);
        let rms = per(&|r| line(&points(r, TOP.0, DEEP.1, 0)).2);
        let zz = per(&|r| line(&points(r, TOP.0, DEEP.1, 1)).1);
        let ratio = per(&|r| line(&points(r, DEEP.0, DEEP.1, 0)).1 / line(&points(r, TOP.0, TOP.1, 0)).1);
        ratios.push((ratio, p.per_run.len()));
        let name = format!("L = {}, h = {}", p.width, p.height);
        numbers.push((format!("slope ratio {name}"), ratio.0, ratio.1));
        numbers.push((format!("slope szz {name}"), zz.0, zz.1));
        numbers.push((format!("slope tr {name}"), all.0, all.1));
        d.rows.push(vec![
            format!("L = {}, h = {}", p.width, p.height),
            pm(at10.0, at10.1),
            pm(all.0, all.1),
            num(rms.0, 2),
            pm(zz.0, zz.1),
            pm(ratio.0, ratio.1),
        ]);
    }
    let verdict = f6_verdict(&ratios);
    vec![Finding {
        id: "F6",
        section: "III D",
        claim: F6,
        measured: "slope of −Tr Σ(depth) in 7–14 d against that in 1–7 d; straight-line fit over 1–14 d".into(),
        value: ratios
            .iter()
            .zip(&usable)
            .map(|(((m, se), _), p)| format!("{} (L = {}, h = {})", pm(*m, *se), p.width, p.height))
            .collect::<Vec<_>>()
            .join("; "),
        verdict,
        details: vec![d],
        numbers: std::mem::take(&mut numbers),
        notes: vec![
            "Per grain, Σzz ≈ −(weight above per unit length) × (area per grain) = −m g × depth when the bed carries \
             its whole weight, so a −Σzz slope below 1 is the share of the weight the side walls take (Janssen)."
                .into(),
            "Reproduced when every system's 90 % interval of the slope ratio (Student, R − 1 degrees of freedom) lies \
             inside 0.9–1.1 (two one-sided tests); not reproduced when one system's 95 % interval lies outside it; \
             systems are not pooled. Only taps at stationary Γ enter."
                .into(),
        ],
    }]
}

/// The verdict of F6 from each system's slope ratio ((mean, standard error), realizations), per system
/// and without pooling (the walls' share of the weight differs between widths): reproduced when every
/// system's 90 % interval (two one-sided tests) lies inside 1 ± [`rules::F6_MARGIN`], not reproduced when
/// one system's 95 % interval lies outside it.
pub fn f6_verdict(ratios: &[((f64, f64), usize)]) -> Verdict {
    let (a, b) = (1.0 - rules::F6_MARGIN, 1.0 + rules::F6_MARGIN);
    let interval = |m: f64, se: f64, r: usize, level: f64| {
        let t = t_quantile(level, r as f64 - 1.0);
        (m - t * se, m + t * se)
    };
    let equivalent = ratios.iter().all(|&((m, se), r)| {
        let (lo, hi) = interval(m, se, r, rules::LEVEL);
        rules::inside(lo, hi, a, b) == Outcome::Inside
    });
    let beyond = ratios.iter().any(|&((m, se), r)| {
        let (lo, hi) = interval(m, se, r, 0.5 * rules::LEVEL);
        rules::inside(lo, hi, a, b) == Outcome::Outside
    });
    if ratios.is_empty() {
        Verdict::NotResolved("no system".into())
    } else if equivalent {
        Verdict::Reproduced
    } else if beyond {
        Verdict::NotReproduced
    } else {
        let ((m, se1), r) = ratios[0];
        Verdict::NotResolved(format!(
            "a slope ratio's interval reaches past ±{} %; about {} realizations would bound it",
            100.0 * rules::F6_MARGIN,
            realizations_needed((1.0 - m).abs().max(0.05) / se1, r)
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn f6_decides_per_system_without_pooling() {
        // t₀.₉₅(7) = 1.895: 1.0 ± 0.038 and 1.02 ± 0.057 lie inside 0.9–1.1.
        assert_eq!(
            f6_verdict(&[((1.0, 0.02), 8), ((1.02, 0.03), 8)]),
            Verdict::Reproduced
        );
        // t₀.₉₇₅(7) = 2.365: 1.3 ± 0.118 lies above 1.1.
        assert_eq!(
            f6_verdict(&[((1.3, 0.05), 8), ((1.0, 0.02), 8)]),
            Verdict::NotReproduced
        );
        // The development campaign's ratios: consistent with one value, yet none bounded alone; without
        // pooling they stay open.
        let measured = [
            ((0.97, 0.06), 8),
            ((1.07, 0.06), 5),
            ((1.09, 0.09), 4),
            ((0.99, 0.05), 8),
        ];
        assert!(matches!(f6_verdict(&measured), Verdict::NotResolved(_)));
    }
}
