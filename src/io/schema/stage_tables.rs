//! The per-run analysis tables: surface depths and profiles, layer membership, Voronoi areas, the
//! force-moment tensors and the per-configuration observables.

use std::sync::Arc;

use arrow::datatypes::{DataType, Schema, SchemaRef};

use super::{f64_fields, field, run_col};

/// Column names of the derived (analysis) tables.
pub mod stage_col {
    /// Depth below the free surface z_s(x_i) − z_i (d).
    pub const DEPTH: &str = "depth";
    /// Abscissa of a profile sample (d).
    pub const XS: &str = "x";
    /// Free-surface height at a profile sample (d).
    pub const SURFACE_Z: &str = "z_s";
    /// Voronoi cell area in the x–z projection (d²).
    pub const AREA: &str = "area";
    /// Local packing fraction (π/4)/area.
    pub const PHI_LOCAL: &str = "phi_local";
    /// Force-moment tensor components Σ^{αβ} = Σ_c r_c^α f_c^β (m g d), literal sign (negative under
    /// compression), row α then column β.
    pub const SIGMA: [[&str; 3]; 3] = [
        ["sxx", "sxy", "sxz"],
        ["syx", "syy", "syz"],
        ["szx", "szy", "szz"],
    ];
    /// Grains in the layer of analysis, N_a.
    pub const N_A: &str = "n_a";
    /// φ_conf = mean of φ_local over the layer (the paper's definition).
    pub const PHI_CONF: &str = "phi_conf";
    /// N_a (π/4) / Σ area over the layer (area-weighted packing fraction).
    pub const PHI_CONF_AREA: &str = "phi_conf_area";
    /// Layer mean of Tr Σ = Σxx + Σzz (m g d), literal sign.
    pub const TR_SIGMA: &str = "tr_sigma";
    /// Centre-of-mass height of the configuration (d).
    pub const Z_CM: &str = "z_cm";
    /// Standard deviation of the free-surface profile (d).
    pub const ROUGHNESS: &str = "roughness";
    /// Mean number of contacts (walls included) per layer grain.
    pub const COORDINATION: &str = "coordination";
}

fn tap_grain(extra: &[&str]) -> SchemaRef {
    let mut fields = vec![
        field(run_col::TAP, DataType::UInt32),
        field(run_col::GRAIN, DataType::UInt32),
    ];
    fields.extend(f64_fields(extra));
    Arc::new(Schema::new(fields))
}

/// Schema of surface.parquet: tap, grain, depth.
pub fn surface_schema() -> SchemaRef {
    tap_grain(&[stage_col::DEPTH])
}

/// Schema of profile.parquet: tap, x, z_s.
pub fn profile_schema() -> SchemaRef {
    let mut fields = vec![field(run_col::TAP, DataType::UInt32)];
    fields.extend(f64_fields(&[stage_col::XS, stage_col::SURFACE_Z]));
    Arc::new(Schema::new(fields))
}

/// Schema of a layer file: tap, grain (members only).
pub fn layer_schema() -> SchemaRef {
    tap_grain(&[])
}

/// Schema of a voronoi file: tap, grain, area, phi_local (layer grains).
pub fn voronoi_schema() -> SchemaRef {
    tap_grain(&[stage_col::AREA, stage_col::PHI_LOCAL])
}

/// Schema of stress.parquet: tap, grain, the 9 components.
pub fn stress_schema() -> SchemaRef {
    let names: Vec<&str> = stage_col::SIGMA.iter().flatten().copied().collect();
    tap_grain(&names)
}

/// Schema of an observables file: one row per configuration.
pub fn observables_schema() -> SchemaRef {
    let mut fields = vec![
        field(run_col::TAP, DataType::UInt32),
        field(stage_col::N_A, DataType::UInt32),
    ];
    let [s0, _, s2] = stage_col::SIGMA;
    let [s20, _, s22] = [s2[0], s2[1], s2[2]];
    fields.extend(f64_fields(&[
        stage_col::PHI_CONF,
        stage_col::PHI_CONF_AREA,
        stage_col::TR_SIGMA,
        s0[0],
        stage_col::SIGMA[1][1],
        s22,
        s0[2],
        s20,
        stage_col::Z_CM,
        stage_col::ROUGHNESS,
        stage_col::COORDINATION,
    ]));
    Arc::new(Schema::new(fields))
}
