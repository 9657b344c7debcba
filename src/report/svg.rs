//! What the SVG figures share: text escaped for XML (so a row named `a<b>&c` draws as written
//! instead of breaking the file), colours, and the font every figure names. The PNGs are
//! rendered from these SVGs (`png.rs`) with that font, which ships with the repository.

/// An sRGB colour.
pub type Rgb = [u8; 3];

/// The font family of every figure: DejaVu Sans, embedded for the PNGs; browsers without it fall
/// back to their sans-serif.
pub const FONT: &str = "font-family=\"DejaVu Sans, sans-serif\"";

/// `text` with `&`, `<`, `>`, `"` and `'` as XML entities.
pub fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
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

/// "#rrggbb".
pub fn hex(c: Rgb) -> String {
    format!("#{:02x}{:02x}{:02x}", c[0], c[1], c[2])
}

/// The opening of a figure: its size, white background and font.
pub fn open(width: f64, height: f64) -> String {
    format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{width}\" height=\"{height}\" viewBox=\"0 0 {width} {height}\" {FONT} font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n"
    )
}

#[cfg(test)]
mod tests {
    #[test]
    fn markup_characters_become_entities() {
        assert_eq!(super::escape("a<b>&c \"d\" 'e' θ"), "a&lt;b&gt;&amp;c &quot;d&quot; &apos;e&apos; θ");
    }
}
