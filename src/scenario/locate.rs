//! Where in a TOML text a field lives: dotted path ↔ byte span ↔ line and column. Errors use
//! this so every message points at the line a user has to change.

use std::ops::Range;
use toml::Spanned;
use toml::de::{DeTable, DeValue};

/// A parsed document that keeps the byte span of every key and value.
pub struct SpanIndex<'i> {
    text: &'i str,
    root: Option<Spanned<DeTable<'i>>>,
}

impl<'i> SpanIndex<'i> {
    pub fn new(text: &'i str) -> SpanIndex<'i> {
        SpanIndex { text, root: DeTable::parse(text).ok() }
    }

    /// The span of the value at `path` (table keys and array indices), or of the deepest
    /// existing prefix when the path ends in a key the file leaves to its default.
    pub fn span_of(&self, path: &[String]) -> Option<Range<usize>> {
        let root = self.root.as_ref()?;
        let mut best = None;
        let mut table = Some(root.get_ref());
        let mut array: Option<&toml::de::DeArray<'i>> = None;
        for part in path {
            let next = if let Some(t) = table {
                t.iter().find(|(k, _)| k.get_ref() == part).map(|(_, v)| v)
            } else if let Some(a) = array {
                part.parse::<usize>().ok().and_then(|i| a.get(i))
            } else {
                None
            };
            let Some(value) = next else { break };
            best = Some(value.span());
            table = value.get_ref().as_table();
            array = value.get_ref().as_array();
        }
        best
    }

    /// The dotted path of the innermost key or value whose span contains `span`.
    pub fn path_at(&self, span: &Range<usize>) -> String {
        let mut path = Vec::new();
        if let Some(root) = &self.root {
            descend_table(root.get_ref(), span, &mut path);
        }
        path.join(".")
    }

    /// 1-based line and column of a byte offset.
    pub fn line_column(&self, offset: usize) -> (u32, u32) {
        line_column(self.text, offset)
    }
}

fn contains(outer: &Range<usize>, inner: &Range<usize>) -> bool {
    outer.start <= inner.start && inner.end <= outer.end.max(outer.start + 1)
}

fn descend_table(table: &DeTable<'_>, span: &Range<usize>, path: &mut Vec<String>) {
    for (key, value) in table.iter() {
        if contains(&key.span(), span) {
            path.push(key.get_ref().to_string());
            return;
        }
        if contains(&value.span(), span) || value_contains(value.get_ref(), span) {
            path.push(key.get_ref().to_string());
            descend_value(value.get_ref(), span, path);
            return;
        }
    }
}

fn value_contains(value: &DeValue<'_>, span: &Range<usize>) -> bool {
    match value {
        DeValue::Table(t) => {
            t.iter().any(|(k, v)| contains(&k.span(), span) || contains(&v.span(), span) || value_contains(v.get_ref(), span))
        }
        DeValue::Array(a) => a.iter().any(|v| contains(&v.span(), span) || value_contains(v.get_ref(), span)),
        _ => false,
    }
}

fn descend_value(value: &DeValue<'_>, span: &Range<usize>, path: &mut Vec<String>) {
    match value {
        DeValue::Table(t) => descend_table(t, span, path),
        DeValue::Array(a) => {
            for (i, item) in a.iter().enumerate() {
                if contains(&item.span(), span) || value_contains(item.get_ref(), span) {
                    path.push(i.to_string());
                    descend_value(item.get_ref(), span, path);
                    return;
                }
            }
        }
        _ => {}
    }
}

/// 1-based line and column of a byte offset in `text`.
pub fn line_column(text: &str, offset: usize) -> (u32, u32) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line as u32, column as u32)
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = "name = \"x\"\n[learners.a]\nepisodes = 5\nlist = [1, 2]\n";

    #[test]
    fn paths_and_spans_round_trip() {
        let index = SpanIndex::new(TEXT);
        let path: Vec<String> = ["learners", "a", "episodes"].map(String::from).to_vec();
        let span = index.span_of(&path).unwrap();
        assert_eq!(&TEXT[span.clone()], "5");
        assert_eq!(index.line_column(span.start), (3, 12));
        assert_eq!(index.path_at(&span), "learners.a.episodes");
        let item = index.span_of(&["learners", "a", "list", "1"].map(String::from)).unwrap();
        assert_eq!(&TEXT[item.clone()], "2");
        assert_eq!(index.path_at(&item), "learners.a.list.1");
    }

    #[test]
    fn missing_key_falls_back_to_its_table() {
        let index = SpanIndex::new(TEXT);
        let span = index.span_of(&["learners", "a", "step_cap"].map(String::from)).unwrap();
        assert_eq!(&TEXT[span], "[learners.a]", "points at the table header");
    }
}
