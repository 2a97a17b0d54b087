//! The tuning procedure: `stage` statements name tunable elements to set (`= VALUE`: for a
//! scalar a constant in its units and range, for a `tunable tf` a declared `tf` of at most
//! its order) and to hold (`fix`) during one step of the tuning.

use crate::ast::{Expr, ExprKind, Ident, StmtKind};
use crate::diagnostic::Diagnostic;
use crate::ir::{Stage, StageItem};

use super::transfer::numeric_ratio;
use super::{Checker, Kind};

impl Checker<'_> {
    pub(crate) fn check_stage(&mut self, stmt: usize) {
        let stmts = self.stmts;
        let StmtKind::Stage { name, items } = &stmts[stmt].kind else {
            return;
        };
        if !self.is_decl(stmt) {
            return;
        }
        let mut out: Vec<StageItem> = Vec::new();
        for item in items {
            let Some((kind, s)) = self.lookup(&item.name) else {
                continue;
            };
            if !matches!(kind, Kind::Tunable | Kind::TunableTf) {
                self.wrong_kind(
                    &item.name,
                    kind,
                    s,
                    "a tunable element (`tunable NAME = ...` or `tunable tf`)",
                );
                continue;
            }
            if let Some(first) = out.iter().find(|o| o.tunable == item.name.name) {
                let first = first.span;
                self.err(
                    Diagnostic::error(
                        "E0704",
                        format!("`{}` appears twice in this stage", item.name.name),
                        item.span,
                    )
                    .label("again here")
                    .with(first, "first here"),
                );
                continue;
            }
            let mut transfer = None;
            let value = match (&item.value, kind) {
                (None, _) if !item.fix => {
                    self.err(
                        Diagnostic::error(
                            "E0705",
                            format!("`start {}` without a value", item.name.name),
                            item.span,
                        )
                        .label("no `= VALUE`")
                        .hint("write `start NAME = VALUE`, or `fix NAME` to hold its value"),
                    );
                    continue;
                }
                (None, _) => None,
                (Some(e), Kind::TunableTf) => {
                    let Some(tf) = self.stage_transfer(&item.name, s, e) else {
                        continue;
                    };
                    transfer = Some(tf);
                    None
                }
                (Some(e), _) => {
                    let Some((dim, v)) = self.constant(e, "a stage value") else {
                        continue;
                    };
                    let id = self.id(s) as usize;
                    let p = &self.m.params[id];
                    let (want, lower, upper) = (p.dim, p.lower, p.upper);
                    if dim != want {
                        self.err(
                            Diagnostic::error(
                                "E0707",
                                format!(
                                    "`{}` is in {want}, this value is in {dim}",
                                    item.name.name
                                ),
                                e.span,
                            )
                            .label(format!("{dim}"))
                            .with(item.name.span, format!("{want}"))
                            .hint("write the value with the tunable's unit"),
                        );
                        continue;
                    }
                    if !(lower..=upper).contains(&v) {
                        self.err(
                            Diagnostic::error(
                                "E0708",
                                format!(
                                    "{v} is outside the range [{lower}, {upper}] of `{}` (SI units)",
                                    item.name.name
                                ),
                                e.span,
                            )
                            .label("out of range"),
                        );
                        continue;
                    }
                    Some(v)
                }
            };
            out.push(StageItem {
                tunable: item.name.name.clone(),
                fixed: item.fix,
                value,
                transfer,
                span: item.span,
            });
        }
        self.m.stages.push(Stage {
            name: name.name.clone(),
            items: out,
            span: name.span,
        });
    }

    /// The start value of a `tunable tf` in a stage: the name of a declared `tf` that is a
    /// ratio of numeric polynomials, proper, of an order at most the tunable's. Returns its
    /// numerator and denominator in descending powers of `s`.
    fn stage_transfer(
        &mut self,
        tunable: &Ident,
        tunable_stmt: usize,
        e: &Expr,
    ) -> Option<(Vec<f64>, Vec<f64>)> {
        let stmts = self.stmts;
        let StmtKind::TunableTf { order, .. } = &stmts[tunable_stmt].kind else {
            return None;
        };
        let order = order.value as usize;
        let bad = |this: &mut Self, label: &str| {
            this.err(
                Diagnostic::error(
                    "E0706",
                    format!(
                        "the value of the tunable transfer function `{}` must be the name of a declared `tf`",
                        tunable.name
                    ),
                    e.span,
                )
                .label(label.to_string())
                .hint("declare the initial controller, e.g. `tf K0 = (2 s + 1) / (s^2 + 3 s + 2)`, and write `start NAME = K0`; `fix NAME` holds it at its current value"),
            );
        };
        let ExprKind::Path(p) = &e.kind else {
            bad(self, "not the name of a `tf`");
            return None;
        };
        if p.segments.len() != 1 {
            bad(self, "not the name of a `tf`");
            return None;
        }
        let (kind, stmt) = self.lookup(&p.segments[0])?;
        let ratio = match (&kind, &stmts[stmt].kind) {
            (Kind::Tf, StmtKind::Tf { value, .. }) => numeric_ratio(value),
            _ => {
                bad(self, &format!("a {}", kind.describe()));
                return None;
            }
        };
        let Some((num, den)) = ratio else {
            bad(
                self,
                "not a ratio of polynomials in `s` with numeric coefficients",
            );
            return None;
        };
        let degree = |p: &[f64]| p.iter().rposition(|c| *c != 0.0);
        let (Some(dd), dn) = (degree(&den), degree(&num).unwrap_or(0)) else {
            bad(self, "a zero denominator");
            return None;
        };
        if dd > order || dn > dd {
            let what = if dn > dd {
                format!("improper: numerator degree {dn} > denominator degree {dd}")
            } else {
                format!("order {dd}")
            };
            self.err(
                Diagnostic::error(
                    "E0709",
                    format!(
                        "`{}` cannot start `{}` of order {order}",
                        p.segments[0].name, tunable.name
                    ),
                    e.span,
                )
                .label(what)
                .hint("a start value is proper and of an order at most the tunable's (a lower order is padded)"),
            );
            return None;
        }
        let descending = |p: &[f64], d: usize| p[..=d].iter().rev().copied().collect::<Vec<_>>();
        Some((descending(&num, dn), descending(&den, dd)))
    }
}
