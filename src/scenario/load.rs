//! Reading a scenario file: parse, apply a profile, validate, and turn every failure into an
//! [`Error::Scenario`] that names the file, line, column and field.

use super::locate::SpanIndex;
use super::types::Scenario;
use super::validate::{Invalid, validate};
use crate::error::{Error, Result};
use std::path::Path;
use toml::{Table, Value};

/// The profiles a scenario file declares, in the `[profiles.<name>]` tables.
pub const PROFILES_KEY: &str = "profiles";

/// Reads, resolves and validates the scenario at `path` under `profile`.
pub fn load_file(path: &Path, profile: Option<&str>, check: &ModelCheck) -> Result<Scenario> {
    load_str(&read_text(path)?, &path.display().to_string(), profile, check)
}

/// The text of a scenario file; bytes that are not UTF-8 are an error at their line, column and
/// byte offset.
pub fn read_text(path: &Path) -> Result<String> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        // Columns count characters, as in every other scenario error.
        let valid = std::str::from_utf8(&e.as_bytes()[..at]).expect("UTF-8 up to `valid_up_to`");
        let (line, column) = super::locate::line_column(valid, at);
        Error::Scenario {
            file: path.display().to_string(),
            line,
            column,
            field: "(document)".into(),
            expected: "UTF-8 text (TOML)".into(),
            found: format!("byte 0x{:02x} at offset {at}, which is not UTF-8", e.as_bytes()[at]),
        }
    })
}

/// Checks that need the model (action names, state counts, mirror support), supplied by the
/// caller so this module stays upstream of `model`.
pub type ModelCheck = dyn Fn(&Scenario) -> Result<(), Invalid>;

/// The profile names a scenario text declares (empty if it does not parse).
pub fn declared_profiles(text: &str) -> Vec<String> {
    toml::from_str::<Table>(text)
        .ok()
        .and_then(|t| t.get(PROFILES_KEY).and_then(Value::as_table).map(|p| p.keys().cloned().collect()))
        .unwrap_or_default()
}

/// Like [`load_file`] for text already in memory; `file` labels error messages.
pub fn load_str(text: &str, file: &str, profile: Option<&str>, check: &ModelCheck) -> Result<Scenario> {
    load_str_with(text, file, profile, &[], check)
}

/// The first element of a failure's path when it lies in a `--set` override; the second is the
/// override's index.
const SET: &str = "--set";

