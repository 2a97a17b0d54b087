//! Statement building: one pest `stmt` pair → an [`ast::Statement`](crate::ast::Statement),
//! with its parts (parameter uncertainties and ranges, block items).

use super::{Builder, P, Rule};
use crate::ast::*;

impl Builder<'_> {
    pub(super) fn statement(&mut self, stmt: P) -> Statement {
        let span_all = self.span(&stmt);
        let Some(p) = stmt.into_inner().next() else {
            unreachable!("grammar: stmt always wraps one statement")
        };
        let span = self.span(&p);
        let rule = p.as_rule();
        let mut it = p.into_inner().peekable();
        let kind = match rule {
            Rule::model_stmt => {
                let name = self.ident(it.next().expect("grammar: model name"));
                StmtKind::Model {
                    name,
                    title: it.next().map(|s| self.string(s)),
                }
            }
            Rule::import_stmt => StmtKind::Import {
                path: self.string(it.next().expect("grammar: import path")),
            },
            Rule::const_stmt | Rule::let_stmt => {
                let name = self.ident(it.next().expect("grammar: name"));
                let value = self.expr(it.next().expect("grammar: value"), 0);
                if rule == Rule::const_stmt {
                    StmtKind::Const { name, value }
                } else {
                    StmtKind::Let { name, value }
                }
            }
            Rule::gravity_stmt => StmtKind::Gravity {
                keyword: Span::new(self.file, span.start, span.start + "gravity".len()),
                value: self.expr(it.next().expect("grammar: gravity value"), 0),
            },
            Rule::param_stmt => {
                let name = self.ident(it.next().expect("grammar: param name"));
                let (mut nominal, mut uncertainty, mut angle) = (None, None, false);
                for q in it {
                    match q.as_rule() {
                        Rule::expr => nominal = Some(self.expr(q, 0)),
                        Rule::uncertainty => uncertainty = Some(self.uncertainty(q)),
                        _ => angle = true,
                    }
                }
                StmtKind::Param {
                    name,
                    nominal,
                    uncertainty,
                    angle,
                }
            }
            Rule::tunable_stmt => {
                let q = it.next().expect("grammar: tunable body");
                let tf = q.as_rule() == Rule::tunable_tf;
                let mut it = q.into_inner();
                let name = self.ident(it.next().expect("grammar: tunable name"));
                if tf {
                    let order = self.integer(it.next().expect("grammar: order"));
                    let value = self.expr(it.next().expect("grammar: tf"), 0);
                    StmtKind::TunableTf {
                        name,
                        order,
                        value,
                        stable: it.next().is_some(),
                    }
                } else {
                    let nominal = self.expr(it.next().expect("grammar: nominal"), 0);
                    let range = self.range(it.next().expect("grammar: range"));
                    StmtKind::TunableScalar {
                        name,
                        nominal,
                        range,
                    }
                }
            }
            Rule::block_stmt => {
                let kind = match it.next().expect("grammar: block kind").as_str() {
                    "body" => BlockKind::Body,
                    "bifilar" => BlockKind::Bifilar,
                    "joint" => BlockKind::Joint,
                    _ => BlockKind::Gimbal,
                };
                let name = self.ident(it.next().expect("grammar: block name"));
                let items = it.map(|i| self.item(i)).collect();
                StmtKind::Block { kind, name, items }
            }
            Rule::input_stmt => {
                let name = self.ident(it.next().expect("grammar: input name"));
                let width = it
                    .next()
                    .map(|w| self.integer(w.into_inner().next().expect("grammar: width")));
                StmtKind::Input { name, width }
            }
            Rule::load_stmt | Rule::output_stmt | Rule::tf_stmt => {
                let name = self.ident(it.next().expect("grammar: name"));
                let value = self.expr(it.next().expect("grammar: value"), 0);
                match rule {
                    Rule::load_stmt => StmtKind::Load { name, value },
                    Rule::output_stmt => StmtKind::Output { name, value },
                    _ => StmtKind::Tf { name, value },
                }
            }
            Rule::signal_stmt => {
                let name = self.ident(it.next().expect("grammar: signal name"));
                StmtKind::Signal {
                    name,
                    value: self.sig_expr(it.next().expect("grammar: signal")),
                }
            }
            Rule::delay_stmt => {
                let name = self.ident(it.next().expect("grammar: delay name"));
                let width = if it.peek().is_some_and(|q| q.as_rule() == Rule::width) {
                    it.next()
                        .and_then(|w| w.into_inner().next())
                        .map(|w| self.integer(w))
                } else {
                    None
                };
                let time = self.expr(it.next().expect("grammar: delay time"), 0);
                let order = self.integer(it.next().expect("grammar: pade order"));
                StmtKind::Delay {
                    name,
                    width,
                    time,
                    order,
                }
            }
            Rule::connect_stmt => {
                let from = self.sig_expr(it.next().expect("grammar: source"));
                StmtKind::Connect {
                    from,
                    to: self.path(it.next().expect("grammar: destination")),
                }
            }
            Rule::requirement_stmt => {
                let name = self.ident(it.next().expect("grammar: requirement name"));
                let mut minimize = false;
                if it.peek().is_some_and(|q| q.as_rule() == Rule::minimize) {
                    minimize = true;
                    it.next();
                }
                let group = it.next().expect("grammar: group");
                let inputs = group.into_inner().map(|q| self.path(q)).collect();
                let output = self.path(it.next().expect("grammar: output"));
                let (mut weight, mut bound) = (None, None);
                while let Some(q) = it.next() {
                    match q.as_rule() {
                        Rule::path => weight = Some(self.path(q)),
                        _ => {
                            let op = if q.as_str() == "<" {
                                BoundOp::Lt
                            } else {
                                BoundOp::Le
                            };
                            let value = self.expr(it.next().expect("grammar: bound"), 0);
                            bound = Some((op, value));
                        }
                    }
                }
                StmtKind::Requirement {
                    name,
                    minimize,
                    inputs,
                    output,
                    weight,
                    bound,
                }
            }
            Rule::stage_stmt => {
                let name = self.ident(it.next().expect("grammar: stage name"));
                let items = it
                    .map(|q| {
                        let span = self.span(&q);
                        let mut parts = q.into_inner();
                        let fix =
                            parts.next().expect("grammar: fix or start").as_rule() == Rule::kw_fix;
                        let name = self.ident(parts.next().expect("grammar: tunable name"));
                        let value = parts.next().map(|e| self.expr(e, 0));
                        StageItem {
                            fix,
                            name,
                            value,
                            span,
                        }
                    })
                    .collect();
                StmtKind::Stage { name, items }
            }
            other => unreachable!("grammar: unexpected statement rule {other:?}"),
        };
        let _ = span_all;
        Statement { kind, span }
    }

    fn uncertainty(&mut self, p: P) -> Uncertainty {
        let q = p.into_inner().next().expect("grammar: uncertainty");
        let span = self.span(&q);
        match q.as_rule() {
            Rule::percent => Uncertainty::Percent {
                percent: self.number(q.into_inner().next().expect("grammar: %")),
                span,
            },
            Rule::plus_minus => Uncertainty::PlusMinus {
                delta: self.expr(q.into_inner().next().expect("grammar: ±"), 0),
                span,
            },
            _ => self.range(q),
        }
    }

    fn range(&mut self, q: P) -> Uncertainty {
        let span = self.span(&q);
        let mut it = q.into_inner();
        let lower = self.expr(it.next().expect("grammar: lower bound"), 0);
        let upper = self.expr(it.next().expect("grammar: upper bound"), 0);
        let unit = it.next().map(|u| self.unit(u));
        Uncertainty::Range {
            lower,
            upper,
            unit,
            span,
        }
    }

    fn item(&mut self, p: P) -> Item {
        let q = p.into_inner().next().expect("grammar: item");
        let span = self.span(&q);
        let point = q.as_rule() == Rule::point_item;
        let mut it = q.into_inner();
        let name = self.ident(it.next().expect("grammar: item name"));
        let value = self.expr(it.next().expect("grammar: item value"), 0);
        let kind = if point {
            ItemKind::Point { name, value }
        } else {
            ItemKind::Field { key: name, value }
        };
        Item { kind, span }
    }
}
