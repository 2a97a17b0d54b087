//! Transfer functions, delays and tunable transfer functions: lowering to IR expressions in the
//! Laplace variable, with shapes, cycle detection and the fixed-order checks of tunables.

use crate::ast::{self, BinOp, Expr as A, ExprKind, StmtKind};
use crate::diagnostic::Diagnostic;
use crate::ir::{DelayId, Expr, ExprId, TfId};
use crate::units::Dim;

use super::{Checker, Kind, State};

/// A lowered transfer function and its shape (outputs × inputs).
struct Tf {
    id: ExprId,
    rows: usize,
    cols: usize,
}

impl Checker<'_> {
    /// Resolves a `tf`, `tunable tf` or `delay` once, detecting cycles.
    pub(crate) fn resolve_tf(&mut self, stmt: usize) {
        if self.tf_state.contains_key(&stmt) {
            return;
        }
        let stmts = self.stmts;
        let s = &stmts[stmt];
        if s.kind
            .name()
            .and_then(|n| self.decls.get(n.name.as_str()))
            .is_none_or(|d| d.stmt != stmt)
        {
            return;
        }
        if self.too_deep(stmt) {
            self.tf_state.insert(stmt, State::Done(None));
            return;
        }
        self.tf_state.insert(stmt, State::InProgress);
        self.stack.push(stmt);
        let id = self.id(stmt) as usize;
        match &s.kind {
            StmtKind::Tf { value, .. } => {
                if let Some(t) = self.lower_tf(value) {
                    let tf = &mut self.m.tfs[id];
                    (tf.value, tf.rows, tf.cols) = (t.id, t.rows, t.cols);
                }
            }
            StmtKind::TunableTf {
                order,
                value,
                stable,
                ..
            } => {
                if self.tunable_shape(order, value)
                    && let Some(t) = self.lower_tf(value)
                {
                    let tf = &mut self.m.tfs[id];
                    (tf.value, tf.rows, tf.cols, tf.tunable) =
                        (t.id, 1, 1, Some((order.value, *stable)));
                }
            }
            StmtKind::Delay {
                width, time, order, ..
            } => {
                let t = self.lower(time).and_then(|l| {
                    if l.v.dim != Dim::TIME || !l.v.is_scalar() {
                        self.dim_mismatch(time.span, Dim::TIME, l.v.dim, None);
                        return None;
                    }
                    let nominal = self.m.eval_nominal(l.v.elems[0]);
                    if nominal <= 0.0 {
                        self.err(
                            Diagnostic::error("E0401", "a delay must be positive", time.span)
                                .label(format!("{nominal} s")),
                        );
                        return None;
                    }
                    Some(l.v)
                });
                if order.value == 0 || order.value > 10 {
                    self.err(
                        Diagnostic::error(
                            "E0603",
                            format!("Padé order {} is not in 1..=10", order.value),
                            order.span,
                        )
                        .label("unsupported order")
                        .hint("the paper uses 3rd-order Padé approximations"),
                    );
                }
                let w = self.width(width.as_ref());
                let d = &mut self.m.delays[id];
                d.order = order.value;
                d.width = w;
                if let Some(t) = t {
                    d.time = t;
                }
            }
            _ => {}
        }
        self.stack.pop();
        self.tf_state.insert(stmt, State::Done(Some(())));
    }

    fn width(&mut self, w: Option<&ast::Integer>) -> usize {
        match w {
            None => 1,
            Some(i) if (1..=1000).contains(&i.value) => i.value as usize,
            Some(i) => {
                self.err(
                    Diagnostic::error("E0202", "a width is between 1 and 1000", i.span)
                        .label("bad width"),
                );
                1
            }
        }
    }

    /// A tunable transfer function is a ratio of polynomials in `s` with numeric coefficients,
    /// of the declared order, proper.
    fn tunable_shape(&mut self, order: &ast::Integer, value: &A) -> bool {
        let Some((num, den)) = numeric_ratio(value) else {
            self.err(
                Diagnostic::error("E0601", "a tunable transfer function is a ratio of polynomials in `s` with numeric coefficients", value.span)
                    .label("not (polynomial)/(polynomial)")
                    .hint("write the initial coefficients, e.g. `(0.36 s^3 + 33 s^2 + 284 s + 4823)/(s^3 + 1054 s^2 + 1807 s + 665)`"),
            );
            return false;
        };
        let degree = |p: &[f64]| p.iter().rposition(|c| *c != 0.0).unwrap_or(0);
        let (dn, dd) = (degree(&num), degree(&den));
        if dd as u32 != order.value {
            self.err(
                Diagnostic::error(
                    "E0602",
                    format!(
                        "order {} declared, but the denominator has degree {dd}",
                        order.value
                    ),
                    value.span,
                )
                .label(format!("degree {dd}"))
                .with(order.span, "declared order"),
            );
            return false;
        }
        if dn > dd {
            self.err(
                Diagnostic::error(
                    "E0602",
                    "a tunable transfer function must be proper",
                    value.span,
                )
                .label(format!("numerator degree {dn} > denominator degree {dd}")),
            );
            return false;
        }
        true
    }

    fn lower_tf(&mut self, e: &A) -> Option<Tf> {
        let scalar = |id| {
            Some(Tf {
                id,
                rows: 1,
                cols: 1,
            })
        };
        match &e.kind {
            ExprKind::Number(n) => scalar(self.m.exprs.literal(n.value)),
            ExprKind::Paren(inner) => self.lower_tf(inner),
            ExprKind::Path(p) if p.segments.len() == 1 && p.segments[0].name == "s" => {
                scalar(self.m.exprs.add(Expr::Laplace))
            }
            ExprKind::Path(p) => {
                let id = &p.segments[0];
                if p.segments.len() != 1 {
                    self.err(
                        Diagnostic::error(
                            "E0103",
                            format!(
                                "expected a transfer function or a number, found `{}`",
                                p.text()
                            ),
                            p.span,
                        )
                        .label("a port"),
                    );
                    return None;
                }
                let (kind, stmt) = self.lookup(id)?;
                match kind {
                    Kind::Tf | Kind::TunableTf | Kind::Delay => {
                        if matches!(self.tf_state.get(&stmt), Some(State::InProgress)) {
                            self.cycle(stmt, id.span);
                            return None;
                        }
                        self.resolve_tf(stmt);
                        let i = self.id(stmt);
                        if kind == Kind::Delay {
                            let w = self.m.delays[i as usize].width;
                            Some(Tf {
                                id: self.m.exprs.add(Expr::Delay(DelayId(i))),
                                rows: w,
                                cols: w,
                            })
                        } else {
                            let t = &self.m.tfs[i as usize];
                            let (rows, cols) = (t.rows, t.cols);
                            Some(Tf {
                                id: self.m.exprs.add(Expr::Tf(TfId(i))),
                                rows,
                                cols,
                            })
                        }
                    }
                    k if k.is_numeric() => {
                        let l = self.lower(e)?;
                        if !l.v.is_scalar() {
                            self.err(
                                Diagnostic::error(
                                    "E0202",
                                    "a coefficient must be a scalar",
                                    e.span,
                                )
                                .label("not a scalar"),
                            );
                            return None;
                        }
                        scalar(l.v.elems[0])
                    }
                    k => {
                        self.wrong_kind(id, k, stmt, "a transfer function or a number");
                        None
                    }
                }
            }
            ExprKind::Neg(inner) => {
                let t = self.lower_tf(inner)?;
                Some(Tf {
                    id: self.mk(Expr::Neg(t.id)),
                    ..t
                })
            }
            ExprKind::Pow(base, exp) => {
                let b = self.lower_tf(base)?;
                let n = match &exp.kind {
                    ExprKind::Number(n) if n.value.fract() == 0.0 && n.value <= 64.0 => {
                        n.value as i32
                    }
                    _ => {
                        self.err(
                            Diagnostic::error(
                                "E0202",
                                "a power in a transfer function is a small integer",
                                exp.span,
                            )
                            .label("not an integer"),
                        );
                        return None;
                    }
                };
                if b.rows != b.cols {
                    self.err(
                        Diagnostic::error(
                            "E0202",
                            "power of a non-square transfer matrix",
                            base.span,
                        )
                        .label("not square"),
                    );
                    return None;
                }
                Some(Tf {
                    id: self.mk(Expr::Powi(b.id, n)),
                    ..b
                })
            }
            ExprKind::Binary(op, a, b) => {
                let ta = self.lower_tf(a);
                let tb = self.lower_tf(b);
                let (ta, tb) = (ta?, tb?);
                let scalar_a = ta.rows == 1 && ta.cols == 1;
                let scalar_b = tb.rows == 1 && tb.cols == 1;
                let (rows, cols) = match op {
                    BinOp::Add | BinOp::Sub if (ta.rows, ta.cols) == (tb.rows, tb.cols) => {
                        (ta.rows, ta.cols)
                    }
                    BinOp::Mul | BinOp::Juxt if scalar_a => (tb.rows, tb.cols),
                    BinOp::Mul | BinOp::Juxt if scalar_b || ta.cols == tb.rows => {
                        (ta.rows, if scalar_b { ta.cols } else { tb.cols })
                    }
                    BinOp::Div if scalar_b => (ta.rows, ta.cols),
                    _ => {
                        self.err(
                            Diagnostic::error(
                                "E0202",
                                "transfer matrices of incompatible shapes",
                                e.span,
                            )
                            .label(format!(
                                "{}×{} with {}×{}",
                                ta.rows, ta.cols, tb.rows, tb.cols
                            )),
                        );
                        return None;
                    }
                };
                let node = match op {
                    BinOp::Add => Expr::Add(ta.id, tb.id),
                    BinOp::Sub => Expr::Sub(ta.id, tb.id),
                    BinOp::Mul | BinOp::Juxt => Expr::Mul(ta.id, tb.id),
                    BinOp::Div => Expr::Div(ta.id, tb.id),
                };
                Some(Tf {
                    id: self.mk(node),
                    rows,
                    cols,
                })
            }
            ExprKind::Call { func, args } => match func.name.as_str() {
                "diag" => {
                    let parts: Vec<Option<Tf>> = args.iter().map(|a| self.lower_tf(a)).collect();
                    let parts: Vec<Tf> = parts.into_iter().collect::<Option<_>>()?;
                    if parts.is_empty() {
                        self.err(
                            Diagnostic::error("E0202", "`diag` of nothing", e.span)
                                .label("no elements"),
                        );
                        return None;
                    }
                    let rows = parts.iter().map(|p| p.rows).sum();
                    let cols = parts.iter().map(|p| p.cols).sum();
                    Some(Tf {
                        id: self
                            .m
                            .exprs
                            .add(Expr::Diag(parts.iter().map(|p| p.id).collect())),
                        rows,
                        cols,
                    })
                }
                "eye" => match &args[..] {
                    [
                        A {
                            kind: ExprKind::Number(n),
                            ..
                        },
                    ] if n.value.fract() == 0.0 && (1.0..=1000.0).contains(&n.value) => {
                        let k = n.value as usize;
                        Some(Tf {
                            id: self.m.exprs.add(Expr::Eye(k as u32)),
                            rows: k,
                            cols: k,
                        })
                    }
                    _ => {
                        self.err(
                            Diagnostic::error("E0202", "`eye(n)` takes one integer", e.span)
                                .label("bad size"),
                        );
                        None
                    }
                },
                "sqrt" | "sin" | "cos" | "tan" => {
                    let l = self.lower(e)?;
                    if !l.v.is_scalar() {
                        return None;
                    }
                    scalar(l.v.elems[0])
                }
                other => {
                    self.err(
                        Diagnostic::error(
                            "E0105",
                            format!("unknown function `{other}` in a transfer function"),
                            func.span,
                        )
                        .label("not a function")
                        .hint("transfer functions may use diag(...), eye(n), sqrt, sin, cos, tan"),
                    );
                    None
                }
            },
            ExprKind::Matrix(rows) => {
                let cols = rows.first().map_or(0, Vec::len);
                let mut elems = Vec::new();
                for row in rows {
                    if row.len() != cols {
                        self.err(
                            Diagnostic::error("E0202", "rows of different lengths", e.span)
                                .label("ragged matrix"),
                        );
                        return None;
                    }
                    for x in row {
                        let t = self.lower_tf(x)?;
                        if (t.rows, t.cols) != (1, 1) {
                            self.err(
                                Diagnostic::error(
                                    "E0202",
                                    "matrix elements must be scalars",
                                    x.span,
                                )
                                .label("not a scalar"),
                            );
                            return None;
                        }
                        elems.push(t.id);
                    }
                }
                if elems.is_empty() {
                    self.err(
                        Diagnostic::error("E0202", "empty matrix", e.span).label("no elements"),
                    );
                    return None;
                }
                let (r, c) = (rows.len(), cols);
                Some(Tf {
                    id: self.m.exprs.add(Expr::Matrix {
                        rows: r as u32,
                        cols: c as u32,
                        elems,
                    }),
                    rows: r,
                    cols: c,
                })
            }
            ExprKind::WithUnit(..) => {
                self.err(
                    Diagnostic::error("E0202", "this cannot appear in a transfer function", e.span)
                        .label("use diag(...) and names of parameters"),
                );
                None
            }
        }
    }
}

