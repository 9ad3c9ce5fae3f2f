//! Figures (SVG and PNG, plotters): the paper's Figs. 1–8 from the ensemble tables, and the figures of the
//! findings; sinks of the data flow (they read what `ensemble` produces). Also the benchmarks' figure
//! (`bench`), drawn from numbers `perf` hands over.

pub mod bench;
pub mod campaign;
pub mod data;
pub mod figures;
pub mod findings;
pub mod load;
mod picture;
mod render;
