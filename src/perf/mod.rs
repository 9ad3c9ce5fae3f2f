//! Measuring tapas: engine throughput (`bench`), how it holds as the cell grows (`bench_sizes`, with
//! LAMMPS's fixed-step runs in `lammps_steps`), the analysis chain (`bench_chain`), side by side with
//! LAMMPS (`bench_lammps`), speed against error of every setting that sets a tap's cost (`levers`), and
//! CPU-time accounting (`cputime`). Sits on top of the flow with the CLI; nothing below imports it.

pub mod bench;
pub mod bench_chain;
pub mod bench_lammps;
pub mod bench_sizes;
pub mod cputime;
pub mod lammps_steps;
pub mod levers;
