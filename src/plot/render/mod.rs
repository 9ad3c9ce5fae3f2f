//! Drawing machinery shared by the figures: a backend-independent panel model (series of points with
//! error bars), its rendering with plotters, the grid layout, and atomic SVG + PNG output.

mod axes;
mod fonts;
mod grid;
mod legend;
mod model;
mod output;
mod panel;
mod style;

pub(crate) use axes::{fmt_tick, tick_decimals};
pub use fonts::register_fonts;
pub(crate) use fonts::{AXIS_PX, FONT, LEGEND_PX, TICK_PX, TITLE_PX};
pub(crate) use grid::Grid;
pub(crate) use model::{Panel, Pt, Series};
pub(crate) use output::{Drawing, write_svg_png};
pub(crate) use style::{SeriesStyle, style_for};

// What the figures' tests measure the images against.
#[cfg(test)]
pub(crate) use grid::GRID_PANEL;
#[cfg(test)]
pub(crate) use output::render_rgb;
#[cfg(test)]
pub(crate) use panel::{MARGIN, X_LABEL_AREA};
#[cfg(test)]
pub(crate) use style::PALETTE;
