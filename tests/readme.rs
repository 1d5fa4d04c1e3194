//! The README and its pages (`docs/`) followed top to bottom, as a newcomer would: every `sh`
//! block in order — the README's, then the command line's page and the others — from the
//! repository's root, with the built `plumb` on the PATH, writing into a fresh `demo/`; and
//! every link between them leads to a file and a heading or anchor that exists.
//!
//! Each command must succeed (or exit with the code its `# exits N` comment gives) and print
//! what its `# → …` comment says (whitespace runs count
//! as one space); every file it reads must exist before it runs (shipped, or made by an
//! earlier example); no example may write a file another one wrote; every output goes into
//! `demo/`; and `git status` must be the same afterwards (the scratch folder is ignored).
//! `cargo` lines (the install step) are not run: the test has the binary already.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

/// One command of the README: its line number, its text (continuations joined), what its
/// comment says it prints (`# → text`) and its exit code (`# exits N`, else 0).
struct Example {
    /// The page and the line.
    file: &'static str,
    line: usize,
    command: String,
    expect: Option<String>,
    code: i32,
}

/// The `sh` blocks' commands, in order.
fn examples(file: &'static str, readme: &str) -> Vec<Example> {
    let mut out = Vec::new();
    let mut in_sh = false;
    let mut pending: Option<(usize, String)> = None;
    for (i, raw) in readme.lines().enumerate() {
        let line = raw.trim_end();
        if line.starts_with("```") {
            in_sh = line == "```sh";
            continue;
        }
        if !in_sh {
            continue;
        }
        let (start, mut text) = pending.take().unwrap_or((i + 1, String::new()));
        if let Some(body) = line.strip_suffix('\\') {
            text.push_str(body.trim());
            text.push(' ');
            pending = Some((start, text));
            continue;
        }
        text.push_str(line.trim());
        let (command, comment) = match text.find(" # ").or_else(|| text.starts_with("# ").then_some(0)) {
            Some(at) => (text[..at].trim().to_string(), Some(text[at + 2..].trim().to_string())),
            None => (text.trim().to_string(), None),
        };
        if command.is_empty() {
            continue;
        }
        let mut comment = comment.unwrap_or_default();
        let mut code = 0;
        if let Some(rest) = comment.strip_prefix("exits ") {
            let (n, rest) = rest.split_once(' ').unwrap_or((rest, ""));
            code = n.parse().expect("`# exits N`");
            comment = rest.trim().to_string();
        }
        let expect = comment.strip_prefix("→ ").map(|e| e.trim().to_string());
        out.push(Example { file, line: start, command, expect, code });
    }
    out
}

/// The files a command writes (the values of its output flags and of `>` redirections) and
/// the paths it reads (every other word that names a file or a folder with a slash).
fn files(command: &str) -> (Vec<String>, Vec<String>) {
    let words: Vec<&str> = command.split_whitespace().collect();
    let (mut writes, mut reads) = (Vec::new(), Vec::new());
    let output_flags = ["--out", "-o", "--truth", "--kalibr", "--csv", ">"];
    let mut i = 0;
    while i < words.len() {
        let w = words[i];
        if output_flags.contains(&w) && i + 1 < words.len() {
            writes.push(words[i + 1].to_string());
            i += 2;
            continue;
        }
        // Names that are not files.
        if ["--rostopic", "--topic"].contains(&w) {
            i += 2;
            continue;
        }
        let path = w.strip_prefix("replay:").map(|p| p.split('@').next().unwrap_or(p)).unwrap_or(w);
        if path.contains('/') && !path.starts_with('-') && !path.contains('$') && !path.contains('*') {
            reads.push(path.to_string());
        }
        i += 1;
    }
    (writes, reads)
}

fn git_status(root: &Path) -> Option<String> {
    let out =
        Command::new("git").args(["status", "--porcelain", "--untracked-files=all"]).current_dir(root).output().ok()?;
    out.status.success().then(|| String::from_utf8_lossy(&out.stdout).into_owned())
}

/// The README and its pages, in the order a newcomer reads them.
const PAGES: [&str; 5] = ["README.md", "docs/cli.md", "docs/files.md", "docs/figures.md", "docs/tests.md"];

/// The anchors of a page: its headings (GitHub's way: lower case, punctuation dropped,
/// spaces to '-') and its `<a id>`s.
fn anchors(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    for line in text.lines() {
        if let Some(h) = line.strip_prefix('#').map(|h| h.trim_start_matches('#').trim()) {
            let slug: String = h
                .to_lowercase()
                .chars()
                .filter(|c| c.is_alphanumeric() || *c == ' ' || *c == '-' || *c == '_')
                .map(|c| if c == ' ' { '-' } else { c })
                .collect();
            out.push(slug);
        }
        let mut rest = line;
        while let Some(at) = rest.find("<a id=\"") {
            let tail = &rest[at + 7..];
            let end = tail.find('"').unwrap_or(0);
            out.push(tail[..end].to_string());
            rest = &tail[end..];
        }
    }
    out
}

