//! Analysis stages: pure functions from tables to tables (surface, layer, Voronoi packing, stress).

pub mod layer;
pub mod stages;
pub mod stress;
pub mod surface;
pub mod voronoi;
