//! The Parquet table reader: random bytes, valid files of every schema with their bytes mutated, and the
//! flipped bytes that once made it panic.

use std::path::{Path, PathBuf};
use std::sync::{Arc, OnceLock};

use arrow::array::{ArrayRef, BooleanArray, Float64Array, Int64Array, StringArray, UInt32Array, UInt64Array};
use arrow::datatypes::{DataType, SchemaRef};
use arrow::record_batch::RecordBatch;
use proptest::prelude::*;
use proptest::test_runner::TestCaseError;
use tapas::io::parquet::{merge_parts, write_table};
use tapas::io::schema;
use tapas::io::table::Table;

use crate::{Tally, fuzz};

// ---------------------------------------------------------------------------------------------------------
// Parquet files

/// Every table schema of the data contract, by name.
fn schemas() -> Vec<(&'static str, SchemaRef)> {
    vec![
        ("taps", schema::taps_schema()),
        ("configs", schema::configs_schema()),
        ("contacts", schema::contacts_schema()),
        ("surface", schema::surface_schema()),
        ("profile", schema::profile_schema()),
        ("layer", schema::layer_schema()),
        ("voronoi", schema::voronoi_schema()),
        ("stress", schema::stress_schema()),
        ("observables", schema::observables_schema()),
        ("realizations", schema::realizations_schema()),
        ("ensemble", schema::ensemble_schema()),
        ("collapse", schema::collapse_schema()),
    ]
}

/// A valid small table of `schema`: `rows` rows, every column filled by its type.
fn sample_batch(schema: &SchemaRef, rows: usize) -> RecordBatch {
    let columns: Vec<ArrayRef> = schema
        .fields()
        .iter()
        .enumerate()
        .map(|(c, f)| -> ArrayRef {
            let r = 0..rows;
            match f.data_type() {
                DataType::UInt32 => Arc::new(UInt32Array::from_iter_values(r.map(|k| (k / 7) as u32))),
                DataType::UInt64 => Arc::new(UInt64Array::from_iter_values(r.map(|k| (k * 1009) as u64))),
                DataType::Int64 => Arc::new(Int64Array::from_iter_values(r.map(|k| k as i64 - 5))),
                DataType::Float64 => Arc::new(Float64Array::from_iter_values(
                    r.map(|k| (k as f64 * 0.37 + c as f64).sin() * 10.0),
                )),
                DataType::Boolean => Arc::new(BooleanArray::from_iter(r.map(|k| Some(k % 3 == 0)))),
                DataType::Utf8 => Arc::new(StringArray::from_iter_values(r.map(|k| format!("s{k}")))),
                other => panic!("no sample for {other}"),
            }
        })
        .collect();
    RecordBatch::try_new(schema.clone(), columns).unwrap()
}

pub fn scratch() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let d = std::env::temp_dir().join(format!("tapas-fuzz-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    })
}

/// A valid file: name, schema, bytes, [`digest`] of its table.
type ValidFile = (String, SchemaRef, Vec<u8>, Vec<u64>);

/// Two valid files per schema, written by the crate's own writer (ZSTD, metadata): 40 rows in one row
/// group, and the same merged into row groups of 16 rows.
fn valid_files() -> &'static [ValidFile] {
    static FILES: OnceLock<Vec<ValidFile>> = OnceLock::new();
    FILES.get_or_init(|| {
        let mut out = Vec::new();
        for (name, s) in schemas() {
            let one = scratch().join(format!("valid-{name}.parquet"));
            let meta = [("tapas.run".to_string(), "{\"fuzz\":true}".to_string())];
            write_table(&one, s.clone(), &meta, &[sample_batch(&s, 40)]).unwrap();
            let three = scratch().join(format!("valid-{name}-groups.parquet"));
            assert_eq!(
                merge_parts(std::slice::from_ref(&one), &three, s.clone(), &meta, 16).unwrap(),
                40
            );
            for (label, path) in [(name.to_string(), one), (format!("{name}-groups"), three)] {
                let t = Table::read(&path, &s).unwrap();
                assert_eq!(t.len(), 40, "{label}");
                out.push((label, s.clone(), std::fs::read(&path).unwrap(), digest(&t, &s)));
            }
        }
        out
    })
}