#[test]
fn every_link_between_the_pages_leads_somewhere() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let mut checked = 0;
    for page in PAGES {
        let text = std::fs::read_to_string(root.join(page)).unwrap();
        let dir = Path::new(page).parent().unwrap_or(Path::new(""));
        let mut rest = text.as_str();
        while let Some(at) = rest.find("](") {
            let tail = &rest[at + 2..];
            let end = tail.find(')').unwrap_or(tail.len());
            let link = &tail[..end];
            rest = &tail[end..];
            if link.starts_with("http") || link.contains(' ') {
                continue;
            }
            let (file, anchor) = link.split_once('#').unwrap_or((link, ""));
            let target = if file.is_empty() { root.join(page) } else { root.join(dir).join(file) };
            assert!(target.exists(), "{page}: the link ({link}) leads to no file");
            if !anchor.is_empty() {
                let t = std::fs::read_to_string(&target).unwrap();
                assert!(
                    anchors(&t).iter().any(|a| a == anchor),
                    "{page}: the link ({link}) leads to no heading or anchor"
                );
            }
            checked += 1;
        }
    }
    assert!(checked > 20, "{checked} links checked");
}

#[test]
fn the_readme_examples_run_in_order_and_leave_the_checkout_clean() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let mut examples = Vec::new();
    for page in PAGES {
        examples.extend(self::examples(page, &std::fs::read_to_string(root.join(page)).unwrap()));
    }
    assert!(examples.len() >= 30, "only {} examples found", examples.len());
    let bin = PathBuf::from(env!("CARGO_BIN_EXE_plumb"));
    let path = format!("{}:{}", bin.parent().unwrap().display(), std::env::var("PATH").unwrap_or_default());
    let demo = root.join("demo");
    let _ = std::fs::remove_dir_all(&demo);
    // The data folder (catalogue) of these runs, fresh too.
    let _ = std::fs::remove_dir_all(concat!(env!("CARGO_TARGET_TMPDIR"), "/plumb-home-readme"));
    let before = git_status(&root);
    let mut written: BTreeMap<String, usize> = BTreeMap::new();
    let mut ran = 0;
    for ex in &examples {
        if ex.command.starts_with("cargo ") {
            continue;
        }
        let (writes, reads) = files(&ex.command);
        for r in &reads {
            assert!(
                root.join(r).exists() || written.contains_key(r),
                "{}:{}: `{}` reads {r}, which is neither shipped nor made by an earlier example",
                ex.file,
                ex.line,
                ex.command
            );
        }
        for w in &writes {
            assert!(w.starts_with("demo/"), "{}:{}: `{}` writes {w} outside demo/", ex.file, ex.line, ex.command);
            if let Some(first) = written.insert(w.clone(), ex.line) {
                panic!("{}:{}: `{}` overwrites {w}, written at line {first}", ex.file, ex.line, ex.command);
            }
        }
        let out = Command::new("sh")
            .arg("-c")
            .arg(&ex.command)
            .current_dir(&root)
            .env("PATH", &path)
            .env("PLUMB_HOME", concat!(env!("CARGO_TARGET_TMPDIR"), "/plumb-home-readme"))
            .output()
            .unwrap();
        let said = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
        assert_eq!(
            out.status.code(),
            Some(ex.code),
            "{}:{}: `{}` exits {:?}, not {}:\n{said}",
            ex.file,
            ex.line,
            ex.command,
            out.status.code(),
            ex.code
        );
        if let Some(e) = &ex.expect {
            let flat = said.split_whitespace().collect::<Vec<_>>().join(" ");
            assert!(
                flat.contains(e.as_str()),
                "{}:{}: `{}` does not print '{e}':\n{said}",
                ex.file,
                ex.line,
                ex.command
            );
        }
        for w in writes.iter().filter(|w| !w.contains('$') && ex.code == 0) {
            assert!(root.join(w).exists(), "{}:{}: `{}` did not write {w}", ex.file, ex.line, ex.command);
        }
        ran += 1;
    }
    assert!(ran >= 30, "{ran} examples ran");
    match (before, git_status(&root)) {
        (Some(b), Some(a)) => assert_eq!(a, b, "the examples changed `git status`"),
        _ => eprintln!("not a git checkout: `git status` not compared"),
    }
}
