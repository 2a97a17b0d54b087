//! The tuning procedure: `stage` statements name tunable elements to set (`= VALUE`, in the
//! tunable's units and range) and to hold (`fix`) during one step of the tuning.

use crate::ast::StmtKind;
use crate::diagnostic::Diagnostic;
use crate::ir::{Stage, StageItem};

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
                    self.err(
                        Diagnostic::error(
                            "E0706",
                            format!(
                                "a stage cannot set the tunable transfer function `{}`",
                                item.name.name
                            ),
                            e.span,
                        )
                        .label("a value for a transfer function")
                        .hint("`fix NAME` holds it at its current value; its initial value is the one of its `tunable tf` statement"),
                    );
                    continue;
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
                span: item.span,
            });
        }
        self.m.stages.push(Stage {
            name: name.name.clone(),
            items: out,
            span: name.span,
        });
    }
}
