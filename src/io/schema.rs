//! Column names, Arrow schemas and batch builders of the three output tables: taps, configs, contacts.
//!
//! This module is the single place where column names are spelled; writers and readers use [`col`].
//! Units: lengths in grain diameters d, times in sqrt(d/g), energies in m g d.

use std::path::Path;
use std::sync::Arc;

use arrow::array::{ArrayRef, ArrowPrimitiveType, BooleanArray, PrimitiveArray};
use arrow::datatypes::{DataType, Field, Float64Type, Int64Type, Schema, SchemaRef, UInt32Type, UInt64Type};
use arrow::record_batch::RecordBatch;

use super::format_error;

/// Version of the data contract (column names, types and meanings); stored in every file's metadata.
pub const SCHEMA_VERSION: &str = "1";

/// File name of the per-tap summary table.
pub const TAPS_FILE: &str = "taps.parquet";
/// File name of the grain-position table.
pub const CONFIGS_FILE: &str = "configs.parquet";
/// File name of the contact table.
pub const CONTACTS_FILE: &str = "contacts.parquet";

/// Column names of all tables.
pub mod col {
    /// Global tap index (UInt32); 0 is the prepared pack before the first tap.
    pub const TAP: &str = "tap";
    /// Index of the tap intensity Γ in the protocol's list (UInt32).
    pub const GAMMA_INDEX: &str = "gamma_index";
    /// Index of the tap within its Γ block (UInt32).
    pub const TAP_IN_GAMMA: &str = "tap_in_gamma";
    /// Reduced tap intensity Γ = A ω² / g (Float64, dimensionless).
    pub const GAMMA: &str = "gamma";
    /// Tap amplitude A (Float64, d).
    pub const AMPLITUDE: &str = "amplitude";
    /// Tap angular frequency ω (Float64, sqrt(g/d)).
    pub const OMEGA: &str = "omega";
    /// Engine steps of the driven sine cycle (UInt64).
    pub const CYCLE_STEPS: &str = "cycle_steps";
    /// Engine steps of the settling phase after the cycle (UInt64).
    pub const SETTLE_STEPS: &str = "settle_steps";
    /// Whether the static criterion was met before the settling limit (Boolean).
    pub const REACHED_STATIC: &str = "reached_static";
    /// Settle steps until the static criterion (phase 1) held.
    pub const STATIC_STEPS: &str = "static_steps";
    /// Whether translational plus rotational kinetic energy also fell below the threshold (phase 2).
    pub const ROTATION_SETTLED: &str = "rotation_settled";
    /// Mean translational kinetic energy per grain at the stored state (Float64, m g d).
    pub const KE_TRANS: &str = "ke_trans";
    /// Mean rotational kinetic energy per grain at the stored state (Float64, m g d).
    pub const KE_ROT: &str = "ke_rot";
    /// Centre-of-mass height of the pack at rest after the tap (Float64, d).
    pub const ZCM_REST: &str = "zcm_rest";
    /// Maximum centre-of-mass height during the tap (Float64, d).
    pub const ZCM_MAX: &str = "zcm_max";
    /// Maximum height of the cell base during the tap, equal to A (Float64, d).
    pub const Z_BASE_MAX: &str = "z_base_max";
    /// Grain id, 0-based (UInt32).
    pub const GRAIN: &str = "grain";
    /// Grain centre x, along the cell width (Float64, d).
    pub const X: &str = "x";
    /// Grain centre y, across the cell thickness (Float64, d).
    pub const Y: &str = "y";
    /// Grain centre z, vertical (Float64, d).
    pub const Z: &str = "z";
    /// First body of a contact: a grain id (UInt32).
    pub const I: &str = "i";
    /// Second body of a contact: a grain id ≥ 0 or a wall code of [`super::wall`] (Int64).
    pub const J: &str = "j";
    /// Contact point x (Float64, d).
    pub const PX: &str = "px";
    /// Contact point y (Float64, d).
    pub const PY: &str = "py";
    /// Contact point z (Float64, d).
    pub const PZ: &str = "pz";
    /// Normal force on body i, x component (Float64, m g).
    pub const FNX: &str = "fnx";
    /// Normal force on body i, y component (Float64, m g).
    pub const FNY: &str = "fny";
    /// Normal force on body i, z component (Float64, m g).
    pub const FNZ: &str = "fnz";
    /// Tangential force on body i, x component (Float64, m g).
    pub const FTX: &str = "ftx";
    /// Tangential force on body i, y component (Float64, m g).
    pub const FTY: &str = "fty";
    /// Tangential force on body i, z component (Float64, m g).
    pub const FTZ: &str = "ftz";
    /// Overlap of the two bodies (Float64, d).
    pub const OVERLAP: &str = "overlap";
}

