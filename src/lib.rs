//! tapas — Tapped Packing Analysis Suite: a DEM simulator of tapped quasi-2D granular columns and the
//! analysis stages that reproduce Gago, Maza & Pugnaloni, Phys. Rev. E 91, 032207 (2015).
#![warn(missing_docs)]

pub mod analysis;
pub mod cli;
pub mod ensemble;
pub mod error;
pub mod huge_pages;
pub mod interop;
pub mod io;
pub mod perf;
pub mod plot;
pub mod report;
pub mod run;
pub mod sim;

pub use error::{Error, Result};

/// Large blocks on transparent huge pages, for every program built on the library (`huge_pages`).
#[global_allocator]
static ALLOCATOR: huge_pages::HugePageAlloc = huge_pages::HugePageAlloc;
