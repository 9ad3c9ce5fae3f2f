//! The key–value metadata keys of every table tapas writes (Parquet footer), one constant per key.

/// tapas version that wrote the file.
pub const VERSION: &str = "tapas.version";
/// Data-contract version ([`super::SCHEMA_VERSION`]).
pub const SCHEMA_VERSION: &str = "tapas.schema_version";
/// Which table the file holds ("configs", "observables", …).
pub const TABLE: &str = "tapas.table";
/// The run's resolved configuration (JSON), copied into every table of and below the run.
pub const RUN: &str = "tapas.run";
/// The parameters of the stage that wrote the table (`key=value` words).
pub const STAGE_PARAMS: &str = "tapas.stage_params";
/// The files the stage read, comma-separated.
pub const STAGE_INPUTS: &str = "tapas.stage_inputs";
/// Warnings of the stage, one per line.
pub const WARNINGS: &str = "tapas.warnings";
/// Where an imported run came from: files, checksums, the importer's options (JSON).
pub const PROVENANCE: &str = "tapas.provenance";