/// Wall codes used in column [`col::J`] of the contact table.
pub mod wall {
    /// The cell base (z = base height).
    pub const BASE: i64 = -1;
    /// The left side wall, x = 0.
    pub const LEFT: i64 = -2;
    /// The right side wall, x = L.
    pub const RIGHT: i64 = -3;
    /// The front plate, y = 0.
    pub const FRONT: i64 = -4;
    /// The back plate, y = thickness.
    pub const BACK: i64 = -5;
}

/// One row of the taps table: the summary of one tap (or of the prepared pack, tap 0).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TapRow {
    /// Global tap index; 0 = the prepared pack.
    pub tap: u32,
    /// Index of Γ in the protocol's list.
    pub gamma_index: u32,
    /// Index of the tap within its Γ block.
    pub tap_in_gamma: u32,
    /// Reduced tap intensity Γ.
    pub gamma: f64,
    /// Amplitude A (d).
    pub amplitude: f64,
    /// Angular frequency ω (sqrt(g/d)).
    pub omega: f64,
    /// Steps of the driven cycle.
    pub cycle_steps: u64,
    /// Steps of the settling phase.
    pub settle_steps: u64,
    /// Steps of the settling phase until the static criterion (phase 1) held.
    pub static_steps: u64,
    /// Whether the static criterion was met.
    pub reached_static: bool,
    /// Whether translational plus rotational kinetic energy also fell below the threshold.
    pub rotation_settled: bool,
    /// Mean translational kinetic energy per grain at the stored state (m g d).
    pub ke_trans: f64,
    /// Mean rotational kinetic energy per grain at the stored state (m g d).
    pub ke_rot: f64,
    /// Centre-of-mass height at rest (d).
    pub zcm_rest: f64,
    /// Maximum centre-of-mass height during the tap (d).
    pub zcm_max: f64,
    /// Maximum base height during the tap, = A (d).
    pub z_base_max: f64,
}

/// One row of the contacts table (the tap index is given per batch).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ContactRow {
    /// Grain id of the first body.
    pub i: u32,
    /// Grain id ≥ 0 of the second body, or a wall code of [`wall`].
    pub j: i64,
    /// Contact point (d).
    pub point: [f64; 3],
    /// Normal force on i (m g).
    pub normal: [f64; 3],
    /// Tangential force on i (m g).
    pub tangential: [f64; 3],
    /// Overlap (d).
    pub overlap: f64,
}

fn field(name: &str, data_type: DataType) -> Field {
    Field::new(name, data_type, false)
}

fn f64_fields(names: &[&str]) -> impl Iterator<Item = Field> {
    names.iter().map(|n| field(n, DataType::Float64))
}

