//! The ensemble table as rows: one system at one tap intensity, each quantity a mean with its error bar;
//! the collapse metric, the findings and the figures read these.

/// A mean with its error bar (the standard deviation over realizations, as in the paper's figures).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Stat {
    /// Mean over realizations.
    pub mean: f64,
    /// Standard deviation over realizations (0 with one realization).
    pub err: f64,
}

/// One system at one tap intensity, averaged over its realizations (the paper's Sec. III C protocol).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct EnsembleRow {
    /// Cell width L (d).
    pub width: f64,
    /// Nominal column height h = N / L (d).
    pub height: f64,
    /// Grains N.
    pub n_grains: u32,
    /// Position of Γ on the ramp (0 = first, highest).
    pub gamma_index: u32,
    /// Reduced peak acceleration Γ = A ω² / g.
    pub gamma: f64,
    /// Amplitude A (d).
    pub amplitude: f64,
    /// Angular frequency ω (sqrt(g/d)).
    pub omega: f64,
    /// Realizations averaged.
    pub realizations: u32,
    /// Configurations used in total (over realizations).
    pub configs: u32,
    /// Mean layer population N_a.
    pub n_a: f64,
    /// Packing fraction φ (mean of φ_realiz).
    pub phi: Stat,
    /// Fluctuation Δφ (mean of Δφ_realiz).
    pub dphi: Stat,
    /// Scaled fluctuation Δφ √N_a.
    pub dphi_sqrt_na: Stat,
    /// Tr Σ = Σxx + Σzz, layer mean (m g d), literal sign: negative under compression.
    pub tr: Stat,
    /// Fluctuation ΔTrΣ.
    pub dtr: Stat,
    /// Scaled fluctuation ΔTrΣ √N_a.
    pub dtr_sqrt_na: Stat,
    /// Effective flight from Eq. 2: ε = 1 + (A ω)² / (2 g h).
    pub eps_eq2: f64,
    /// Measured effective flight (Eq. 1): max centre-of-mass height during the tap over its rest height
    /// before the tap.
    pub eps_measured: Stat,
    /// Centre-of-mass height at rest (d), for ε of Eq. 2 with h₀ = z_cm.
    pub zcm: Stat,
    /// A stationarity test rejected this point (`ensemble::stationarity`): it is drawn hollow and
    /// decides no verdict.
    pub non_stationary: bool,
}

impl EnsembleRow {
    /// ε of Eq. 2 with h₀ the centre-of-mass height at rest instead of the nominal h: 1 + (Aω)²/(2 g z_cm).
    pub fn eps_rest(&self) -> f64 {
        let aw = self.amplitude * self.omega;
        1.0 + aw * aw / (2.0 * self.zcm.mean)
    }
}