/// Reads `bytes` as a table of `schema` from a file `name` in the scratch directory and checks the
/// outcome: no panic, no hang, an error names the file, a table read is one the reader promises (its
/// [`digest`] is returned).
fn check_read(
    name: &str,
    bytes: &[u8],
    schema: &SchemaRef,
    tally: &Tally,
) -> Result<Option<Vec<u64>>, TestCaseError> {
    let path = scratch().join(name);
    std::fs::write(&path, bytes).unwrap();
    let r = match std::panic::catch_unwind(|| Table::read(&path, schema)) {
        Ok(r) => r,
        Err(p) => {
            let msg = p
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| p.downcast_ref::<String>().cloned())
                .unwrap_or_default();
            // The reader turns decoder panics into errors naming the file: any panic is a failure.
            prop_assert!(false, "Table::read panicked: {msg}");
            return Ok(None);
        }
    };
    match r {
        Err(e) => {
            let s = e.to_string();
            prop_assert!(
                s.contains(&*path.to_string_lossy()),
                "error does not name the file: {s}"
            );
            let what = s
                .split(": ")
                .nth(1)
                .unwrap_or("")
                .chars()
                .take(40)
                .collect::<String>();
            tally.add(&format!("error: {what}"));
            Ok(None)
        }
        Ok(t) => {
            tally.add("read Ok");
            for f in schema.fields() {
                match f.data_type() {
                    DataType::Float64 => {
                        let v = t.f64(f.name()).map_err(|e| TestCaseError::fail(e.to_string()))?;
                        prop_assert!(
                            v.iter().all(|x| x.is_finite()),
                            "non-finite `{}` accepted",
                            f.name()
                        );
                    }
                    DataType::UInt32 => {
                        t.u32(f.name()).map_err(|e| TestCaseError::fail(e.to_string()))?;
                    }
                    DataType::Int64 => {
                        t.i64(f.name()).map_err(|e| TestCaseError::fail(e.to_string()))?;
                    }
                    _ => {}
                }
            }
            Ok(Some(digest(&t, schema)))
        }
    }
}

/// The row count and every value (bits) of the numeric and boolean columns of `t`.
fn digest(t: &Table, schema: &SchemaRef) -> Vec<u64> {
    let mut out = vec![t.len() as u64];
    for f in schema.fields() {
        let n = f.name();
        match f.data_type() {
            DataType::Float64 => out.extend(t.f64(n).unwrap().iter().map(|v| v.to_bits())),
            DataType::UInt32 => out.extend(t.u32(n).unwrap().iter().map(|&v| u64::from(v))),
            DataType::Int64 => out.extend(t.i64(n).unwrap().iter().map(|&v| v as u64)),
            DataType::Boolean => out.extend(t.bools(n).unwrap().into_iter().map(u64::from)),
            _ => {}
        }
    }
    out
}

/// One mutation of a file's bytes.
#[derive(Debug, Clone)]
enum Mutation {
    /// XOR the byte at (position mod len) with a non-zero mask.
    Flip(usize, u8),
    /// The same, in the last 256 bytes (the footer: Thrift metadata, its length, the magic).
    FlipFooter(usize, u8),
    /// Keep the first (n mod len) bytes.
    Truncate(usize),
    /// Insert bytes at (position mod len).
    Insert(usize, Vec<u8>),
    /// Overwrite bytes from (position mod len).
    Overwrite(usize, Vec<u8>),
    /// Remove (n mod 64) bytes at (position mod len).
    Delete(usize, usize),
}

impl Mutation {
    /// The kind of mutation, as a tally label.
    fn kind(&self) -> &'static str {
        match self {
            Mutation::Flip(..) => "mutation: flip",
            Mutation::FlipFooter(..) => "mutation: flip in the footer",
            Mutation::Truncate(..) => "mutation: truncate",
            Mutation::Insert(..) => "mutation: insert",
            Mutation::Overwrite(..) => "mutation: overwrite",
            Mutation::Delete(..) => "mutation: delete",
        }
    }
}

