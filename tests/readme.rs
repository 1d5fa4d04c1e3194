//! The README followed top to bottom, as a newcomer would: every `sh` block in order, from the
//! repository's root, with the built `plumb` on the PATH, writing into a fresh `demo/`.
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
    line: usize,
    command: String,
    expect: Option<String>,
    code: i32,
}

/// The `sh` blocks' commands, in order.
fn examples(readme: &str) -> Vec<Example> {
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
        out.push(Example { line: start, command, expect, code });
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

#[test]
fn the_readme_examples_run_in_order_and_leave_the_checkout_clean() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let readme = std::fs::read_to_string(root.join("README.md")).unwrap();
    let examples = examples(&readme);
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
                "README.md:{}: `{}` reads {r}, which is neither shipped nor made by an earlier example",
                ex.line,
                ex.command
            );
        }
        for w in &writes {
            assert!(w.starts_with("demo/"), "README.md:{}: `{}` writes {w} outside demo/", ex.line, ex.command);
            if let Some(first) = written.insert(w.clone(), ex.line) {
                panic!("README.md:{}: `{}` overwrites {w}, written at line {first}", ex.line, ex.command);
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
            "README.md:{}: `{}` exits {:?}, not {}:\n{said}",
            ex.line,
            ex.command,
            out.status.code(),
            ex.code
        );
        if let Some(e) = &ex.expect {
            let flat = said.split_whitespace().collect::<Vec<_>>().join(" ");
            assert!(flat.contains(e.as_str()), "README.md:{}: `{}` does not print '{e}':\n{said}", ex.line, ex.command);
        }
        for w in writes.iter().filter(|w| !w.contains('$') && ex.code == 0) {
            assert!(root.join(w).exists(), "README.md:{}: `{}` did not write {w}", ex.line, ex.command);
        }
        ran += 1;
    }
    assert!(ran >= 30, "{ran} examples ran");
    match (before, git_status(&root)) {
        (Some(b), Some(a)) => assert_eq!(a, b, "the examples changed `git status`"),
        _ => eprintln!("not a git checkout: `git status` not compared"),
    }
}
