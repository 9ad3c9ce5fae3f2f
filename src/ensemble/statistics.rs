//! Campaign-level statistics (the paper's Sec. III C protocol): realization averages over the last K_avg
//! configurations at each Γ, ensemble averages over realizations with their standard deviations as error
//! bars, √N_a-scaled fluctuations, and the effective flight ε (Eq. 2, and measured as Eq. 1).
//!
//! The campaign tree is read with a polars scan over its hive partitions (`L=…/h=…/realization=…/`): the
//! observables of one layer joined with the taps table, aggregated twice.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use polars::prelude::*;
use rayon::prelude::*;

use crate::ensemble::rows::{EnsembleRow, ensemble_rows};
use crate::ensemble::windows;
use crate::error::{Error, Result};
use crate::io::run_dir::find_runs;
use crate::io::run_dir::{hive_keys, read_run_info};
use crate::io::schema::Columns;
use crate::io::schema::{self, ColumnData, campaign_col, hive, run_col, stage_col};
use crate::io::table::Table;

/// Configurations averaged per realization and Γ unless told otherwise: the paper's last 100 taps
/// (Sec. III C); the default of `tapas ensemble`, `tapas report` and the pipelines' `K_AVG`.
pub const DEFAULT_K_AVG: u32 = 100;

/// Parameters of the ensemble stage.
#[derive(Debug, Clone, PartialEq)]
pub struct EnsembleParams {
    /// Layer definition whose observables are averaged (e.g. `D10_T3_M2`).
    pub layer: String,
    /// Configurations averaged per realization and Γ: the last K_avg taps at that Γ (paper: 100).
    pub k_avg: u32,
}

/// The stage's results: the two tables (in schema order), the ensemble as rows, and the warnings.
#[derive(Debug, Clone)]
pub struct EnsembleOutput {
    /// Columns of the realization table.
    pub realizations: Columns,
    /// Columns of the ensemble table.
    pub ensemble: Columns,
    /// The ensemble table as rows (for figures and the collapse metric).
    pub rows: Vec<EnsembleRow>,
    /// Columns of the relaxation table (taps to relax after each change of Γ).
    pub relaxation: Columns,
    /// Guard-rail warnings: short windows, flagged taps, missing realizations.
    pub warnings: Vec<String>,
}

/// One run of the tree: its directory, hive keys and grain count.
#[derive(Debug, Clone, PartialEq)]
struct RunKey {
    dir: PathBuf,
    width: f64,
    height: f64,
    realization: u32,
    n_grains: u32,
}

/// Hive keys and grain count of a run directory.
fn run_key(dir: &Path) -> Result<RunKey> {
    let keys = hive_keys(dir)?;
    let cfg = read_run_info(dir)?;
    Ok(RunKey {
        dir: dir.to_path_buf(),
        width: keys.width,
        height: keys.height,
        realization: keys.realization,
        n_grains: u32::try_from(cfg.n_grains).map_err(|_| Error::Format {
            path: dir.to_path_buf(),
            what: "n_grains exceeds u32".into(),
        })?,
    })
}

pub(super) fn polars_err(path: &Path) -> impl Fn(PolarsError) -> Error + '_ {
    move |e| Error::Format {
        path: path.to_path_buf(),
        what: format!("polars: {e}"),
    }
}

/// Scans `file` in every run of the tree as one hive-partitioned frame (L and h as Float64, realization
/// as Int64 whatever their spelling).
fn scan(tree: &Path, file: &str) -> Result<LazyFrame> {
    let pattern = tree.join("**").join(file);
    let pattern = pattern.to_str().ok_or_else(|| Error::Format {
        path: tree.to_path_buf(),
        what: "path is not valid UTF-8".into(),
    })?;
    let hive_schema = Schema::from_iter([
        Field::new(hive::WIDTH.into(), DataType::Float64),
        Field::new(hive::HEIGHT.into(), DataType::Float64),
        Field::new(hive::REALIZATION.into(), DataType::Int64),
    ]);
    let args = ScanArgsParquet {
        hive_options: HiveOptions {
            enabled: Some(true),
            hive_start_idx: 0,
            schema: Some(Arc::new(hive_schema)),
            try_parse_dates: false,
        },
        ..Default::default()
    };
    LazyFrame::scan_parquet(PlRefPath::new(pattern), args).map_err(polars_err(tree))
}

