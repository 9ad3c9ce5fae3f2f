//! The grid layout: panels in equal cells row by row, with an optional title band above them.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::fonts::{FONT, TITLE_PX};
use super::model::Panel;
use super::output::Drawing;
use super::panel::draw_panel;

/// One panel of a multi-panel grid (px). Fonts are absolute, so they are relatively larger here than in
/// a single 1600×1200 panel, which keeps a grid readable when scaled down to a slide.
pub(crate) const GRID_PANEL: (u32, u32) = (1200, 900);
/// A figure with a single panel (px).
pub(crate) const SINGLE_PANEL: (u32, u32) = (1600, 1200);

/// Height of a grid's title band (px).
const TITLE_BAND: u32 = 80;

/// Panels laid out row by row in a grid of equal cells.
#[derive(Debug, Clone)]
pub(crate) struct Grid {
    /// Panels, row-major.
    pub panels: Vec<Panel>,
    /// Columns of the grid.
    pub cols: usize,
    /// A line above the panels (what the figure is, which layer it reads).
    pub title: Option<String>,
}

impl Grid {
    /// A grid with a column count that keeps the image roughly landscape: up to 3 panels in one row,
    /// then ⌈√n⌉ columns.
    pub fn auto(panels: Vec<Panel>) -> Self {
        let n = panels.len().max(1);
        let cols = if n <= 3 {
            n
        } else {
            (n as f64).sqrt().ceil() as usize
        };
        Grid {
            panels,
            cols,
            title: None,
        }
    }
    /// A grid with a fixed number of columns.
    pub fn with_cols(panels: Vec<Panel>, cols: usize) -> Self {
        Grid {
            panels,
            cols: cols.max(1),
            title: None,
        }
    }
    /// The grid with a title line above its panels.
    pub fn titled(mut self, title: String) -> Self {
        self.title = Some(title);
        self
    }
    fn rows(&self) -> usize {
        self.panels.len().max(1).div_ceil(self.cols)
    }
    fn panel_size(&self) -> (u32, u32) {
        if self.panels.len() <= 1 {
            SINGLE_PANEL
        } else {
            GRID_PANEL
        }
    }
}

impl Drawing for Grid {
    fn size(&self) -> (u32, u32) {
        let (w, h) = self.panel_size();
        let band = if self.title.is_some() { TITLE_BAND } else { 0 };
        (w * self.cols as u32, h * self.rows() as u32 + band)
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> std::result::Result<(), String> {
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let body = match &self.title {
            Some(t) => {
                let (top, body) = root.split_vertically(TITLE_BAND);
                let (w, _) = top.dim_in_pixel();
                let style = TextStyle::from((FONT, TITLE_PX + 6).into_font())
                    .pos(Pos::new(HPos::Center, VPos::Center));
                top.draw_text(t, &style, (w as i32 / 2, TITLE_BAND as i32 / 2))
                    .map_err(|e| e.to_string())?;
                body
            }
            None => root.clone(),
        };
        let cells = body.split_evenly((self.rows(), self.cols));
        for (panel, cell) in self.panels.iter().zip(cells.iter()) {
            draw_panel(cell, panel)?;
        }
        Ok(())
    }
}
