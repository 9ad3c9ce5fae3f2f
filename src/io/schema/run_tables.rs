//! The tables of one run: taps (one row per tap), configs (grain positions per stored tap), contacts
//! (one row per contact per stored tap), their columns, rows and batch builders.

use std::sync::Arc;

use arrow::array::{ArrayRef, ArrowPrimitiveType, BooleanArray, PrimitiveArray};
use arrow::datatypes::{DataType, Float64Type, Int64Type, Schema, SchemaRef, UInt32Type, UInt64Type};
use arrow::record_batch::RecordBatch;

use super::{f64_fields, field};

/// Column names of all tables.
pub mod run_col {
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

/// Wall codes used in column [`run_col::J`] of the contact table.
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

/// Schema of the taps table (all fields non-nullable).
pub fn taps_schema() -> SchemaRef {
    let mut fields = vec![
        field(run_col::TAP, DataType::UInt32),
        field(run_col::GAMMA_INDEX, DataType::UInt32),
        field(run_col::TAP_IN_GAMMA, DataType::UInt32),
    ];
    fields.extend(f64_fields(&[run_col::GAMMA, run_col::AMPLITUDE, run_col::OMEGA]));
    fields.push(field(run_col::CYCLE_STEPS, DataType::UInt64));
    fields.push(field(run_col::SETTLE_STEPS, DataType::UInt64));
    fields.push(field(run_col::STATIC_STEPS, DataType::UInt64));
    fields.push(field(run_col::REACHED_STATIC, DataType::Boolean));
    fields.push(field(run_col::ROTATION_SETTLED, DataType::Boolean));
    fields.extend(f64_fields(&[
        run_col::KE_TRANS,
        run_col::KE_ROT,
        run_col::ZCM_REST,
        run_col::ZCM_MAX,
        run_col::Z_BASE_MAX,
    ]));
    Arc::new(Schema::new(fields))
}

/// Schema of the configs table: one row per grain and stored tap.
pub fn configs_schema() -> SchemaRef {
    let mut fields = vec![
        field(run_col::TAP, DataType::UInt32),
        field(run_col::GRAIN, DataType::UInt32),
    ];
    fields.extend(f64_fields(&[run_col::X, run_col::Y, run_col::Z]));
    Arc::new(Schema::new(fields))
}

/// Schema of the contacts table: one row per contact and stored tap.
pub fn contacts_schema() -> SchemaRef {
    let mut fields = vec![
        field(run_col::TAP, DataType::UInt32),
        field(run_col::I, DataType::UInt32),
        field(run_col::J, DataType::Int64),
    ];
    fields.extend(f64_fields(&[
        run_col::PX,
        run_col::PY,
        run_col::PZ,
        run_col::FNX,
        run_col::FNY,
        run_col::FNZ,
        run_col::FTX,
        run_col::FTY,
        run_col::FTZ,
        run_col::OVERLAP,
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
