//! Campaign level: realization and ensemble statistics over a campaign tree (the paper's Sec. III C
//! protocol), the collapse metric, the findings of the paper measured with their errors, and the report.
//! Reads the tables the analysis stages wrote; the figures consume what this module produces.

pub mod collapse;
pub mod findings;
pub mod report;
pub mod rows;
pub mod stationarity;
pub mod statistics;
pub mod summary;
mod windows;