/// Like [`load_str`], then `overrides` (`KEY=VALUE`, as on the command line: KEY a dotted path
/// as in a profile, VALUE a TOML value) applied in order over the profile. An override obeys a
/// profile's rules — it may only change a key the base sets, to a value of the same type — and
/// the resolved scenario, its digest and a run's metadata include it. A failure it causes names
/// the override, not a line of the file.
pub fn load_str_with(text: &str, file: &str, profile: Option<&str>, overrides: &[String], check: &ModelCheck) -> Result<Scenario> {
    let index = SpanIndex::new(text);
    // Typed first: unknown keys and wrong types in the base come back with exact spans.
    toml::from_str::<Scenario>(text).map_err(|e| from_toml(&e, file, &index))?;
    let base: Table = toml::from_str(text).map_err(|e| from_toml(&e, file, &index))?;
    let mut merged = base.clone();
    let profiles = merged.remove(PROFILES_KEY);
    let mut overridden: Vec<Vec<String>> = Vec::new();
    if let Some(name) = profile {
        let table = profiles.as_ref().and_then(|p| p.as_table()).and_then(|p| p.get(name)).and_then(Value::as_table).ok_or_else(|| {
            let known =
                profiles.as_ref().and_then(|p| p.as_table()).map(|p| p.keys().cloned().collect::<Vec<_>>().join(", ")).unwrap_or_default();
            Error::Usage(format!("{file}: no profile `{name}` (the file has: {known})"))
        })?;
        let mut path = vec![PROFILES_KEY.to_string(), name.to_string()];
        overlay(&mut merged, table, &mut path, &mut overridden).map_err(|bad| bad.locate(file, &index))?;
    }
    for (i, arg) in overrides.iter().enumerate() {
        let table = parse_override(arg)?;
        let mut path = vec![SET.to_string(), i.to_string()];
        overlay(&mut merged, &table, &mut path, &mut overridden).map_err(|bad| bad.locate_in(file, &index, overrides))?;
    }
    // The profiles themselves must parse as scenarios-in-part: check every one's shape, so a
    // typo in `paper` is caught while running `ci`.
    if let Some(Value::Table(all)) = &profiles {
        for (name, table) in all {
            let mut scratch = base.clone();
            scratch.remove(PROFILES_KEY);
            let mut path = vec![PROFILES_KEY.to_string(), name.clone()];
            let table =
                table.as_table().ok_or_else(|| Invalid::new(path.clone(), "a table of overrides", "a plain value").locate(file, &index))?;
            overlay(&mut scratch, table, &mut path, &mut Vec::new()).map_err(|bad| bad.locate(file, &index))?;
        }
    }
    // TOML can spell `nan` and `inf`; no number of a scenario may be either.
    finite_numbers(&Value::Table(merged.clone()), &mut Vec::new())
        .map_err(|bad| relocate(bad, &overridden).locate_in(file, &index, overrides))?;
    // Re-read the merged document as text so a type error introduced by a profile comes back
    // with a span, hence a field path, which then points at the profile's line.
    let merged_text = toml::to_string(&merged).expect("a TOML table always serialises");
    let mut scenario: Scenario = toml::from_str(&merged_text).map_err(|e| {
        let merged_index = SpanIndex::new(&merged_text);
        let path: Vec<String> = merged_index.path_at(&e.span().unwrap_or(0..0)).split('.').map(String::from).collect();
        let (found, expected) = split_message(e.message());
        let bad = Invalid::new(path, expected, found);
        relocate(bad, &overridden).locate_in(file, &index, overrides)
    })?;
    scenario.profiles.clear();
    validate(&scenario).and_then(|()| check(&scenario)).map_err(|bad| relocate(bad, &overridden).locate_in(file, &index, overrides))?;
    // Zero refinement rounds is no refinement, and hashes as a scenario without the table: a
    // profile may only change keys the base sets, so this is how one leaves the base's out.
    if scenario.jtables.refine.as_ref().is_some_and(|r| r.rounds == 0) {
        scenario.jtables.refine = None;
    }
    Ok(scenario)
}

/// The first number in `value` that is NaN or infinite, as a located failure.
fn finite_numbers(value: &Value, path: &mut Vec<String>) -> Result<(), Invalid> {
    match value {
        Value::Float(x) if !x.is_finite() => Err(Invalid::new(path.clone(), "a finite number", x.to_string())),
        Value::Table(table) => table.iter().try_for_each(|(key, v)| {
            path.push(key.clone());
            let found = finite_numbers(v, path);
            path.pop();
            found
        }),
        Value::Array(items) => items.iter().enumerate().try_for_each(|(i, v)| {
            path.push(i.to_string());
            let found = finite_numbers(v, path);
            path.pop();
            found
        }),
        _ => Ok(()),
    }
}

/// One `--set KEY=VALUE` as the table a profile would hold: `trees.p4-M1.uct_c=2000` reads as
/// the TOML line `trees.p4-M1.uct_c = 2000`.
fn parse_override(arg: &str) -> Result<Table> {
    let usage = |found: String| {
        Error::Usage(format!(
            "--set {arg}: expected KEY=VALUE, KEY a dotted path as in a profile (trees.p4-M1.uct_c) and VALUE a TOML value (2000, \"text\", [1, 2]); found {found}"
        ))
    };
    let (key, value) = arg.split_once('=').ok_or_else(|| usage("no `=`".into()))?;
    if key.trim().is_empty() || value.trim().is_empty() {
        return Err(usage("an empty KEY or VALUE".into()));
    }
    // One line, so an override is one key: a newline would let VALUE smuggle in more keys.
    if arg.contains(['\n', '\r']) {
        return Err(usage("a line break".into()));
    }
    toml::from_str::<Table>(&format!("{key} = {value}")).map_err(|e| usage(e.message().trim().to_string()))
}

