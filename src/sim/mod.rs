//! The discrete-element engine of the tapped quasi-2D cell (docs/model.md, the paper's Sec. II).

pub mod cell;
pub mod collision;
pub mod contact;
pub mod engine;
pub mod neighbor;
pub mod order;
pub mod pack;
pub mod parabola;
pub mod params;
pub mod reference;
pub mod simd;

pub use cell::{Drive, Wall};
pub use engine::{Body, ContactRecord, Engine, Kinematics, KineticEnergy};
pub use params::{Model, Params};