/// Schema of the taps table (all fields non-nullable).
pub fn taps_schema() -> SchemaRef {
    let mut fields = vec![
        field(col::TAP, DataType::UInt32),
        field(col::GAMMA_INDEX, DataType::UInt32),
        field(col::TAP_IN_GAMMA, DataType::UInt32),
    ];
    fields.extend(f64_fields(&[col::GAMMA, col::AMPLITUDE, col::OMEGA]));
    fields.push(field(col::CYCLE_STEPS, DataType::UInt64));
    fields.push(field(col::SETTLE_STEPS, DataType::UInt64));
    fields.push(field(col::STATIC_STEPS, DataType::UInt64));
    fields.push(field(col::REACHED_STATIC, DataType::Boolean));
    fields.push(field(col::ROTATION_SETTLED, DataType::Boolean));
    fields.extend(f64_fields(&[
        col::KE_TRANS,
        col::KE_ROT,
        col::ZCM_REST,
        col::ZCM_MAX,
        col::Z_BASE_MAX,
    ]));
    Arc::new(Schema::new(fields))
}

/// Schema of the configs table: one row per grain and stored tap.
pub fn configs_schema() -> SchemaRef {
    let mut fields = vec![
        field(col::TAP, DataType::UInt32),
        field(col::GRAIN, DataType::UInt32),
    ];
    fields.extend(f64_fields(&[col::X, col::Y, col::Z]));
    Arc::new(Schema::new(fields))
}

/// Schema of the contacts table: one row per contact and stored tap.
pub fn contacts_schema() -> SchemaRef {
    let mut fields = vec![
        field(col::TAP, DataType::UInt32),
        field(col::I, DataType::UInt32),
        field(col::J, DataType::Int64),
    ];
    fields.extend(f64_fields(&[
        col::PX,
        col::PY,
        col::PZ,
        col::FNX,
        col::FNY,
        col::FNZ,
        col::FTX,
        col::FTY,
        col::FTZ,
        col::OVERLAP,
    ]));
    Arc::new(Schema::new(fields))
}

fn prim<P: ArrowPrimitiveType, T>(rows: &[T], f: impl Fn(&T) -> P::Native) -> ArrayRef {
    Arc::new(PrimitiveArray::<P>::from_iter_values(rows.iter().map(f)))
}

fn f64s<T>(rows: &[T], f: impl Fn(&T) -> f64) -> ArrayRef {
    prim::<Float64Type, T>(rows, f)
}

fn u32s<T>(rows: &[T], f: impl Fn(&T) -> u32) -> ArrayRef {
    prim::<UInt32Type, T>(rows, f)
}

fn batch(schema: SchemaRef, columns: Vec<ArrayRef>) -> RecordBatch {
    // The columns are built right here, one per field, with the field's type and the same length.
    RecordBatch::try_new(schema, columns).expect("batch columns are built to match their schema")
}

/// A taps-table batch with one row per [`TapRow`].
pub fn taps_batch(rows: &[TapRow]) -> RecordBatch {
    let columns = vec![
        u32s(rows, |r| r.tap),
        u32s(rows, |r| r.gamma_index),
        u32s(rows, |r| r.tap_in_gamma),
        f64s(rows, |r| r.gamma),
        f64s(rows, |r| r.amplitude),
        f64s(rows, |r| r.omega),
        prim::<UInt64Type, _>(rows, |r| r.cycle_steps),
        prim::<UInt64Type, _>(rows, |r| r.settle_steps),
        prim::<UInt64Type, _>(rows, |r| r.static_steps),
        Arc::new(BooleanArray::from_iter(
            rows.iter().map(|r| Some(r.reached_static)),
        )),
        Arc::new(BooleanArray::from_iter(
            rows.iter().map(|r| Some(r.rotation_settled)),
        )),
        f64s(rows, |r| r.ke_trans),
        f64s(rows, |r| r.ke_rot),
        f64s(rows, |r| r.zcm_rest),
        f64s(rows, |r| r.zcm_max),
        f64s(rows, |r| r.z_base_max),
    ];
    batch(taps_schema(), columns)
}