/// Points a failure in an overridden field at the profile line (or `--set`) that set it; the
/// latest override of a field is the one that counts. A failure in a
/// tagged table (`model`, a prior, a leaf, a method) whose `kind` a profile changed is the
/// profile's too: the base's keys were right for the base's kind, so it points at the `kind`
/// line of the profile.
fn relocate(bad: Invalid, overridden: &[Vec<String>]) -> Invalid {
    if let Some(o) = overridden.iter().rev().find(|o| bad.path.starts_with(&o[2..])) {
        let mut path = o[..2].to_vec();
        path.extend_from_slice(&bad.path);
        return Invalid { path, ..bad };
    }
    let retagged = overridden
        .iter()
        .filter(|o| o.len() > 2 && o.last().is_some_and(|k| k == "kind") && bad.path.starts_with(&o[2..o.len() - 1]))
        .max_by_key(|o| o.len()); // the last of equals: the latest override
    match retagged {
        Some(o) => Invalid { path: o.clone(), ..bad },
        None => bad,
    }
}

/// serde's "X, expected Y" as (found, expected).
fn split_message(message: &str) -> (String, String) {
    let message = message.trim();
    if let Some(field) = message.strip_prefix("missing field ") {
        return ("no such key".to_string(), format!("the required key {field}"));
    }
    match message.split_once(", expected ") {
        Some((found, expected)) => (found.to_string(), expected.to_string()),
        None => (message.to_string(), "valid TOML for a tenon scenario".to_string()),
    }
}

/// Deep-merges a profile's `table` into `base`. Every key must already exist in the base with
/// the same type: a profile changes budgets, it never invents settings (and so a typo in a
/// profile is an error, not a new key).
fn overlay(base: &mut Table, table: &Table, path: &mut Vec<String>, overridden: &mut Vec<Vec<String>>) -> Result<(), Invalid> {
    for (key, value) in table {
        path.push(key.clone());
        let Some(existing) = base.get_mut(key) else {
            return Err(Invalid::new(path.clone(), "a key that the base scenario sets", format!("`{key}`, which it does not")));
        };
        match (existing, value) {
            (Value::Table(inner), Value::Table(over)) => overlay(inner, over, path, overridden)?,
            // `uct_c = 2000` where the base has `2000.0`: an integer is a float's value exactly
            // when it is below 2^53, and anything larger would not be a sensible setting.
            (existing @ Value::Float(_), Value::Integer(i)) if i.unsigned_abs() < 1 << 53 => {
                *existing = Value::Float(*i as f64);
                overridden.push(path.clone());
            }
            (existing, value) if existing.same_type(value) => {
                *existing = value.clone();
                overridden.push(path.clone());
            }
            (existing, value) => {
                return Err(Invalid::new(path.clone(), existing.type_str(), value.type_str()));
            }
        }
        path.pop();
    }
    Ok(())
}

/// A toml/serde error, located and split into expected / found.
fn from_toml(error: &toml::de::Error, file: &str, index: &SpanIndex<'_>) -> Error {
    let span = error.span().unwrap_or(0..0);
    let (line, column) = index.line_column(span.start);
    let (found, expected) = split_message(error.message());
    let field = index.path_at(&span);
    Error::Scenario {
        file: file.to_string(),
        line,
        column,
        field: if field.is_empty() { "(document)".into() } else { field },
        expected,
        found,
    }
}

impl Invalid {
    /// [`Invalid::locate`], except that a failure in a `--set` override names the override.
    fn locate_in(self, file: &str, index: &SpanIndex<'_>, overrides: &[String]) -> Error {
        match self.path.as_slice() {
            [set, i, field @ ..] if set == SET => {
                let arg = i.parse::<usize>().ok().and_then(|i| overrides.get(i)).map_or("?", String::as_str);
                Error::Usage(format!("{file}: --set {arg}: field `{}`: expected {}, found {}", field.join("."), self.expected, self.found))
            }
            _ => self.locate(file, index),
        }
    }

    fn locate(self, file: &str, index: &SpanIndex<'_>) -> Error {
        let offset = index.span_of(&self.path).map_or(0, |s| s.start);
        let (line, column) = index.line_column(offset);
        Error::Scenario { file: file.to_string(), line, column, field: self.path.join("."), expected: self.expected, found: self.found }
    }
}
