//! The writer: a figure rendered on plotters' bitmap and SVG backends, saved as `NAME.png` and
//! `NAME.svg` through phcf-output's atomic write (a temporary file in the same folder, fsynced
//! and renamed over the target), so a reader never sees half a figure.

use crate::error::{ErrorKind, PlotError};
use crate::style::{Area, DrawResult, Tx};
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// A figure that draws itself on any plotters backend, on a white `root` of its size.
pub(crate) trait Draw {
    /// Draws the figure; `tx` fits its text to the backend.
    fn draw<DB: DrawingBackend>(&self, root: &Area<DB>, tx: Tx) -> DrawResult
    where
        DB::ErrorType: 'static;
}

/// Renders `fig` at `size` pixels as PNG and SVG, and writes `name.png` then `name.svg` into
/// the folder `out`, each atomically; returns the paths written.
pub(crate) fn save(
    out: &Path,
    name: &str,
    size: (u32, u32),
    fig: &impl Draw,
) -> Result<Vec<PathBuf>, PlotError> {
    let fail =
        |e: Box<dyn std::error::Error>| PlotError::new(ErrorKind::Render, format!("{name}: {e}"));
    let mut rgb = vec![255u8; 3 * size.0 as usize * size.1 as usize];
    render(BitMapBackend::with_buffer(&mut rgb, size), fig, Tx { bitmap: true }).map_err(fail)?;
    let png = encode_png(&rgb, size).map_err(|e| fail(e.into()))?;
    let mut svg = String::new();
    render(SVGBackend::with_string(&mut svg, size), fig, Tx { bitmap: false }).map_err(fail)?;
    let mut written = Vec::new();
    for (ext, bytes) in [("png", png), ("svg", svg.into_bytes())] {
        let path = out.join(format!("{name}.{ext}"));
        phcf_output::atomic_write(&path, &bytes)
            .map_err(|e| PlotError::new(ErrorKind::Write, e.to_string()))?;
        written.push(path);
    }
    Ok(written)
}

/// Draws `fig` on a white page of `backend`.
fn render<DB: DrawingBackend>(backend: DB, fig: &impl Draw, tx: Tx) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let root = backend.into_drawing_area();
    root.fill(&WHITE)?;
    fig.draw(&root, tx)?;
    root.present()?;
    Ok(())
}

/// An 8-bit RGB PNG, compressed harder than plotters' own encoder does (figures for a README
/// stay small).
fn encode_png(rgb: &[u8], (w, h): (u32, u32)) -> Result<Vec<u8>, png::EncodingError> {
    let mut out = Vec::new();
    let mut enc = png::Encoder::new(&mut out, w, h);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    enc.set_compression(png::Compression::High);
    let mut writer = enc.write_header()?;
    writer.write_image_data(rgb)?;
    writer.finish()?;
    Ok(out)
}
