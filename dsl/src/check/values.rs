//! Numbers: value expressions → IR [`Value`]s in SI with dimensions; `const`, `let`, `param`
//! and `tunable` declarations with their ranges.

use crate::ast::{self, BinOp, Expr as A, ExprKind, Span, StmtKind, Uncertainty};
use crate::diagnostic::Diagnostic;
use crate::ir::{Expr, ExprId, ParamId, ParamKind, Value};
use crate::units::{Dim, unit_of};

use super::{Checker, State};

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
    /// Resolves a numeric declaration (const, let, param, tunable) once, detecting cycles.
    pub(crate) fn resolve_value(&mut self, stmt: usize) -> Option<Lowered> {
        match self.values.get(&stmt) {
            Some(State::Done(v)) => return v.clone(),
            Some(State::InProgress) => return None,
            None => {}
        }
        if self.too_deep(stmt) {
            self.values.insert(stmt, State::Done(None));
            return None;
        }
        self.values.insert(stmt, State::InProgress);
        self.stack.push(stmt);
        let stmts = self.stmts;
        let s = &stmts[stmt];
        let result = match &s.kind {
            StmtKind::Const { name, value } => self.lower(value).and_then(|l| {
                if !l.constant {
                    self.err(
                        Diagnostic::error(
                            "E0204",
                            format!("constant `{}` depends on a parameter", name.name),
                            value.span,
                        )
                        .label("not a constant")
                        .hint("use `let` for a quantity derived from parameters"),
                    );
                    return None;
                }
                let elems = l.v.elems.iter().map(|&e| {
                    let v = self.m.eval_nominal(e);
                    self.m.exprs.literal(v)
                });
                let elems = elems.collect();
                let v = Value { elems, ..l.v };
                self.m.consts.push(crate::ir::Let {
                    name: name.name.clone(),
                    value: v.clone(),
                    span: name.span,
                });
                Some(Lowered { v, ..l })
            }),
            StmtKind::Let { name, value } => self.lower(value).inspect(|l| {
                self.m.lets.push(crate::ir::Let {
                    name: name.name.clone(),
                    value: l.v.clone(),
                    span: name.span,
                });
            }),
            StmtKind::Param {
                name,
                nominal,
                uncertainty,
                angle,
            } => self.param(
                stmt,
                name,
                nominal.as_ref(),
                uncertainty.as_ref(),
                *angle,
                false,
            ),
            StmtKind::TunableScalar {
                name,
                nominal,
                range,
            } => self.param(stmt, name, Some(nominal), Some(range), false, true),
            _ => None,
        };
        self.stack.pop();
        self.values.insert(stmt, State::Done(result.clone()));
        result
    }

    fn param(
        &mut self,
        stmt: usize,
        name: &ast::Ident,
        nominal: Option<&A>,
        uncertainty: Option<&Uncertainty>,
        angle: bool,
        tunable: bool,
    ) -> Option<Lowered> {
        let pid = ParamId(self.id(stmt));
        let nominal_l = match nominal {
            Some(e) => Some((self.constant(e, "a nominal value")?, e.span)),
            None => None,
        };
        let (dim, nom, lower, upper, kind) = match (nominal_l, uncertainty) {
            (None, None) => {
                self.err(
                    Diagnostic::error(
                        "E0305",
                        format!("parameter `{}` has no value", name.name),
                        name.span,
                    )
                    .label("no nominal value and no range")
                    .hint(
                        "write `param x = 1 kg`, `param x = 1 kg ± 5%` or `param x in [0, 2] kg`",
                    ),
                );
                return None;
            }
            (Some(((d, v), _)), None) => (d, v, v, v, ParamKind::Fixed),
            (nominal, Some(u)) => {
                let (d, lo, hi, span) = match u {
                    Uncertainty::Percent { percent, span } => {
                        let ((d, v), _) = nominal?;
                        let delta = (v * percent.value / 100.0).abs();
                        (d, v - delta, v + delta, *span)
                    }
                    Uncertainty::PlusMinus { delta, span } => {
                        let ((d, v), nspan) = nominal?;
                        let (dd, dv) = self.constant(delta, "an uncertainty")?;
                        if dd != d && dv != 0.0 {
                            self.dim_mismatch(
                                delta.span,
                                d,
                                dd,
                                Some((nspan, "the nominal value")),
                            );
                            return None;
                        }
                        if dv < 0.0 {
                            self.err(
                                Diagnostic::error("E0303", "negative uncertainty", delta.span)
                                    .label("± of a negative amount")
                                    .hint("write the range explicitly with `in [lo, hi]` for an asymmetric one"),
                            );
                            return None;
                        }
                        (d, v - dv, v + dv, *span)
                    }
                    Uncertainty::Range {
                        lower,
                        upper,
                        unit,
                        span,
                    } => {
                        let (ld, lv) = self.bound(lower, unit.as_ref())?;
                        let (ud, uv) = self.bound(upper, unit.as_ref())?;
                        let d = if lv == 0.0 { ud } else { ld };
                        if ld != ud && lv != 0.0 && uv != 0.0 {
                            self.dim_mismatch(
                                upper.span,
                                ld,
                                ud,
                                Some((lower.span, "the lower bound")),
                            );
                            return None;
                        }
                        if let Some(((nd, nv), nspan)) = nominal
                            && nd != d
                            && nv != 0.0
                        {
                            self.dim_mismatch(nspan, d, nd, Some((*span, "the range")));
                            return None;
                        }
                        (d, lv, uv, *span)
                    }
                };
                let nom = nominal.map_or(0.5 * (lo + hi), |((_, v), _)| v);
                if lo > hi {
                    self.err(
                        Diagnostic::error(
                            "E0303",
                            format!("reversed range for `{}`: {lo} > {hi}", name.name),
                            span,
                        )
                        .label("lower bound above upper bound")
                        .hint("write the bounds in increasing order"),
                    );
                    return None;
                }
                if lo == hi {
                    self.err(
                        Diagnostic::error(
                            "E0302",
                            format!("empty range for `{}`: [{lo}, {hi}]", name.name),
                            span,
                        )
                        .label("the range has no width")
                        .hint("give a fixed parameter without an uncertainty: `param x = 1 kg`"),
                    );
                    return None;
                }
                if let Some((_, nspan)) = nominal
                    && !(lo..=hi).contains(&nom)
                {
                    self.err(
                        Diagnostic::error(
                            "E0301",
                            format!("nominal value of `{}` is outside its range", name.name),
                            nspan,
                        )
                        .label(format!("nominal {nom} (SI)"))
                        .with(span, format!("range [{lo}, {hi}] (SI)"))
                        .hint("omit the nominal value to take the middle of the range"),
                    );
                    return None;
                }
                let kind = if tunable {
                    ParamKind::Tunable
                } else if angle {
                    ParamKind::TanHalfAngle
                } else {
                    ParamKind::Uncertain
                };
                (d, nom, lo, hi, kind)
            }
        };
        if angle {
            if !dim.is_none() {
                self.err(
                    Diagnostic::error(
                        "E0306",
                        format!("angle parameter `{}` has dimension {dim}", name.name),
                        name.span,
                    )
                    .label("`as angle` needs an angle (rad, deg)"),
                );
                return None;
            }
            if kind == ParamKind::Fixed {
                self.err(
                    Diagnostic::error(
                        "E0306",
                        format!("angle parameter `{}` has no range", name.name),
                        name.span,
                    )
                    .label("`as angle` is for uncertain angles")
                    .hint("add a range, e.g. `in [5, 20] deg`, or drop `as angle`"),
                );
                return None;
            }
            let half_turn = std::f64::consts::PI;
            if lower <= -half_turn || upper >= half_turn {
                let span = uncertainty.map_or(name.span, |u| u.span());
                self.err(
                    Diagnostic::error(
                        "E0304",
                        format!("the range of angle `{}` reaches ±180°", name.name),
                        span,
                    )
                    .label(format!(
                        "[{:.1}°, {:.1}°]",
                        lower.to_degrees(),
                        upper.to_degrees()
                    ))
                    .hint("t = tan(θ/2) is infinite at ±180°: keep the range inside (-180°, 180°)"),
                );
                return None;
            }
        }
        let p = &mut self.m.params[pid.index()];
        p.dim = dim;
        p.kind = kind;
        p.nominal = nom;
        p.lower = lower;
        p.upper = upper;
        let e = self.m.exprs.add(Expr::Param(pid));
        Some(Lowered {
            v: Value::scalar(dim, e),
            zero: false,
            constant: kind == ParamKind::Fixed,
        })
    }

    /// A range bound: a constant scalar, the range's unit applied as by `EXPR UNIT`.
    fn bound(&mut self, e: &A, unit: Option<&ast::Unit>) -> Option<(Dim, f64)> {
        let (d, v) = self.constant(e, "a range bound")?;
        match unit {
            None => Some((d, v)),
            Some(u) => {
                let (scale, ud) = unit_of(u);
                if d.is_none() {
                    Some((ud, v * scale))
                } else if d == ud || v == 0.0 {
                    Some((ud, v))
                } else {
                    self.dim_mismatch(e.span, ud, d, Some((u.span, "the unit")));
                    None
                }
            }
        }
    }

    /// A constant scalar: its dimension and SI value.
    pub(crate) fn constant(&mut self, e: &A, what: &str) -> Option<(Dim, f64)> {
        let l = self.lower(e)?;
        if !l.v.is_scalar() {
            self.err(
                Diagnostic::error("E0202", format!("{what} must be a scalar"), e.span)
                    .label(format!("this is {}×{}", l.v.rows, l.v.cols)),
            );
            return None;
        }
        if !l.constant {
            self.err(
                Diagnostic::error(
                    "E0204",
                    format!("{what} must not depend on uncertain or tunable parameters"),
                    e.span,
                )
                .label("depends on a parameter"),
            );
            return None;
        }
        let v = self.m.eval_nominal(l.v.elems[0]);
        if !v.is_finite() {
            self.err(
                Diagnostic::error("E0204", format!("{what} is not a finite number"), e.span)
                    .label(format!("evaluates to {v}")),
            );
            return None;
        }
        Some((l.v.dim, v))
    }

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
