//! Property tests of the LFR algebra: random rational expressions of three normalised
//! parameters, realised as LFRs, agree with direct evaluation everywhere in the box, and
//! the structured reduction keeps the function while never adding channels.

use proptest::prelude::*;
use skychain_compiler::lfr::Lfr;

/// A random scalar expression tree over δ₀, δ₁, δ₂.
#[derive(Debug, Clone)]
enum Expr {
    Const(f64),
    Param(usize),
    Add(Box<Expr>, Box<Expr>),
    Mul(Box<Expr>, Box<Expr>),
    /// 1 / (c + e) with |c| larger than any value e takes in the box, so it is well posed.
    Recip(f64, Box<Expr>),
}

fn expr() -> impl Strategy<Value = Expr> {
    let leaf = prop_oneof![
        (-3.0f64..3.0).prop_map(Expr::Const),
        (0usize..3).prop_map(Expr::Param),
    ];
    leaf.prop_recursive(4, 24, 2, |inner| {
        prop_oneof![
            (inner.clone(), inner.clone()).prop_map(|(a, b)| Expr::Add(Box::new(a), Box::new(b))),
            (inner.clone(), inner.clone()).prop_map(|(a, b)| Expr::Mul(Box::new(a), Box::new(b))),
            inner.prop_map(|a| Expr::Recip(0.0, Box::new(a))),
        ]
    })
}

/// Bound on |e| over the box (interval arithmetic, loose).
fn bound(e: &Expr) -> f64 {
    match e {
        Expr::Const(c) => c.abs(),
        Expr::Param(_) => 1.0,
        Expr::Add(a, b) => bound(a) + bound(b),
        Expr::Mul(a, b) => bound(a) * bound(b),
        Expr::Recip(c, a) => 1.0 / (c.abs() - bound(a)),
    }
}

/// Makes each reciprocal well posed: its offset exceeds twice the bound of its argument.
fn fix(e: Expr) -> Expr {
    match e {
        Expr::Add(a, b) => Expr::Add(Box::new(fix(*a)), Box::new(fix(*b))),
        Expr::Mul(a, b) => Expr::Mul(Box::new(fix(*a)), Box::new(fix(*b))),
        Expr::Recip(_, a) => {
            let a = fix(*a);
            let c = 2.0 * bound(&a) + 1.0;
            Expr::Recip(c, Box::new(a))
        }
        leaf => leaf,
    }
}

fn value(e: &Expr, d: &[f64]) -> f64 {
    match e {
        Expr::Const(c) => *c,
        Expr::Param(k) => d[*k],
        Expr::Add(a, b) => value(a, d) + value(b, d),
        Expr::Mul(a, b) => value(a, d) * value(b, d),
        Expr::Recip(c, a) => 1.0 / (c + value(a, d)),
    }
}

fn lfr(e: &Expr) -> Lfr {
    match e {
        Expr::Const(c) => Lfr::scalar(*c),
        Expr::Param(k) => Lfr::parameter(*k),
        Expr::Add(a, b) => lfr(a).add(&lfr(b)).unwrap(),
        Expr::Mul(a, b) => lfr(a).mul(&lfr(b)).unwrap(),
        Expr::Recip(c, a) => Lfr::scalar(*c).add(&lfr(a)).unwrap().inverse().unwrap(),
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]
    #[test]
    fn lfr_equals_direct_evaluation(e in expr().prop_map(fix), pts in prop::collection::vec(prop::array::uniform3(-1.0f64..=1.0), 5)) {
        let x = lfr(&e);
        let r = x.reduce(1e-12);
        prop_assert!(r.channels().len() <= x.channels().len());
        for d in &pts {
            let expect = value(&e, d);
            let tol = 1e-9 * expect.abs().max(1.0);
            let got = x.eval(d).unwrap()[(0, 0)];
            prop_assert!((got - expect).abs() <= tol, "full: {got} vs {expect}");
            let got = r.eval(d).unwrap()[(0, 0)];
            prop_assert!((got - expect).abs() <= tol, "reduced: {got} vs {expect}");
        }
    }
}