/// A configs-table batch for tap `tap`: one row per grain, `grain` = index in `xyz`.
pub fn configs_batch(tap: u32, xyz: &[[f64; 3]]) -> RecordBatch {
    let grains: Vec<u32> = (0..xyz.len() as u32).collect();
    let columns = vec![
        u32s(xyz, |_| tap),
        u32s(&grains, |g| *g),
        f64s(xyz, |p| p[0]),
        f64s(xyz, |p| p[1]),
        f64s(xyz, |p| p[2]),
    ];
    batch(configs_schema(), columns)
}

/// A contacts-table batch for tap `tap`: one row per [`ContactRow`].
pub fn contacts_batch(tap: u32, rows: &[ContactRow]) -> RecordBatch {
    let mut columns = vec![
        u32s(rows, |_| tap),
        u32s(rows, |r| r.i),
        prim::<Int64Type, _>(rows, |r| r.j),
    ];
    for k in 0..3 {
        columns.push(f64s(rows, |r| r.point[k]));
    }
    for k in 0..3 {
        columns.push(f64s(rows, |r| r.normal[k]));
    }
    for k in 0..3 {
        columns.push(f64s(rows, |r| r.tangential[k]));
    }
    columns.push(f64s(rows, |r| r.overlap));
    batch(contacts_schema(), columns)
}