/// Coefficients (ascending powers of `s`) of a polynomial written with numbers and `s` only.
/// `(num, den)` of a ratio of polynomials in `s` with numeric coefficients (ascending
/// powers), or `None` for any other expression.
pub(super) fn numeric_ratio(value: &A) -> Option<(Vec<f64>, Vec<f64>)> {
    let mut e = value;
    while let ExprKind::Paren(inner) = &e.kind {
        e = inner;
    }
    match &e.kind {
        ExprKind::Binary(BinOp::Div, n, d) => Some((poly(n)?, poly(d)?)),
        _ => Some((poly(e)?, vec![1.0])),
    }
}

fn poly(e: &A) -> Option<Vec<f64>> {
    fn add(a: Vec<f64>, b: Vec<f64>, sign: f64) -> Vec<f64> {
        let n = a.len().max(b.len());
        (0..n)
            .map(|i| a.get(i).copied().unwrap_or(0.0) + sign * b.get(i).copied().unwrap_or(0.0))
            .collect()
    }
    fn mul(a: &[f64], b: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; a.len() + b.len() - 1];
        for (i, x) in a.iter().enumerate() {
            for (j, y) in b.iter().enumerate() {
                out[i + j] += x * y;
            }
        }
        out
    }
    match &e.kind {
        ExprKind::Number(n) => Some(vec![n.value]),
        ExprKind::Path(p) if p.text() == "s" => Some(vec![0.0, 1.0]),
        ExprKind::Paren(inner) => poly(inner),
        ExprKind::Neg(inner) => Some(poly(inner)?.into_iter().map(|c| -c).collect()),
        ExprKind::Binary(BinOp::Add, a, b) => Some(add(poly(a)?, poly(b)?, 1.0)),
        ExprKind::Binary(BinOp::Sub, a, b) => Some(add(poly(a)?, poly(b)?, -1.0)),
        ExprKind::Binary(BinOp::Mul | BinOp::Juxt, a, b) => Some(mul(&poly(a)?, &poly(b)?)),
        ExprKind::Pow(a, n) => {
            let ExprKind::Number(n) = &n.kind else {
                return None;
            };
            if n.value.fract() != 0.0 || !(0.0..=16.0).contains(&n.value) {
                return None;
            }
            let base = poly(a)?;
            let mut out = vec![1.0];
            for _ in 0..n.value as usize {
                out = mul(&out, &base);
            }
            Some(out)
        }
        _ => None,
    }
}
