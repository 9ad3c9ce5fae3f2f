//! Measuring tapas: engine throughput (`bench`), the analysis chain (`bench_chain`), side by side with
//! LAMMPS (`bench_lammps`), speed against error of every setting that sets a tap's cost (`levers`), and
//! CPU-time accounting (`cputime`). Sits on top of the flow with the CLI; nothing below imports it.

pub mod bench;
pub mod bench_chain;
pub mod bench_lammps;
pub mod cputime;
pub mod levers;