/// The statistics of the realization level for quantity columns `q` (mean and standard deviation over the
/// window) and the √N_a-scaled fluctuations.
fn realization_aggs() -> Vec<Expr> {
    let mut aggs = vec![
        col(run_col::GAMMA).first(),
        col(run_col::GAMMA).n_unique().alias("gamma_values"),
        col(run_col::AMPLITUDE).first(),
        col(run_col::OMEGA).first(),
        len().cast(DataType::UInt32).alias(campaign_col::CONFIGS),
        col(run_col::REACHED_STATIC)
            .not()
            .cast(DataType::UInt32)
            .sum()
            .alias(campaign_col::FLAGGED),
        col(stage_col::N_A)
            .cast(DataType::Float64)
            .mean()
            .alias(campaign_col::N_A),
    ];
    for q in campaign_col::QUANTITIES {
        aggs.push(col(q).mean().alias(campaign_col::mean(q)));
        aggs.push(col(q).std(1).alias(campaign_col::fluct(q)));
    }
    for q in campaign_col::SCALED {
        let sqrt_na = col(stage_col::N_A).cast(DataType::Float64).mean().sqrt();
        aggs.push((col(q).std(1) * sqrt_na).alias(campaign_col::scaled(q)));
    }
    aggs
}

/// Runs the stage on a campaign tree.
pub fn ensemble(tree: &Path, p: &EnsembleParams) -> Result<EnsembleOutput> {
    if p.k_avg < 2 {
        return Err(Error::Parameter {
            name: "k-avg".into(),
            value: p.k_avg.to_string(),
            allowed: "≥ 2 (a standard deviation needs two configurations)".into(),
        });
    }
    let obs_file = schema::observables_file(&p.layer);
    let runs: Vec<RunKey> = find_runs(tree)?
        .iter()
        .map(|d| run_key(d))
        .collect::<Result<_>>()?;
    // Every input through the project's reader first: schema, finiteness and readability are checked with
    // errors naming file, column and row (polars' scan would name the tree, and skips empty files).
    runs.par_iter()
        .map(|r| -> Result<()> {
            let f = r.dir.join(&obs_file);
            if !f.is_file() {
                return Err(Error::Format {
                    path: f,
                    what: format!(
                        "input missing: produce it with `tapas observables --layer {}`",
                        p.layer
                    ),
                });
            }
            let obs = Table::read(&f, &schema::observables_schema())?;
            let taps = Table::read(&r.dir.join(schema::TAPS_FILE), &schema::taps_schema())?;
            let known = taps.u32(run_col::TAP)?;
            if let Some((row, t)) = obs
                .u32(run_col::TAP)?
                .iter()
                .enumerate()
                .find(|(_, t)| !known.contains(t))
            {
                return Err(obs.error(&format!("row {row}: tap {t} is not in {}", taps.path().display())));
            }
            Ok(())
        })
        .collect::<Result<Vec<()>>>()?;
    let mut warnings = missing_realizations(&runs);
    let keys = [hive::WIDTH, hive::HEIGHT, hive::REALIZATION];
    let keys_tap: Vec<Expr> = keys.iter().chain([&run_col::TAP]).map(|k| col(*k)).collect();

    let taps = scan(tree, schema::TAPS_FILE)?;
    let before = taps.clone().select([
        col(hive::WIDTH),
        col(hive::HEIGHT),
        col(hive::REALIZATION),
        (col(run_col::TAP) + lit(1u32)).alias(run_col::TAP),
        col(run_col::ZCM_REST).alias("zcm_before"),
    ]);
    // The prepared pack (tap 0, no cycle) is not a tap of the ramp.
    let group: Vec<Expr> = keys
        .iter()
        .chain([&run_col::GAMMA_INDEX])
        .map(|k| col(*k))
        .collect();
    let last_in_gamma = col(run_col::TAP_IN_GAMMA)
        .max()
        .over(&group)
        .map_err(polars_err(tree))?;
    let all_taps = taps
        .filter(col(run_col::CYCLE_STEPS).gt(lit(0u64)))
        .join(
            before,
            keys_tap.clone(),
            keys_tap.clone(),
            JoinArgs::new(JoinType::Inner),
        )
        .with_column((col(run_col::ZCM_MAX) / col("zcm_before")).alias(campaign_col::EPS_MEASURED));
    let taps = all_taps.clone().filter(
        (col(run_col::TAP_IN_GAMMA).cast(DataType::Int64) + lit(i64::from(p.k_avg)))
            .gt(last_in_gamma.cast(DataType::Int64)),
    );
    let obs = scan(tree, &obs_file)?;
    let joined = obs.clone().join(
        taps,
        keys_tap.clone(),
        keys_tap.clone(),
        JoinArgs::new(JoinType::Inner),
    );
    // The window tests need each window in tap order; the relaxation needs every tap of the ramp.
    let series = |frame: LazyFrame, extra: &[&str]| -> Result<DataFrame> {
        let mut cols: Vec<Expr> = [hive::WIDTH, hive::HEIGHT, hive::REALIZATION, run_col::GAMMA_INDEX]
            .iter()
            .chain(extra)
            .chain(campaign_col::STATIONARITY.iter())
            .map(|c| col(*c))
            .collect();
        cols.push(col(run_col::TAP));
        frame
            .select(cols)
            .sort(
                [
                    hive::WIDTH,
                    hive::HEIGHT,
                    hive::REALIZATION,
                    run_col::GAMMA_INDEX,
                    run_col::TAP,
                ],
                Default::default(),
            )
            .collect()
            .map_err(polars_err(tree))
    };
    let windows = windows::realization_windows(&series(joined.clone(), &[])?, tree)?;
    let everything = obs.join(
        all_taps,
        keys_tap.clone(),
        keys_tap,
        JoinArgs::new(JoinType::Inner),
    );
    let relaxation = windows::relaxation(
        &series(everything, &[run_col::GAMMA, run_col::TAP_IN_GAMMA])?,
        p.k_avg,
        tree,
    )?;
    let window_keys = [
        col(hive::WIDTH),
        col(hive::HEIGHT),
        col(hive::REALIZATION),
        col(run_col::GAMMA_INDEX).cast(DataType::UInt32),
    ];
    let real = joined
        .group_by(&group)
        .agg(realization_aggs())
        .with_column(col(run_col::GAMMA_INDEX).cast(DataType::UInt32))
        .join(
            windows.lazy(),
            window_keys.clone(),
            window_keys,
            JoinArgs::new(JoinType::Inner),
        )
        .sort(
            [hive::WIDTH, hive::HEIGHT, hive::REALIZATION, run_col::GAMMA_INDEX],
            Default::default(),
        )
        .collect()
        .map_err(polars_err(tree))?;
    let real = with_runs(real, &runs, tree)?;
    check_realizations(&real, p, tree, &mut warnings)?;

    let mut aggs = vec![
        col(run_col::GAMMA).first(),
        col(run_col::GAMMA).n_unique().alias("gamma_values"),
        col(run_col::AMPLITUDE).first(),
        col(run_col::OMEGA).first(),
        col(campaign_col::EPS_EQ2).first(),
        col(campaign_col::N_GRAINS).first(),
        len().cast(DataType::UInt32).alias(campaign_col::REALIZATIONS),
        col(campaign_col::CONFIGS).sum(),
        col(campaign_col::FLAGGED).sum(),
        col(campaign_col::N_A).mean(),
        col(campaign_col::N_A)
            .std(1)
            .fill_null(lit(0.0))
            .alias(campaign_col::err(campaign_col::N_A)),
    ];
    for c in schema::realization_stat_columns() {
        aggs.push(col(&c).mean());
        aggs.push(col(&c).std(1).fill_null(lit(0.0)).alias(campaign_col::err(&c)));
    }
    for q in campaign_col::STATIONARITY {
        aggs.push(col(campaign_col::tau_int(q)).mean());
    }
    let tests = windows::point_tests(&real, tree)?;
    let point_keys = [
        col(hive::WIDTH),
        col(hive::HEIGHT),
        col(run_col::GAMMA_INDEX).cast(DataType::UInt32),
    ];
    let ens = real
        .clone()
        .lazy()
        .group_by([col(hive::WIDTH), col(hive::HEIGHT), col(run_col::GAMMA_INDEX)])
        .agg(aggs)
        .join(
            tests.lazy(),
            point_keys.clone(),
            point_keys,
            JoinArgs::new(JoinType::Inner),
        )
        .sort(
            [hive::WIDTH, hive::HEIGHT, run_col::GAMMA_INDEX],
            Default::default(),
        )
        .collect()
        .map_err(polars_err(tree))?;
    check_gamma_values(&ens, tree)?;
    let one = ens
        .column(campaign_col::REALIZATIONS)
        .and_then(|c| c.u32().map(|a| a.into_no_null_iter().any(|n| n < 2)))
        .map_err(polars_err(tree))?;
    if one {
        warnings.push("a system has a single realization at some Γ: its error bars are 0".into());
    }
    let realizations = frame_columns(&real, &schema::realizations_schema(), tree)?;
    let ensemble = frame_columns(&ens, &schema::ensemble_schema(), tree)?;
    let rows = ensemble_rows(&ensemble, &schema::ensemble_schema());
    Ok(EnsembleOutput {
        realizations,
        ensemble,
        rows,
        relaxation,
        warnings,
    })
}

