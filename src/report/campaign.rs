//! What a report says about its campaign: the systems, the protocol and its settle (recognised from the
//! parsed run configuration, with the settle's measured bias), the layers and the errors, and what the
//! paper's scale would bring.

use crate::ensemble::findings::{Q, System};
use crate::io::run_dir::RUN_TOML;
use crate::run::config::RunConfig;
use crate::run::preset::SettlePreset;

/// The campaign's paragraphs (Markdown): `run_toml` is one run's stored run.toml, `k_avg` the
/// configurations averaged per Γ, `layer` and `fluct` the layers' names.
pub(super) fn campaign_text(
    systems: &[System],
    run_toml: &str,
    k_avg: u32,
    layer: &str,
    fluct: &str,
) -> Vec<String> {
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
    // The settle is recognised from the parsed configuration, not from its text.
    let cfg = RunConfig::from_recorded(run_toml, RUN_TOML).ok();
    let predicted = cfg.as_ref().is_some_and(|c| c.model.predicted_velocity);
    let bias = match cfg.as_ref().and_then(SettlePreset::of) {
        _ if predicted => {
            "The predicted-velocity step is an opt-in whose bias is documented in docs/speed-vs-error.md.".into()
        }
        Some(p) => format!(
            "This is the {} (`src/run/preset.rs`: {}). {} A common bias of that size shifts every system alike \
             and cancels in the comparisons between systems F1b–F4.",
            p.name,
            p.summary,
            p.bias_text()
        ),
        None => "Settings other than the quick settle: see docs/speed-vs-error.md for the measured bias of each lever."
            .into(),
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
