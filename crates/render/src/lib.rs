//! # dynlab-render: pictures and workbooks of the activities
//!
//! The activities describe what they show as data ([`dynlab_activities::view`]): plots with
//! labelled axes and series, scenes made of rods, springs, masses and the ground. This crate
//! turns those descriptions into files a student opens:
//!
//! - [`plot`]: a [`Plot`](dynlab_activities::view::Plot) as SVG (plotters) and as an
//!   anti-aliased PNG (the same SVG rasterised by resvg), so both look the same;
//! - [`anim`]: the [`Scene`](dynlab_activities::view::Scene)s of one or more runs as an
//!   animated GIF at a chosen playback speed, with a time stamp;
//! - [`xlsx`]: a workbook with the results, the parameters, the time series and a native
//!   chart of the main plot; with [`sheet_xlsx`], also the integration as live formulas.
//!
//! No terminal, no HTTP, no system fonts: the one font (DejaVu Sans, licence in
//! `assets/DejaVuSans-LICENSE.txt`) is compiled in, so output is the same on every machine.

pub mod anim;
pub mod plot;
pub mod sheet_xlsx;
pub mod xlsx;

use std::sync::{Arc, OnceLock};

/// DejaVu Sans (Bitstream Vera licence, see `assets/DejaVuSans-LICENSE.txt`): the only font
/// used, for plot text and animation labels.
pub(crate) static FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

/// The family name SVG text asks for; the font database maps it to [`FONT`].
pub(crate) const FAMILY: &str = "sans-serif";

/// Why rendering failed.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// The requested picture size is unusable (zero, or too large to allocate).
    #[error("{field}: {message}")]
    Size {
        /// The option at fault (`width`, `height`, `fps`, `speed`).
        field: &'static str,
        /// What is wrong with it.
        message: String,
    },
    /// Drawing failed inside plotters (font or backend).
    #[error("drawing failed: {0}")]
    Draw(String),
    /// The SVG could not be rasterised.
    #[error("rasterising failed: {0}")]
    Raster(String),
    /// Encoding the GIF failed (including writing it).
    #[error("GIF encoding failed: {0}")]
    Gif(String),
    /// Building the workbook failed.
    #[error("workbook: {0}")]
    Xlsx(#[from] rust_xlsxwriter::XlsxError),
    /// There is nothing to draw (no runs).
    #[error("{0}")]
    Empty(String),
}

/// Checks a picture size: 16–8192 pixels each way.
pub(crate) fn check_size(width: u32, height: u32) -> Result<(), RenderError> {
    for (field, v) in [("width", width), ("height", height)] {
        if !(16..=8192).contains(&v) {
            return Err(RenderError::Size {
                field,
                message: format!("must be 16 to 8192 pixels, got {v}"),
            });
        }
    }
    Ok(())
}

/// The colours of series and bodies, as RGB: the Okabe–Ito palette (distinguishable with
/// every common colour-vision deficiency), strongest first.
pub const PALETTE: [[u8; 3]; 8] = [
    [0, 114, 178],   // blue
    [213, 94, 0],    // vermillion
    [0, 158, 115],   // bluish green
    [204, 121, 167], // reddish purple
    [230, 159, 0],   // orange
    [86, 180, 233],  // sky blue
    [120, 120, 120], // grey
    [240, 228, 66],  // yellow (last: weak on white)
];

/// Colour `i` of [`PALETTE`], cycling.
pub fn colour(i: usize) -> [u8; 3] {
    PALETTE[i % PALETTE.len()]
}

/// The font database resvg draws text with: the embedded font only, standing in for every
/// generic family, so rendering never depends on what is installed.
pub(crate) fn fontdb() -> Arc<resvg::usvg::fontdb::Database> {
    static DB: OnceLock<Arc<resvg::usvg::fontdb::Database>> = OnceLock::new();
    DB.get_or_init(|| {
        let mut db = resvg::usvg::fontdb::Database::new();
        db.load_font_data(FONT.to_vec());
        db.set_sans_serif_family("DejaVu Sans");
        db.set_serif_family("DejaVu Sans");
        db.set_monospace_family("DejaVu Sans");
        Arc::new(db)
    })
    .clone()
}

/// Rasterises an SVG document to an RGBA pixmap of the given size on white.
pub(crate) fn rasterise(
    svg: &str,
    width: u32,
    height: u32,
) -> Result<resvg::tiny_skia::Pixmap, RenderError> {
    let opt = resvg::usvg::Options {
        fontdb: fontdb(),
        font_family: "DejaVu Sans".to_string(),
        ..Default::default()
    };
    let tree =
        resvg::usvg::Tree::from_str(svg, &opt).map_err(|e| RenderError::Raster(e.to_string()))?;
    let mut pixmap = resvg::tiny_skia::Pixmap::new(width, height).ok_or(RenderError::Size {
        field: "width",
        message: format!("cannot allocate {width}×{height} pixels"),
    })?;
    pixmap.fill(resvg::tiny_skia::Color::WHITE);
    let size = tree.size();
    // Scale the document onto the pixmap (they agree when the SVG was written at this size).
    let transform = resvg::tiny_skia::Transform::from_scale(
        width as f32 / size.width(),
        height as f32 / size.height(),
    );
    resvg::render(&tree, transform, &mut pixmap.as_mut());
    Ok(pixmap)
}

/// Escapes text for an SVG (XML) document.
pub(crate) fn xml_escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for ch in s.chars() {
        match ch {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c => out.push(c),
        }
    }
    out
}
