//! Style rules enforced as a test: data flows one way through the modules, every file says what
//! it is for, and nothing order- or clock-dependent sneaks into the library.

use super::common::root;
use std::path::{Path, PathBuf};

/// The modules in data-flow order; a module may use only those at or before its position.
const ORDER: &[&str] =
    &["error", "codec", "scenario", "rng", "record", "grid", "model", "learn", "plan", "eval", "pipeline", "log", "audit", "report", "cli"];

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

fn module_of(src: &Path, file: &Path) -> String {
    let rel = file.strip_prefix(src).unwrap();
    let first = rel.components().next().unwrap().as_os_str().to_string_lossy().to_string();
    first.trim_end_matches(".rs").to_string()
}

#[test]
fn modules_only_import_upstream() {
    let src = root().join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    files.sort();
    let mut problems = Vec::new();
    for file in &files {
        let module = module_of(&src, file);
        let Some(own) = ORDER.iter().position(|m| *m == module) else {
            assert_eq!(module, "lib", "{} is not in the module order", file.display());
            continue;
        };
        let text = std::fs::read_to_string(file).unwrap();
        for (i, line) in text.lines().enumerate() {
            for (pos, used) in ORDER.iter().enumerate() {
                if pos > own && line.contains(&format!("crate::{used}::")) {
                    problems.push(format!("{}:{}: `{module}` uses downstream `{used}`", file.display(), i + 1));
                }
            }
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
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
    let src = root().join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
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
