//! Figures as PNG: the SVG a figure module wrote, rendered by resvg with the DejaVu Sans that
//! ships in `assets/fonts/` (no system font is consulted), so the PNG is the SVG — titles, axes
//! and legends included — and the same on every machine.

use crate::error::{Error, Result};
use resvg::{tiny_skia, usvg};

const DEJAVU_SANS: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// `svg` as PNG bytes, at the SVG's own pixel size.
pub fn png_of(svg: &str) -> Result<Vec<u8>> {
    let fonts = usvg::FontdbResolver::new(|| {
        let mut db = usvg::fontdb::Database::new();
        db.load_font_data(DEJAVU_SANS.to_vec());
        db.set_sans_serif_family("DejaVu Sans");
        db
    });
    let resolvers = usvg::Resolvers { font: &fonts, ..usvg::Resolvers::default() };
    let options = usvg::Options { font_family: "DejaVu Sans".into(), ..usvg::Options::default() };
    let tree =
        usvg::Tree::from_data(svg.as_bytes(), &options, &resolvers).map_err(|e| Error::Figure(format!("the SVG does not parse: {e}")))?;
    let size = tree.size().to_int_size();
    let mut pixmap =
        tiny_skia::Pixmap::new(size.width(), size.height()).ok_or_else(|| Error::Figure(format!("no pixels in a {size:?} figure")))?;
    resvg::render(&tree, tiny_skia::Transform::default(), &mut pixmap.as_mut());
    pixmap.encode_png().map_err(|e| Error::Figure(format!("PNG encoding: {e}")))
}

#[cfg(test)]
mod tests {
    /// Text is drawn: the same figure with and without a label differs in its pixels, and a
    /// label with markup characters renders (it is escaped in the SVG).
    #[test]
    fn text_reaches_the_pixels() {
        let frame = |label: &str| {
            format!("{}<text x=\"10\" y=\"30\">{}</text></svg>", super::super::svg::open(120.0, 40.0), super::super::svg::escape(label))
        };
        let blank = super::png_of(&frame("")).unwrap();
        let text = super::png_of(&frame("a<b>&c θ")).unwrap();
        assert_eq!(&text[..8], b"\x89PNG\r\n\x1a\n");
        assert_ne!(blank, text, "the label changed no pixel: no font was found");
    }
}
