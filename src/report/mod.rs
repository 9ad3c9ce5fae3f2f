//! The findings report, the last sink of the data flow: the paper's findings measured from a campaign's
//! stored tables (the layers' realization tables, per-grain stress and depth), with the stationarity and
//! relaxation tables, the findings' figures, and the figures `tapas plot` wrote; as report.md and a
//! self-contained report.html. Owns layer discovery (`layers`), the captions (`captions`) and the
//! campaign's prose (`campaign`); `render` writes the two forms.

use std::path::PathBuf;

use crate::ensemble::findings::{self, Finding, Inputs, depth, stationary};
use crate::error::{Error, Result};
use crate::io::lock::TreeLocks;
use crate::io::run_dir::{find_runs, read_run_info};
use crate::io::schema;

mod campaign;
mod captions;
pub mod layers;
pub mod render;

pub use render::{Context, Section, tally, write_report};

/// What to report on, and where.
#[derive(Debug, Clone)]
pub struct ReportOptions {
    /// Campaign tree holding the realization tables.
    pub tree: PathBuf,
    /// Layer of the means.
    pub layer: String,
    /// Layer of the fluctuations.
    pub fluct_layer: String,
    /// Configurations per realization and Γ in the pressure-depth profiles (F6): the last K_avg.
    pub k_avg: u32,
    /// Least distance from the side walls of the grains in the pressure-depth profiles [d].
    pub wall_margin: f64,
    /// Directory of the figures; default TREE/figures.
    pub figures: Option<PathBuf>,
    /// Where report.md and report.html go; default: the figures directory.
    pub out: Option<PathBuf>,
}

/// What a report found and wrote.
#[derive(Debug, Clone)]
pub struct Report {
    /// The findings, each with its verdict.
    pub findings: Vec<Finding>,
    /// The files written (report.md, report.html).
    pub written: Vec<PathBuf>,
}

