//! Style rules enforced as a test: data flows one way through the modules, every file says what
//! it is for, and nothing order- or clock-dependent sneaks into the library.

use super::common::root;
use std::path::{Path, PathBuf};

/// The modules in data-flow order; a module may use only those at or before its position.
const ORDER: &[&str] = &[
    "error", "codec", "scenario", "rng", "record", "lanes", "grid", "model", "learn", "plan", "eval", "pipeline", "log", "audit", "report",
    "cli",
];

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The library's source directory and its .rs files, sorted.
fn library_files() -> (PathBuf, Vec<PathBuf>) {
    let src = root().join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    files.sort();
    (src, files)
}

fn module_of(src: &Path, file: &Path) -> String {
    let rel = file.strip_prefix(src).unwrap();
    let first = rel.components().next().unwrap().as_os_str().to_string_lossy().to_string();
    first.trim_end_matches(".rs").to_string()
}

fn is_ident(b: u8) -> bool {
    b.is_ascii_alphanumeric() || b == b'_'
}

/// The source with comments and the insides of string and char literals blanked to spaces
/// (newlines kept, so byte offsets and line numbers stay put).
fn code_only(text: &str) -> Vec<u8> {
    let b = text.as_bytes();
    let mut out = b.to_vec();
    let blank = |out: &mut Vec<u8>, from: usize, to: usize| {
        for c in &mut out[from..to.min(b.len())] {
            if *c != b'\n' {
                *c = b' ';
            }
        }
    };
    let mut i = 0;
    while i < b.len() {
        let prev_ident = i > 0 && is_ident(b[i - 1]);
        if b[i..].starts_with(b"//") {
            let end = b[i..].iter().position(|c| *c == b'\n').map_or(b.len(), |n| i + n);
            blank(&mut out, i, end);
            i = end;
        } else if b[i..].starts_with(b"/*") {
            let (mut depth, mut j) = (1, i + 2);
            while j < b.len() && depth > 0 {
                if b[j..].starts_with(b"/*") {
                    depth += 1;
                    j += 2;
                } else if b[j..].starts_with(b"*/") {
                    depth -= 1;
                    j += 2;
                } else {
                    j += 1;
                }
            }
            blank(&mut out, i, j);
            i = j;
        } else if let Some((body, hashes)) = raw_string_at(b, i).filter(|_| !prev_ident) {
            let close: Vec<u8> = std::iter::once(b'"').chain(std::iter::repeat_n(b'#', hashes)).collect();
            let end = b[body..].windows(close.len()).position(|w| w == close.as_slice()).map_or(b.len(), |n| body + n + close.len());
            blank(&mut out, body, end - close.len());
            i = end;
        } else if b[i] == b'"' {
            let mut j = i + 1;
            while j < b.len() && b[j] != b'"' {
                j += if b[j] == b'\\' { 2 } else { 1 };
            }
            blank(&mut out, i + 1, j);
            i = j + 1;
        } else if b[i] == b'\'' {
            // A char literal ('x', '\n', '"'), or else a lifetime / label.
            let width = match b.get(i + 1) {
                // '\n', '\'', '\u{…}': the closing quote comes after the escaped character.
                Some(b'\\') => b[i + 3..].iter().position(|c| *c == b'\'').map(|n| n + 3),
                Some(c) => {
                    let len = if *c < 0x80 { 1 } else { c.leading_ones() as usize };
                    (b.get(i + 1 + len) == Some(&b'\'')).then_some(len + 1)
                }
                None => None,
            };
            match width {
                Some(w) => {
                    blank(&mut out, i + 1, i + w);
                    i += w + 1;
                }
                None => i += 1,
            }
        } else {
            i += 1;
        }
    }
    out
}

