//! The markdown tenon writes (Table 1, its shape verdicts, timings) as HTML, for `report.html`:
//! pipe tables with their alignment row, numbered lists, paragraphs and `**bold**`. It reads
//! only what `table1.rs` writes; anything else passes through escaped, as a paragraph.

use super::svg::escape;

/// `md` as an HTML fragment.
pub fn to_html(md: &str) -> String {
    let mut out = String::new();
    let lines: Vec<&str> = md.lines().collect();
    let mut i = 0;
    while i < lines.len() {
        let line = lines[i].trim();
        if line.starts_with('|') {
            let start = i;
            while i < lines.len() && lines[i].trim().starts_with('|') {
                i += 1;
            }
            out.push_str(&table(&lines[start..i]));
        } else if numbered(line).is_some() {
            out.push_str("<ol>\n");
            while let Some(item) = lines.get(i).and_then(|l| numbered(l.trim())) {
                out.push_str(&format!("<li>{}</li>\n", inline(item)));
                i += 1;
            }
            out.push_str("</ol>\n");
        } else {
            if !line.is_empty() {
                out.push_str(&format!("<p>{}</p>\n", inline(line)));
            }
            i += 1;
        }
    }
    out
}

/// The text of a `1. item` line.
fn numbered(line: &str) -> Option<&str> {
    let (number, rest) = line.split_once(". ")?;
    (!number.is_empty() && number.chars().all(|c| c.is_ascii_digit())).then_some(rest)
}

fn cells(line: &str) -> Vec<&str> {
    let inner = line.trim().trim_start_matches('|').trim_end_matches('|');
    inner.split('|').map(str::trim).collect()
}

/// A header row, an alignment row (`---:` right-aligns), then body rows; a body row whose first
/// cell starts with `↳` (the paper's published row) gets the class `paper`.
fn table(lines: &[&str]) -> String {
    let header = cells(lines[0]);
    let right: Vec<bool> = lines.get(1).map(|l| cells(l).iter().map(|c| c.ends_with(':')).collect()).unwrap_or_default();
    let align = |k: usize| if right.get(k).copied().unwrap_or(false) { " class=\"num\"" } else { "" };
    let mut s = String::from("<table>\n<thead><tr>");
    for (k, h) in header.iter().enumerate() {
        s.push_str(&format!("<th{}>{}</th>", align(k), inline(h)));
    }
    s.push_str("</tr></thead>\n<tbody>\n");
    for line in lines.iter().skip(2) {
        let row = cells(line);
        let class = if row.first().is_some_and(|c| c.starts_with('↳')) { " class=\"paper\"" } else { "" };
        s.push_str(&format!("<tr{class}>"));
        for (k, c) in row.iter().enumerate() {
            s.push_str(&format!("<td{}>{}</td>", align(k), inline(c)));
        }
        s.push_str("</tr>\n");
    }
    s + "</tbody>\n</table>\n"
}

/// Escaped text with `**x**` as `<strong>`; the verdicts `holds` and `fails` get a class.
fn inline(text: &str) -> String {
    let mut out = String::new();
    for (k, part) in escape(text).split("**").enumerate() {
        if k % 2 == 1 {
            let class = match part {
                "holds" => " class=\"holds\"",
                "fails" => " class=\"fails\"",
                _ => "",
            };
            out.push_str(&format!("<strong{class}>{part}</strong>"));
        } else {
            out.push_str(part);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    #[test]
    fn tables_lists_and_verdicts_become_html() {
        let md =
            "| row | n |\n| --- | ---: |\n| a<b | 3 |\n| ↳ paper: x | 4 |\n\nTargets:\n\n1. first: **holds** (1 %)\n2. second: **fails**\n";
        let html = super::to_html(md);
        assert!(html.contains("<th>row</th><th class=\"num\">n</th>"), "{html}");
        assert!(html.contains("<tr><td>a&lt;b</td><td class=\"num\">3</td></tr>"), "{html}");
        assert!(html.contains("<tr class=\"paper\"><td>↳ paper: x</td>"), "{html}");
        assert!(html.contains("<p>Targets:</p>"), "{html}");
        assert!(
            html.contains(
                "<li>first: <strong class=\"holds\">holds</strong> (1 %)</li>\n<li>second: <strong class=\"fails\">fails</strong></li>"
            ),
            "{html}"
        );
    }
}
