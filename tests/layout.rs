//! The layout says what the code does: no two modules of `src/` import each other (a module
//! and its own submodules aside), so each shared type lives where both can take it from below.
//! The one pair allowed is the wizard's state and its views: `ui::app` calls the views once a
//! frame, and the views read and change its state.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// Every module of `src/` (`calib::fit`, `io::text::rows`, …) and its file's text, without
/// comments and tests.
fn modules(root: &Path) -> BTreeMap<String, String> {
    let mut out = BTreeMap::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(dir) = stack.pop() {
        for e in std::fs::read_dir(&dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
                continue;
            }
            if p.extension().is_none_or(|x| x != "rs") {
                continue;
            }
            let rel = p.strip_prefix(root).unwrap().with_extension("");
            let mut parts: Vec<String> = rel.iter().map(|s| s.to_string_lossy().into_owned()).collect();
            if matches!(parts.last().map(String::as_str), Some("mod" | "lib" | "main")) {
                parts.pop();
            }
            let text = std::fs::read_to_string(&p).unwrap();
            let text = text.split("#[cfg(test)]").next().unwrap_or_default();
            let code: String =
                text.lines().map(|l| l.split("//").next().unwrap_or_default()).collect::<Vec<_>>().join("\n");
            out.insert(parts.join("::"), code);
        }
    }
    out
}

/// The module a path names (`super::lm::Problem` from `calib::fit` is `calib::lm`).
fn resolve(names: &BTreeSet<String>, at: &str, path: &str) -> Option<String> {
    let mut parts: Vec<&str> = path.split("::").collect();
    let mut base: Vec<&str> = if at.is_empty() { Vec::new() } else { at.split("::").collect() };
    match parts.first().copied() {
        Some("crate") => {
            base.clear();
            parts.remove(0);
        }
        Some("super") => {
            while parts.first() == Some(&"super") {
                base.pop();
                parts.remove(0);
            }
        }
        Some("self") => {
            parts.remove(0);
        }
        _ => return None,
    }
    (0..=parts.len())
        .rev()
        .map(|i| base.iter().chain(&parts[..i]).copied().collect::<Vec<_>>().join("::"))
        .find(|m| names.contains(m))
}

#[test]
fn no_two_modules_import_each_other() {
    let mods = modules(&Path::new(env!("CARGO_MANIFEST_DIR")).join("src"));
    let names: BTreeSet<String> = mods.keys().cloned().collect();
    let mut uses: BTreeMap<&str, BTreeSet<String>> = BTreeMap::new();
    for (m, code) in &mods {
        let set = uses.entry(m).or_default();
        let bytes = code.as_bytes();
        let mut i = 0;
        while let Some(at) = code[i..].find(['c', 's']).map(|k| k + i) {
            i = at + 1;
            if at > 0 && (bytes[at - 1].is_ascii_alphanumeric() || bytes[at - 1] == b'_') {
                continue;
            }
            let rest = &code[at..];
            if !(rest.starts_with("crate::") || rest.starts_with("super::") || rest.starts_with("self::")) {
                continue;
            }
            let path: String = rest.chars().take_while(|c| c.is_alphanumeric() || *c == '_' || *c == ':').collect();
            let path = path.trim_end_matches(':');
            // `use super::{a, b}`: each name of the group.
            let group = rest[path.len()..].strip_prefix("::{").and_then(|g| g.split('}').next());
            let mut paths = vec![path.to_string()];
            for item in group.into_iter().flat_map(|g| g.split(',')) {
                let item = item.split_whitespace().next().unwrap_or_default();
                paths.push(format!("{path}::{item}"));
            }
            for p in paths {
                if let Some(r) = resolve(&names, m, &p).filter(|r| r != m) {
                    set.insert(r);
                }
            }
        }
    }
    let within = |a: &str, b: &str| a.is_empty() || b.starts_with(&format!("{a}::"));
    let allowed = [("ui::app", "ui::steps")];
    let mut circles = Vec::new();
    for (a, set) in &uses {
        for b in set {
            if a < &b.as_str()
                && uses.get(b.as_str()).is_some_and(|s| s.contains(*a))
                && !within(a, b)
                && !within(b, a)
                && !allowed.contains(&(*a, b.as_str()))
            {
                circles.push(format!("{a} ↔ {b}"));
            }
        }
    }
    assert!(circles.is_empty(), "modules that import each other: {circles:?}");
    // The check sees imports at all: the reader's parts import their parent.
    assert!(uses["calib::fit"].contains("calib::lm") && uses["io::bag"].contains("io::read_error"));
}