/// A raw string (`r"…"`, `r#"…"#`, `br"…"`) starting at `i`: (where its body starts, its #s).
fn raw_string_at(b: &[u8], i: usize) -> Option<(usize, usize)> {
    let k = i + if b[i..].starts_with(b"br") {
        2
    } else if b[i] == b'r' {
        1
    } else {
        return None;
    };
    let hashes = b[k..].iter().take_while(|c| **c == b'#').count();
    (b.get(k + hashes) == Some(&b'"')).then_some((k + hashes + 1, hashes))
}

/// The 1-based line of byte offset `at`.
fn line_of(b: &[u8], at: usize) -> usize {
    b[..at].iter().filter(|c| **c == b'\n').count() + 1
}

fn skip_space(b: &[u8], mut i: usize) -> usize {
    while i < b.len() && b[i].is_ascii_whitespace() {
        i += 1;
    }
    i
}

fn ident_at(b: &[u8], i: usize) -> &str {
    let len = b[i..].iter().take_while(|c| is_ident(**c)).count();
    std::str::from_utf8(&b[i..i + len]).unwrap()
}

/// The first segment of every item of the use group opening at `b[open] == '{'`, with its byte
/// offset; nested groups (`{a, {b, c}}`) are entered, the rest of each item (`::x::{…}`) skipped.
fn group_heads(b: &[u8], open: usize, out: &mut Vec<(String, usize)>) -> usize {
    let mut i = open + 1;
    let mut at_item_start = true;
    while i < b.len() {
        i = skip_space(b, i);
        match b.get(i) {
            Some(b'}') => return i + 1,
            Some(b',') => {
                at_item_start = true;
                i += 1;
            }
            Some(b'{') if at_item_start => {
                i = group_heads(b, i, out);
                at_item_start = false;
            }
            Some(b'{') => {
                let mut ignored = Vec::new();
                i = group_heads(b, i, &mut ignored);
            }
            Some(c) if is_ident(*c) => {
                let name = ident_at(b, i);
                if at_item_start {
                    out.push((name.to_string(), i));
                }
                at_item_start = false;
                i += name.len();
            }
            Some(_) => i += 1,
            None => break,
        }
    }
    i
}

/// Every top-level name reached through `crate::` — `use crate::x…;`, `use crate::{x, y::z};`
/// (grouped, nested, across lines) and `crate::x::…` paths in code — with its line.
fn crate_paths(text: &str) -> Vec<(String, usize)> {
    let b = code_only(text);
    let mut found = Vec::new();
    let mut i = 0;
    while let Some(n) = b[i..].windows(5).position(|w| w == b"crate") {
        let at = i + n;
        i = at + 5;
        if (at > 0 && is_ident(b[at - 1])) || b.get(at + 5).is_some_and(|c| is_ident(*c)) {
            continue;
        }
        let j = skip_space(&b, at + 5);
        if !b[j..].starts_with(b"::") {
            continue; // `pub(crate)`, `crate as x`
        }
        let k = skip_space(&b, j + 2);
        match b.get(k) {
            Some(b'{') => {
                group_heads(&b, k, &mut found);
            }
            Some(c) if is_ident(*c) => found.push((ident_at(&b, k).to_string(), k)),
            _ => {}
        }
    }
    found.into_iter().map(|(name, at)| (name, line_of(&b, at))).collect()
}

/// Where the crate root's own items sit in the order: a `pub use m::…` re-export belongs to m;
/// a `pub fn` in lib.rs to the most downstream module its body names.
fn root_items(lib: &str) -> Vec<(String, usize)> {
    let code = String::from_utf8(code_only(lib)).unwrap();
    let mut items = Vec::new();
    for stmt in code.split(';') {
        let Some(rest) = stmt.trim().strip_prefix("pub use ") else { continue };
        let Some((module, names)) = rest.split_once("::") else { continue };
        let Some(pos) = ORDER.iter().position(|m| *m == module.trim()) else { continue };
        for name in names.trim().trim_start_matches('{').trim_end_matches('}').split(',') {
            let name = name.rsplit(" as ").next().unwrap().rsplit("::").next().unwrap().trim();
            if !name.is_empty() {
                items.push((name.to_string(), pos));
            }
        }
    }
    for body in code.split("pub fn ").skip(1) {
        let name = ident_at(body.as_bytes(), 0).to_string();
        let names = |m: &&str| body.match_indices(&format!("{m}::")).any(|(at, _)| at == 0 || !is_ident(body.as_bytes()[at - 1]));
        if let Some(pos) = ORDER.iter().rposition(names) {
            items.push((name, pos));
        }
    }
    items
}