/// Adds n_grains and ε (Eq. 2) from the runs' parameters, and the realization index as UInt32.
fn with_runs(real: DataFrame, runs: &[RunKey], tree: &Path) -> Result<DataFrame> {
    let n: Vec<u32> = runs.iter().map(|r| r.n_grains).collect();
    let w: Vec<f64> = runs.iter().map(|r| r.width).collect();
    let h: Vec<f64> = runs.iter().map(|r| r.height).collect();
    let rz: Vec<i64> = runs.iter().map(|r| i64::from(r.realization)).collect();
    let run_frame = DataFrame::new_infer_height(vec![
        Column::new(hive::WIDTH.into(), w),
        Column::new(hive::HEIGHT.into(), h),
        Column::new(hive::REALIZATION.into(), rz),
        Column::new(campaign_col::N_GRAINS.into(), n),
    ])
    .map_err(polars_err(tree))?;
    let keys = [col(hive::WIDTH), col(hive::HEIGHT), col(hive::REALIZATION)];
    let aw = col(run_col::AMPLITUDE) * col(run_col::OMEGA);
    real.lazy()
        .join(
            run_frame.lazy(),
            keys.clone(),
            keys,
            JoinArgs::new(JoinType::Inner),
        )
        .with_columns([
            (lit(1.0) + aw.clone() * aw / (lit(2.0) * col(hive::HEIGHT))).alias(campaign_col::EPS_EQ2),
            col(hive::REALIZATION).cast(DataType::UInt32),
        ])
        .sort(
            [hive::WIDTH, hive::HEIGHT, hive::REALIZATION, run_col::GAMMA_INDEX],
            Default::default(),
        )
        .collect()
        .map_err(polars_err(tree))
}

