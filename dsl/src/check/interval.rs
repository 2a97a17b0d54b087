//! Interval evaluation of IR expressions over the parameter box, for the sign checks (a mass
//! must stay positive over every parameter's range). Bounds are conservative.

use crate::ir::{Expr, ExprId, Module, Param};

/// `(lower, upper)` of `id` when each parameter lies in `range(param)`. Transfer-function nodes
/// give `NaN`.
pub fn eval(m: &Module, id: ExprId, range: &dyn Fn(&Param) -> (f64, f64)) -> (f64, f64) {
    let mut memo = vec![None; m.exprs.len()];
    eval_memo(m, id, range, &mut memo)
}

/// Expressions are DAGs (hash-consed): each node is evaluated once.
fn eval_memo(
    m: &Module,
    id: ExprId,
    range: &dyn Fn(&Param) -> (f64, f64),
    memo: &mut Vec<Option<(f64, f64)>>,
) -> (f64, f64) {
    if let Some(Some(v)) = memo.get(id.index()) {
        return *v;
    }
    let v = eval_node(m, id, range, memo);
    if let Some(slot) = memo.get_mut(id.index()) {
        *slot = Some(v);
    }
    v
}

fn eval_node(
    m: &Module,
    id: ExprId,
    range: &dyn Fn(&Param) -> (f64, f64),
    memo: &mut Vec<Option<(f64, f64)>>,
) -> (f64, f64) {
    let mut r = |e: ExprId| eval_memo(m, e, range, memo);
    match m.exprs.get(id) {
        Expr::Literal(b) => {
            let v = f64::from_bits(*b);
            (v, v)
        }
        Expr::Param(p) => range(&m.params[p.index()]),
        Expr::Neg(a) => {
            let (lo, hi) = r(*a);
            (-hi, -lo)
        }
        Expr::Add(a, b) => {
            let ((a0, a1), (b0, b1)) = (r(*a), r(*b));
            (a0 + b0, a1 + b1)
        }
        Expr::Sub(a, b) => {
            let ((a0, a1), (b0, b1)) = (r(*a), r(*b));
            (a0 - b1, a1 - b0)
        }
        Expr::Mul(a, b) => hull(&products(r(*a), r(*b))),
        Expr::Div(a, b) => {
            let (b0, b1) = r(*b);
            if b0 <= 0.0 && b1 >= 0.0 {
                (f64::NEG_INFINITY, f64::INFINITY)
            } else {
                hull(&products(r(*a), (1.0 / b1, 1.0 / b0)))
            }
        }
        Expr::Powi(a, n) => {
            let (lo, hi) = r(*a);
            let (p, q) = (lo.powi(*n), hi.powi(*n));
            if n % 2 == 0 && lo < 0.0 && hi > 0.0 {
                (0.0, p.max(q))
            } else {
                (p.min(q), p.max(q))
            }
        }
        Expr::Pow(a, b) => {
            let ((a0, a1), (b0, b1)) = (r(*a), r(*b));
            hull(&[a0.powf(b0), a0.powf(b1), a1.powf(b0), a1.powf(b1)])
        }
        Expr::Sqrt(a) => {
            let (lo, hi) = r(*a);
            (lo.max(0.0).sqrt(), hi.sqrt())
        }
        Expr::Sin(a) | Expr::Cos(a) => {
            let (lo, hi) = r(*a);
            if lo == hi {
                let v = if matches!(m.exprs.get(id), Expr::Sin(_)) {
                    lo.sin()
                } else {
                    lo.cos()
                };
                (v, v)
            } else {
                (-1.0, 1.0)
            }
        }
        Expr::Tan(a) => {
            let (lo, hi) = r(*a);
            if hi - lo < std::f64::consts::PI && (lo.tan() <= hi.tan()) {
                (lo.tan(), hi.tan())
            } else {
                (f64::NEG_INFINITY, f64::INFINITY)
            }
        }
        Expr::Laplace
        | Expr::Tf(_)
        | Expr::Delay(_)
        | Expr::Diag(_)
        | Expr::Eye(_)
        | Expr::Matrix { .. } => (f64::NAN, f64::NAN),
    }
}

fn products((a0, a1): (f64, f64), (b0, b1): (f64, f64)) -> [f64; 4] {
    [a0 * b0, a0 * b1, a1 * b0, a1 * b1]
}

fn hull(v: &[f64]) -> (f64, f64) {
    if v.iter().any(|x| x.is_nan()) {
        return (f64::NEG_INFINITY, f64::INFINITY);
    }
    (
        v.iter().copied().fold(f64::INFINITY, f64::min),
        v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
    )
}
