//! Interoperability with LAMMPS, LIGGGHTS, OVITO and ASE: import of text dumps into a run directory of the
//! data contract, export of configurations as extended XYZ and LAMMPS data files, and `tapas info`.
//!
//! Data flow: interop reads and writes run directories through `io` only; it never calls the simulator.

pub mod contacts;
pub mod export_lammps_data;
pub mod export_xyz;
pub mod import;
pub mod lammps_dump;
pub mod run_writer;
pub mod tap_sources;
