//! The font every figure draws with (the embedded DejaVu Sans, registered once) and its sizes.

use std::sync::Once;

/// Font family name the embedded DejaVu Sans is registered under.
pub(crate) const FONT: &str = "sans-serif";
/// Panel titles (px).
pub(crate) const TITLE_PX: u32 = 40;
/// Axis descriptions (px); the brief asks ≥ 28 at 1600×1200.
pub(crate) const AXIS_PX: u32 = 38;
/// Tick labels (px); the brief asks ≥ 22.
pub(crate) const TICK_PX: u32 = 32;
/// Legend entries (px).
pub(crate) const LEGEND_PX: u32 = 28;

/// Registers the embedded DejaVu Sans font with plotters once (idempotent; call before drawing).
///
/// Plotters is built without font-kit, so without this every text fails with `FontUnavailable`.
pub fn register_fonts() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The embedded font is a valid TrueType file, so this cannot fail in practice; were it to, the
        // first text drawn reports the missing font as a figure error naming the file.
        let _ = plotters::style::register_font(
            "sans-serif",
            plotters::style::FontStyle::Normal,
            dejavu::sans::regular(),
        );
    });
}
