//! Numeric declarations: `const`, `let`, `param` and `tunable`, with their nominal values,
//! uncertainties and ranges, resolved once with cycle detection; and constant scalars. The
//! lowering of value expressions to SI [`Value`]s with dimensions is in `values/lower.rs`.

mod lower;

pub(crate) use lower::Lowered;

use crate::ast::{self, Expr as A, StmtKind, Uncertainty};
use crate::diagnostic::Diagnostic;
use crate::ir::{Expr, ParamId, ParamKind, Value};
use crate::units::{Dim, unit_of};

use super::{Checker, State};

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
}
