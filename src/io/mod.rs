//! The files of the data contract: the column names and Arrow schemas ([`schema`]), atomic Parquet
//! writing, merging and reading ([`parquet`]), the run directory and campaign tree ([`run_dir`]), the
//! tables a stage reads and writes in a run directory ([`stage_files`]) and the locks of their writers
//! ([`lock`]).

pub mod inspect;
pub mod lock;
pub mod parquet;
pub mod run_dir;
pub mod schema;
pub mod stage_files;
pub mod table;

pub use self::parquet::{TableWriter, merge_parts, read_batches, read_metadata, write_table};
pub use self::schema::{
    CONFIGS_FILE, CONTACTS_FILE, ContactRow, SCHEMA_VERSION, TAPS_FILE, TapRow, check_schema, configs_batch,
    configs_schema, contacts_batch, contacts_schema, taps_batch, taps_schema,
};

use std::path::Path;

use crate::Error;

/// A [`Error::Format`] on `path`.
pub(crate) fn format_error(path: &Path, what: impl Into<String>) -> Error {
    Error::Format {
        path: path.to_path_buf(),
        what: what.into(),
    }
}

/// A fresh, empty directory for one test; removed by [`TestDir`]'s drop.
#[cfg(test)]
pub(crate) struct TestDir(pub std::path::PathBuf);

#[cfg(test)]
impl TestDir {
    pub(crate) fn new(name: &str) -> Self {
        let dir = std::env::temp_dir().join(format!("tapas-io-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        TestDir(dir)
    }
}

#[cfg(test)]
impl Drop for TestDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}