/// Measures the findings of `o.tree` and writes the report. Holds every run and layer table it reads
/// shared, and the directories it writes exclusive.
pub fn report(o: &ReportOptions) -> Result<Report> {
    let tree = &o.tree;
    let figures_dir = o.figures.clone().unwrap_or_else(|| tree.join("figures"));
    let out = o.out.clone().unwrap_or_else(|| figures_dir.clone());
    let runs = find_runs(tree)?;
    let mut locks = TreeLocks::default();
    locks.read_runs(&runs)?;
    let names = layers::layers_with_tables(tree)?;
    for layer in &names {
        locks.read(&tree.join(schema::ensemble_file(layer)))?;
    }
    locks.write_dir(&figures_dir)?;
    if out != figures_dir {
        locks.write_dir(&out)?;
    }
    let (means_all, mut notes) = findings::read_systems(tree, &o.layer)?;
    let (fluct_all, n2) = findings::read_systems(tree, &o.fluct_layer)?;
    notes.extend(n2);
    let (means, dropped) = stationary::only_stationary(&means_all);
    let (fluct, _) = stationary::only_stationary(&fluct_all);
    // The layers as their files define them; the two named ones must be among them.
    let all = layers::campaign_layers(&names, &runs)?;
    let params_of = |name: &str| {
        all.iter()
            .find(|l| l.name == name)
            .map(|l| l.params)
            .ok_or_else(|| Error::Format {
                path: tree.join(schema::realizations_file(name)),
                what: format!("no realization table of layer `{name}` (run `tapas ensemble --layer {name}`)"),
            })
    };
    let (means_layer, fluct_layer) = (params_of(&o.layer)?, params_of(&o.fluct_layer)?);
    let mut thickness = Vec::new();
    for l in layers::thickness_sweep(&all, &means_layer, &fluct_layer) {
        let systems = findings::read_systems(tree, &l.name)?.0;
        thickness.push((l.params.thickness, stationary::only_stationary(&systems).0));
    }
    if thickness.len() < 3 {
        // What the sweep's layers share with the layer of the means, as its name writes it (from `_M` on).
        let kind = means_layer.default_name();
        let kind = &kind[kind.find("_M").unwrap_or(0)..];
        notes.push(format!(
            "thickness sweep (F7): realization tables for {} thicknesses centred at {} d ({kind}); at least 3 \
             needed",
            thickness.len(),
            fluct_layer.depth + 0.5 * fluct_layer.thickness
        ));
        thickness.clear();
    }
    let flat = match layers::flat_twin(&all, &means_layer) {
        Some(l) => stationary::only_stationary(&findings::read_systems(tree, &l.name)?.0).0,
        None => Vec::new(),
    };
    let run_toml = read_run_info(&runs[0])?.text;
    // The seeds of the campaign's runs, so a reader knows which realizations the verdicts rest on.
    let mut seeds: Vec<i64> = runs
        .iter()
        .filter_map(|r| read_run_info(r).ok())
        .filter_map(|i| i.text.parse::<toml::Table>().ok()?.get("seed")?.as_integer())
        .collect();
    seeds.sort_unstable();
    seeds.dedup();
    let excluded = |w: f64, h: f64| {
        dropped
            .iter()
            .find(|d| d.0 == w && d.1 == h)
            .map_or_else(Vec::new, |d| d.2.clone())
    };
    let inputs = Inputs {
        means,
        fluct,
        thickness,
        flat,
        depth: depth::read_depth_profiles(&runs, o.k_avg, o.wall_margin, &excluded)?,
        roughness: depth::read_roughness(&runs, &o.layer)?,
    };
    let sections = stationarity_sections(o, &seeds)?;
    let found = findings::findings(&inputs);
    crate::plot::findings::findings_figures(
        &inputs.depth,
        &inputs.thickness,
        &inputs.means,
        &inputs.flat,
        &figures_dir,
    )?;
    let figures: Vec<(String, String)> = captions::FIGURES
        .iter()
        .filter(|(stem, _)| figures_dir.join(format!("{stem}.svg")).is_file())
        .map(|(s, c)| (s.to_string(), c.to_string()))
        .collect();
    let name = tree
        .canonicalize()
        .ok()
        .and_then(|p| {
            p.parent()
                .and_then(|q| q.file_name())
                .map(|n| n.to_string_lossy().into_owned())
        })
        .unwrap_or_else(|| "campaign".into());
    let ctx = Context {
        title: format!("Gago, Maza & Pugnaloni (2015) measured: the {name} campaign"),
        campaign: campaign::campaign_text(&means_all, &run_toml, o.k_avg, &o.layer, &o.fluct_layer),
        figures,
        figures_dir,
        notes,
        sections,
    };
    let written = write_report(&found, &ctx, &out)?;
    Ok(Report {
        findings: found,
        written,
    })
}

/// The sections before the findings: stationarity (rules, seeds, the points left out) and relaxation.
fn stationarity_sections(o: &ReportOptions, seeds: &[i64]) -> Result<Vec<Section>> {
    let tree = &o.tree;
    let (table, out_means) = stationary::stationarity_table(tree, &o.layer)?;
    let (_, out_fluct) = stationary::stationarity_table(tree, &o.fluct_layer)?;
    let listed = |v: &[String]| {
        if v.is_empty() {
            "none".to_string()
        } else {
            v.join("; ")
        }
    };
    let mut sections = vec![(
        "Stationarity".to_string(),
        vec![
            format!(
                "**Rules**: {} (src/ensemble/findings/rules.rs, docs/findings/rules.md), written on the development \
                 campaign and fixed before this campaign's data. Points that fail a stationarity test are drawn hollow \
                 in every figure and enter no verdict.",
                findings::rules::VERSION
            ),
            format!(
                "**Seeds** of the runs judged: {}.",
                seeds.iter().map(i64::to_string).collect::<Vec<_>>().join(", ")
            ),
            format!("**Left out** (layer of the means): {}.", listed(&out_means)),
            format!("**Left out** (fluctuation layer): {}.", listed(&out_fluct)),
        ],
        vec![table],
    )];
    if let Some(r) = stationary::relaxation_table(tree, &o.layer)? {
        sections.push(("Relaxation".to_string(), Vec::new(), vec![r]));
    }
    Ok(sections)
}
