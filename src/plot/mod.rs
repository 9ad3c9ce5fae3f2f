//! Figures (SVG and PNG, plotters): analogues of the paper's Figs. 2–8 from the ensemble table.

pub mod data;
pub mod figures;
pub mod load;
mod picture;
mod render;
