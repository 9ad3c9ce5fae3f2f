//! Atomic Parquet files: ZSTD, key–value metadata, written to `<path>.tmp` and renamed on finish;
//! merging of many small part files into one; reading of small files.

use std::collections::VecDeque;
use std::fs::File;
use std::path::{Path, PathBuf};

use ::parquet::arrow::ArrowWriter;
use ::parquet::arrow::arrow_reader::{ParquetRecordBatchReader, ParquetRecordBatchReaderBuilder};
use ::parquet::basic::{Compression, ZstdLevel};
use ::parquet::errors::ParquetError;
use ::parquet::file::metadata::KeyValue;
use ::parquet::file::properties::{DEFAULT_MAX_ROW_GROUP_ROW_COUNT, WriterProperties};
use arrow::compute::concat_batches;
use arrow::datatypes::SchemaRef;
use arrow::error::ArrowError;
use arrow::record_batch::RecordBatch;

use super::format_error;
use super::schema::{SCHEMA_VERSION, check_schema, metadata};
use crate::{Error, Result};

/// Metadata key of the Arrow schema that the Parquet writer embeds; hidden by [`read_metadata`].
const ARROW_SCHEMA_KEY: &str = "ARROW:schema";
/// ZSTD level of every file (the level is not stored in the file).
const ZSTD_LEVEL: i32 = 3;
/// Upper bound of the batch size when reading parts.
const READ_BATCH_ROWS: usize = 65_536;

fn parquet_error(path: &Path, e: ParquetError) -> Error {
    match e {
        ParquetError::External(inner) => match inner.downcast::<std::io::Error>() {
            Ok(io) => Error::io(path, *io),
            Err(other) => format_error(path, other.to_string()),
        },
        other => format_error(path, other.to_string()),
    }
}

fn arrow_error(path: &Path, e: ArrowError) -> Error {
    match e {
        ArrowError::IoError(_, io) => Error::io(path, io),
        other => format_error(path, other.to_string()),
    }
}

use super::run_dir::tmp_path;

/// The writer's properties: ZSTD, the reserved metadata keys first, then the caller's (minus any
/// reserved key), and at most `max_rows` rows per row group.
fn writer_properties(
    path: &Path,
    metadata: &[(String, String)],
    max_rows: usize,
) -> Result<WriterProperties> {
    let level = ZstdLevel::try_new(ZSTD_LEVEL).map_err(|e| parquet_error(path, e))?;
    let reserved = [metadata::VERSION, metadata::SCHEMA_VERSION, ARROW_SCHEMA_KEY];
    let mut kv = vec![
        KeyValue::new(metadata::VERSION.into(), env!("CARGO_PKG_VERSION").to_string()),
        KeyValue::new(metadata::SCHEMA_VERSION.into(), SCHEMA_VERSION.to_string()),
    ];
    kv.extend(
        metadata
            .iter()
            .filter(|(k, _)| !reserved.contains(&k.as_str()))
            .map(|(k, v)| KeyValue::new(k.clone(), v.clone())),
    );
    Ok(WriterProperties::builder()
        .set_compression(Compression::ZSTD(level))
        .set_key_value_metadata(Some(kv))
        .set_max_row_group_row_count(Some(max_rows.max(1)))
        .build())
}

/// Writes one Parquet file atomically: data goes to `<path>.tmp`, and [`TableWriter::finish`] syncs
/// it and renames it to `<path>`. A writer dropped before `finish` removes the tmp file, so `<path>`
/// either holds a complete file or is left as it was.
pub struct TableWriter {
    path: PathBuf,
    tmp: PathBuf,
    schema: SchemaRef,
    writer: Option<ArrowWriter<File>>,
    rows: u64,
    done: bool,
}

impl TableWriter {
    /// Starts `<path>.tmp` with `schema` and the key–value `metadata`, to which `tapas.version` and
    /// `tapas.schema_version` are always added (caller entries with those keys are dropped).
    pub fn create(path: &Path, schema: SchemaRef, metadata: &[(String, String)]) -> Result<Self> {
        Self::open(path, schema, metadata, DEFAULT_MAX_ROW_GROUP_ROW_COUNT)
    }

