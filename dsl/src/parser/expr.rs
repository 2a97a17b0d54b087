//! Expression building: value and transfer-function expressions (with the depth bound of
//! [`MAX_EXPR_DEPTH`]), units, and signal expressions.

use super::{Builder, MAX_EXPR_DEPTH, P, Rule};
use crate::ast::*;

impl Builder<'_> {
    pub(super) fn unit(&self, p: P) -> Unit {
        let span = self.span(&p);
        let mut factors = Vec::new();
        let mut divide = false;
        for q in p.into_inner() {
            match q.as_rule() {
                Rule::unit_op => divide = q.as_str() == "/",
                _ => {
                    let mut it = q.into_inner();
                    let name = it.next().map_or(String::new(), |n| n.as_str().to_string());
                    let power = it
                        .next()
                        .map_or(1, |e| e.as_str().parse().unwrap_or(i32::MAX));
                    factors.push(UnitFactor {
                        name,
                        power,
                        divide,
                    });
                }
            }
        }
        Unit { factors, span }
    }

    fn mk(&mut self, kind: ExprKind, span: Span, depth: usize) -> Expr {
        if depth > MAX_EXPR_DEPTH && self.depth_error.is_none() {
            self.depth_error = Some(span.start);
        }
        Expr { kind, span }
    }

    /// Builds any expression rule (value or transfer function). `depth` bounds the tree height.
    pub(super) fn expr(&mut self, p: P, depth: usize) -> Expr {
        let span = self.span(&p);
        match p.as_rule() {
            Rule::expr | Rule::tf_expr | Rule::product | Rule::tf_product => {
                let mut it = p.into_inner();
                let mut acc = self.expr(it.next().expect("grammar: operand"), depth + 1);
                let mut level = depth;
                while let Some(q) = it.next() {
                    level += 1;
                    let (op, rhs) = match q.as_rule() {
                        Rule::add_op | Rule::mul_op => {
                            let op = match q.as_str() {
                                "+" => BinOp::Add,
                                "-" => BinOp::Sub,
                                "*" => BinOp::Mul,
                                _ => BinOp::Div,
                            };
                            (
                                op,
                                self.expr(it.next().expect("grammar: operand"), depth + 1),
                            )
                        }
                        _ => (BinOp::Juxt, self.expr(q, depth + 1)),
                    };
                    let s = acc.span.to(rhs.span);
                    acc = self.mk(ExprKind::Binary(op, Box::new(acc), Box::new(rhs)), s, level);
                }
                acc
            }
            Rule::tf_juxt => self.expr(p.into_inner().next().expect("grammar: juxt"), depth + 1),
            Rule::unary | Rule::tf_unary => {
                let inner: Vec<P> = p.into_inner().collect();
                let negs: Vec<Span> = inner
                    .iter()
                    .filter(|q| q.as_rule() == Rule::neg)
                    .map(|q| self.span(q))
                    .collect();
                let last = inner.into_iter().last().expect("grammar: unary operand");
                let mut e = self.expr(last, depth + negs.len() + 1);
                for (k, n) in negs.iter().enumerate().rev() {
                    let s = n.to(e.span);
                    e = self.mk(ExprKind::Neg(Box::new(e)), s, depth + k);
                }
                e
            }
            Rule::power | Rule::tf_power => {
                let mut it = p.into_inner();
                let base = self.expr(it.next().expect("grammar: base"), depth + 1);
                match it.next() {
                    None => base,
                    Some(q) => {
                        let exponent = if q.as_rule() == Rule::integer {
                            let n = self.number(q);
                            let s = n.span;
                            Expr {
                                kind: ExprKind::Number(n),
                                span: s,
                            }
                        } else {
                            self.expr(q, depth + 1)
                        };
                        self.mk(
                            ExprKind::Pow(Box::new(base), Box::new(exponent)),
                            span,
                            depth,
                        )
                    }
                }
            }
            Rule::quantity => {
                let mut it = p.into_inner();
                let e = self.expr(it.next().expect("grammar: quantity"), depth + 1);
                match it.next() {
                    None => e,
                    Some(u) => {
                        let unit = self.unit(u);
                        self.mk(ExprKind::WithUnit(Box::new(e), unit), span, depth)
                    }
                }
            }
            Rule::tf_atom => self.expr(p.into_inner().next().expect("grammar: atom"), depth),
            Rule::number => Expr {
                kind: ExprKind::Number(self.number(p)),
                span,
            },
            Rule::path => Expr {
                kind: ExprKind::Path(self.path(p)),
                span,
            },
            Rule::call | Rule::tf_call => {
                let mut it = p.into_inner();
                let func = self.ident(it.next().expect("grammar: function name"));
                let args = it.map(|a| self.expr(a, depth + 1)).collect();
                self.mk(ExprKind::Call { func, args }, span, depth)
            }
            Rule::matrix | Rule::tf_matrix => {
                let rows = p
                    .into_inner()
                    .map(|row| row.into_inner().map(|e| self.expr(e, depth + 1)).collect())
                    .collect();
                self.mk(ExprKind::Matrix(rows), span, depth)
            }
            Rule::paren | Rule::tf_paren => {
                let inner = self.expr(
                    p.into_inner().next().expect("grammar: parenthesised"),
                    depth + 1,
                );
                self.mk(ExprKind::Paren(Box::new(inner)), span, depth)
            }
            other => unreachable!("grammar: unexpected expression rule {other:?}"),
        }
    }

    pub(super) fn sig_expr(&mut self, p: P) -> SigExpr {
        let span = self.span(&p);
        let mut terms = Vec::new();
        let mut sign = None;
        let mut sign_span: Option<Span> = None;
        for q in p.into_inner() {
            match q.as_rule() {
                Rule::sig_sign => {
                    sign = Some(if q.as_str() == "+" {
                        Sign::Plus
                    } else {
                        Sign::Minus
                    });
                    sign_span = Some(self.span(&q));
                }
                _ => {
                    let term_span = self.span(&q);
                    let t = q.into_inner().next().expect("grammar: signal term");
                    let kind = match t.as_rule() {
                        Rule::sig_concat => {
                            SigTermKind::Concat(t.into_inner().map(|e| self.sig_expr(e)).collect())
                        }
                        _ => {
                            let mut it = t.into_inner();
                            let path = self.path(it.next().expect("grammar: signal path"));
                            let index = it.next().map(|ix| {
                                let mut it = ix.into_inner();
                                let a = self.integer(it.next().expect("grammar: index"));
                                (a, it.next().map(|b| self.integer(b)))
                            });
                            SigTermKind::Ref { path, index }
                        }
                    };
                    let s = sign_span.take().map_or(term_span, |ss| ss.to(term_span));
                    terms.push(SigTerm {
                        sign: sign.take(),
                        kind,
                        span: s,
                    });
                }
            }
        }
        SigExpr { terms, span }
    }
}
