//! docs/tutorial.md, followed verbatim: every file it shows is written, every command it
//! shows is run (in a fresh directory) and its output compared with what the tutorial
//! prints.
//!
//! The tutorial's conventions, which this test reads:
//! - a ```` ```chain ```` block whose first line is `// file: NAME` is written to `NAME`;
//!   one whose first line is `// append: NAME` is appended to it;
//! - a ```` ```console ```` block holds commands, each on a line starting with `$ `, followed
//!   by the output it prints (stdout, then stderr) up to the next `$ ` line. `skychain` is
//!   this build's binary; a command that fails ends its output with the line `[exit 1]`.
//! - Matching: a line `...` matches any number of lines; `[..]` within a line matches any
//!   text (timings, for instance). Trailing spaces are ignored.
//!
//! `UPDATE_TUTORIAL=1` prints the actual outputs instead of failing, to review a change.

use std::path::{Path, PathBuf};
use std::process::Command;

enum Step {
    Write {
        name: String,
        text: String,
        append: bool,
    },
    Run {
        line: usize,
        args: Vec<String>,
        expected: Vec<String>,
    },
}

fn steps(doc: &str) -> Vec<Step> {
    let mut out = Vec::new();
    let mut lines = doc.lines().enumerate().peekable();
    while let Some((_, line)) = lines.next() {
        let fence = line.trim_start();
        if fence == "```chain" {
            let mut body = Vec::new();
            for (_, l) in lines.by_ref() {
                if l.trim_start() == "```" {
                    break;
                }
                body.push(l);
            }
            let first = body.first().copied().unwrap_or("");
            let (name, append) = if let Some(n) = first.strip_prefix("// file: ") {
                (n.trim().to_string(), false)
            } else if let Some(n) = first.strip_prefix("// append: ") {
                (n.trim().to_string(), true)
            } else {
                continue; // an illustration, not a file of the tutorial
            };
            let mut text = body[1..].join("\n");
            text.push('\n');
            out.push(Step::Write { name, text, append });
        } else if fence == "```console" {
            let mut current: Option<Step> = None;
            for (i, l) in lines.by_ref() {
                if l.trim_start() == "```" {
                    break;
                }
                if let Some(cmd) = l.strip_prefix("$ ") {
                    if let Some(s) = current.take() {
                        out.push(s);
                    }
                    current = Some(Step::Run {
                        line: i + 1,
                        args: cmd.split_whitespace().map(str::to_string).collect(),
                        expected: Vec::new(),
                    });
                } else if let Some(Step::Run { expected, .. }) = current.as_mut() {
                    expected.push(l.trim_end().to_string());
                }
            }
            if let Some(s) = current.take() {
                out.push(s);
            }
        }
    }
    out
}

/// `line` matches `pattern` where each `[..]` of the pattern matches any text.
fn line_matches(pattern: &str, line: &str) -> bool {
    let parts: Vec<&str> = pattern.split("[..]").collect();
    if parts.len() == 1 {
        return pattern == line;
    }
    let Some(mut rest) = line.strip_prefix(parts[0]) else {
        return false;
    };
    for (k, part) in parts.iter().enumerate().skip(1) {
        if k == parts.len() - 1 {
            return rest.ends_with(part);
        }
        match rest.find(part) {
            Some(i) => rest = &rest[i + part.len()..],
            None => return false,
        }
    }
    true
}

/// `actual` matches `expected`, where an expected line `...` matches any number of lines.
fn lines_match(expected: &[String], actual: &[String]) -> bool {
    match expected.split_first() {
        None => actual.is_empty(),
        Some((e, rest)) if e == "..." => {
            (0..=actual.len()).any(|k| lines_match(rest, &actual[k..]))
        }
        Some((e, rest)) => {
            !actual.is_empty() && line_matches(e, &actual[0]) && lines_match(rest, &actual[1..])
        }
    }
}

fn skychain_in(dir: &Path, args: &[String]) -> Vec<String> {
    let out = Command::new(env!("CARGO_BIN_EXE_skychain"))
        .args(args)
        .current_dir(dir)
        .env("NO_COLOR", "1")
        .output()
        .expect("the skychain binary runs");
    let mut lines: Vec<String> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .chain(String::from_utf8_lossy(&out.stderr).lines())
        .map(|l| l.trim_end().to_string())
        .collect();
    if !out.status.success() {
        lines.push(format!("[exit {}]", out.status.code().unwrap_or(-1)));
    }
    lines
}

#[test]
fn the_tutorial_runs_verbatim() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let doc = std::fs::read_to_string(root.join("docs/tutorial.md")).expect("docs/tutorial.md");
    let steps = steps(&doc);
    assert!(
        steps
            .iter()
            .filter(|s| matches!(s, Step::Run { .. }))
            .count()
            >= 8,
        "the tutorial shows its commands"
    );
    let dir: PathBuf =
        std::env::temp_dir().join(format!("skychain-tutorial-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let update = std::env::var_os("UPDATE_TUTORIAL").is_some();
    let mut failures = Vec::new();
    for step in &steps {
        match step {
            Step::Write { name, text, append } => {
                let path = dir.join(name);
                let mut content = if *append {
                    std::fs::read_to_string(&path)
                        .unwrap_or_else(|_| panic!("append to {name} before it is written"))
                } else {
                    String::new()
                };
                content.push_str(text);
                std::fs::write(&path, content).unwrap();
            }
            Step::Run {
                line,
                args,
                expected,
            } => {
                assert_eq!(
                    args.first().map(String::as_str),
                    Some("skychain"),
                    "line {line}"
                );
                let actual = skychain_in(&dir, &args[1..]);
                // The block's trailing blank lines are layout, not output.
                let mut expected = expected.clone();
                while expected.last().is_some_and(String::is_empty) {
                    expected.pop();
                }
                if update {
                    println!("--- docs/tutorial.md:{line}: $ {}", args.join(" "));
                    for l in &actual {
                        println!("{l}");
                    }
                } else if !lines_match(&expected, &actual) {
                    failures.push(format!(
                        "docs/tutorial.md:{line}: $ {}\n--- expected\n{}\n--- actual\n{}",
                        args.join(" "),
                        expected.join("\n"),
                        actual.join("\n")
                    ));
                }
            }
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
}

#[test]
fn the_matcher_reads_the_conventions() {
    assert!(line_matches("took [..] s", "took 1.25 s"));
    assert!(line_matches("[..]", "anything"));
    assert!(!line_matches("took [..] s", "took 1.25 ms!"));
    let v = |s: &[&str]| s.iter().map(|x| x.to_string()).collect::<Vec<_>>();
    assert!(lines_match(
        &v(&["a", "...", "d"]),
        &v(&["a", "b", "c", "d"])
    ));
    assert!(lines_match(&v(&["a", "..."]), &v(&["a"])));
    assert!(!lines_match(&v(&["a", "d"]), &v(&["a", "b", "d"])));
}
