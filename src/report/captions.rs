//! The figures a report shows and their captions, in the paper's order (the files `tapas plot` and the
//! report's own findings figures write).

/// The figures a report shows, in the paper's order, with their captions.
pub(super) const FIGURES: [(&str, &str); 12] = [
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
