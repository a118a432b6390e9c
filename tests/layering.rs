//! The crate's layering stays acyclic: each top-level module of the library may use only the
//! layers below it (README, "Code layout"):
//!
//! ```text
//! model, spectra            pure computation
//! msgs                      message types, CDR, schemas (no ROS client)
//! predict                   the prediction pipeline
//! bag                       MCAP recording / reading / recovery
//! monitor                   the sans-I/O monitoring pipeline
//! export                    fleet tables (Parquet) of monitor results
//! simulation                synthetic and simulated passages, demo bags
//! config                    parameter files → typed inputs of the layers below
//! jobs                      whole requests of the CLI and the Python package
//! node                      the live ROS 2 node (feature `node`)
//! cli                       the binary's command line (not part of the library)
//! ```
//!
//! The check reads every `.rs` file under `src/`, drops comments, string literals and
//! `#[cfg(test)]` items (unit tests may build their fixtures through any layer, as
//! `cargo modules` excludes them by default), and collects the `crate::<module>` paths each
//! file uses (the binary's `cli` uses `symtrack::<module>`). It fails on any path into a layer
//! that the table does not allow — so a new upward import fails CI with the file, the layer
//! and the line.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Layer → the layers it may use (besides itself).
fn allowed() -> BTreeMap<&'static str, Vec<&'static str>> {
    let below = |layers: &[&'static str]| layers.to_vec();
    BTreeMap::from([
        ("model", below(&[])),
        ("spectra", below(&[])),
        ("msgs", below(&[])),
        ("predict", below(&["model", "spectra", "msgs"])),
        ("bag", below(&["msgs"])),
        ("monitor", below(&["model", "spectra", "msgs", "predict"])),
        (
            "export",
            below(&["model", "spectra", "msgs", "predict", "bag", "monitor"]),
        ),
        (
            "simulation",
            below(&["model", "spectra", "msgs", "predict", "bag", "monitor"]),
        ),
        (
            "config",
            below(&[
                "model",
                "spectra",
                "msgs",
                "predict",
                "bag",
                "monitor",
                "export",
                "simulation",
            ]),
        ),
        (
            "jobs",
            below(&[
                "model",
                "spectra",
                "msgs",
                "predict",
                "bag",
                "monitor",
                "export",
                "simulation",
                "config",
            ]),
        ),
        (
            "node",
            below(&[
                "model",
                "spectra",
                "msgs",
                "predict",
                "bag",
                "monitor",
                "export",
                "simulation",
                "config",
                "jobs",
            ]),
        ),
        (
            "cli",
            below(&[
                "model",
                "spectra",
                "msgs",
                "predict",
                "bag",
                "monitor",
                "export",
                "simulation",
                "config",
                "jobs",
                "node",
            ]),
        ),
    ])
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The source without comments, string/char literals and `#[cfg(test)]` items (each
/// replaced by spaces, newlines kept so line numbers stay right).
fn code_only(src: &str) -> String {
    let b: Vec<char> = src.chars().collect();
    let mut out = String::with_capacity(src.len());
    let mut i = 0;
    let blank = |c: char| if c == '\n' { '\n' } else { ' ' };
    while i < b.len() {
        let rest: String = b[i..b.len().min(i + 16)].iter().collect();
        if rest.starts_with("//") {
            while i < b.len() && b[i] != '\n' {
                out.push(' ');
                i += 1;
            }
        } else if rest.starts_with("/*") {
            let mut depth = 0;
            while i < b.len() {
                if b[i] == '/' && b.get(i + 1) == Some(&'*') {
                    depth += 1;
                    out.push_str("  ");
                    i += 2;
                } else if b[i] == '*' && b.get(i + 1) == Some(&'/') {
                    depth -= 1;
                    out.push_str("  ");
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    out.push(blank(b[i]));
                    i += 1;
                }
            }
        } else if b[i] == 'r' && matches!(b.get(i + 1), Some('"') | Some('#')) && {
            // raw string r"…" / r#"…"#
            let mut j = i + 1;
            while b.get(j) == Some(&'#') {
                j += 1;
            }
            b.get(j) == Some(&'"')
        } {
            let mut j = i + 1;
            let mut hashes = 0;
            while b[j] == '#' {
                hashes += 1;
                j += 1;
            }
            j += 1;
            loop {
                if j >= b.len() {
                    break;
                }
                if b[j] == '"' && (0..hashes).all(|h| b.get(j + 1 + h) == Some(&'#')) {
                    j += 1 + hashes;
                    break;
                }
                j += 1;
            }
            for &c in &b[i..j.min(b.len())] {
                out.push(blank(c));
            }
            i = j;
        } else if b[i] == '"' {
            out.push(' ');
            i += 1;
            while i < b.len() && b[i] != '"' {
                if b[i] == '\\' {
                    out.push(' ');
                    i += 1;
                }
                if i < b.len() {
                    out.push(blank(b[i]));
                    i += 1;
                }
            }
            out.push(' ');
            i += 1;
        } else if b[i] == '\'' && b.get(i + 2) == Some(&'\'') {
            out.push_str("   ");
            i += 3;
        } else if b[i] == '\'' && b.get(i + 1) == Some(&'\\') {
            // an escaped char literal: '\n', '\'', '\u{..}'
            let mut j = i + 3;
            while j < b.len() && b[j] != '\'' {
                j += 1;
            }
            for &c in &b[i..(j + 1).min(b.len())] {
                out.push(blank(c));
            }
            i = j + 1;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    strip_cfg_test(&out)
}

/// Blanks every item that follows `#[cfg(test)]` (a `mod … { … }` or a single item up to its
/// closing brace or semicolon).
fn strip_cfg_test(code: &str) -> String {
    let mut s: Vec<char> = code.chars().collect();
    let pat: Vec<char> = "#[cfg(test)]".chars().collect();
    let mut i = 0;
    while i + pat.len() <= s.len() {
        if s[i..i + pat.len()] == pat[..] {
            let mut j = i + pat.len();
            let mut depth = 0i32;
            while j < s.len() {
                match s[j] {
                    '{' => depth += 1,
                    '}' => {
                        depth -= 1;
                        if depth == 0 {
                            j += 1;
                            break;
                        }
                    }
                    ';' if depth == 0 => {
                        j += 1;
                        break;
                    }
                    _ => {}
                }
                j += 1;
            }
            let end = j.min(s.len());
            for c in &mut s[i..end] {
                if *c != '\n' {
                    *c = ' ';
                }
            }
            i = j;
        } else {
            i += 1;
        }
    }
    s.into_iter().collect()
}

/// `(line, layer)` of every `<root>::<layer>` path in `code`.
fn uses(code: &str, root: &str) -> Vec<(usize, String)> {
    let mut found = Vec::new();
    let needle = format!("{root}::");
    for (n, line) in code.lines().enumerate() {
        let mut rest = line;
        while let Some(k) = rest.find(&needle) {
            let before_ok = rest[..k]
                .chars()
                .last()
                .is_none_or(|c| !(c.is_alphanumeric() || c == '_'));
            let after = &rest[k + needle.len()..];
            let name: String = after
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            if before_ok && !name.is_empty() {
                found.push((n + 1, name));
            }
            rest = after;
        }
    }
    found
}

#[test]
fn no_module_imports_a_layer_above_it() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let table = allowed();
    let mut files = Vec::new();
    rust_files(&root, &mut files);
    files.sort();
    let mut violations = Vec::new();
    let mut checked = 0;
    for f in &files {
        let rel = f.strip_prefix(&root).unwrap();
        let first = rel
            .components()
            .next()
            .unwrap()
            .as_os_str()
            .to_string_lossy();
        let layer = first.trim_end_matches(".rs").to_string();
        if layer == "lib" || layer == "main" {
            continue;
        }
        let Some(ok) = table.get(layer.as_str()) else {
            violations.push(format!(
                "{}: top-level module `{layer}` is not in the layer table of tests/layering.rs",
                rel.display()
            ));
            continue;
        };
        let code = code_only(&std::fs::read_to_string(f).unwrap());
        let root_name = if layer == "cli" { "symtrack" } else { "crate" };
        for (line, used) in uses(&code, root_name) {
            checked += 1;
            if used != layer && !ok.contains(&used.as_str()) {
                violations.push(format!(
                    "{}:{line}: layer `{layer}` uses `{used}`, which is not below it",
                    rel.display()
                ));
            }
        }
        if layer == "cli" && !uses(&code, "crate").is_empty() {
            // The binary's modules reach the library as `symtrack::…` only.
            for (line, used) in uses(&code, "crate") {
                if used != "cli" {
                    violations.push(format!(
                        "{}:{line}: cli uses `crate::{used}` (the library is `symtrack::`)",
                        rel.display()
                    ));
                }
            }
        }
    }
    assert!(violations.is_empty(), "{}", violations.join("\n"));
    // Today ≈ 90 cross-module paths (most files reach siblings through `super::`).
    assert!(
        checked > 50,
        "only {checked} paths found: is the scan broken?"
    );
}

/// The scanner itself: comments, strings and test modules do not count; real paths do.
#[test]
fn scanner_sees_code_and_ignores_comments_strings_and_tests() {
    let src = r##"
use crate::model::pad; // crate::config in a comment
/// doc crate::monitor
let s = "crate::bag in a string";
let r = r#"crate::node"#;
fn f() { crate::predict::predict(); }
#[cfg(test)]
mod tests { use crate::config::load; }
let c = 'x';
"##;
    let got: Vec<String> = uses(&code_only(src), "crate")
        .into_iter()
        .map(|(_, m)| m)
        .collect();
    assert_eq!(got, ["model", "predict"]);
}
