//! Campaign level: realization and ensemble statistics over a campaign tree (the paper's Sec. III C
//! protocol), the collapse metric, and the findings of the paper measured with their errors (written up
//! by `report`).
//! Reads the tables the analysis stages wrote; the figures consume what this module produces.

pub mod collapse;
pub mod findings;
pub mod rows;
pub mod stationarity;
pub mod statistics;
pub mod summary;
pub mod tables;
mod windows;
