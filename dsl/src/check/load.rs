//! Reading the root file and its imports (depth first, each file once), with missing-file and
//! import-cycle diagnostics at the `import` statement.

use std::path::{Component, Path, PathBuf};

use crate::ast::{Statement, StmtKind};
use crate::diagnostic::Diagnostic;
use crate::source::{Loader, SourceMap};

/// All statements of the root file and of every file it imports, imports first.
pub(super) fn load_all(
    root: &Path,
    text: String,
    loader: &dyn Loader,
    sources: &mut SourceMap,
    diags: &mut Vec<Diagnostic>,
) -> Vec<Statement> {
    let mut out = Vec::new();
    let root = normalize(root);
    let id = sources.add(root.clone(), text);
    let mut stack = vec![root];
    visit(id, loader, sources, diags, &mut stack, &mut out);
    out
}

fn visit(
    id: usize,
    loader: &dyn Loader,
    sources: &mut SourceMap,
    diags: &mut Vec<Diagnostic>,
    stack: &mut Vec<PathBuf>,
    out: &mut Vec<Statement>,
) {
    let (file, errors) = crate::parser::parse(id, sources.text(id));
    diags.extend(errors);
    let dir = sources
        .path(id)
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_default();
    for stmt in &file.statements {
        let StmtKind::Import { path } = &stmt.kind else {
            continue;
        };
        let target = normalize(&dir.join(&path.value));
        if let Some(pos) = stack.iter().position(|p| *p == target) {
            let chain: Vec<String> = stack[pos..]
                .iter()
                .chain([&target])
                .map(|p| p.display().to_string())
                .collect();
            diags.push(
                Diagnostic::error(
                    "E0802",
                    format!("import cycle: {}", chain.join(" -> ")),
                    path.span,
                )
                .label("this import closes the cycle")
                .hint("move the shared declarations into a file that both can import"),
            );
            continue;
        }
        if sources.find(&target).is_some() {
            continue; // already loaded through another import
        }
        match loader.load(&target) {
            Err(e) => diags.push(
                Diagnostic::error(
                    "E0801",
                    format!("cannot import `{}`: {e}", path.value),
                    path.span,
                )
                .label(format!("looked for {}", target.display()))
                .hint("import paths are relative to the importing file"),
            ),
            Ok(text) => {
                let child = sources.add(target.clone(), text);
                stack.push(target);
                visit(child, loader, sources, diags, stack, out);
                stack.pop();
            }
        }
    }
    out.extend(file.statements);
}

/// Removes `.` and resolves `..` lexically, so that one file has one name.
fn normalize(p: &Path) -> PathBuf {
    let mut out = PathBuf::new();
    for c in p.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir => {
                // `..` cancels a normal component; above the start of a relative path it
                // stays (`../../x` is two levels up, not one).
                let climbs = matches!(
                    out.components().next_back(),
                    None | Some(Component::ParentDir)
                );
                if climbs || !out.pop() {
                    out.push("..");
                }
            }
            other => out.push(other.as_os_str()),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::normalize;
    use std::path::Path;

    #[test]
    fn parent_components_above_a_relative_start_are_kept() {
        assert_eq!(
            normalize(Path::new("../../work/a.chain")),
            Path::new("../../work/a.chain")
        );
        assert_eq!(
            normalize(Path::new("x/../../y/./a.chain")),
            Path::new("../y/a.chain")
        );
        assert_eq!(
            normalize(Path::new("m/common/../a.chain")),
            Path::new("m/a.chain")
        );
        assert_eq!(
            normalize(Path::new("/tmp/fb/../../w/a.chain")),
            Path::new("/w/a.chain")
        );
    }
}
