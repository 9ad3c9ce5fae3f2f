//! Colours and markers: each system's fixed style, and the marker shapes as pixel outlines.

use plotters::prelude::*;

/// Pixel coordinate (plotters' backend coordinate).
type BackendCoord = (i32, i32);

/// Marker radius (px).
pub(super) const MARKER_PX: i32 = 10;

/// Marker shapes, cycled with the colours so neighbouring systems differ in both.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Shape {
    /// Filled disc.
    Circle,
    /// Filled square.
    Square,
    /// Filled triangle, apex up.
    TriangleUp,
    /// Filled diamond.
    Diamond,
    /// Filled triangle, apex down.
    TriangleDown,
    /// Diagonal cross.
    Cross,
}

/// Colour and marker of one system, fixed across all figures.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct SeriesStyle {
    /// Line, marker and error-bar colour.
    pub color: RGBColor,
    /// Marker shape.
    pub shape: Shape,
}

/// Colour-blind-friendly palette (Tableau 10), saturated enough for thin lines on white.
pub(crate) const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];
const SHAPES: [Shape; 6] = [
    Shape::Circle,
    Shape::Square,
    Shape::TriangleUp,
    Shape::Diamond,
    Shape::TriangleDown,
    Shape::Cross,
];

/// The style of the `index`-th system: 10 colours × 6 shapes give 30 distinct combinations.
pub(crate) fn style_for(index: usize) -> SeriesStyle {
    SeriesStyle {
        color: PALETTE[index % PALETTE.len()],
        shape: SHAPES[index % SHAPES.len()],
    }
}

/// Outline of a marker as pixel offsets from its centre. Every shape is a polygon (the disc a 20-gon, the
/// cross a 12-gon) so all markers are one element type and go through the same `draw_series` call.
pub(crate) fn marker_outline(shape: Shape, r: i32) -> Vec<BackendCoord> {
    let unit: Vec<(f64, f64)> = match shape {
        Shape::Circle => (0..20)
            .map(|k| {
                let a = k as f64 * std::f64::consts::TAU / 20.0;
                (a.cos(), a.sin())
            })
            .collect(),
        Shape::Square => vec![(-0.85, -0.85), (0.85, -0.85), (0.85, 0.85), (-0.85, 0.85)],
        Shape::TriangleUp => vec![(0.0, -1.2), (1.1, 0.8), (-1.1, 0.8)],
        Shape::TriangleDown => vec![(0.0, 1.2), (1.1, -0.8), (-1.1, -0.8)],
        Shape::Diamond => vec![(0.0, -1.25), (1.1, 0.0), (0.0, 1.25), (-1.1, 0.0)],
        Shape::Cross => {
            // An X of arms 0.35 r wide.
            let (a, b) = (1.0, 0.25);
            vec![
                (-a, -a + b),
                (-a + b, -a),
                (0.0, -b),
                (a - b, -a),
                (a, -a + b),
                (b, 0.0),
                (a, a - b),
                (a - b, a),
                (0.0, b),
                (-a + b, a),
                (-a, a - b),
                (-b, 0.0),
            ]
        }
    };
    unit.into_iter()
        .map(|(dx, dy)| ((dx * r as f64).round() as i32, (dy * r as f64).round() as i32))
        .collect()
}
