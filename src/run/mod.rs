//! Running realizations: run.toml, the tap protocol driver with per-tap Parquet parts and checkpoints, and
//! campaigns of many runs.

pub mod campaign;
pub mod checkpoint;
pub mod config;
pub mod preset;
pub mod simulate;