    fn open(path: &Path, schema: SchemaRef, metadata: &[(String, String)], max_rows: usize) -> Result<Self> {
        let tmp = tmp_path(path);
        let props = writer_properties(path, metadata, max_rows)?;
        let file = File::create(&tmp).map_err(|e| Error::io(&tmp, e))?;
        // Built before the ArrowWriter so that an error below still removes the tmp file.
        let mut this = TableWriter {
            path: path.to_path_buf(),
            tmp,
            schema: schema.clone(),
            writer: None,
            rows: 0,
            done: false,
        };
        let writer = ArrowWriter::try_new(file, schema, Some(props));
        this.writer = Some(writer.map_err(|e| parquet_error(&this.tmp, e))?);
        Ok(this)
    }

    /// The final path of the file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Rows written so far.
    pub fn rows(&self) -> u64 {
        self.rows
    }

    /// Appends a batch; its columns must match the writer's schema (checked by name and type).
    pub fn write(&mut self, batch: &RecordBatch) -> Result<()> {
        check_schema(&self.path, batch.schema_ref(), &self.schema)?;
        let writer = self.writer.as_mut().ok_or_else(|| closed(&self.path))?;
        writer.write(batch).map_err(|e| parquet_error(&self.tmp, e))?;
        self.rows += batch.num_rows() as u64;
        Ok(())
    }

    /// Writes the footer, syncs the file, renames it to its final path and syncs the directory.
    pub fn finish(mut self) -> Result<()> {
        let writer = self.writer.take().ok_or_else(|| closed(&self.path))?;
        let file = writer.into_inner().map_err(|e| parquet_error(&self.tmp, e))?;
        file.sync_all().map_err(|e| Error::io(&self.tmp, e))?;
        drop(file);
        std::fs::rename(&self.tmp, &self.path).map_err(|e| Error::io(&self.path, e))?;
        self.done = true;
        sync_parent(&self.path)
    }
}

fn closed(path: &Path) -> Error {
    format_error(path, "writer already closed after an error")
}

/// Makes a rename durable: fsync of the directory holding `path` (Unix; a no-op elsewhere).
fn sync_parent(path: &Path) -> Result<()> {
    if !cfg!(unix) {
        return Ok(());
    }
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let handle = File::open(dir).map_err(|e| Error::io(dir, e))?;
    handle.sync_all().map_err(|e| Error::io(dir, e))
}

