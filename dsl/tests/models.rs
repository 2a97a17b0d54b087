//! Data-driven tests over `tests/models/` (workspace root):
//! * `pass/*.chain` must check without errors; the IR dump must equal `pass/NAME.ir`;
//! * `fail/*.chain` must fail; the rendered diagnostics must equal `fail/NAME.stderr`;
//! * every pass file, `models/fireball.chain`, `models/ldb.chain`, `models/common/*.chain` and
//!   `models/examples/*.chain` round-trip through the formatter: `fmt(fmt(x)) == fmt(x)` and
//!   the syntax tree is unchanged.
//!
//! `UPDATE_EXPECT=1 cargo test -p skychain-dsl --test models` rewrites the golden files.

use std::path::{Path, PathBuf};

use skychain_dsl::source::Loader;

/// Reads files relative to the workspace root, so that diagnostics name `tests/models/...`.
struct RootLoader(PathBuf);

impl Loader for RootLoader {
    fn load(&self, path: &Path) -> Result<String, String> {
        std::fs::read_to_string(self.0.join(path)).map_err(|_| "no such file".to_string())
    }
}

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("dsl/ is inside the workspace")
        .to_path_buf()
}

/// The `.chain` files directly in `dir` (relative to the root), sorted.
fn chain_files(dir: &str) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(root().join(dir))
        .unwrap_or_else(|e| panic!("cannot list {dir}: {e}"))
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "chain"))
        .map(|p| Path::new(dir).join(p.file_name().expect("a file")))
        .collect();
    files.sort();
    files
}

/// Compares `actual` with the golden file, or rewrites it under UPDATE_EXPECT=1.
fn expect(golden: &Path, actual: &str) -> Result<(), String> {
    let path = root().join(golden);
    if std::env::var_os("UPDATE_EXPECT").is_some() {
        std::fs::write(&path, actual).map_err(|e| e.to_string())?;
        return Ok(());
    }
    let expected = std::fs::read_to_string(&path).unwrap_or_default();
    if expected == actual {
        Ok(())
    } else {
        Err(format!(
            "{} differs:\n--- expected\n{expected}\n--- actual\n{actual}",
            golden.display()
        ))
    }
}

#[test]
fn pass_cases_check_and_match_their_ir() {
    let loader = RootLoader(root());
    let files = chain_files("tests/models/pass");
    assert!(files.len() >= 6, "pass cases missing");
    let mut failures = Vec::new();
    for f in &files {
        let out = skychain_dsl::check_file(f, &loader).expect("readable");
        let Some(m) = &out.module else {
            failures.push(format!("{} has errors:\n{}", f.display(), out.render()));
            continue;
        };
        if let Err(e) = expect(&f.with_extension("ir"), &m.dump()) {
            failures.push(e);
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn fail_cases_report_their_diagnostics() {
    let loader = RootLoader(root());
    let files = chain_files("tests/models/fail");
    assert!(files.len() >= 40, "only {} fail cases", files.len());
    let mut failures = Vec::new();
    for f in &files {
        let out = skychain_dsl::check_file(f, &loader).expect("readable");
        if !out.has_errors() || out.module.is_some() {
            failures.push(format!("{} checks without errors", f.display()));
            continue;
        }
        if let Err(e) = expect(&f.with_extension("stderr"), &out.render()) {
            failures.push(e);
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn models_check_cleanly() {
    let loader = RootLoader(root());
    let mut files = vec![
        PathBuf::from("models/fireball.chain"),
        PathBuf::from("models/ldb.chain"),
    ];
    files.extend(chain_files("models/examples"));
    assert!(files.len() >= 5);
    for f in &files {
        let out = skychain_dsl::check_file(f, &loader).expect("readable");
        assert!(
            out.diagnostics.is_empty(),
            "{}:\n{}",
            f.display(),
            out.render()
        );
        // the IR the compiler will consume, as a reviewable golden file
        let stem = f.file_stem().expect("a file name").to_string_lossy();
        let m = out.module.as_ref().expect("checked without errors");
        let golden = Path::new("dsl/tests/out").join(format!("{stem}.ir"));
        expect(&golden, &m.dump()).unwrap_or_else(|e| panic!("{e}"));
    }
}

/// The Debug form of a syntax tree with every span blanked.
fn without_spans(file: &skychain_dsl::ast::File) -> String {
    let text = format!("{:?}", file.statements);
    let mut out = String::with_capacity(text.len());
    let mut rest = text.as_str();
    while let Some(i) = rest.find("Span(") {
        out.push_str(&rest[..i]);
        out.push_str("Span");
        rest = &rest[i..];
        rest = &rest[rest.find(')').map_or(rest.len(), |j| j + 1)..];
    }
    out.push_str(rest);
    out
}

#[test]
fn formatting_is_idempotent_and_keeps_the_tree() {
    let mut files = chain_files("tests/models/pass");
    files.push(PathBuf::from("models/fireball.chain"));
    files.push(PathBuf::from("models/ldb.chain"));
    files.extend(chain_files("models/common"));
    files.extend(chain_files("models/examples"));
    for f in &files {
        let text = std::fs::read_to_string(root().join(f)).expect("readable");
        let (ast, errors) = skychain_dsl::parser::parse(0, &text);
        assert!(errors.is_empty(), "{}: syntax errors", f.display());
        let once = skychain_dsl::fmt::format(&ast, &text);
        let (ast_once, errors) = skychain_dsl::parser::parse(0, &once);
        assert!(
            errors.is_empty(),
            "{}: the formatted text does not parse:\n{once}",
            f.display()
        );
        assert_eq!(
            without_spans(&ast),
            without_spans(&ast_once),
            "{}: formatting changed the tree",
            f.display()
        );
        assert_eq!(
            ast.comments.len(),
            ast_once.comments.len(),
            "{}: comments lost",
            f.display()
        );
        let twice = skychain_dsl::fmt::format(&ast_once, &once);
        assert_eq!(once, twice, "{}: formatting is not idempotent", f.display());
    }
}

#[test]
fn models_are_formatted() {
    let mut files = vec![
        PathBuf::from("models/fireball.chain"),
        PathBuf::from("models/ldb.chain"),
    ];
    files.extend(chain_files("models/common"));
    files.extend(chain_files("models/examples"));
    for f in &files {
        let text = std::fs::read_to_string(root().join(f)).expect("readable");
        let formatted = skychain_dsl::fmt::format_source(&text).expect("parses");
        assert_eq!(
            text,
            formatted,
            "{} is not in canonical layout (run skychain fmt)",
            f.display()
        );
    }
}
