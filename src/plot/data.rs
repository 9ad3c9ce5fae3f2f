//! The in-memory input of the configuration figure (the paper's Fig. 2): one static configuration with
//! its layer and surface; `plot::load` fills it from the stored tables.

/// One static configuration drawn as in the paper's Fig. 2.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ConfigPicture {
    /// Title (system, realization, tap, Γ).
    pub title: String,
    /// Cell width L (d); the cell spans 0 ≤ x ≤ L.
    pub width: f64,
    /// Grain centres, x (d).
    pub x: Vec<f64>,
    /// Grain centres, z (d).
    pub z: Vec<f64>,
    /// Whether each grain is in the layer of analysis.
    pub in_layer: Vec<bool>,
    /// Free-surface profile abscissae (d).
    pub profile_x: Vec<f64>,
    /// Free-surface profile heights z_s (d).
    pub profile_z: Vec<f64>,
    /// Layer bounds as depths below the surface [D, D + T] (d), drawn as the surface shifted down.
    pub layer_depths: [f64; 2],
}
