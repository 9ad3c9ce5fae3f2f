//! Axis labels, in reduced units (d, m, g), and figure titles naming their layer: the words every figure shares.

/// Axis descriptions, in reduced units (d, m, g).
pub(crate) const GAMMA: &str = "Γ";
pub(crate) const PHI: &str = "φ";
pub(crate) const MINUS_TR_SIGMA: &str = "−Tr Σ (m g d)";
pub(crate) const DPHI: &str = "Δφ";
pub(crate) const DPHI_NA: &str = "Δφ √N_a";
pub(crate) const DTR: &str = "ΔTr Σ (m g d)";
pub(crate) const DTR_NA: &str = "ΔTr Σ √N_a (m g d)";
pub(crate) const EPS_MEASURED: &str = "measured ε = h_max/h_0";
/// ε of Eq. 2 with h₀ = h, as the paper reads it, and with h₀ = z_cm at rest.
pub(crate) const EPS_EQ2_H: &str = "ε = 1 + (Aω)²/(2gh)";
pub(crate) const EPS_EQ2_ZCM: &str = "ε = 1 + (Aω)²/(2g z_cm)";

/// "layer D10_T15_M2: 10 d below the surface, 15 d thick" for a figure's title.
pub(crate) fn layer_title(what: &str, layer: &str) -> String {
    match crate::analysis::layer::LayerParams::from_name(layer) {
        Some(p) => format!(
            "{what} — layer {layer}: {} d below the {} surface, {} d thick",
            p.depth,
            if p.flat { "mean (flat)" } else { "free" },
            p.thickness
        ),
        None => format!("{what} — layer {layer}"),
    }
}
