//! What the SVG figures share: text escaped for XML, so a row named `a<b>&c` draws as written
//! instead of breaking the file.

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

#[cfg(test)]
mod tests {
    #[test]
    fn markup_characters_become_entities() {
        assert_eq!(super::escape("a<b>&c \"d\" 'e' θ"), "a&lt;b&gt;&amp;c &quot;d&quot; &apos;e&apos; θ");
    }
}
