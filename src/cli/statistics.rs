//! Campaign statistics and figures on the command line: `tapas ensemble` (realization and ensemble
//! tables, collapse metric, printed summary) and `tapas plot`.

use std::path::PathBuf;
use std::time::Instant;

use clap::Args;

use crate::ensemble::collapse::{CollapseRow, collapse};
use crate::ensemble::statistics::{EnsembleParams, ensemble};
use crate::ensemble::summary;
use crate::io::lock::TreeLocks;
use crate::io::parquet::write_table;
use crate::io::run_dir::find_runs;
use crate::io::schema;
use crate::plot::figures;
use crate::plot::load::{config_picture, read_ensemble};

/// Flags of `tapas ensemble`.
#[derive(Debug, Args)]
pub struct EnsembleArgs {
    /// Campaign tree (L=…/h=…/realization=…/).
    pub path: PathBuf,
    /// Layer definition whose observables are averaged.
    #[arg(long, default_value = crate::analysis::layer::DEFAULT_NAME)]
    pub layer: String,
    /// Configurations averaged per realization and Γ: the last K_avg at that Γ (the paper: 100).
    #[arg(long, default_value_t = 100)]
    pub k_avg: u32,
    /// Abscissae sampled on the common range of the h-curves by the collapse metric.
    #[arg(long, default_value_t = 50)]
    pub samples: usize,
}

/// Flags of `tapas plot`.
#[derive(Debug, Args)]
pub struct PlotArgs {
    /// Campaign tree holding the ensemble tables.
    pub path: PathBuf,
    /// Layer of the means (φ, Tr Σ).
    #[arg(long, default_value = crate::analysis::layer::DEFAULT_NAME)]
    pub layer: String,
    /// Layer of the fluctuations (the paper: 15 d thick); default: --layer.
    #[arg(long)]
    pub fluct_layer: Option<String>,
    /// Output directory (default: PATH/figures).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Width of Fig. 8 (default: the widest with two heights or more).
    #[arg(long)]
    pub width: Option<f64>,
}

pub(super) fn stage_ensemble(a: &EnsembleArgs) -> anyhow::Result<()> {
    let t0 = Instant::now();
    // One writer of a layer's tables; no run read beside its writer (other layers run side by side).
    let mut locks = TreeLocks::default();
    locks.read_runs(&find_runs(&a.path)?)?;
    locks.write(&a.path.join(schema::ensemble_file(&a.layer)))?;
    let p = EnsembleParams {
        layer: a.layer.clone(),
        k_avg: a.k_avg,
    };
    let out = ensemble(&a.path, &p)?;
    for w in &out.warnings {
        eprintln!("ensemble: warning: {w}");
    }
    let (collapse_rows, notes) = collapse(&out.rows, a.samples);
    for n in &notes {
        eprintln!("ensemble: note: {n}");
    }
    let params = format!("layer={} k_avg={} samples={}", a.layer, a.k_avg, a.samples);
    let inputs = format!("{},{}", schema::observables_file(&a.layer), schema::TAPS_FILE);
    let meta = |table: &str| {
        vec![
            (schema::metadata::TABLE.to_string(), table.to_string()),
            (schema::metadata::STAGE_PARAMS.to_string(), params.clone()),
            (schema::metadata::STAGE_INPUTS.to_string(), inputs.clone()),
            (schema::metadata::WARNINGS.to_string(), out.warnings.join("\n")),
        ]
    };
    let write = |file: String, s: arrow::datatypes::SchemaRef, cols, table: &str| -> anyhow::Result<()> {
        let batch = schema::batch_from(s.clone(), cols)?;
        write_table(&a.path.join(file), s, &meta(table), &[batch])?;
        Ok(())
    };
    write(
        schema::realizations_file(&a.layer),
        schema::realizations_schema(),
        out.realizations.clone(),
        "realizations",
    )?;
    write(
        schema::ensemble_file(&a.layer),
        schema::ensemble_schema(),
        out.ensemble.clone(),
        "ensemble",
    )?;
    write(
        schema::relaxation_file(&a.layer),
        schema::relaxation_schema(),
        out.relaxation.clone(),
        "relaxation",
    )?;
    write(
        schema::collapse_file(&a.layer),
        schema::collapse_schema(),
        collapse_columns(&collapse_rows),
        "collapse",
    )?;
    print!("{}", summary::ensemble_table(&out.rows));
    print!("{}", summary::collapse_table(&collapse_rows));
    eprintln!(
        "ensemble: {} rows, {} collapse rows, {} warnings ({:.2} s)",
        out.rows.len(),
        collapse_rows.len(),
        out.warnings.len(),
        t0.elapsed().as_secs_f64()
    );
    Ok(())
}

fn collapse_columns(rows: &[CollapseRow]) -> Vec<schema::ColumnData> {
    use schema::ColumnData::{F64, Str, U32};
    vec![
        F64(rows.iter().map(|r| r.width).collect()),
        Str(rows.iter().map(|r| r.observable.to_string()).collect()),
        Str(rows.iter().map(|r| r.axis.to_string()).collect()),
        U32(rows.iter().map(|r| r.curves).collect()),
        F64(rows.iter().map(|r| r.x_lo).collect()),
        F64(rows.iter().map(|r| r.x_hi).collect()),
        F64(rows.iter().map(|r| r.spread).collect()),
        F64(rows.iter().map(|r| r.mean_err).collect()),
    ]
}

pub(super) fn stage_plot(a: &PlotArgs) -> anyhow::Result<()> {
    let t0 = Instant::now();
    let out = a.out.clone().unwrap_or_else(|| a.path.join("figures"));
    let fl = a.fluct_layer.as_deref().unwrap_or(&a.layer);
    let runs = find_runs(&a.path)?;
    let mut locks = TreeLocks::default();
    locks.read_runs(&runs)?;
    locks.read(&a.path.join(schema::ensemble_file(&a.layer)))?;
    locks.read(&a.path.join(schema::ensemble_file(fl)))?;
    locks.write_dir(&out)?;
    let means = read_ensemble(&a.path.join(schema::ensemble_file(&a.layer)))?;
    let fluct = read_ensemble(&a.path.join(schema::ensemble_file(fl)))?;
    // The paper's Fig. 2: the widest system's (then tallest's) first realization, last configuration. Read
    // before any figure is written, so a bad input leaves every figure as it was.
    let mut sized = Vec::new();
    for d in &runs {
        let c = crate::io::run_dir::read_run_info(d)?;
        sized.push((c.width, c.n_grains, d));
    }
    // Runs are sorted, so among equal sizes the first is realization 0 (max_by keeps the last maximum).
    let pick = sized
        .iter()
        .rev()
        .max_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)))
        .map(|s| s.2.clone())
        .unwrap_or_else(|| runs[0].clone());
    let pic = config_picture(&pick, &a.layer, None)?;
    figures::register_fonts();
    let layers = figures::FigureLayers {
        means: &a.layer,
        fluct: fl,
        fig8_width: a.width,
    };
    let mut written = figures::ensemble_figures(&means, &fluct, &layers, &out)?;
    written.extend(figures::configuration_figure(&pic, &out, "fig2_configuration")?);
    for w in &written {
        println!("{}", w.display());
    }
    eprintln!(
        "plot: {} files in {} ({:.2} s)",
        written.len(),
        out.display(),
        t0.elapsed().as_secs_f64()
    );
    Ok(())
}
