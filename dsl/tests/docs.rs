//! The examples of docs/language.md are tests: every ```chain block parses and is in canonical
//! layout, all of them together form a model that checks without a diagnostic, and every
//! ```chain-fail CODE block fails with that code.

use std::path::Path;

use skychain_dsl::source::MemoryLoader;

const DOC: &str = include_str!("../../docs/language.md");

/// `(info string, code)` of every fenced block whose info string starts with `chain`.
fn blocks() -> Vec<(String, String)> {
    let mut out = Vec::new();
    let mut current: Option<(String, String)> = None;
    for line in DOC.lines() {
        match &mut current {
            None => {
                if let Some(info) = line.strip_prefix("```chain") {
                    current = Some((format!("chain{info}"), String::new()));
                }
            }
            Some((_, code)) if line.starts_with("```") => {
                let _ = code;
                out.push(current.take().expect("inside a block"));
            }
            Some((_, code)) => {
                code.push_str(line);
                code.push('\n');
            }
        }
    }
    out
}

/// The file the doc's import example reads.
fn loader() -> MemoryLoader {
    let mut loader = MemoryLoader::default();
    loader.files.insert(
        "docs/shared/constants.chain".into(),
        "const shared_gravity = 9.81 m/s^2\n".into(),
    );
    loader
}

#[test]
fn every_example_parses_and_is_formatted() {
    let blocks = blocks();
    assert!(blocks.len() >= 15, "only {} examples", blocks.len());
    for (info, code) in blocks.iter().filter(|(i, _)| i == "chain") {
        let formatted = skychain_dsl::fmt::format_source(code)
            .unwrap_or_else(|_| panic!("{info} does not parse:\n{code}"));
        assert_eq!(&formatted, code, "example not in canonical layout");
    }
}

#[test]
fn the_examples_together_check_cleanly() {
    let model: String = blocks()
        .into_iter()
        .filter(|(i, _)| i == "chain")
        .map(|(_, c)| c)
        .collect();
    let out = skychain_dsl::check_source(Path::new("docs/language.chain"), model, &loader());
    assert!(out.diagnostics.is_empty(), "{}", out.render());
}

#[test]
fn the_failing_examples_fail_with_their_code() {
    let fails: Vec<_> = blocks()
        .into_iter()
        .filter(|(i, _)| i.starts_with("chain-fail"))
        .collect();
    assert!(!fails.is_empty());
    for (info, code) in fails {
        let expected = info.trim_start_matches("chain-fail").trim();
        let out = skychain_dsl::check_source(Path::new("docs/fail.chain"), code.clone(), &loader());
        assert!(
            out.diagnostics.iter().any(|d| d.code == expected),
            "{code} should fail with {expected}:\n{}",
            out.render()
        );
    }
}
