//! Output: anything drawable at a fixed size, written as SVG and PNG atomically (or, in tests, rendered
//! into a pixel buffer).

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::error::{Error, Result};

/// Something drawable on any plotters backend, at a fixed pixel size.
pub(crate) trait Drawing {
    /// Image size (px).
    fn size(&self) -> (u32, u32);
    /// Draws the whole image onto `root` (which has `size()`).
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> std::result::Result<(), String>;
}

/// Renders `fig` as `<name>.svg` and `<name>.png` in `out_dir`, each written under a temporary name
/// and renamed into place so a reader never sees a half-written figure.
pub(crate) fn write_svg_png<F: Drawing>(fig: &F, out_dir: &Path, name: &str) -> Result<Vec<PathBuf>> {
    let size = fig.size();
    let svg_path = out_dir.join(format!("{name}.svg"));
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        let drawn = fig
            .draw(&root)
            .and_then(|()| root.present().map_err(|e| e.to_string()));
        drawn.map_err(|what| format_err(&svg_path, what))?;
    }
    crate::io::run_dir::atomic_write(&svg_path, svg.as_bytes())?;

    // The bitmap encoder picks the format from the extension, so the temporary keeps `.png` last.
    let png_path = out_dir.join(format!("{name}.png"));
    let tmp = out_dir.join(format!("{name}.{}.tmp.png", std::process::id()));
    let drawn = (|| {
        let root = BitMapBackend::new(&tmp, size).into_drawing_area();
        fig.draw(&root)?;
        root.present().map_err(|e| e.to_string())
    })();
    let result = match drawn {
        Ok(()) => std::fs::rename(&tmp, &png_path).map_err(|e| Error::io(&png_path, e)),
        Err(what) => Err(format_err(&png_path, what)),
    };
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result?;
    Ok(vec![svg_path, png_path])
}

/// Renders `fig` into an RGB buffer (3 bytes per pixel, row-major), for pixel-level tests.
#[cfg(test)]
pub(crate) fn render_rgb<F: Drawing>(fig: &F) -> std::result::Result<Vec<u8>, String> {
    let (w, h) = fig.size();
    let mut buf = vec![0u8; w as usize * h as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        fig.draw(&root)?;
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(buf)
}

fn format_err(path: &Path, what: String) -> Error {
    Error::Format {
        path: path.to_path_buf(),
        what: format!("drawing the figure failed: {what}"),
    }
}
