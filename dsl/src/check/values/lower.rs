//! Value expressions → IR [`Value`]s in SI with their physical dimension: numbers, names,
//! units (`EXPR UNIT`), negation, matrices, powers, sums and products (with shape and dimension
//! checks), the functions `sin cos tan sqrt diag`, and the folding of literal arithmetic.

use crate::ast::{self, BinOp, Expr as A, ExprKind, Span};
use crate::check::{Checker, State};
use crate::diagnostic::Diagnostic;
use crate::ir::{Expr, ExprId, Value};
use crate::units::{Dim, unit_of};

/// A lowered value expression.
#[derive(Clone, Debug)]
pub(crate) struct Lowered {
    pub v: Value,
    /// A bare literal zero: it takes whatever dimension it meets.
    pub zero: bool,
    /// Depends on no uncertain or tunable parameter.
    pub constant: bool,
}

impl Checker<'_> {
    /// Reports E0201: `at` has dimension `found` where `expected` is needed; `other` is what
    /// set the expectation.
    pub(crate) fn dim_mismatch(
        &mut self,
        at: Span,
        expected: Dim,
        found: Dim,
        other: Option<(Span, &str)>,
    ) {
        let name = |d: Dim| {
            if d.is_none() {
                "1 (dimensionless)".to_string()
            } else {
                d.to_string()
            }
        };
        let mut d = Diagnostic::error(
            "E0201",
            format!(
                "dimension mismatch: expected {}, found {}",
                name(expected),
                name(found)
            ),
            at,
        )
        .label(format!("this has dimension {}", name(found)));
        if let Some((s, what)) = other {
            d = d.with(s, format!("{what} has dimension {}", name(expected)));
        }
        self.err(
            d.hint("units are SI after conversion: 1 N = 1 kg*m/s^2, angles are dimensionless"),
        );
    }

    /// Adds a node to the arena; arithmetic on literals only is folded to a literal.
    pub(crate) fn mk(&mut self, e: Expr) -> ExprId {
        // fold literal arithmetic so that the IR keeps only what depends on parameters
        let lit = |c: &Self, a: ExprId| c.m.exprs.as_literal(a);
        let folded = match &e {
            Expr::Neg(a) => lit(self, *a).map(|x| -x),
            Expr::Add(a, b) => lit(self, *a).zip(lit(self, *b)).map(|(x, y)| x + y),
            Expr::Sub(a, b) => lit(self, *a).zip(lit(self, *b)).map(|(x, y)| x - y),
            Expr::Mul(a, b) => lit(self, *a).zip(lit(self, *b)).map(|(x, y)| x * y),
            Expr::Div(a, b) => lit(self, *a).zip(lit(self, *b)).map(|(x, y)| x / y),
            Expr::Powi(a, n) => lit(self, *a).map(|x| x.powi(*n)),
            Expr::Pow(a, b) => lit(self, *a).zip(lit(self, *b)).map(|(x, y)| x.powf(y)),
            Expr::Sqrt(a) => lit(self, *a).map(f64::sqrt),
            Expr::Sin(a) => lit(self, *a).map(f64::sin),
            Expr::Cos(a) => lit(self, *a).map(f64::cos),
            Expr::Tan(a) => lit(self, *a).map(f64::tan),
            _ => None,
        };
        match folded {
            Some(v) if v.is_finite() => self.m.exprs.literal(v),
            _ => self.m.exprs.add(e),
        }
    }

    /// Lowers a value expression (no Laplace variable).
    pub(crate) fn lower(&mut self, e: &A) -> Option<Lowered> {
        match &e.kind {
            ExprKind::Number(n) => {
                let id = self.m.exprs.literal(n.value);
                Some(Lowered {
                    v: Value::scalar(Dim::NONE, id),
                    zero: n.value == 0.0,
                    constant: true,
                })
            }
            ExprKind::Paren(inner) => self.lower(inner),
            ExprKind::Path(p) => {
                if p.segments.len() != 1 {
                    self.err(
                        Diagnostic::error(
                            "E0103",
                            format!("expected a number, found the port `{}`", p.text()),
                            p.span,
                        )
                        .label("a dotted name is a point or a port"),
                    );
                    return None;
                }
                let id = &p.segments[0];
                if id.name == "s" && !self.decls.contains_key("s") {
                    self.err(
                        Diagnostic::error(
                            "E0101",
                            "the Laplace variable `s` outside a transfer function",
                            id.span,
                        )
                        .label("only `tf` expressions may use `s`")
                        .hint("for seconds write a number before the unit: `1 s`"),
                    );
                    return None;
                }
                let (kind, stmt) = self.lookup(id)?;
                if !kind.is_numeric() {
                    self.wrong_kind(id, kind, stmt, "a number");
                    return None;
                }
                if matches!(self.values.get(&stmt), Some(State::InProgress)) {
                    self.cycle(stmt, id.span);
                    return None;
                }
                let l = self.resolve_value(stmt)?;
                Some(Lowered { zero: false, ..l })
            }
            ExprKind::WithUnit(inner, unit) => {
                let l = self.lower(inner)?;
                let (scale, ud) = unit_of(unit);
                if l.v.dim.is_none() {
                    let elems = l.v.elems.iter().map(|&x| {
                        let s = self.m.exprs.literal(scale);
                        self.mk(Expr::Mul(x, s))
                    });
                    let elems = elems.collect();
                    Some(Lowered {
                        v: Value {
                            dim: ud,
                            elems,
                            ..l.v
                        },
                        zero: false,
                        constant: l.constant,
                    })
                } else if l.v.dim == ud {
                    Some(Lowered { zero: false, ..l })
                } else {
                    self.dim_mismatch(inner.span, ud, l.v.dim, Some((unit.span, "the unit")));
                    None
                }
            }
            ExprKind::Neg(inner) => {
                let l = self.lower(inner)?;
                let elems = l.v.elems.iter().map(|&x| self.mk(Expr::Neg(x))).collect();
                Some(Lowered {
                    v: Value { elems, ..l.v },
                    ..l
                })
            }
            ExprKind::Matrix(rows) => {
                let mut out: Vec<Lowered> = Vec::new();
                let mut spans = Vec::new();
                let cols = rows.first().map_or(0, Vec::len);
                for row in rows {
                    if row.len() != cols {
                        self.err(
                            Diagnostic::error("E0202", "rows of different lengths", e.span).label(
                                format!("the first row has {cols} elements, another {}", row.len()),
                            ),
                        );
                        return None;
                    }
                    for x in row {
                        let l = self.lower(x)?;
                        if !l.v.is_scalar() {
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
                        out.push(l);
                        spans.push(x.span);
                    }
                }
                if out.is_empty() {
                    self.err(
                        Diagnostic::error("E0202", "empty matrix", e.span).label("no elements"),
                    );
                    return None;
                }
                let (dim, first) = match out.iter().position(|l| !l.zero) {
                    Some(k) => (out[k].v.dim, k),
                    None => (Dim::NONE, 0),
                };
                for (k, l) in out.iter().enumerate() {
                    if !l.zero && l.v.dim != dim {
                        self.dim_mismatch(
                            spans[k],
                            dim,
                            l.v.dim,
                            Some((spans[first], "the first element")),
                        );
                        return None;
                    }
                }
                let constant = out.iter().all(|l| l.constant);
                let elems = out.iter().map(|l| l.v.elems[0]).collect();
                Some(Lowered {
                    v: Value {
                        dim,
                        rows: rows.len(),
                        cols,
                        elems,
                    },
                    zero: false,
                    constant,
                })
            }
            ExprKind::Call { func, args } => self.call(e, func, args),
            ExprKind::Pow(base, exp) => {
                let b = self.lower(base)?;
                let (ed, ev) = self.constant(exp, "an exponent")?;
                if !ed.is_none() {
                    self.dim_mismatch(exp.span, Dim::NONE, ed, None);
                    return None;
                }
                if !b.v.is_scalar() {
                    self.err(
                        Diagnostic::error("E0202", "only scalars have powers", base.span)
                            .label("not a scalar"),
                    );
                    return None;
                }
                let x = b.v.elems[0];
                let (id, dim) = if ev.fract() == 0.0 && ev.abs() <= 64.0 {
                    (self.mk(Expr::Powi(x, ev as i32)), b.v.dim.pow(ev as i32))
                } else if b.v.dim.is_none() {
                    let ex = self.m.exprs.literal(ev);
                    (self.mk(Expr::Pow(x, ex)), Dim::NONE)
                } else {
                    self.err(
                        Diagnostic::error(
                            "E0201",
                            "a quantity with a dimension needs an integer exponent",
                            exp.span,
                        )
                        .label(format!("exponent {ev}"))
                        .hint("use sqrt(...) for square roots"),
                    );
                    return None;
                };
                Some(Lowered {
                    v: Value::scalar(dim, id),
                    zero: false,
                    constant: b.constant,
                })
            }
            ExprKind::Binary(op, a, b) => self.binary(*op, a, b),
        }
    }

    fn binary(&mut self, op: BinOp, a: &A, b: &A) -> Option<Lowered> {
        let la = self.lower(a);
        let lb = self.lower(b);
        let (la, lb) = (la?, lb?);
        let constant = la.constant && lb.constant;
        match op {
            BinOp::Add | BinOp::Sub => {
                if (la.v.rows, la.v.cols) != (lb.v.rows, lb.v.cols) {
                    self.err(
                        Diagnostic::error("E0202", "shape mismatch in a sum", b.span)
                            .label(format!("this is {}×{}", lb.v.rows, lb.v.cols))
                            .with(a.span, format!("this is {}×{}", la.v.rows, la.v.cols)),
                    );
                    return None;
                }
                let dim = if la.zero { lb.v.dim } else { la.v.dim };
                if !la.zero && !lb.zero && la.v.dim != lb.v.dim {
                    self.dim_mismatch(
                        b.span,
                        la.v.dim,
                        lb.v.dim,
                        Some((a.span, "the left operand")),
                    );
                    return None;
                }
                let elems =
                    la.v.elems
                        .iter()
                        .zip(&lb.v.elems)
                        .map(|(&x, &y)| {
                            self.mk(if op == BinOp::Add {
                                Expr::Add(x, y)
                            } else {
                                Expr::Sub(x, y)
                            })
                        })
                        .collect();
                Some(Lowered {
                    v: Value { dim, elems, ..la.v },
                    zero: la.zero && lb.zero,
                    constant,
                })
            }
            BinOp::Mul | BinOp::Juxt | BinOp::Div => {
                let div = op == BinOp::Div;
                let dim = if div {
                    la.v.dim / lb.v.dim
                } else {
                    la.v.dim * lb.v.dim
                };
                let zero = la.zero && !div;
                if lb.v.is_scalar() {
                    let y = lb.v.elems[0];
                    let elems =
                        la.v.elems
                            .iter()
                            .map(|&x| {
                                self.mk(if div {
                                    Expr::Div(x, y)
                                } else {
                                    Expr::Mul(x, y)
                                })
                            })
                            .collect();
                    return Some(Lowered {
                        v: Value { dim, elems, ..la.v },
                        zero,
                        constant,
                    });
                }
                if div {
                    self.err(
                        Diagnostic::error("E0202", "division by a matrix", b.span)
                            .label("not a scalar"),
                    );
                    return None;
                }
                if la.v.is_scalar() {
                    let x = la.v.elems[0];
                    let elems =
                        lb.v.elems
                            .iter()
                            .map(|&y| self.mk(Expr::Mul(x, y)))
                            .collect();
                    return Some(Lowered {
                        v: Value { dim, elems, ..lb.v },
                        zero,
                        constant,
                    });
                }
                if la.v.cols != lb.v.rows {
                    self.err(
                        Diagnostic::error("E0202", "matrix product of incompatible shapes", b.span)
                            .label(format!("this is {}×{}", lb.v.rows, lb.v.cols))
                            .with(a.span, format!("this is {}×{}", la.v.rows, la.v.cols)),
                    );
                    return None;
                }
                let (n, k, p) = (la.v.rows, la.v.cols, lb.v.cols);
                let mut elems = Vec::with_capacity(n * p);
                for i in 0..n {
                    for j in 0..p {
                        let mut acc = self.m.exprs.literal(0.0);
                        for l in 0..k {
                            let t =
                                self.mk(Expr::Mul(la.v.elems[i * k + l], lb.v.elems[l * p + j]));
                            acc = if l == 0 {
                                t
                            } else {
                                self.mk(Expr::Add(acc, t))
                            };
                        }
                        elems.push(acc);
                    }
                }
                Some(Lowered {
                    v: Value {
                        dim,
                        rows: n,
                        cols: p,
                        elems,
                    },
                    zero,
                    constant,
                })
            }
        }
    }

    fn call(&mut self, e: &A, func: &ast::Ident, args: &[A]) -> Option<Lowered> {
        let lowered: Vec<Option<Lowered>> = args.iter().map(|a| self.lower(a)).collect();
        let lowered: Vec<Lowered> = lowered.into_iter().collect::<Option<_>>()?;
        let constant = lowered.iter().all(|l| l.constant);
        match func.name.as_str() {
            "sin" | "cos" | "tan" | "sqrt" => {
                if lowered.len() != 1 || !lowered[0].v.is_scalar() {
                    self.err(
                        Diagnostic::error(
                            "E0202",
                            format!("`{}` takes one scalar", func.name),
                            e.span,
                        )
                        .label(format!("{} arguments", lowered.len())),
                    );
                    return None;
                }
                let x = &lowered[0];
                let arg = x.v.elems[0];
                let (expr, dim) = match func.name.as_str() {
                    "sqrt" => match x.v.dim.sqrt() {
                        Some(d) => (Expr::Sqrt(arg), d),
                        None => {
                            self.err(
                                Diagnostic::error(
                                    "E0201",
                                    format!("square root of a quantity of dimension {}", x.v.dim),
                                    args[0].span,
                                )
                                .label("odd powers of base units"),
                            );
                            return None;
                        }
                    },
                    name => {
                        if !x.v.dim.is_none() {
                            self.dim_mismatch(args[0].span, Dim::NONE, x.v.dim, None);
                            return None;
                        }
                        let f = match name {
                            "sin" => Expr::Sin(arg),
                            "cos" => Expr::Cos(arg),
                            _ => Expr::Tan(arg),
                        };
                        (f, Dim::NONE)
                    }
                };
                let id = self.mk(expr);
                Some(Lowered {
                    v: Value::scalar(dim, id),
                    zero: false,
                    constant,
                })
            }
            "diag" => {
                let mut items = Vec::new();
                let mut dim = None;
                for (l, a) in lowered.iter().zip(args) {
                    if !(l.v.rows == 1 || l.v.cols == 1) {
                        self.err(
                            Diagnostic::error("E0202", "`diag` takes scalars or a vector", a.span)
                                .label("a matrix"),
                        );
                        return None;
                    }
                    if !l.zero {
                        match dim {
                            None => dim = Some((l.v.dim, a.span)),
                            Some((d, s)) if d != l.v.dim => {
                                self.dim_mismatch(
                                    a.span,
                                    d,
                                    l.v.dim,
                                    Some((s, "the first element")),
                                );
                                return None;
                            }
                            _ => {}
                        }
                    }
                    items.extend(l.v.elems.iter().copied());
                }
                if items.is_empty() {
                    self.err(
                        Diagnostic::error("E0202", "`diag` of nothing", e.span)
                            .label("no elements"),
                    );
                    return None;
                }
                let n = items.len();
                let zero = self.m.exprs.literal(0.0);
                let mut elems = vec![zero; n * n];
                for (i, x) in items.into_iter().enumerate() {
                    elems[i * n + i] = x;
                }
                let dim = dim.map_or(Dim::NONE, |(d, _)| d);
                Some(Lowered {
                    v: Value {
                        dim,
                        rows: n,
                        cols: n,
                        elems,
                    },
                    zero: false,
                    constant,
                })
            }
            other => {
                self.err(
                    Diagnostic::error("E0105", format!("unknown function `{other}`"), func.span)
                        .label("not a function")
                        .hint("functions are sin, cos, tan, sqrt and diag"),
                );
                None
            }
        }
    }
}