fn mutation() -> impl Strategy<Value = Mutation> {
    let mask = 1..=255u8;
    let bytes = prop::collection::vec(any::<u8>(), 1..16);
    prop_oneof![
        3 => (any::<usize>(), mask.clone()).prop_map(|(p, m)| Mutation::Flip(p, m)),
        3 => (any::<usize>(), mask).prop_map(|(p, m)| Mutation::FlipFooter(p, m)),
        1 => any::<usize>().prop_map(Mutation::Truncate),
        1 => (any::<usize>(), bytes.clone()).prop_map(|(p, b)| Mutation::Insert(p, b)),
        2 => (any::<usize>(), bytes).prop_map(|(p, b)| Mutation::Overwrite(p, b)),
        1 => (any::<usize>(), any::<usize>()).prop_map(|(p, n)| Mutation::Delete(p, n)),
    ]
}

fn mutate(bytes: &mut Vec<u8>, m: &Mutation) {
    let len = bytes.len().max(1);
    match m {
        Mutation::Flip(p, x) => {
            if !bytes.is_empty() {
                bytes[p % len] ^= x;
            }
        }
        Mutation::FlipFooter(p, x) => {
            if !bytes.is_empty() {
                let tail = len.min(256);
                bytes[len - tail + p % tail] ^= x;
            }
        }
        Mutation::Truncate(n) => bytes.truncate(n % len),
        Mutation::Insert(p, b) => {
            let at = p % (bytes.len() + 1);
            bytes.splice(at..at, b.iter().copied());
        }
        Mutation::Overwrite(p, b) => {
            let at = p % len;
            for (k, v) in b.iter().enumerate() {
                if let Some(slot) = bytes.get_mut(at + k) {
                    *slot = *v;
                }
            }
        }
        Mutation::Delete(p, n) => {
            let at = p % len;
            let end = (at + n % 64).min(bytes.len());
            if at < end {
                bytes.drain(at..end);
            }
        }
    }
}

/// Random bytes, bare or between the Parquet magic with a random footer length: an error naming the
/// file, for every schema.
#[test]
fn table_reader_rejects_random_bytes() {
    let input = (
        any::<usize>(),
        prop::collection::vec(any::<u8>(), 0..600),
        0..3u8,
        prop_oneof![Just(None), any::<u32>().prop_map(Some)],
    );
    let ran = fuzz(
        "random-bytes",
        2048,
        input,
        |(k, body, framing, footer_len), tally| {
            let all = schemas();
            let (name, s) = &all[k % all.len()];
            tally.add(&format!("schema: {name}"));
            tally.add(
                [
                    "input: bare",
                    "input: after the magic",
                    "input: framed as Parquet",
                ][framing as usize],
            );
            let mut bytes = Vec::new();
            if framing > 0 {
                bytes.extend_from_slice(b"PAR1");
            }
            bytes.extend_from_slice(&body);
            if framing > 1 {
                let n = footer_len.unwrap_or(body.len() as u32);
                bytes.extend_from_slice(&n.to_le_bytes());
                bytes.extend_from_slice(b"PAR1");
            }
            let read = check_read(&format!("random-{name}.parquet"), &bytes, s, tally)?;
            prop_assert!(read.is_none(), "random bytes read as a table");
            Ok(())
        },
    );
    // Every case is an error (a table read fails the case above); every schema and framing was drawn.
    ran.assert_per_call("error: ", 1);
    ran.assert_kinds("schema: ", schemas().len());
    ran.assert_each_ran(&[
        "input: bare",
        "input: after the magic",
        "input: framed as Parquet",
    ]);
}

