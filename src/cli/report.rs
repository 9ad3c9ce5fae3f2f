//! `tapas report TREE`: the paper's findings measured from a campaign's stored tables (realization tables
//! of the layers, per-grain stress and depth), written as report.md and a self-contained report.html.

use std::path::{Path, PathBuf};

use clap::Args;

use crate::analysis::layer::LayerParams;
use crate::ensemble::findings::{self, Inputs, Q, System, depth, stationary};
use crate::ensemble::report::{Context, tally, write_report};
use crate::io::lock::TreeLocks;
use crate::io::run_dir::{find_runs, read_run_info};
use crate::io::schema;

/// Flags of `tapas report`.
#[derive(Debug, Args)]
pub struct ReportArgs {
    /// Campaign tree holding the realization tables (`tapas ensemble` for each layer first).
    pub path: PathBuf,
    /// Layer of the means (the paper: 10 d below the surface, 3 d thick).
    #[arg(long, default_value = crate::analysis::layer::DEFAULT_NAME)]
    pub layer: String,
    /// Layer of the fluctuations (the paper: 15 d thick).
    #[arg(long, default_value = "D10_T15_M2")]
    pub fluct_layer: String,
    /// Configurations per realization and Γ in the pressure-depth profiles (F6): the last K_avg.
    #[arg(long, default_value_t = 100)]
    pub k_avg: u32,
    /// Least distance from the side walls of the grains in the pressure-depth profiles [d].
    #[arg(long, default_value_t = 2.0)]
    pub wall_margin: f64,
    /// Directory of the figures (`tapas plot --out`); default PATH/figures.
    #[arg(long)]
    pub figures: Option<PathBuf>,
    /// Where report.md and report.html go; default: the figures directory.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// The layers at the root of `tree` that have a realization table.
fn layers_with_tables(tree: &Path) -> anyhow::Result<Vec<String>> {
    let prefix = schema::realizations_file("");
    let (head, tail) = prefix
        .split_once(".parquet")
        .map_or((prefix.as_str(), ""), |(h, _)| (h, ".parquet"));
    let mut out = Vec::new();
    for e in std::fs::read_dir(tree).map_err(|e| anyhow::anyhow!("{}: {e}", tree.display()))? {
        let name = e?.file_name().to_string_lossy().into_owned();
        if let Some(layer) = name.strip_prefix(head).and_then(|n| n.strip_suffix(tail)) {
            out.push(layer.to_string());
        }
    }
    out.sort();
    Ok(out)
}

/// The figures a report shows, in the paper's order, with their captions.
const FIGURES: [(&str, &str); 12] = [
    (
        "fig1_systems",
        "Fig. 1 — the systems of the campaign: width L, nominal height h, grains N",
    ),
    (
        "fig2_configuration",
        "Fig. 2 — a static configuration, its free surface and the layer of the means",
    ),
    (
        "fig3_phi_gamma",
        "Fig. 3 — φ against Γ (layer of the means); error bars: standard deviation over realizations",
    ),
    ("fig4_tr_gamma", "Fig. 4 — −Tr Σ against Γ (layer of the means)"),
    (
        "fig5_fluctuations",
        "Fig. 5 — fluctuations of φ and Tr Σ, unscaled and scaled by √N_a (fluctuation layer)",
    ),
    ("fig6_tr_phi", "Fig. 6 — −Tr Σ against φ (fluctuation layer)"),
    (
        "fig7_phase",
        "Fig. 7 — the phase diagram: φ against −Tr Σ and the scaled fluctuations (fluctuation layer)",
    ),
    (
        "fig8_epsilon",
        "Fig. 8 — φ and −Tr Σ against ε of Eq. 2 at one width, with the Γ panels of the insets",
    ),
    (
        "fig8_epsilon_readings",
        "ε measured (Eq. 1) against the two readings of Eq. 2 (h₀ = h, h₀ = z_cm at rest)",
    ),
    (
        "pressure_depth",
        "−Tr Σ per grain against depth below the surface (F6)",
    ),
    (
        "thickness_sweep",
        "φ_conf and Δφ√N_a against the thickness of layers centred on one depth (F7)",
    ),
    ("flat_layer", "Surface-following against flat layer (F8)"),
];

fn campaign_text(systems: &[System], run_toml: &str, k_avg: u32, layer: &str, fluct: &str) -> Vec<String> {
    let table: toml::Table = run_toml.parse().unwrap_or_default();
    let get = |a: &str, b: &str| table.get(a).and_then(|t| t.get(b)).cloned();
    let gammas = get("tap", "gammas").map_or("?".into(), |g| g.to_string());
    let taps = get("tap", "taps_per_gamma").map_or("?".into(), |g| g.to_string());
    let r = systems.iter().map(System::r).max().unwrap_or(0);
    let list = systems
        .iter()
        .map(|s| {
            format!(
                "L = {}, h = {} (N = {}, R = {})",
                s.width,
                s.height,
                s.n_grains,
                s.r()
            )
        })
        .collect::<Vec<_>>()
        .join("; ");
    let f = |k: &str| get("static", k).map_or("(default)".into(), |v| v.to_string());
    let model = |k: &str| get("model", k).map_or("(default)".into(), |v| v.to_string());
    let float = |k: &str| get("static", k).and_then(|v| v.as_float());
    let paper_settle = f("include_rotation") == "false"
        && float("ke_threshold") == Some(1e-5)
        && float("settle_dt") == Some(3.5e-4)
        && float("settle_dt_below") == Some(1e-2);
    let predicted = model("predicted_velocity") == "true";
    let bias = if paper_settle && !predicted {
        "This is the settle of `pipelines/paper.toml`. Measured as a chain against the reference criterion (36 seeds × \
         48 taps per Γ, N = 266), it moves ⟨φ_conf⟩ by +0.0006 ± 0.0006 (Γ = 16) and +0.0004 ± 0.0006 (Γ = 6) and \
         ⟨Tr Σ⟩ by −0.18 ± 0.20 and −0.07 ± 0.15: not resolved, below +0.0018 in φ at two standard errors \
         (docs/speed-vs-error.md). A common bias of that size shifts every system alike and cancels in the \
         comparisons between systems F1b–F4."
    } else if predicted {
        "The predicted-velocity step is an opt-in whose bias is documented in docs/speed-vs-error.md."
    } else {
        "Settings other than the paper.toml settle: see docs/speed-vs-error.md for the measured bias of each lever."
    };
    let paper_factor =
        (20.0 * 100.0 / (r as f64 * f64::from(k_avg.min(taps.parse().unwrap_or(k_avg))))).sqrt();
    // Correlated configurations count as K / 2τ_int: the projection holds only at the same τ_int, and
    // only for stationary points (the others have no stationary mean to shrink the error of).
    let taus: Vec<f64> = systems
        .iter()
        .flat_map(|s| {
            (0..s.r()).flat_map(move |i| (0..s.gammas.len()).map(move |k| s.value(i, k, Q::TauPhi)))
        })
        .collect();
    let tau = taus.iter().sum::<f64>() / taus.len().max(1) as f64;
    vec![
        format!("**Systems**: {list}."),
        format!(
            "**Protocol**: a descending ramp Γ = {gammas}, {taps} taps per Γ; each realization's statistics average \
             the last {k_avg} configurations at each Γ (the paper: 200 taps, the last 100). Static criterion: \
             `include_rotation = {}`, `ke_threshold = {}`, `settle_dt = {}`, `settle_dt_below = {}`; model `dt = {}`, \
             `predicted_velocity = {}`. {bias}",
            f("include_rotation"),
            f("ke_threshold"),
            f("settle_dt"),
            f("settle_dt_below"),
            model("dt"),
            model("predicted_velocity"),
        ),
        format!(
            "**Layers**: means in `{layer}`, fluctuations in `{fluct}` (D = depth of the top below the free surface, \
             T = thickness, M = least distance from the side walls, all in d). **Errors**: each finding states its \
             interval (Student, two one-sided tests, or percentile bootstrap over the R ≤ {r} realizations); \
             figures draw the standard deviation over realizations, as the paper's; hollow markers are points that \
             failed a stationarity test."
        ),
        format!(
            "**At paper scale** (`pipelines/paper.toml`: 20 realizations, 100 configurations averaged per Γ), the \
             standard error of a stationary point shrinks by about √(20·100 / (R·K)) ≈ {paper_factor:.1} if the \
             configurations there are as correlated as here (mean τ_int of φ over the windows: {tau:.2}; \
             independent configurations have 0.5); points that are not stationary have no stationary mean, and no \
             projection."
        ),
    ]
}

/// `tapas report`.
pub fn run(a: &ReportArgs) -> anyhow::Result<()> {
    let t0 = std::time::Instant::now();
    let tree = &a.path;
    let figures_dir = a.figures.clone().unwrap_or_else(|| tree.join("figures"));
    let out = a.out.clone().unwrap_or_else(|| figures_dir.clone());
    // Shared on every run and layer read, exclusive on the directories written.
    let mut locks = TreeLocks::default();
    locks.read_runs(&find_runs(tree)?)?;
    for layer in layers_with_tables(tree)? {
        locks.read(&tree.join(schema::ensemble_file(&layer)))?;
    }
    locks.write_dir(&figures_dir)?;
    if out != figures_dir {
        locks.write_dir(&out)?;
    }
    let (means_all, mut notes) = findings::read_systems(tree, &a.layer)?;
    let (fluct_all, n2) = findings::read_systems(tree, &a.fluct_layer)?;
    notes.extend(n2);
    let (means, dropped) = stationary::only_stationary(&means_all);
    let (fluct, _) = stationary::only_stationary(&fluct_all);
    let means_layer = LayerParams::from_name(&a.layer)
        .ok_or_else(|| anyhow::anyhow!("--layer {}: not a layer name like D10_T3_M2", a.layer))?;
    let fluct_layer = LayerParams::from_name(&a.fluct_layer).ok_or_else(|| {
        anyhow::anyhow!(
            "--fluct-layer {}: not a layer name like D10_T15_M2",
            a.fluct_layer
        )
    })?;
    // What the layers of a sweep share with the layer of the means: margins and flatness (the name from `_M` on).
    let same_kind = |p: &LayerParams| {
        (p.wall_margin, p.base_margin, p.flat)
            == (means_layer.wall_margin, means_layer.base_margin, means_layer.flat)
    };
    let rest = &a.layer[a.layer.find("_M").unwrap_or(0)..];
    let (fd, ft) = (fluct_layer.depth, fluct_layer.thickness);
    // F7's sweep: the layers centred where the fluctuation layer is (D + T/2), thickness apart from depth.
    let centre = fd + 0.5 * ft;
    let mut thickness = Vec::new();
    let mut flat = Vec::new();
    for name in layers_with_tables(tree)? {
        if name == format!("{}_flat", a.layer) {
            flat = stationary::only_stationary(&findings::read_systems(tree, &name)?.0).0;
        } else if let Some(p) = LayerParams::from_name(&name)
            && (p.depth + 0.5 * p.thickness - centre).abs() < 1e-9
            && same_kind(&p)
        {
            thickness.push((
                p.thickness,
                stationary::only_stationary(&findings::read_systems(tree, &name)?.0).0,
            ));
        }
    }
    thickness.sort_by(|x, y| x.0.total_cmp(&y.0));
    if thickness.len() < 3 {
        notes.push(format!(
            "thickness sweep (F7): realization tables for {} thicknesses centred at {centre} d ({rest}); at least 3 \
             needed",
            thickness.len()
        ));
        thickness.clear();
    }
    let runs = find_runs(tree)?;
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
    let depth = depth::read_depth_profiles(&runs, a.k_avg, a.wall_margin, &excluded)?;
    let roughness = depth::read_roughness(&runs, &a.layer)?;
    let inputs = Inputs {
        means,
        fluct,
        thickness,
        flat,
        depth,
        roughness,
    };
    let mut sections = Vec::new();
    let (table, out_means) = stationary::stationarity_table(tree, &a.layer)?;
    let (_, out_fluct) = stationary::stationarity_table(tree, &a.fluct_layer)?;
    let listed = |v: &[String]| {
        if v.is_empty() {
            "none".to_string()
        } else {
            v.join("; ")
        }
    };
    sections.push((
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
    ));
    if let Some(r) = stationary::relaxation_table(tree, &a.layer)? {
        sections.push(("Relaxation".to_string(), Vec::new(), vec![r]));
    }
    let found = findings::findings(&inputs);
    crate::plot::findings::findings_figures(
        &inputs.depth,
        &inputs.thickness,
        &inputs.means,
        &inputs.flat,
        &figures_dir,
    )?;
    let figures: Vec<(String, String)> = FIGURES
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
        campaign: campaign_text(&means_all, &run_toml, a.k_avg, &a.layer, &a.fluct_layer),
        figures,
        figures_dir,
        notes,
        sections,
    };
    let written = write_report(&found, &ctx, &out)?;
    for f in &found {
        println!("{:4} {:15} {}", f.id, f.verdict.tag(), f.value);
    }
    println!("{}", tally(&found));
    for w in &written {
        println!("{}", w.display());
    }
    eprintln!(
        "report: {} findings ({:.2} s)",
        found.len(),
        t0.elapsed().as_secs_f64()
    );
    Ok(())
}
