//! Writing a tuned model back as `.chain` text (`tune --out`): the source with the initial
//! values of its `tunable` statements replaced by the tuned ones (scalars: the written
//! number rescaled, keeping its unit; transfer functions: `(num) / (den)` in the grammar's
//! number syntax), and its `import` paths rebased when the file goes to another directory.

use std::path::{Path, PathBuf};

use skychain_dsl::ast::{ExprKind, StmtKind};
use skychain_runtime::plant::{Tunable, TunableKind};

/// A number as the `.chain` grammar reads it (shortest round-trip text, exponent form
/// for very small or large magnitudes; never a sign).
fn number_text(x: f64) -> String {
    let a = x.abs();
    if a != 0.0 && !(1e-3..1e7).contains(&a) {
        format!("{a:e}")
    } else {
        format!("{a}")
    }
}

/// `x` to 15 significant digits (the rescaling of a written number adds rounding noise).
fn round_digits(x: f64) -> f64 {
    format!("{x:.14e}").parse().unwrap_or(x)
}

/// A polynomial in `s` (descending coefficients) as `.chain` text.
fn poly_text(c: &[f64]) -> String {
    let n = c.len().saturating_sub(1);
    let mut out = String::new();
    for (i, &x) in c.iter().enumerate() {
        if x == 0.0 {
            continue;
        }
        let pow = n - i;
        let sign = if x < 0.0 { "-" } else { "+" };
        if out.is_empty() {
            if x < 0.0 {
                out.push('-');
            }
        } else {
            out.push_str(&format!(" {sign} "));
        }
        let coef = number_text(x);
        match (pow, x.abs() == 1.0) {
            (0, _) => out.push_str(&coef),
            (1, true) => out.push('s'),
            (1, false) => out.push_str(&format!("{coef} s")),
            (_, true) => out.push_str(&format!("s^{pow}")),
            (_, false) => out.push_str(&format!("{coef} s^{pow}")),
        }
    }
    if out.is_empty() {
        out.push('0');
    }
    out
}

/// `(num) / (den)` as `.chain` text.
pub(super) fn tf_text(num: &[f64], den: &[f64]) -> String {
    format!("({}) / ({})", poly_text(num), poly_text(den))
}

/// The source with the initial values of its `tunable` statements replaced by the
/// tunables' current values (scalars: the written number rescaled, keeping its unit;
/// transfer functions: `(num) / (den)`). Tunables declared in imported files are refused.
/// Where a rewritten model's imports start from and where the new file goes: `import`
/// paths are relative to the importing file, so a model written to another directory has
/// its imports rewritten relative to that directory.
pub(super) struct ImportBase {
    /// The source file's directory (canonical).
    from: PathBuf,
    /// The output file's directory (canonical).
    to: PathBuf,
}

impl ImportBase {
    /// `None` when the output is in the source's directory (nothing to rewrite).
    pub(super) fn new(source: &Path, out: &Path) -> Result<Option<Self>, String> {
        let dir = |p: &Path| {
            let parent = p.parent().filter(|d| !d.as_os_str().is_empty());
            parent
                .unwrap_or_else(|| Path::new("."))
                .canonicalize()
                .map_err(|e| format!("{}: {e}", p.display()))
        };
        let (from, to) = (dir(source)?, dir(out)?);
        Ok((from != to).then_some(Self { from, to }))
    }

    /// `path` (relative to the source's directory) relative to the output's directory.
    fn rebase(&self, path: &str) -> String {
        let target = self.from.join(path);
        let target = target.canonicalize().unwrap_or(target);
        let t: Vec<_> = target.components().collect();
        let o: Vec<_> = self.to.components().collect();
        let common = t.iter().zip(&o).take_while(|(a, b)| a == b).count();
        let mut rel = PathBuf::new();
        for _ in common..o.len() {
            rel.push("..");
        }
        for c in &t[common..] {
            rel.push(c);
        }
        rel.display().to_string()
    }
}