/// A valid file of each schema with 1–4 random byte flips (half of them in the footer), truncations,
/// insertions, overwrites or deletions: Ok (a table the reader promises) or an error naming the file;
/// the unmodified bytes read back whole.
#[test]
fn table_reader_survives_mutated_files() {
    let input = (any::<usize>(), prop::collection::vec(mutation(), 1..5));
    let ran = fuzz("mutated-files", 6144, input, |(k, mutations), tally| {
        let files = valid_files();
        let (name, s, valid, digest) = &files[k % files.len()];
        tally.add(&format!("file: {name}"));
        let mut bytes = valid.clone();
        for m in &mutations {
            tally.add(m.kind());
            mutate(&mut bytes, m);
        }
        let read = check_read(&format!("mutated-{name}.parquet"), &bytes, s, tally)?;
        if bytes == *valid {
            tally.add("input: bytes unchanged (the mutations cancel)");
            prop_assert_eq!(read.as_ref(), Some(digest));
        } else if let Some(d) = read {
            tally.add(if d == *digest {
                "  of which: the same values"
            } else {
                "  of which: other values (corruption not detected: no page checksums)"
            });
        }
        Ok(())
    });
    // One outcome per case, both outcomes reached, every file and every kind of mutation drawn.
    assert_eq!(
        ran.count("error: ") + ran.count("read Ok"),
        ran.calls,
        "{:?}",
        ran.counts
    );
    ran.assert_kinds("file: ", valid_files().len());
    ran.assert_each_ran(&[
        "error: ",
        "read Ok",
        "input: bytes unchanged",
        "mutation: flip",
        "mutation: flip in the footer",
        "mutation: truncate",
        "mutation: insert",
        "mutation: overwrite",
        "mutation: delete",
    ]);
}

/// Flips one byte of file `k mod 24` of [`valid_files`] (the input proptest shrank a panic to, kept in
/// proptest-regressions/fuzz-mutated-files.txt) and asserts that reading it is an error naming the file.
fn assert_flip_is_an_error(k: usize, position: usize, mask: u8) {
    let files = valid_files();
    let (name, s, valid, _) = &files[k % files.len()];
    assert_flip_of(name, s, valid, position, mask);
}

/// The ensemble table as it was when the regressions were found (before its stationarity columns), its
/// one-group valid file as [`valid_files`] writes it.
fn legacy_ensemble_file() -> (SchemaRef, Vec<u8>) {
    let added: Vec<String> = schema::ensemble_stationarity_columns()
        .into_iter()
        .chain([schema::campaign_col::STATIONARY.to_string()])
        .collect();
    let fields: Vec<arrow::datatypes::Field> = schema::ensemble_schema()
        .fields()
        .iter()
        .filter(|f| !added.contains(f.name()))
        .map(|f| f.as_ref().clone())
        .collect();
    let s: SchemaRef = Arc::new(arrow::datatypes::Schema::new(fields));
    let path = scratch().join("valid-legacy-ensemble.parquet");
    let meta = [("tapas.run".to_string(), "{\"fuzz\":true}".to_string())];
    write_table(&path, s.clone(), &meta, &[sample_batch(&s, 40)]).unwrap();
    (s, std::fs::read(&path).unwrap())
}

fn assert_flip_of(name: &str, s: &SchemaRef, valid: &[u8], position: usize, mask: u8) {
    let mut bytes = valid.to_vec();
    let at = position % bytes.len();
    bytes[at] ^= mask;
    let path = scratch().join(format!("flip-{name}-{at}.parquet"));
    std::fs::write(&path, &bytes).unwrap();
    match std::panic::catch_unwind(|| Table::read(&path, s).map(|t| t.len())) {
        Err(_) => panic!(
            "Table::read panicked on {name} ({} bytes) with byte {at} ^ {mask}",
            bytes.len()
        ),
        Ok(r) => {
            let e = r.expect_err("a corrupt file read as a table");
            assert!(e.to_string().contains(&*path.to_string_lossy()), "{e}");
        }
    }
}

#[test]
fn table_reader_returns_an_error_for_a_flipped_dictionary_offset() {
    // Found on file 20 of the list, the ensemble table of its day.
    let (s, valid) = legacy_ensemble_file();
    assert_flip_of("ensemble", &s, &valid, 14605333421286979387, 130);
}

#[test]
fn table_reader_returns_an_error_for_a_flipped_chunk_offset() {
    assert_flip_is_an_error(12648581684300694163, 5133695655845560067, 187);
}
