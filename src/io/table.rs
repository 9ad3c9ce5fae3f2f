//! Whole-file reading of run tables into typed columns, with the schema checked at the door and every
//! value checked finite, so a bad file fails with its name, column and row before any stage runs.

use std::path::{Path, PathBuf};

use arrow::array::{Array, BooleanArray, Float64Array, Int64Array, RecordBatch, UInt32Array, UInt64Array};
use arrow::compute::concat_batches;
use arrow::datatypes::SchemaRef;

use super::parquet::read_batches;
use crate::error::{Error, Result};

/// A table read from one file: one batch holding every row.
#[derive(Debug, Clone)]
pub struct Table {
    path: PathBuf,
    batch: RecordBatch,
}

impl Table {
    /// Reads `path`, checking its schema against `schema` and every float for finiteness.
    pub fn read(path: &Path, schema: &SchemaRef) -> Result<Table> {
        if !path.is_file() {
            return Err(Error::Format {
                path: path.to_path_buf(),
                what: "file not found".into(),
            });
        }
        let batches = read_batches(path, schema)?;
        let batch = concat_batches(schema, &batches).map_err(|e| Error::Format {
            path: path.to_path_buf(),
            what: e.to_string(),
        })?;
        let t = Table {
            path: path.to_path_buf(),
            batch,
        };
        for f in schema.fields() {
            let column = t
                .batch
                .column_by_name(f.name())
                .and_then(|c| c.as_any().downcast_ref::<Float64Array>());
            if let Some((a, row)) =
                column.and_then(|a| a.values().iter().position(|v| !v.is_finite()).map(|r| (a, r)))
            {
                let what = format!(
                    "row {row}: column `{}` is {} (must be finite)",
                    f.name(),
                    a.value(row)
                );
                return Err(t.error(&what));
            }
        }
        Ok(t)
    }

    /// Rows.
    pub fn len(&self) -> usize {
        self.batch.num_rows()
    }
    /// Whether the table has no rows.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// The file it was read from.
    pub fn path(&self) -> &Path {
        &self.path
    }
    /// An error about this file.
    pub fn error(&self, what: &str) -> Error {
        Error::Format {
            path: self.path.clone(),
            what: what.to_string(),
        }
    }

    fn column<T: 'static>(&self, name: &str) -> Result<&T> {
        self.batch
            .column_by_name(name)
            .and_then(|c| c.as_any().downcast_ref::<T>())
            .ok_or_else(|| self.error(&format!("column `{name}` missing or of another type")))
    }
    /// A Float64 column.
    pub fn f64(&self, name: &str) -> Result<&[f64]> {
        Ok(self.column::<Float64Array>(name)?.values())
    }
    /// A UInt32 column.
    pub fn u32(&self, name: &str) -> Result<&[u32]> {
        Ok(self.column::<UInt32Array>(name)?.values())
    }
    /// A UInt64 column.
    pub fn u64(&self, name: &str) -> Result<&[u64]> {
        Ok(self.column::<UInt64Array>(name)?.values())
    }
    /// A Boolean column (copied out of its bitmap).
    pub fn bools(&self, name: &str) -> Result<Vec<bool>> {
        Ok(self.column::<BooleanArray>(name)?.values().iter().collect())
    }
    /// An Int64 column.
    pub fn i64(&self, name: &str) -> Result<&[i64]> {
        Ok(self.column::<Int64Array>(name)?.values())
    }

    /// Row ranges of consecutive equal values of the UInt32 column `name` (e.g. one range per tap), which
    /// must be ascending; the error names the first row out of order.
    pub fn groups(&self, name: &str) -> Result<Vec<(u32, std::ops::Range<usize>)>> {
        let keys = self.u32(name)?;
        let mut out: Vec<(u32, std::ops::Range<usize>)> = Vec::new();
        for (row, &k) in keys.iter().enumerate() {
            match out.last_mut() {
                Some((last, r)) if *last == k => r.end = row + 1,
                Some((last, _)) if *last > k => {
                    return Err(self.error(&format!(
                        "row {row}: column `{name}` = {k} after {last} (must ascend)"
                    )));
                }
                _ => out.push((k, row..row + 1)),
            }
        }
        Ok(out)
    }
}
