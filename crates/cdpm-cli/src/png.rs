//! PNG copies of the SVG figures, rendered by `resvg`, so that a figure shows in any README,
//! issue tracker or notebook, also where SVG does not.

use std::path::{Path, PathBuf};
use std::sync::{Arc, LazyLock};

use resvg::{tiny_skia, usvg};

use crate::error::{CliError, LogError};
use cdpm_log::outputs::write_atomic;

/// Pixels per SVG unit: twice the SVG's size, sharp on high-density screens.
const ZOOM: f32 = 2.0;

/// Sans-serif families tried in this order for the figures' `font-family="sans-serif"`:
/// fontdb maps the generic family to Arial, which Linux machines rarely have.
const SANS: [&str; 6] = [
    "DejaVu Sans",
    "Liberation Sans",
    "Noto Sans",
    "Arial",
    "Helvetica",
    "FreeSans",
];

/// The system's fonts, loaded once per process (loading scans the font folders).
static FONTS: LazyLock<Arc<usvg::fontdb::Database>> = LazyLock::new(|| {
    let mut db = usvg::fontdb::Database::new();
    db.load_system_fonts();
    let sans = SANS.iter().find(|name| {
        db.faces()
            .any(|f| f.families.iter().any(|(family, _)| family == *name))
    });
    if let Some(name) = sans {
        db.set_sans_serif_family(*name);
    }
    Arc::new(db)
});

/// Why a PNG copy was not made.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum PngError {
    /// No font on the system: the picture would lose every label.
    #[error("no fonts found on this system (a PNG would have no text)")]
    NoFonts,
    /// The SVG did not parse (a bug of the figure code).
    #[error("the figure's SVG does not parse: {0}")]
    Svg(String),
    /// The picture has no size, or is too large for one allocation.
    #[error("the figure's size ({0}×{1} px) cannot be rendered")]
    Size(u32, u32),
    /// Encoding failed.
    #[error("PNG encoding failed: {0}")]
    Encode(String),
}

/// Renders `svg` to PNG bytes at [`ZOOM`] times its size.
pub fn render(svg: &str) -> Result<Vec<u8>, PngError> {
    if FONTS.is_empty() {
        return Err(PngError::NoFonts);
    }
    let fonts = Arc::clone(&FONTS);
    let font = usvg::FontdbResolver::new(move || fonts);
    let resolvers = usvg::Resolvers {
        font: &font,
        ..usvg::Resolvers::default()
    };
    let tree = usvg::Tree::from_str(svg, &usvg::Options::default(), &resolvers)
        .map_err(|e| PngError::Svg(e.to_string()))?;
    let size = tree.size();
    let (w, h) = (
        (size.width() * ZOOM).ceil() as u32,
        (size.height() * ZOOM).ceil() as u32,
    );
    let mut pixmap = tiny_skia::Pixmap::new(w, h).ok_or(PngError::Size(w, h))?;
    resvg::render(
        &tree,
        tiny_skia::Transform::from_scale(ZOOM, ZOOM),
        &mut pixmap.as_mut(),
    );
    pixmap
        .encode_png()
        .map_err(|e| PngError::Encode(e.to_string()))
}

/// Writes a figure as `path` (an `.svg` file) and beside it as PNG (same name, `.png`),
/// each completely or not at all. Returns the files written. Without fonts, only the SVG
/// is written and a warning says why.
pub fn write_figure(path: &Path, svg: &str) -> Result<Vec<PathBuf>, CliError> {
    write_atomic(path, svg.as_bytes())?;
    let png = path.with_extension("png");
    match render(svg) {
        Ok(bytes) => {
            write_atomic(&png, &bytes)?;
            Ok(vec![path.to_path_buf(), png])
        }
        Err(PngError::NoFonts) => {
            eprintln!(
                "cdpm: warning: {}: {}; the SVG is complete",
                png.display(),
                PngError::NoFonts
            );
            Ok(vec![path.to_path_buf()])
        }
        Err(e) => Err(CliError::Log(LogError::Data(format!(
            "{}: {e}",
            png.display()
        )))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn renders_a_figure_at_twice_its_size_with_its_colours() {
        let svg = "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"40\" height=\"30\">\
                   <rect width=\"100%\" height=\"100%\" fill=\"white\"/>\
                   <rect x=\"10\" y=\"10\" width=\"10\" height=\"10\" fill=\"#ff0000\"/>\
                   <text x=\"22\" y=\"25\" font-family=\"sans-serif\">x</text></svg>";
        let png = match render(svg) {
            Err(PngError::NoFonts) => return, // machines without fonts: write_figure warns
            r => r.expect("renders"),
        };
        let pix = tiny_skia::Pixmap::decode_png(&png).expect("a PNG");
        assert_eq!((pix.width(), pix.height()), (80, 60));
        let at = |x: u32, y: u32| pix.pixel(x, y).expect("inside").demultiply();
        let red = at(30, 30);
        assert_eq!((red.red(), red.green(), red.blue()), (255, 0, 0));
        let white = at(2, 2);
        assert_eq!((white.red(), white.green(), white.blue()), (255, 255, 255));
        // The label is drawn: the fonts were found.
        let dark = (44..60)
            .flat_map(|x| (30..52).map(move |y| (x, y)))
            .any(|(x, y)| at(x, y).red() < 128);
        assert!(dark, "the text left no mark");
    }

    #[test]
    fn a_broken_svg_is_an_error() {
        if FONTS.is_empty() {
            return;
        }
        assert!(matches!(render("<svg"), Err(PngError::Svg(_))));
    }
}
