//! Figures of a hunt, drawn from its recording with plotters, each as PNG and SVG: the
//! paper's Figs. 8–17 for one run ([`figures`]) and histograms of capture iterations per
//! method from a comparison ([`histogram`]); learning curves of the planner ([`curves`]).
//!
//! Text is drawn with a font compiled into the program (DejaVu Sans), so figures render the
//! same on a machine with no fonts installed. Roles are coloured as in [`palette`] along every
//! path; a robot's loss is marked with a cross and its restart with a ring.
//!
//! Invariant: every figure function writes both files of its name or returns an error; a
//! recording that lacks what a figure needs (no ticks, never captured) still gets the figure,
//! with a note in its caption instead of the missing part.

pub mod curves;
pub mod figures;
pub mod histogram;
pub use hfc_record::palette;

use std::path::{Path, PathBuf};
use std::sync::Once;

/// Size of the map figures (8–11, 13–16), pixels.
pub const MAP_SIZE: (u32, u32) = (800, 800);
/// Size of the cost figures (12, 17) and the histograms, pixels.
pub const CHART_SIZE: (u32, u32) = (960, 540);

/// Why a figure could not be drawn.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The output directory could not be created.
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    /// plotters failed to draw or to encode the file.
    #[error("{path}: cannot draw: {message}")]
    Draw { path: PathBuf, message: String },
    /// An input file is not what the figure needs.
    #[error("{path}: {message}")]
    Input { path: PathBuf, message: String },
    /// The input holds nothing to draw.
    #[error("nothing to plot: {0}")]
    Empty(String),
}

impl PlotError {
    /// Whether the error is the input's fault.
    pub fn is_bad_input(&self) -> bool {
        matches!(self, PlotError::Input { .. } | PlotError::Empty(_))
            || matches!(self, PlotError::Io { source, .. } if source.kind() == std::io::ErrorKind::NotFound)
    }
}

impl hfc_core::failure::Failure for PlotError {
    fn exit_code(&self) -> i32 {
        hfc_core::failure::exit_code(self.is_bad_input())
    }
}

/// The font family every figure uses (registered from the bundled font on first use).
pub const FONT: &str = "sans-serif";

/// Register the bundled font with plotters (once per process).
pub fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // DejaVu Sans is a valid TrueType font; a failure would only lose text.
        let _ = plotters::style::register_font(
            FONT,
            plotters::style::FontStyle::Normal,
            dejavu::sans::regular(),
        );
    });
}

/// Create `dir` if needed.
pub fn ensure_dir(dir: &Path) -> Result<(), PlotError> {
    std::fs::create_dir_all(dir).map_err(|source| PlotError::Io {
        path: dir.to_path_buf(),
        source,
    })
}

/// The width and height of a PNG file, from its header (for checks and tests).
pub fn png_size(bytes: &[u8]) -> Option<(u32, u32)> {
    if bytes.len() < 24 || &bytes[..8] != b"\x89PNG\r\n\x1a\n" || &bytes[12..16] != b"IHDR" {
        return None;
    }
    let w = u32::from_be_bytes(bytes[16..20].try_into().ok()?);
    let h = u32::from_be_bytes(bytes[20..24].try_into().ok()?);
    Some((w, h))
}

/// The width and height an SVG file declares on its root element.
pub fn svg_size(text: &str) -> Option<(u32, u32)> {
    let start = text.find("<svg")?;
    let end = start + text[start..].find('>')?;
    let tag = &text[start..end];
    let attr = |name: &str| -> Option<u32> {
        let k = tag.find(&format!(" {name}=\""))? + name.len() + 3;
        let v = &tag[k..];
        v[..v.find('"')?].trim_end_matches("px").parse().ok()
    };
    Some((attr("width")?, attr("height")?))
}

/// The error type figures return while drawing (any backend's error, boxed).
pub type DrawResult = Result<(), Box<dyn std::error::Error>>;

/// A figure that can draw itself on any plotters backend.
pub trait Figure {
    /// Draw on `root` (already sized; the caller presents it).
    fn draw<DB: plotters::prelude::DrawingBackend>(
        &self,
        root: &plotters::prelude::DrawingArea<DB, plotters::coord::Shift>,
    ) -> DrawResult
    where
        DB::ErrorType: 'static;
}

/// An 8-bit RGB image of `size` (rows top to bottom, as plotters' bitmap backend draws it)
/// as a PNG file's bytes.
pub fn encode_png(rgb: &[u8], size: (u32, u32)) -> Result<Vec<u8>, ::png::EncodingError> {
    let mut out = Vec::new();
    let mut enc = ::png::Encoder::new(&mut out, size.0, size.1);
    enc.set_color(::png::ColorType::Rgb);
    enc.set_depth(::png::BitDepth::Eight);
    let mut w = enc.write_header()?;
    w.write_image_data(rgb)?;
    w.finish()?;
    Ok(out)
}

/// Draw `fig` into `DIR/NAME.png` and `DIR/NAME.svg`; returns both paths.
pub fn render(
    dir: &Path,
    name: &str,
    size: (u32, u32),
    fig: &impl Figure,
) -> Result<Vec<PathBuf>, PlotError> {
    use plotters::prelude::*;
    register_font();
    let png = dir.join(format!("{name}.png"));
    let svg = dir.join(format!("{name}.svg"));
    let fail = |path: &Path, e: &dyn std::fmt::Display| PlotError::Draw {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    // Both are drawn in memory and written atomically: a figure file is never half-written.
    let mut rgb = vec![0u8; size.0 as usize * size.1 as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| fail(&png, &e))?;
        fig.draw(&root).map_err(|e| fail(&png, &e))?;
        root.present().map_err(|e| fail(&png, &e))?;
    }
    let png_bytes = encode_png(&rgb, size).map_err(|e| fail(&png, &e))?;
    let mut svg_text = String::new();
    {
        let root = SVGBackend::with_string(&mut svg_text, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| fail(&svg, &e))?;
        fig.draw(&root).map_err(|e| fail(&svg, &e))?;
        root.present().map_err(|e| fail(&svg, &e))?;
    }
    let write = |path: &Path, bytes: &[u8]| {
        hfc_core::persist::atomic_write(path, bytes).map_err(|e| PlotError::Draw {
            path: path.to_path_buf(),
            message: e.to_string(),
        })
    };
    write(&png, &png_bytes)?;
    write(&svg, svg_text.as_bytes())?;
    Ok(vec![png, svg])
}