/// Realization ids missing from a system, against the union over the campaign.
fn missing_realizations(runs: &[RunKey]) -> Vec<String> {
    let all: BTreeSet<u32> = runs.iter().map(|r| r.realization).collect();
    let mut by_system: BTreeMap<(u64, u64), (f64, f64, BTreeSet<u32>)> = BTreeMap::new();
    for r in runs {
        by_system
            .entry((r.width.to_bits(), r.height.to_bits()))
            .or_insert((r.width, r.height, BTreeSet::new()))
            .2
            .insert(r.realization);
    }
    let mut out = Vec::new();
    for (w, h, have) in by_system.values() {
        let missing: Vec<String> = all.difference(have).map(u32::to_string).collect();
        if !missing.is_empty() {
            out.push(format!(
                "{}={w}/{}={h}: realization(s) {} missing (no complete run); averaged over {}",
                hive::WIDTH,
                hive::HEIGHT,
                missing.join(", "),
                have.len()
            ));
        }
    }
    out
}

/// Column `name` of a frame as f64 (missing values as NaN), errors naming the tree.
pub(super) fn f64_values(df: &DataFrame, name: &str, tree: &Path) -> Result<Vec<f64>> {
    let c = df.column(name).map_err(polars_err(tree))?;
    let c = c.cast(&DataType::Float64).map_err(polars_err(tree))?;
    let a = c.f64().map_err(polars_err(tree))?;
    Ok(a.iter().map(|v| v.unwrap_or(f64::NAN)).collect())
}