/// The downstream names `text` (a file of module `own`) reaches through `crate::`.
fn downstream_uses(own: usize, text: &str, root: &[(String, usize)]) -> Vec<(usize, String)> {
    crate_paths(text)
        .into_iter()
        .filter_map(|(name, line)| {
            let pos = ORDER.iter().position(|m| *m == name).or_else(|| root.iter().find(|(n, _)| *n == name).map(|(_, p)| *p))?;
            (pos > own).then(|| (line, if ORDER[pos] == name { name } else { format!("{name} (from {})", ORDER[pos]) }))
        })
        .collect()
}

#[test]
fn modules_only_import_upstream() {
    let (src, files) = library_files();
    let root_items = root_items(&std::fs::read_to_string(src.join("lib.rs")).unwrap());
    assert!(root_items.iter().any(|(n, p)| n == "run_scenario" && ORDER[*p] == "pipeline"), "{root_items:?}");
    let mut problems = Vec::new();
    for file in &files {
        let module = module_of(&src, file);
        let Some(own) = ORDER.iter().position(|m| *m == module) else {
            assert_eq!(module, "lib", "{} is not in the module order", file.display());
            continue;
        };
        let text = std::fs::read_to_string(file).unwrap();
        for (line, used) in downstream_uses(own, &text, &root_items) {
            problems.push(format!("{}:{line}: `{module}` uses downstream `{used}`", file.display()));
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

#[test]
fn the_import_check_sees_grouped_multiline_and_inline_paths() {
    let text = r##"//! A pretend `grid` file.
use crate::{log, plan};
use crate::plan;
pub(crate) use crate::{
    rng::Stream,
    report::{self, Table}, {eval, scenario::Prior},
};
fn f() -> u32 { let x = crate :: audit::run(); 'outer: loop { break 'outer; } }
// use crate::cli::x;
/* crate::cli::y /* nested crate::cli */ */
const S: &str = "crate::cli::z \" crate::cli"; const R: &str = r#"crate::cli "quoted""#;
const C: [char; 2] = ['"', '\'']; type T = crate::model::M<'static>;
fn g() { crate::run_scenario(); let _: crate::Scenario; }
"##;
    let want = [("log", 2), ("plan", 2), ("plan", 3), ("rng", 5), ("report", 6), ("eval", 6), ("scenario", 6), ("audit", 8), ("model", 12)];
    let mut got = crate_paths(text);
    got.retain(|(n, _)| ORDER.contains(&n.as_str()));
    assert_eq!(got, want.iter().map(|(n, l)| (n.to_string(), *l)).collect::<Vec<_>>());
    let at = |m: &str| ORDER.iter().position(|o| *o == m).unwrap();
    let root = [("run_scenario".to_string(), at("pipeline")), ("Scenario".to_string(), at("scenario"))];
    let grid = ORDER.iter().position(|m| *m == "grid").unwrap();
    let lines: Vec<usize> = downstream_uses(grid, text, &root).into_iter().map(|(l, _)| l).collect();
    assert_eq!(lines, vec![2, 2, 3, 6, 6, 8, 12, 13]);
    assert_eq!(
        root_items("pub use error::{Error, Result};\npub fn run(x: pipeline::Job, r: &mut record::Recorder) { model::go() }"),
        vec![("Error".to_string(), at("error")), ("Result".to_string(), at("error")), ("run".to_string(), at("pipeline"))]
    );
}

#[test]
fn every_file_starts_with_a_module_doc() {
    let mut files = Vec::new();
    for dir in ["src", "tools", "tests", "benches"] {
        rust_files(&root().join(dir), &mut files);
    }
    let missing: Vec<_> = files.iter().filter(|f| !std::fs::read_to_string(f).unwrap().starts_with("//!")).collect();
    assert!(missing.is_empty(), "files without a //! doc: {missing:?}");
}

#[test]
fn no_hash_order_os_randomness_or_clock_in_results() {
    let (src, files) = library_files();
    let mut problems = Vec::new();
    for file in &files {
        let module = module_of(&src, file);
        let text = std::fs::read_to_string(file).unwrap();
        for banned in ["HashMap", "HashSet", "thread_rng", "rand::rng()", "SystemTime"] {
            if text.contains(banned) && !(banned == "HashMap" && module == "log") {
                problems.push(format!("{}: {banned}", file.display()));
            }
        }
        // Wall-clock time is for the timings table only.
        if text.contains("Instant::now") && module != "pipeline" && module != "cli" {
            problems.push(format!("{}: Instant::now outside the stage timer", file.display()));
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

/// The f64 methods that std forwards to the system libm. glibc picks an FMA or an SSE2 variant of
/// these by CPU at load time, and the two can differ in the last bit (ARCHITECTURE.md, determinism
/// contract); `libm::…` computes them in software, the same bits on every x86-64 CPU. `sqrt`,
/// `abs`, `floor`, `powi` and the like are exact or compiled inline, so they are not listed.
const PLATFORM_LIBM: &[&str] = &[
    "sin", "cos", "tan", "sin_cos", "asin", "acos", "atan", "atan2", "sinh", "cosh", "tanh", "asinh", "acosh", "atanh", "exp", "exp2",
    "exp_m1", "ln", "log", "log2", "log10", "ln_1p", "powf", "cbrt", "hypot",
];

/// Every `.name(` or `f64::name(` call of a [`PLATFORM_LIBM`] method in code (not comments or
/// strings), by line.
fn platform_libm_calls(text: &str) -> Vec<(usize, &'static str)> {
    let b = code_only(text);
    let mut found = Vec::new();
    for i in 0..b.len() {
        let start = if b[i] == b'.' {
            i + 1
        } else if b[i..].starts_with(b"f64::") && (i == 0 || !is_ident(b[i - 1])) {
            i + 5
        } else {
            continue;
        };
        if !b.get(start).is_some_and(|c| is_ident(*c) && !c.is_ascii_digit()) {
            continue; // `1.5`, `..`
        }
        let name = ident_at(&b, start);
        if let Some(banned) = PLATFORM_LIBM.iter().find(|n| **n == name)
            && b.get(skip_space(&b, start + name.len())) == Some(&b'(')
        {
            found.push((line_of(&b, i), *banned));
        }
    }
    found
}

#[test]
fn no_platform_libm_in_the_library() {
    let (_, files) = library_files();
    let mut problems = Vec::new();
    for file in &files {
        for (line, name) in platform_libm_calls(&std::fs::read_to_string(file).unwrap()) {
            problems.push(format!("{}:{line}: f64 `{name}` calls the system libm; use the libm crate", file.display()));
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

#[test]
fn the_libm_check_sees_calls_in_code_only() {
    let text = "fn f(a: f64) -> f64 {\n    // a.sin() in a comment\n    let s = \"x.ln()\";\n    a.cos() + libm::sin(a) + a.sqrt() + 1.5f64.ln ()\n    + f64::exp(a) + f64::EPSILON + a.max(0.0)\n}\n";
    assert_eq!(platform_libm_calls(text), vec![(4, "cos"), (4, "ln"), (5, "exp")]);
}