/// Checks that `found` (the schema of file `path`) has exactly the columns of `expected`, with their
/// types; column order and nullability flags are not compared. The error names the first missing,
/// mistyped or unexpected column.
pub fn check_schema(path: &Path, found: &Schema, expected: &Schema) -> crate::Result<()> {
    for want in expected.fields() {
        let Ok(got) = found.field_with_name(want.name()) else {
            let what = format!("missing column `{}` ({})", want.name(), want.data_type());
            return Err(format_error(path, what));
        };
        if got.data_type() != want.data_type() {
            let what = format!(
                "column `{}` has type {}, expected {}",
                want.name(),
                got.data_type(),
                want.data_type()
            );
            return Err(format_error(path, what));
        }
    }
    match found
        .fields()
        .iter()
        .find(|f| expected.field_with_name(f.name()).is_err())
    {
        Some(extra) => Err(format_error(
            path,
            format!("unexpected column `{}`", extra.name()),
        )),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn schemas_have_the_documented_columns() {
        assert_eq!(taps_schema().fields().len(), 16);
        assert_eq!(configs_schema().fields().len(), 5);
        assert_eq!(contacts_schema().fields().len(), 13);
        for s in [taps_schema(), configs_schema(), contacts_schema()] {
            assert!(s.fields().iter().all(|f| !f.is_nullable()));
            assert_eq!(s.field(0).name(), col::TAP);
        }
    }

    #[test]
    fn builders_give_one_row_per_item() {
        let b = configs_batch(7, &[[1.0, 2.0, 3.0], [4.0, 5.0, 6.0], [7.0, 8.0, 9.0]]);
        assert_eq!(b.num_rows(), 3);
        let grain = b.column(1).as_any().downcast_ref::<arrow::array::UInt32Array>();
        assert_eq!(grain.map(|a| a.values().to_vec()), Some(vec![0, 1, 2]));
        assert_eq!(taps_batch(&[TapRow::default(); 4]).num_rows(), 4);
        assert_eq!(contacts_batch(1, &[]).num_rows(), 0);
    }

    #[test]
    fn check_schema_names_missing_mistyped_and_extra_columns() {
        let p = Path::new("/x/part.parquet");
        let want = configs_schema();
        assert!(check_schema(p, &want, &want).is_ok());
        let missing = Schema::new(want.fields()[..4].to_vec());
        let e = check_schema(p, &missing, &want).unwrap_err().to_string();
        assert!(
            e.contains("/x/part.parquet") && e.contains("missing column `z`"),
            "{e}"
        );
        let mut fields = want.fields().to_vec();
        fields[2] = Arc::new(Field::new(col::X, DataType::Float32, false));
        let e = check_schema(p, &Schema::new(fields.clone()), &want).unwrap_err();
        assert!(e.to_string().contains("column `x` has type Float32"), "{e}");
        fields[2] = Arc::new(Field::new(col::X, DataType::Float64, false));
        fields.push(Arc::new(Field::new("w", DataType::Float64, false)));
        let e = check_schema(p, &Schema::new(fields), &want).unwrap_err();
        assert!(e.to_string().contains("unexpected column `w`"), "{e}");
    }
}

/// Column names of the derived (analysis) tables.
pub mod dcol {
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

/// Hive partition keys of a campaign tree: `L=27.3/h=20/realization=3/`.
pub mod hive {
    /// Cell width L (d).
    pub const WIDTH: &str = "L";
    /// Nominal column height h (d).
    pub const HEIGHT: &str = "h";
    /// Realization index.
    pub const REALIZATION: &str = "realization";
}

/// Column names of the campaign-level tables (realization and ensemble statistics, collapse metric).
pub mod ecol {
    /// Grains N of the system.
    pub const N_GRAINS: &str = "n_grains";
    /// Configurations averaged.
    pub const CONFIGS: &str = "configs";
    /// Taps inside the averaging window that did not reach the static criterion.
    pub const FLAGGED: &str = "flagged";
    /// Realizations averaged.
    pub const REALIZATIONS: &str = "realizations";
    /// Mean layer population N_a.
    pub const N_A: &str = "n_a";
    /// Effective flight from Eq. 2, ε = 1 + (Aω)²/(2 g h).
    pub const EPS_EQ2: &str = "eps_eq2";
    /// Measured effective flight per tap (Eq. 1): max z_cm during the tap / z_cm at rest before it.
    pub const EPS_MEASURED: &str = "eps_measured";
    /// Per-configuration quantities averaged by the ensemble stage (observables columns, and ε measured).
    pub const QUANTITIES: [&str; 10] = [
        super::dcol::PHI_CONF,
        super::dcol::PHI_CONF_AREA,
        super::dcol::TR_SIGMA,
        super::dcol::SIGMA[0][0],
        super::dcol::SIGMA[1][1],
        super::dcol::SIGMA[2][2],
        super::dcol::SIGMA[0][2],
        super::dcol::Z_CM,
        super::dcol::COORDINATION,
        EPS_MEASURED,
    ];
    /// Quantities whose fluctuations are also given scaled by √N_a.
    pub const SCALED: [&str; 2] = [super::dcol::PHI_CONF, super::dcol::TR_SIGMA];
    /// Realization table: mean of `q` over the window. Ensemble table: mean over realizations of that.
    pub fn mean(q: &str) -> String {
        q.to_string()
    }
    /// Realization table: standard deviation of `q` over the window (Δq_realiz). Ensemble table: mean
    /// over realizations of Δq_realiz (Δq).
    pub fn fluct(q: &str) -> String {
        format!("d_{q}")
    }
    /// Δq √N_a (realization level, then averaged).
    pub fn scaled(q: &str) -> String {
        format!("d_{q}_sqrt_na")
    }
    /// Ensemble table: standard deviation over realizations of the column `c` (its error bar).
    pub fn err(c: &str) -> String {
        format!("{c}_err")
    }
    /// Collapse table: the abscissa (gamma, eps_eq2, eps_measured).
    pub const AXIS: &str = "axis";
    /// Collapse table: the observable compared.
    pub const OBSERVABLE: &str = "observable";
    /// Collapse table: heights compared.
    pub const CURVES: &str = "curves";
    /// Collapse table: common abscissa range, low end.
    pub const X_LO: &str = "x_lo";
    /// Collapse table: common abscissa range, high end.
    pub const X_HI: &str = "x_hi";
    /// Collapse table: mean over the common range of (max − min) across the h-curves.
    pub const SPREAD: &str = "spread";
    /// Collapse table: mean error bar of the curves over the common range (spread / mean_err < 1: the
    /// curves agree within their error bars).
    pub const MEAN_ERR: &str = "mean_err";
}

/// Per-grain depths written by the surface stage.
pub const SURFACE_FILE: &str = "surface.parquet";
/// Free-surface profiles written by the surface stage.
pub const PROFILE_FILE: &str = "profile.parquet";
/// Per-grain force-moment tensors written by the stress stage.
pub const STRESS_FILE: &str = "stress.parquet";

/// File of layer membership for layer definition `name`.
pub fn layer_file(name: &str) -> String {
    format!("layer_{name}.parquet")
}
/// File of layer-grain Voronoi areas for layer definition `name`.
pub fn voronoi_file(name: &str) -> String {
    format!("voronoi_{name}.parquet")
}
/// File of per-configuration observables for layer definition `name`.
pub fn observables_file(name: &str) -> String {
    format!("observables_{name}.parquet")
}

/// Campaign-level table of realization averages (one row per L, h, realization, Γ) for layer `name`.
pub fn realizations_file(name: &str) -> String {
    format!("realizations_{name}.parquet")
}
/// Campaign-level table of ensemble averages (one row per L, h, Γ) for layer `name`.
pub fn ensemble_file(name: &str) -> String {
    format!("ensemble_{name}.parquet")
}
/// Campaign-level collapse metrics of the h-curves on the Γ and ε axes for layer `name`.
pub fn collapse_file(name: &str) -> String {
    format!("collapse_{name}.parquet")
}

/// The columns shared by the realization and ensemble tables, up to the statistics.
fn system_gamma_fields(realization: bool) -> Vec<Field> {
    let mut f = vec![
        field(hive::WIDTH, DataType::Float64),
        field(hive::HEIGHT, DataType::Float64),
    ];
    if realization {
        f.push(field(hive::REALIZATION, DataType::UInt32));
    }
    f.push(field(ecol::N_GRAINS, DataType::UInt32));
    f.push(field(col::GAMMA_INDEX, DataType::UInt32));
    f.extend(f64_fields(&[
        col::GAMMA,
        col::AMPLITUDE,
        col::OMEGA,
        ecol::EPS_EQ2,
    ]));
    if !realization {
        f.push(field(ecol::REALIZATIONS, DataType::UInt32));
    }
    f.push(field(ecol::CONFIGS, DataType::UInt32));
    f.push(field(ecol::FLAGGED, DataType::UInt32));
    f.push(field(ecol::N_A, DataType::Float64));
    f
}

/// Names of the statistics columns of the realization table, in order.
pub fn realization_stat_columns() -> Vec<String> {
    let mut names: Vec<String> = ecol::QUANTITIES
        .iter()
        .flat_map(|q| [ecol::mean(q), ecol::fluct(q)])
        .collect();
    names.extend(ecol::SCALED.iter().map(|q| ecol::scaled(q)));
    names
}

/// Names of the statistics columns of the ensemble table, in order: each realization statistic and its
/// error (standard deviation over realizations).
pub fn ensemble_stat_columns() -> Vec<String> {
    let mut names = vec![ecol::err(ecol::N_A)];
    for c in realization_stat_columns() {
        names.push(ecol::err(&c));
        names.insert(names.len() - 1, c);
    }
    names
}

/// Schema of the realization table.
pub fn realizations_schema() -> SchemaRef {
    let mut f = system_gamma_fields(true);
    f.extend(
        realization_stat_columns()
            .iter()
            .map(|n| field(n, DataType::Float64)),
    );
    Arc::new(Schema::new(f))
}

/// Schema of the ensemble table.
pub fn ensemble_schema() -> SchemaRef {
    let mut f = system_gamma_fields(false);
    f.extend(
        ensemble_stat_columns()
            .iter()
            .map(|n| field(n, DataType::Float64)),
    );
    Arc::new(Schema::new(f))
}

/// Schema of the collapse table: one row per (L, observable, axis).
pub fn collapse_schema() -> SchemaRef {
    Arc::new(Schema::new(vec![
        field(hive::WIDTH, DataType::Float64),
        field(ecol::OBSERVABLE, DataType::Utf8),
        field(ecol::AXIS, DataType::Utf8),
        field(ecol::CURVES, DataType::UInt32),
        field(ecol::X_LO, DataType::Float64),
        field(ecol::X_HI, DataType::Float64),
        field(ecol::SPREAD, DataType::Float64),
        field(ecol::MEAN_ERR, DataType::Float64),
    ]))
}

fn tap_grain(extra: &[&str]) -> SchemaRef {
    let mut fields = vec![
        field(col::TAP, DataType::UInt32),
        field(col::GRAIN, DataType::UInt32),
    ];
    fields.extend(f64_fields(extra));
    Arc::new(Schema::new(fields))
}

/// Schema of surface.parquet: tap, grain, depth.
pub fn surface_schema() -> SchemaRef {
    tap_grain(&[dcol::DEPTH])
}
/// Schema of profile.parquet: tap, x, z_s.
pub fn profile_schema() -> SchemaRef {
    let mut fields = vec![field(col::TAP, DataType::UInt32)];
    fields.extend(f64_fields(&[dcol::XS, dcol::SURFACE_Z]));
    Arc::new(Schema::new(fields))
}
/// Schema of a layer file: tap, grain (members only).
pub fn layer_schema() -> SchemaRef {
    tap_grain(&[])
}
/// Schema of a voronoi file: tap, grain, area, phi_local (layer grains).
pub fn voronoi_schema() -> SchemaRef {
    tap_grain(&[dcol::AREA, dcol::PHI_LOCAL])
}
/// Schema of stress.parquet: tap, grain, the 9 components.
pub fn stress_schema() -> SchemaRef {
    let names: Vec<&str> = dcol::SIGMA.iter().flatten().copied().collect();
    tap_grain(&names)
}
/// Schema of an observables file: one row per configuration.
pub fn observables_schema() -> SchemaRef {
    let mut fields = vec![
        field(col::TAP, DataType::UInt32),
        field(dcol::N_A, DataType::UInt32),
    ];
    let [s0, _, s2] = dcol::SIGMA;
    let [s20, _, s22] = [s2[0], s2[1], s2[2]];
    fields.extend(f64_fields(&[
        dcol::PHI_CONF,
        dcol::PHI_CONF_AREA,
        dcol::TR_SIGMA,
        s0[0],
        dcol::SIGMA[1][1],
        s22,
        s0[2],
        s20,
        dcol::Z_CM,
        dcol::ROUGHNESS,
        dcol::COORDINATION,
    ]));
    Arc::new(Schema::new(fields))
}

/// A column of a table being built.
#[derive(Debug, Clone, PartialEq)]
pub enum ColumnData {
    /// UInt32 values.
    U32(Vec<u32>),
    /// Float64 values.
    F64(Vec<f64>),
    /// UTF-8 strings.
    Str(Vec<String>),
}

/// A batch of `schema` from columns given in its field order (types must match).
pub fn batch_from(schema: SchemaRef, columns: Vec<ColumnData>) -> crate::Result<RecordBatch> {
    let arrays: Vec<ArrayRef> = columns
        .into_iter()
        .map(|c| -> ArrayRef {
            match c {
                ColumnData::U32(v) => Arc::new(PrimitiveArray::<UInt32Type>::from(v)),
                ColumnData::F64(v) => Arc::new(PrimitiveArray::<Float64Type>::from(v)),
                ColumnData::Str(v) => Arc::new(arrow::array::StringArray::from(v)),
            }
        })
        .collect();
    RecordBatch::try_new(schema, arrays).map_err(|e| crate::Error::Format {
        path: std::path::PathBuf::from("<batch>"),
        what: format!("columns do not match the schema: {e}"),
    })
}