pub(super) fn rewrite_source(
    text: &str,
    tunables: &[Tunable],
    imports: Option<&ImportBase>,
) -> Result<String, String> {
    let (file, diags) = skychain_dsl::parser::parse(0, text);
    if !diags.is_empty() {
        return Err("the model no longer parses".into());
    }
    let mut edits: Vec<(usize, usize, String)> = Vec::new();
    let mut seen = Vec::new();
    for st in &file.statements {
        match &st.kind {
            StmtKind::TunableScalar { name, nominal, .. } => {
                let Some(t) = tunables.iter().find(|t| t.name == name.name) else {
                    continue;
                };
                let TunableKind::Scalar { initial, value, .. } = &t.kind else {
                    continue;
                };
                seen.push(t.name.clone());
                let number = match &nominal.kind {
                    ExprKind::Number(n) => Some(n),
                    ExprKind::WithUnit(inner, _) => match &inner.kind {
                        ExprKind::Number(n) => Some(n),
                        _ => None,
                    },
                    _ => None,
                };
                match number {
                    Some(n) if n.value != 0.0 => {
                        // written = SI / (initial / written initial)
                        let w = round_digits(value * n.value / initial);
                        edits.push((n.span.start, n.span.end, number_text(w)));
                    }
                    _ => {
                        let orig = &text[nominal.span.start..nominal.span.end];
                        edits.push((
                            nominal.span.start,
                            nominal.span.end,
                            format!("{} * ({orig})", number_text(value / initial)),
                        ));
                    }
                }
            }
            StmtKind::TunableTf { name, value, .. } => {
                let Some(t) = tunables.iter().find(|t| t.name == name.name) else {
                    continue;
                };
                let TunableKind::Tf { num, den, .. } = &t.kind else {
                    continue;
                };
                seen.push(t.name.clone());
                edits.push((value.span.start, value.span.end, tf_text(num, den)));
            }
            StmtKind::Import { path } => {
                if let Some(base) = imports {
                    let new = base.rebase(&path.value);
                    edits.push((path.span.start, path.span.end, format!("\"{new}\"")));
                }
            }
            _ => {}
        }
    }
    if let Some(t) = tunables
        .iter()
        .find(|t| t.repeats > 0 && !seen.contains(&t.name))
    {
        return Err(format!(
            "tunable `{}` is declared in an imported file; --out rewrites the main file only",
            t.name
        ));
    }
    edits.sort_by_key(|e| std::cmp::Reverse(e.0));
    let mut out = text.to_string();
    for (a, b, s) in edits {
        out.replace_range(a..b, &s);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn polynomials_are_written_as_the_grammar_reads_them() {
        assert_eq!(
            tf_text(&[0.0, -2.5, 1.0], &[1.0, 3.0, 1e-9]),
            "(-2.5 s + 1) / (s^2 + 3 s + 1e-9)"
        );
        assert_eq!(poly_text(&[1.0, -1.0, 0.0]), "s^2 - s");
        assert_eq!(poly_text(&[0.0, 0.0]), "0");
        assert_eq!(number_text(12345678.9), "1.23456789e7");
    }

    #[test]
    fn imports_are_rebased_on_the_output_directory() {
        let base = ImportBase {
            from: PathBuf::from("/work/models"),
            to: PathBuf::from("/tmp/report"),
        };
        assert_eq!(
            base.rebase("common/pointing.chain"),
            "../../work/models/common/pointing.chain"
        );
        let src = "import \"common/pointing.chain\"\ntunable tau = 66 ms in [1 ms, 10 s]\n";
        let out = rewrite_source(src, &[], Some(&base)).unwrap();
        assert_eq!(
            out,
            "import \"../../work/models/common/pointing.chain\"\ntunable tau = 66 ms in [1 ms, 10 s]\n"
        );
    }

    #[test]
    fn rewrites_tunable_values_in_place() {
        let src = "tunable tau = 66 ms in [1 ms, 10 s]  // keep\ntunable tf K order 1 = 2 / (s + 1) stable\n";
        let tunables = vec![
            Tunable {
                name: "tau".into(),
                kind: TunableKind::Scalar {
                    initial: 0.066,
                    value: 0.5,
                    lower: 1e-3,
                    upper: 10.0,
                },
                repeats: 1,
            },
            Tunable {
                name: "K".into(),
                kind: TunableKind::Tf {
                    order: 1,
                    num: vec![0.5, 3.0],
                    den: vec![1.0, 4.0],
                    stable: true,
                },
                repeats: 1,
            },
        ];
        let out = rewrite_source(src, &tunables, None).unwrap();
        assert_eq!(
            out,
            "tunable tau = 500 ms in [1 ms, 10 s]  // keep\ntunable tf K order 1 = (0.5 s + 3) / (s + 4) stable\n"
        );
    }
}
