//! The data contract in one place: every column name, Arrow schema and file name of the tables tapas
//! writes, and the checks of a file's schema. Writers and readers use these names only.
//! Units: lengths in grain diameters d, times in sqrt(d/g), energies in m g d.
//!
//! - `run_tables`: the tables of a run (taps, configs, contacts), columns [`run_col`], wall codes [`wall`];
//! - `stage_tables`: the per-run analysis tables (surface, profile, layer, voronoi, stress, observables),
//!   columns [`stage_col`];
//! - `campaign_tables`: the campaign-level tables (realizations, ensemble, collapse), columns
//!   [`campaign_col`]; the hive keys of a campaign tree are [`hive`];
//! - `metadata`: the keys of every file's key–value metadata.

mod campaign_tables;
pub mod metadata;
mod run_tables;
mod stage_tables;

pub use campaign_tables::*;
pub use run_tables::*;
pub use stage_tables::*;

use std::path::Path;
use std::sync::Arc;

use arrow::array::{ArrayRef, PrimitiveArray};
use arrow::datatypes::{DataType, Field, Float64Type, Schema, SchemaRef, UInt32Type};
use arrow::record_batch::RecordBatch;

use super::format_error;

/// The columns of a table, in schema order.
pub type Columns = Vec<ColumnData>;

/// Version of the data contract (column names, types and meanings); stored in every file's metadata.
pub const SCHEMA_VERSION: &str = "1";

/// File name of the per-tap summary table.
pub const TAPS_FILE: &str = "taps.parquet";

/// File name of the grain-position table.
pub const CONFIGS_FILE: &str = "configs.parquet";

/// File name of the contact table.
pub const CONTACTS_FILE: &str = "contacts.parquet";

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

/// Campaign-level relaxation after each change of Γ (one row per L, h, Γ) for layer `name`.
pub fn relaxation_file(name: &str) -> String {
    format!("relaxation_{name}.parquet")
}

/// Campaign-level collapse metrics of the h-curves on the Γ and ε axes for layer `name`.
pub fn collapse_file(name: &str) -> String {
    format!("collapse_{name}.parquet")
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

pub(super) fn field(name: &str, data_type: DataType) -> Field {
    Field::new(name, data_type, false)
}

pub(super) fn f64_fields(names: &[&str]) -> impl Iterator<Item = Field> {
    names.iter().map(|n| field(n, DataType::Float64))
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
            assert_eq!(s.field(0).name(), run_col::TAP);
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
        fields[2] = Arc::new(Field::new(run_col::X, DataType::Float32, false));
        let e = check_schema(p, &Schema::new(fields.clone()), &want).unwrap_err();
        assert!(e.to_string().contains("column `x` has type Float32"), "{e}");
        fields[2] = Arc::new(Field::new(run_col::X, DataType::Float64, false));
        fields.push(Arc::new(Field::new("w", DataType::Float64, false)));
        let e = check_schema(p, &Schema::new(fields), &want).unwrap_err();
        assert!(e.to_string().contains("unexpected column `w`"), "{e}");
    }
}