/// Guard rails of the realization level: fewer than K_avg configurations (warning; fewer than 2 is an
/// error), flagged taps in the window (warning), a Γ index carrying two Γ values (error).
fn check_realizations(
    real: &DataFrame,
    p: &EnsembleParams,
    tree: &Path,
    warnings: &mut Vec<String>,
) -> Result<()> {
    let w = f64_values(real, hive::WIDTH, tree)?;
    let h = f64_values(real, hive::HEIGHT, tree)?;
    let r = f64_values(real, hive::REALIZATION, tree)?;
    let g = f64_values(real, run_col::GAMMA, tree)?;
    let n = f64_values(real, campaign_col::CONFIGS, tree)?;
    let f = f64_values(real, campaign_col::FLAGGED, tree)?;
    let gv = f64_values(real, "gamma_values", tree)?;
    for k in 0..real.height() {
        let name = format!(
            "{}={}/{}={}/{}={} at Γ = {}",
            hive::WIDTH,
            w[k],
            hive::HEIGHT,
            h[k],
            hive::REALIZATION,
            r[k],
            g[k]
        );
        if gv[k] != 1.0 {
            return Err(Error::Format {
                path: tree.to_path_buf(),
                what: format!("{name}: taps of one Γ index carry different Γ values"),
            });
        }
        if n[k] < 2.0 {
            return Err(Error::Format {
                path: tree.to_path_buf(),
                what: format!(
                    "{name}: {} configuration(s) with observables; fluctuations need at least 2",
                    n[k]
                ),
            });
        }
        if n[k] < f64::from(p.k_avg) {
            warnings.push(format!(
                "{name}: only {} configurations (K_avg = {}); all of them used",
                n[k], p.k_avg
            ));
        }
        if f[k] > 0.0 {
            warnings.push(format!(
                "{name}: {} of {} taps in the window did not reach the static criterion (kept, counted in `{}`)",
                f[k],
                n[k],
                campaign_col::FLAGGED
            ));
        }
        let stats: Vec<Vec<f64>> = schema::realization_stat_columns()
            .iter()
            .map(|c| f64_values(real, c, tree))
            .collect::<Result<_>>()?;
        if let Some(c) = stats.iter().position(|s| !s[k].is_finite()) {
            return Err(Error::Format {
                path: tree.to_path_buf(),
                what: format!(
                    "{name}: `{}` is not finite",
                    schema::realization_stat_columns()[c]
                ),
            });
        }
    }
    Ok(())
}

fn check_gamma_values(ens: &DataFrame, tree: &Path) -> Result<()> {
    let gv = f64_values(ens, "gamma_values", tree)?;
    let w = f64_values(ens, hive::WIDTH, tree)?;
    let h = f64_values(ens, hive::HEIGHT, tree)?;
    let gi = f64_values(ens, run_col::GAMMA_INDEX, tree)?;
    if let Some(k) = gv.iter().position(|&v| v != 1.0) {
        return Err(Error::Format {
            path: tree.to_path_buf(),
            what: format!(
                "{}={}/{}={}: realizations disagree on Γ at ramp position {} (different ramps in one system)",
                hive::WIDTH,
                w[k],
                hive::HEIGHT,
                h[k],
                gi[k]
            ),
        });
    }
    Ok(())
}

/// The frame's columns in the order and types of `schema`; a null is an error.
fn frame_columns(df: &DataFrame, schema: &arrow::datatypes::SchemaRef, tree: &Path) -> Result<Columns> {
    schema
        .fields()
        .iter()
        .map(|f| {
            let name = f.name();
            let c = df.column(name).map_err(polars_err(tree))?;
            if c.null_count() > 0 {
                return Err(Error::Format {
                    path: tree.to_path_buf(),
                    what: format!("column `{name}` of the result has missing values"),
                });
            }
            Ok(match f.data_type() {
                arrow::datatypes::DataType::UInt32 => {
                    let c = c.cast(&DataType::UInt32).map_err(polars_err(tree))?;
                    ColumnData::U32(c.u32().map_err(polars_err(tree))?.into_no_null_iter().collect())
                }
                _ => {
                    let c = c.cast(&DataType::Float64).map_err(polars_err(tree))?;
                    ColumnData::F64(c.f64().map_err(polars_err(tree))?.into_no_null_iter().collect())
                }
            })
        })
        .collect()
}