impl Drop for TableWriter {
    fn drop(&mut self) {
        if !self.done {
            drop(self.writer.take());
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

/// Writes `batches` to `path` atomically in one go (see [`TableWriter`]).
pub fn write_table(
    path: &Path,
    schema: SchemaRef,
    metadata: &[(String, String)],
    batches: &[RecordBatch],
) -> Result<()> {
    let mut writer = TableWriter::create(path, schema, metadata)?;
    for batch in batches {
        writer.write(batch)?;
    }
    writer.finish()
}

/// Opens `path` for reading after checking its schema against `expected`.
fn open_reader(path: &Path, expected: &SchemaRef, batch_rows: usize) -> Result<ParquetRecordBatchReader> {
    let file = File::open(path).map_err(|e| Error::io(path, e))?;
    let builder = ParquetRecordBatchReaderBuilder::try_new(file).map_err(|e| parquet_error(path, e))?;
    check_schema(path, builder.schema(), expected)?;
    builder
        .with_batch_size(batch_rows.clamp(1, READ_BATCH_ROWS))
        .build()
        .map_err(|e| parquet_error(path, e))
}

/// `batch` (read from `path`, schema already checked) with the columns in `schema`'s order and
/// `schema` itself as its schema.
fn conform(path: &Path, batch: RecordBatch, schema: &SchemaRef) -> Result<RecordBatch> {
    let columns = schema
        .fields()
        .iter()
        .map(|f| {
            let column = batch.column_by_name(f.name()).cloned();
            column.ok_or_else(|| format_error(path, format!("missing column `{}`", f.name())))
        })
        .collect::<Result<Vec<_>>>()?;
    RecordBatch::try_new(schema.clone(), columns).map_err(|e| arrow_error(path, e))
}

/// Batches waiting to fill a row group of the merged file.
struct GroupBuffer {
    batches: VecDeque<RecordBatch>,
    rows: usize,
}

impl GroupBuffer {
    fn push(&mut self, batch: RecordBatch) {
        self.rows += batch.num_rows();
        self.batches.push_back(batch);
    }

    /// Takes the first `n` buffered rows (zero-copy slices), or all of them if fewer.
    fn take(&mut self, n: usize) -> Vec<RecordBatch> {
        let mut out = Vec::new();
        let mut need = n.min(self.rows);
        self.rows -= need;
        while need > 0 {
            let Some(b) = self.batches.pop_front() else {
                break;
            };
            if b.num_rows() > need {
                self.batches.push_front(b.slice(need, b.num_rows() - need));
                out.push(b.slice(0, need));
                break;
            }
            need -= b.num_rows();
            out.push(b);
        }
        out
    }
}

/// Concatenates `batches` into one row group and writes it.
fn write_group(writer: &mut TableWriter, schema: &SchemaRef, batches: &[RecordBatch]) -> Result<()> {
    if batches.is_empty() {
        return Ok(());
    }
    let group = concat_batches(schema, batches).map_err(|e| arrow_error(&writer.tmp, e))?;
    writer.write(&group)
}

/// Streams the batches of the Parquet files `parts` (each checked against `schema`) into one file
/// `out`, written atomically, with row groups of `rows_per_group` rows (the last one holds the
/// rest). At most about one row group is held in memory. Returns the number of rows written.
pub fn merge_parts(
    parts: &[PathBuf],
    out: &Path,
    schema: SchemaRef,
    metadata: &[(String, String)],
    rows_per_group: usize,
) -> Result<u64> {
    if rows_per_group == 0 {
        return Err(Error::Parameter {
            name: "rows_per_group".into(),
            value: "0".into(),
            allowed: "at least 1".into(),
        });
    }
    let mut writer = TableWriter::open(out, schema.clone(), metadata, rows_per_group)?;
    let mut buffer = GroupBuffer {
        batches: VecDeque::new(),
        rows: 0,
    };
    for part in parts {
        for batch in open_reader(part, &schema, rows_per_group)? {
            let batch = batch.map_err(|e| arrow_error(part, e))?;
            buffer.push(conform(part, batch, &schema)?);
            while buffer.rows >= rows_per_group {
                write_group(&mut writer, &schema, &buffer.take(rows_per_group))?;
            }
        }
    }
    write_group(&mut writer, &schema, &buffer.take(rows_per_group))?;
    let rows = writer.rows();
    writer.finish()?;
    Ok(rows)
}

/// The key–value metadata of a Parquet file, without the embedded Arrow schema entry.
pub fn read_metadata(path: &Path) -> Result<Vec<(String, String)>> {
    decoding(path, || read_metadata_unguarded(path))
}

fn read_metadata_unguarded(path: &Path) -> Result<Vec<(String, String)>> {
    let file = File::open(path).map_err(|e| Error::io(path, e))?;
    let builder = ParquetRecordBatchReaderBuilder::try_new(file).map_err(|e| parquet_error(path, e))?;
    let kv = builder.metadata().file_metadata().key_value_metadata();
    Ok(kv
        .into_iter()
        .flatten()
        .filter(|e| e.key != ARROW_SCHEMA_KEY)
        .map(|e| (e.key.clone(), e.value.clone().unwrap_or_default()))
        .collect())
}

/// All batches of a (small) Parquet file, after checking its schema against `expected`; the batches
/// carry `expected` as their schema, columns in its order.
pub fn read_batches(path: &Path, expected: &SchemaRef) -> Result<Vec<RecordBatch>> {
    decoding(path, || {
        let reader = open_reader(path, expected, READ_BATCH_ROWS)?;
        reader
            .map(|b| conform(path, b.map_err(|e| arrow_error(path, e))?, expected))
            .collect()
    })
}

/// Runs `f`, turning a panic of the Parquet decoder into an error naming the file: parquet 60.2 panics
/// on some corrupt footers (e.g. a lost dictionary page offset) instead of returning an error.
fn decoding<T>(path: &Path, f: impl FnOnce() -> Result<T>) -> Result<T> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)).unwrap_or_else(|panic| {
        let what = panic
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| panic.downcast_ref::<&str>().copied())
            .unwrap_or("unknown");
        Err(Error::Format {
            path: path.to_path_buf(),
            what: format!("corrupt Parquet file (the decoder failed: {what})"),
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::TestDir;
    use crate::io::schema::*;
    use arrow::array::{Array, Float64Array, Int64Array, UInt32Array};
    use arrow::datatypes::{DataType, Field, Schema};
    use std::sync::Arc;

    fn meta() -> Vec<(String, String)> {
        vec![("run.seed".into(), "42".into())]
    }

    fn xyz(n: usize, offset: f64) -> Vec<[f64; 3]> {
        (0..n)
            .map(|k| {
                let k = k as f64 + offset;
                [k * 0.1, 1.0 / (k + 3.0), -k * 1e-7]
            })
            .collect()
    }

    fn round_trip(path: &Path, batch: &RecordBatch) -> Vec<RecordBatch> {
        write_table(path, batch.schema(), &meta(), std::slice::from_ref(batch)).unwrap();
        read_batches(path, &batch.schema()).unwrap()
    }

    fn f64_col(b: &RecordBatch, name: &str) -> Vec<f64> {
        let c = b.column_by_name(name).unwrap();
        c.as_any()
            .downcast_ref::<Float64Array>()
            .unwrap()
            .values()
            .to_vec()
    }

    fn row_group_sizes(path: &Path) -> Vec<i64> {
        let builder = ParquetRecordBatchReaderBuilder::try_new(File::open(path).unwrap()).unwrap();
        let groups = builder.metadata().row_groups();
        groups.iter().map(|g| g.num_rows()).collect()
    }

    #[test]
    fn taps_round_trip_is_exact() {
        let dir = TestDir::new("taps");
        let rows: Vec<TapRow> = (0..5u32)
            .map(|t| TapRow {
                tap: t,
                gamma_index: t / 2,
                tap_in_gamma: t % 2,
                gamma: 1.0 + 0.1 * t as f64,
                amplitude: 0.017 * t as f64,
                omega: std::f64::consts::PI * t as f64,
                cycle_steps: 1 << (33 + t),
                settle_steps: 12_345 + t as u64,
                static_steps: 12_000 + t as u64,
                reached_static: t % 2 == 0,
                rotation_settled: t % 3 == 0,
                ke_trans: 1e-12 * t as f64,
                ke_rot: f64::MIN_POSITIVE,
                zcm_rest: 10.0 / 3.0,
                zcm_max: 1e300,
                z_base_max: -0.0,
            })
            .collect();
        let batch = taps_batch(&rows);
        let back = round_trip(&dir.0.join(TAPS_FILE), &batch);
        assert_eq!(back, vec![batch]);
        assert_eq!(back[0].num_rows(), 5);
        assert_eq!(f64_col(&back[0], run_col::GAMMA)[3], 1.0 + 0.1 * 3.0);
        assert_eq!(f64_col(&back[0], run_col::ZCM_MAX)[4], 1e300);
    }

    #[test]
    fn configs_round_trip_is_exact() {
        let dir = TestDir::new("configs");
        let batch = configs_batch(9, &xyz(1000, 0.0));
        let back = round_trip(&dir.0.join(CONFIGS_FILE), &batch);
        assert_eq!(back, vec![batch]);
        assert_eq!(f64_col(&back[0], run_col::Y)[997], 1.0 / 1000.0);
    }

    #[test]
    fn contacts_round_trip_is_exact() {
        let dir = TestDir::new("contacts");
        let walls = [wall::BASE, wall::LEFT, wall::RIGHT, wall::FRONT, wall::BACK, 17];
        let rows: Vec<ContactRow> = walls
            .iter()
            .enumerate()
            .map(|(k, &j)| ContactRow {
                i: k as u32,
                j,
                point: [k as f64, 0.5, 2.25],
                normal: [0.0, 0.0, 1.5 * k as f64],
                tangential: [1e-9, -1e-9, 0.0],
                overlap: 1e-4 * (k + 1) as f64,
            })
            .collect();
        let batch = contacts_batch(3, &rows);
        let back = round_trip(&dir.0.join(CONTACTS_FILE), &batch);
        assert_eq!(back, vec![batch]);
        let j = back[0].column_by_name(run_col::J).unwrap();
        let j = j.as_any().downcast_ref::<Int64Array>().unwrap();
        assert_eq!(j.values().to_vec(), walls.to_vec());
        assert_eq!(f64_col(&back[0], run_col::FNZ)[4], 6.0);
    }

    #[test]
    fn metadata_holds_versions_and_caller_entries() {
        let dir = TestDir::new("meta");
        let path = dir.0.join(TAPS_FILE);
        let mut m = meta();
        m.push((metadata::SCHEMA_VERSION.into(), "999".into()));
        write_table(&path, taps_schema(), &m, &[]).unwrap();
        let kv = read_metadata(&path).unwrap();
        let get = |k: &str| kv.iter().find(|(key, _)| key == k).map(|(_, v)| v.as_str());
        assert_eq!(get(metadata::VERSION), Some(env!("CARGO_PKG_VERSION")));
        assert_eq!(get(metadata::SCHEMA_VERSION), Some(SCHEMA_VERSION));
        assert_eq!(get("run.seed"), Some("42"));
        assert_eq!(kv.len(), 3, "{kv:?}");
        assert!(read_batches(&path, &taps_schema()).unwrap().is_empty());
    }

    #[test]
    fn merge_of_five_parts_rechunks_row_groups() {
        let dir = TestDir::new("merge");
        let sizes = [30usize, 45, 5, 60, 10];
        let mut parts = Vec::new();
        let mut all = Vec::new();
        for (k, &n) in sizes.iter().enumerate() {
            let p = dir.0.join(format!("part-{k}.parquet"));
            let b = configs_batch(k as u32, &xyz(n, 100.0 * k as f64));
            write_table(&p, configs_schema(), &meta(), std::slice::from_ref(&b)).unwrap();
            parts.push(p);
            all.push(b);
        }
        let out = dir.0.join(CONFIGS_FILE);
        let rows = merge_parts(&parts, &out, configs_schema(), &meta(), 40).unwrap();
        assert_eq!(rows, 150);
        assert_eq!(row_group_sizes(&out), vec![40, 40, 40, 30]);
        let back = read_batches(&out, &configs_schema()).unwrap();
        let merged = concat_batches(&configs_schema(), &back).unwrap();
        assert_eq!(merged, concat_batches(&configs_schema(), &all).unwrap());
        let tap = merged.column(0).as_any().downcast_ref::<UInt32Array>().unwrap();
        assert_eq!((tap.value(0), tap.value(75), tap.value(149)), (0, 2, 4));
        assert_eq!(read_metadata(&out).unwrap().len(), 3);
        assert!(!tmp_path(&out).exists());
    }

    #[test]
    fn merge_uses_zstd() {
        let dir = TestDir::new("zstd");
        let p = dir.0.join("part.parquet");
        write_table(&p, configs_schema(), &[], &[configs_batch(1, &xyz(10, 0.0))]).unwrap();
        let builder = ParquetRecordBatchReaderBuilder::try_new(File::open(&p).unwrap()).unwrap();
        let column = builder.metadata().row_group(0).column(2).compression();
        assert!(matches!(column, Compression::ZSTD(_)), "{column:?}");
    }

    #[test]
    fn merge_rejects_a_part_with_a_wrong_column() {
        let dir = TestDir::new("wrong");
        let good = dir.0.join("part-0.parquet");
        write_table(&good, configs_schema(), &[], &[configs_batch(0, &xyz(4, 0.0))]).unwrap();
        let mut fields = configs_schema().fields().to_vec();
        fields[4] = Arc::new(Field::new(run_col::Z, DataType::Float32, false));
        let bad_schema = Arc::new(Schema::new(fields));
        let bad = dir.0.join("part-1.parquet");
        write_table(&bad, bad_schema, &[], &[]).unwrap();
        let out = dir.0.join(CONFIGS_FILE);
        let parts = [good, bad.clone()];
        let err = merge_parts(&parts, &out, configs_schema(), &[], 10).unwrap_err();
        let msg = err.to_string();
        assert!(
            msg.contains("column `z` has type Float32, expected Float64"),
            "{msg}"
        );
        assert!(msg.contains(&*bad.to_string_lossy()), "{msg}");
        assert!(!out.exists() && !tmp_path(&out).exists());
    }

    #[test]
    fn write_rejects_a_batch_with_another_schema() {
        let dir = TestDir::new("batch");
        let path = dir.0.join(TAPS_FILE);
        let mut w = TableWriter::create(&path, taps_schema(), &[]).unwrap();
        let err = w.write(&configs_batch(0, &xyz(2, 0.0))).unwrap_err();
        assert!(err.to_string().contains("missing column `gamma_index`"), "{err}");
    }

    #[test]
    fn unfinished_writer_leaves_no_file_and_keeps_the_old_one() {
        let dir = TestDir::new("unfinished");
        let path = dir.0.join(CONFIGS_FILE);
        let mut w = TableWriter::create(&path, configs_schema(), &meta()).unwrap();
        w.write(&configs_batch(0, &xyz(50, 0.0))).unwrap();
        assert!(tmp_path(&path).exists());
        drop(w);
        assert!(!path.exists() && !tmp_path(&path).exists());
        assert_eq!(std::fs::read_dir(&dir.0).unwrap().count(), 0);
        let old = configs_batch(1, &xyz(3, 0.0));
        write_table(&path, configs_schema(), &[], std::slice::from_ref(&old)).unwrap();
        let mut w = TableWriter::create(&path, configs_schema(), &[]).unwrap();
        w.write(&configs_batch(2, &xyz(8, 0.0))).unwrap();
        drop(w);
        assert_eq!(read_batches(&path, &configs_schema()).unwrap(), vec![old]);
        assert!(!tmp_path(&path).exists());
    }

    #[test]
    fn missing_directory_gives_an_error_naming_the_path() {
        let dir = TestDir::new("nodir");
        let path = dir.0.join("no/such/dir").join(TAPS_FILE);
        let err = TableWriter::create(&path, taps_schema(), &[]).err().unwrap();
        assert!(matches!(err, Error::Io { .. }));
        assert!(err.to_string().contains(&*path.to_string_lossy()), "{err}");
        let err = read_batches(&path, &taps_schema()).unwrap_err();
        assert!(err.to_string().contains(&*path.to_string_lossy()), "{err}");
        let err = read_metadata(&path).unwrap_err();
        assert!(err.to_string().contains(&*path.to_string_lossy()), "{err}");
    }

    #[test]
    fn not_a_parquet_file_is_a_format_error() {
        let dir = TestDir::new("garbage");
        let path = dir.0.join(TAPS_FILE);
        std::fs::write(&path, b"not parquet at all").unwrap();
        let err = read_batches(&path, &taps_schema()).unwrap_err();
        assert!(matches!(err, Error::Format { .. }), "{err}");
        assert!(err.to_string().contains(&*path.to_string_lossy()), "{err}");
    }

    #[test]
    fn zero_rows_per_group_is_a_parameter_error() {
        let dir = TestDir::new("zero");
        let out = dir.0.join(TAPS_FILE);
        let err = merge_parts(&[], &out, taps_schema(), &[], 0).unwrap_err();
        assert!(err.to_string().contains("rows_per_group"), "{err}");
        assert_eq!(merge_parts(&[], &out, taps_schema(), &[], 5).unwrap(), 0);
        assert!(row_group_sizes(&out).is_empty());
    }
}
