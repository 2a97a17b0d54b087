//! Lowering of transfer-function expressions into blocks of one signal graph.
//!
//! An expression is realised *structurally*, so that each uncertain or tunable scalar keeps
//! the few occurrences it has in the written model and each factor keeps its conditioning:
//! a product is a series connection of its factors (a scalar times a matrix acts on every
//! channel), a sum a summing junction, `diag`/`eye`/`[…]` wiring, a reference to another
//! `tf` or `delay` a fresh instance of it. The leaves are
//! - SISO rational functions of `s` (a quotient, or a product that is improper factor by
//!   factor), realised by the runtime's balanced companion form when their coefficients are
//!   numbers, else as an LFT in `(p = 1/s, δ, v)` whose `p` channels become the states;
//! - static gains (numbers or rational functions of δ and of the tunable scalars `v`);
//! - Padé approximations of delays;
//! - instances of tunable transfer functions, left open as channels of the tunable block.
//!
//! Signal names are strings unique in the graph; the parent module wires everything with
//! the runtime's `connect` in one step.

use faer::Mat;
use skychain_dsl::ast::Span;
use skychain_dsl::diagnostic::Diagnostic;
use skychain_dsl::ir::{Expr, ExprId, Module, TfId};
use skychain_runtime::StateSpace;
use skychain_runtime::interconnect::Sum;
use skychain_runtime::tf::TransferFunction;

use super::eval::{EvalError, Symbolic, eval, eval_error};
use crate::lfr::Lfr;
use crate::symbolic::{Rational, realize_matrix, realize_rational, realize_transfer};

/// Rank tolerance of the LFT reduction of a block.
const REDUCE_TOL: f64 = 1e-12;

/// A Δ or tunable-scalar channel of a block: its variable and the names of the channel's
/// input (`w`, read by the block) and output (`z`, driven by it).
#[derive(Debug, Clone)]
pub(super) struct VarChannel {
    pub var: usize,
    pub w: String,
    pub z: String,
}

/// An open channel pair of a tunable transfer function instance: `w` is the instance's
/// output (an input of the plant), `z` its input (an output of the plant).
#[derive(Debug, Clone)]
pub(super) struct TunableChannel {
    pub tunable: usize,
    pub w: String,
    pub z: String,
}

/// The blocks and junctions of the signal graph under construction.
#[derive(Default)]
pub(super) struct Graph {
    pub systems: Vec<StateSpace>,
    pub sums: Vec<Sum>,
    pub vars: Vec<VarChannel>,
    pub tunable_tfs: Vec<TunableChannel>,
    counter: usize,
    /// The top-level instance being lowered and how many states it has so far: its
    /// blocks' states are named `NAME.x1`, `NAME.x2`, … (`None`: the default `x1`, …).
    scope: Option<(String, usize)>,
}

impl Graph {
    /// A fresh signal name.
    pub fn fresh(&mut self, hint: &str) -> String {
        self.counter += 1;
        format!("#{}:{hint}", self.counter)
    }

    /// The names of the next `n` states of the current instance (`None` outside one).
    fn state_names(&mut self, n: usize) -> Option<Vec<String>> {
        let (name, count) = self.scope.as_mut()?;
        let names = (1..=n).map(|k| format!("{name}.x{}", *count + k)).collect();
        *count += n;
        Some(names)
    }

    /// `out = Σ gain · name`.
    pub fn sum(&mut self, out: impl Into<String>, terms: Vec<(String, f64)>) {
        self.sums.push(Sum {
            output: out.into(),
            terms,
        });
    }

    /// A block from an LFR `X(vars) = D + C Δ (I − A Δ)⁻¹ B` whose channels of variable
    /// `p_var` are integrators (`p = 1/s`): those become the states, the others Δ or
    /// tunable channels. Returns the output names.
    fn lfr_block(&mut self, lfr: &Lfr, p_var: usize, inputs: &[String], hint: &str) -> Vec<String> {
        let (a, b, c, d) = lfr.matrices();
        let ch = lfr.channels();
        let xs: Vec<usize> = (0..ch.len()).filter(|&i| ch[i] == p_var).collect();
        let ds: Vec<usize> = (0..ch.len()).filter(|&i| ch[i] != p_var).collect();
        let (nx, nd, m, p) = (xs.len(), ds.len(), inputs.len(), lfr.nrows());
        let am = Mat::from_fn(nx, nx, |i, j| a[(xs[i], xs[j])]);
        let bm = Mat::from_fn(nx, nd + m, |i, j| {
            if j < nd {
                a[(xs[i], ds[j])]
            } else {
                b[(xs[i], j - nd)]
            }
        });
        let cm = Mat::from_fn(nd + p, nx, |i, j| {
            if i < nd {
                a[(ds[i], xs[j])]
            } else {
                c[(i - nd, xs[j])]
            }
        });
        let dm = Mat::from_fn(nd + p, nd + m, |i, j| match (i < nd, j < nd) {
            (true, true) => a[(ds[i], ds[j])],
            (true, false) => b[(ds[i], j - nd)],
            (false, true) => c[(i - nd, ds[j])],
            (false, false) => d[(i - nd, j - nd)],
        });
        let mut in_names = Vec::with_capacity(nd + m);
        let mut out_names = Vec::with_capacity(nd + p);
        for &k in &ds {
            let (w, z) = (self.fresh("w"), self.fresh("z"));
            in_names.push(w.clone());
            out_names.push(z.clone());
            self.vars.push(VarChannel { var: ch[k], w, z });
        }
        in_names.extend(inputs.iter().cloned());
        let outputs: Vec<String> = (0..p).map(|_| self.fresh(hint)).collect();
        out_names.extend(outputs.iter().cloned());
        let mut sys = StateSpace::new(am, bm, cm, dm)
            .and_then(|s| s.with_inputs(in_names))
            .and_then(|s| s.with_outputs(out_names))
            .expect("invariant: block sizes follow the LFR's");
        if let Some(names) = self.state_names(nx) {
            sys = sys
                .with_states(names)
                .expect("invariant: one name per state");
        }
        self.systems.push(sys);
        outputs
    }

    /// A numeric block reading `inputs`; returns its output names.
    fn numeric_block(&mut self, sys: StateSpace, inputs: &[String], hint: &str) -> Vec<String> {
        let outputs: Vec<String> = (0..sys.noutputs()).map(|_| self.fresh(hint)).collect();
        let mut sys = sys
            .with_inputs(inputs.iter().cloned())
            .and_then(|s| s.with_outputs(outputs.iter().cloned()))
            .expect("invariant: names match the block's size");
        if let Some(names) = self.state_names(sys.nstates()) {
            sys = sys
                .with_states(names)
                .expect("invariant: one name per state");
        }
        self.systems.push(sys);
        outputs
    }
}

/// A polynomial in `s` with rational coefficients, ascending powers.
type SPoly = Vec<Rational>;

fn trim(mut p: SPoly) -> SPoly {
    while p.len() > 1 && p.last().is_some_and(Rational::is_zero) {
        p.pop();
    }
    p
}

fn padd(a: &SPoly, b: &SPoly, sign: f64) -> SPoly {
    let n = a.len().max(b.len());
    let zero = Rational::from(0.0);
    trim(
        (0..n)
            .map(|i| {
                a.get(i)
                    .unwrap_or(&zero)
                    .add(&b.get(i).unwrap_or(&zero).scale(sign))
            })
            .collect(),
    )
}

fn pmul(a: &SPoly, b: &SPoly) -> SPoly {
    let mut out = vec![Rational::from(0.0); a.len() + b.len() - 1];
    for (i, x) in a.iter().enumerate() {
        for (j, y) in b.iter().enumerate() {
            out[i + j] = out[i + j].add(&x.mul(y));
        }
    }
    trim(out)
}

fn is_constant_poly(p: &SPoly) -> bool {
    p.iter().all(|c| c.as_constant().is_some())
}

/// Why a transfer-function expression cannot be lowered.
pub(super) enum LowerError {
    Eval(EvalError),
    Improper,
    NotSiso(&'static str),
    TunableUse,
    Lfr(String),
}

impl LowerError {
    pub(super) fn diagnostic(self, what: &str, span: Span) -> Diagnostic {
        let (msg, hint) = match self {
            LowerError::Eval(e) => return eval_error(e, what, span),
            LowerError::Improper => (
                format!("{what} has a part with more zeros than poles (improper)"),
                "group each numerator with a denominator of at least its degree".to_string(),
            ),
            LowerError::NotSiso(why) => (
                format!("{what}: {why}"),
                "write the matrix with diag(...), eye(n) or [...] of scalar transfer functions"
                    .to_string(),
            ),
            LowerError::TunableUse => (
                format!("{what} uses a tunable transfer function inside a quotient or power"),
                "a tunable transfer function may be used in products, sums, diag and matrices"
                    .to_string(),
            ),
            LowerError::Lfr(e) => (
                format!("{what} cannot be realised as an LFT: {e}"),
                "check that its coefficients are defined at the nominal point".to_string(),
            ),
        };
        Diagnostic::error("E0914", msg, span)
            .label("in this definition")
            .hint(hint)
    }
}

impl From<EvalError> for LowerError {
    fn from(e: EvalError) -> Self {
        LowerError::Eval(e)
    }
}

/// Lowers transfer-function expressions of one module into a [`Graph`].
pub(super) struct TfLowering<'a> {
    pub module: &'a Module,
    pub ctx: Symbolic<'a>,
    /// The variable standing for `p = 1/s`.
    pub p_var: usize,
    /// Tunable transfer functions: their index among the tunables, by `TfId`.
    pub tunable_tf: Vec<Option<usize>>,
    pub graph: Graph,
}

impl TfLowering<'_> {
    /// `(rows, cols)` of an expression.
    fn dims(&self, e: ExprId) -> (usize, usize) {
        let m = self.module;
        match m.exprs.get(e) {
            Expr::Tf(id) => (m.tfs[id.index()].rows, m.tfs[id.index()].cols),
            Expr::Delay(id) => (m.delays[id.index()].width, m.delays[id.index()].width),
            Expr::Eye(n) => (*n as usize, *n as usize),
            Expr::Diag(v) => v.iter().fold((0, 0), |(r, c), &x| {
                let (a, b) = self.dims(x);
                (r + a, c + b)
            }),
            Expr::Matrix { rows, cols, .. } => (*rows as usize, *cols as usize),
            Expr::Add(a, b) | Expr::Sub(a, b) => {
                let (x, y) = (self.dims(*a), self.dims(*b));
                if x == (1, 1) { y } else { x }
            }
            Expr::Mul(a, b) => {
                let (x, y) = (self.dims(*a), self.dims(*b));
                if x == (1, 1) {
                    y
                } else if y == (1, 1) {
                    x
                } else {
                    (x.0, y.1)
                }
            }
            Expr::Div(a, _) | Expr::Neg(a) | Expr::Powi(a, _) => self.dims(*a),
            _ => (1, 1),
        }
    }

    /// Does the expression depend on `s` (the Laplace variable, a transfer function or a
    /// delay)?
    fn dynamic(&self, e: ExprId) -> bool {
        let d = |x: &ExprId| self.dynamic(*x);
        match self.module.exprs.get(e) {
            Expr::Laplace | Expr::Tf(_) | Expr::Delay(_) => true,
            Expr::Literal(_) | Expr::Param(_) | Expr::Eye(_) => false,
            Expr::Neg(a)
            | Expr::Powi(a, _)
            | Expr::Sqrt(a)
            | Expr::Sin(a)
            | Expr::Cos(a)
            | Expr::Tan(a) => d(a),
            Expr::Add(a, b)
            | Expr::Sub(a, b)
            | Expr::Mul(a, b)
            | Expr::Div(a, b)
            | Expr::Pow(a, b) => d(a) || d(b),
            Expr::Diag(v) => v.iter().any(d),
            Expr::Matrix { elems, .. } => elems.iter().any(d),
        }
    }

    /// The expression as one SISO rational function of `s`, `None` when it is not one
    /// (a matrix, or a tunable transfer function inside).
    fn rational(&self, e: ExprId) -> Result<Option<(SPoly, SPoly)>, LowerError> {
        let m = self.module;
        if !self.dynamic(e) {
            if self.dims(e) != (1, 1) {
                return Ok(None);
            }
            let v = eval(m, e, &self.ctx)?;
            return Ok(Some((vec![v], vec![Rational::from(1.0)])));
        }
        let one = || vec![Rational::from(1.0)];
        Ok(match m.exprs.get(e) {
            Expr::Laplace => Some((vec![Rational::from(0.0), Rational::from(1.0)], one())),
            Expr::Tf(id) => {
                if self.tunable_tf[id.index()].is_some() || self.dims(e) != (1, 1) {
                    None
                } else {
                    self.rational(m.tfs[id.index()].value)?
                }
            }
            Expr::Delay(id) => {
                let d = &m.delays[id.index()];
                if d.width != 1 {
                    return Ok(None);
                }
                let tf = self.pade(id.index())?;
                let asc = |c: &[f64]| c.iter().rev().map(|&x| Rational::from(x)).collect();
                Some((asc(tf.num().coeffs()), asc(tf.den().coeffs())))
            }
            Expr::Neg(a) => self
                .rational(*a)?
                .map(|(n, d)| (n.iter().map(Rational::neg).collect(), d)),
            Expr::Add(a, b) | Expr::Sub(a, b) => {
                let sign = if matches!(m.exprs.get(e), Expr::Sub(..)) {
                    -1.0
                } else {
                    1.0
                };
                match (self.rational(*a)?, self.rational(*b)?) {
                    (Some((na, da)), Some((nb, db))) => {
                        Some((padd(&pmul(&na, &db), &pmul(&nb, &da), sign), pmul(&da, &db)))
                    }
                    _ => None,
                }
            }
            Expr::Mul(a, b) => match (self.rational(*a)?, self.rational(*b)?) {
                (Some((na, da)), Some((nb, db))) => Some((pmul(&na, &nb), pmul(&da, &db))),
                _ => None,
            },
            Expr::Div(a, b) => match (self.rational(*a)?, self.rational(*b)?) {
                (Some((na, da)), Some((nb, db))) => {
                    if nb.iter().all(Rational::is_zero) {
                        return Err(LowerError::Eval(EvalError::Infinite));
                    }
                    Some((pmul(&na, &db), pmul(&da, &nb)))
                }
                _ => None,
            },
            Expr::Powi(a, k) => match self.rational(*a)? {
                Some((n, d)) => {
                    let (mut pn, mut pd) = (one(), one());
                    for _ in 0..k.unsigned_abs() {
                        pn = pmul(&pn, &n);
                        pd = pmul(&pd, &d);
                    }
                    if *k < 0 {
                        if pn.iter().all(Rational::is_zero) {
                            return Err(LowerError::Eval(EvalError::Infinite));
                        }
                        Some((pd, pn))
                    } else {
                        Some((pn, pd))
                    }
                }
                None => None,
            },
            _ => None,
        })
    }

    fn pade(&self, delay: usize) -> Result<TransferFunction, LowerError> {
        let d = &self.module.delays[delay];
        let t = d
            .time
            .elems
            .first()
            .map_or(f64::NAN, |&x| self.module.eval_nominal(x));
        skychain_runtime::tf::pade(t, d.order as usize)
            .map_err(|e| LowerError::Lfr(format!("delay `{}`: {e}", d.name)))
    }

    /// Is the expression realisable on its own (proper, or not a plain rational)?
    fn proper(&self, e: ExprId) -> Result<bool, LowerError> {
        Ok(match self.rational(e)? {
            Some((n, d)) => trim(n).len() <= trim(d).len(),
            None => true,
        })
    }

    /// A SISO rational leaf on one input.
    fn rational_leaf(
        &mut self,
        num: SPoly,
        den: SPoly,
        input: &str,
        hint: &str,
    ) -> Result<Vec<String>, LowerError> {
        let (num, den) = (trim(num), trim(den));
        if den.iter().all(Rational::is_zero) {
            return Err(LowerError::Eval(EvalError::Infinite));
        }
        if num.len() > den.len() {
            return Err(LowerError::Improper);
        }
        let inputs = [input.to_string()];
        if num.len() == 1 && den.len() == 1 {
            let g = num[0].div(&den[0]).map_err(|_| EvalError::Infinite)?;
            return self.gain(&[vec![g]], &inputs, hint);
        }
        if is_constant_poly(&num) && is_constant_poly(&den) {
            let desc = |p: &SPoly| -> Vec<f64> {
                p.iter()
                    .rev()
                    .map(|c| c.as_constant().unwrap_or(0.0))
                    .collect()
            };
            let sys = TransferFunction::from_coeffs(&desc(&num), &desc(&den))
                .and_then(|tf| tf.to_state_space())
                .map_err(|e| LowerError::Lfr(e.to_string()))?;
            return Ok(self.graph.numeric_block(sys, &inputs, hint));
        }
        // In p = 1/s: num(s)/den(s) = Σ nᵢ p^{n−i} / Σ dᵢ p^{n−i}, n = deg den.
        let n = den.len() - 1;
        let p = Rational::var(self.p_var);
        let in_p = |c: &SPoly| {
            c.iter()
                .enumerate()
                .fold(Rational::from(0.0), |acc, (i, x)| {
                    let mut term = x.clone();
                    for _ in 0..(n - i) {
                        term = term.mul(&p);
                    }
                    acc.add(&term)
                })
        };
        let r = in_p(&num)
            .div(&in_p(&den))
            .map_err(|_| EvalError::Infinite)?;
        let lfr = realize_rational(&r)
            .map_err(|e| LowerError::Lfr(e.to_string()))?
            .reduce(REDUCE_TOL);
        // The observer form has one state per order; the nested `n · d⁻¹` above can have
        // more (a hidden mode) but sometimes fewer parameter occurrences. The fewer
        // occurrences of the parameters win (the conservatism of the μ bounds grows with
        // them: the two-mass plant's margin bound is 2.88 with the nested form's 5 and 1.58
        // with the observer form's 6), then the fewer states.
        let coefficient = |c: &SPoly, j: usize| c.get(n - j).cloned().unwrap_or_else(|| 0.0.into());
        let (num_p, den_p): (Vec<Rational>, Vec<Rational>) = (0..=n)
            .map(|j| (coefficient(&num, j), coefficient(&den, j)))
            .unzip();
        let p_var = self.p_var;
        let cost = |l: &Lfr| {
            let states = l.repetitions(p_var);
            (l.channels().len() - states, states)
        };
        let lfr = match realize_transfer(&num_p, &den_p, p_var) {
            Ok(obs) if cost(&obs) < cost(&lfr) => obs,
            _ => lfr,
        };
        Ok(self.graph.lfr_block(&lfr, self.p_var, &inputs, hint))
    }

    /// A static gain (rows of rational functions of δ and v).
    fn gain(
        &mut self,
        rows: &[Vec<Rational>],
        inputs: &[String],
        hint: &str,
    ) -> Result<Vec<String>, LowerError> {
        let numeric: Option<Vec<Vec<f64>>> = rows
            .iter()
            .map(|r| r.iter().map(Rational::as_constant).collect())
            .collect();
        if let Some(g) = numeric {
            let (r, c) = (g.len(), inputs.len());
            let outs: Vec<String> = (0..r).map(|_| self.graph.fresh(hint)).collect();
            for (i, o) in outs.iter().enumerate() {
                let terms = (0..c)
                    .filter(|&j| g[i][j] != 0.0)
                    .map(|j| (inputs[j].clone(), g[i][j]))
                    .collect();
                self.graph.sum(o.clone(), terms);
            }
            return Ok(outs);
        }
        let lfr = realize_matrix(rows)
            .map_err(|e| LowerError::Lfr(e.to_string()))?
            .reduce(REDUCE_TOL);
        Ok(self.graph.lfr_block(&lfr, self.p_var, inputs, hint))
    }

    fn scaled(&mut self, inputs: &[String], gain: f64, hint: &str) -> Vec<String> {
        inputs
            .iter()
            .map(|x| {
                let o = self.graph.fresh(hint);
                self.graph.sum(o.clone(), vec![(x.clone(), gain)]);
                o
            })
            .collect()
    }

    /// Lowers expression `e` applied to the signals `inputs`; returns its output names.
    pub fn lower(&mut self, e: ExprId, inputs: &[String]) -> Result<Vec<String>, LowerError> {
        let m = self.module;
        let (rows, cols) = self.dims(e);
        let hint = "tf";
        if inputs.len() != cols {
            return Err(LowerError::NotSiso(
                "the widths of the operands do not agree",
            ));
        }
        if !self.dynamic(e) {
            // A constant matrix or scalar gain.
            return match m.exprs.get(e) {
                Expr::Eye(_) => Ok(inputs.to_vec()),
                Expr::Diag(_)
                | Expr::Matrix { .. }
                | Expr::Mul(..)
                | Expr::Add(..)
                | Expr::Sub(..)
                | Expr::Neg(_)
                | Expr::Div(..)
                    if (rows, cols) != (1, 1) =>
                {
                    self.lower_structure(e, inputs)
                }
                _ => {
                    let g = eval(m, e, &self.ctx)?;
                    self.gain(&[vec![g]], inputs, hint)
                }
            };
        }
        if (rows, cols) == (1, 1)
            && let Expr::Div(..) | Expr::Powi(..) | Expr::Laplace = m.exprs.get(e)
            && let Some((n, d)) = self.rational(e)?
        {
            if let Expr::Powi(a, k) = m.exprs.get(e)
                && *k > 0
                && self.proper(*a)?
            {
                let mut u = inputs.to_vec();
                for _ in 0..*k {
                    u = self.lower(*a, &u)?;
                }
                return Ok(u);
            }
            return self.rational_leaf(n, d, &inputs[0], hint);
        }
        self.lower_structure(e, inputs)
    }

    fn lower_structure(&mut self, e: ExprId, inputs: &[String]) -> Result<Vec<String>, LowerError> {
        let m = self.module;
        let hint = "tf";
        match m.exprs.get(e).clone() {
            Expr::Eye(_) => Ok(inputs.to_vec()),
            Expr::Tf(id) => self.tf_instance(id, inputs),
            Expr::Delay(id) => {
                let tf = self.pade(id.index())?;
                let sys = tf
                    .to_state_space()
                    .map_err(|e| LowerError::Lfr(e.to_string()))?;
                let mut out = Vec::new();
                for u in inputs {
                    out.extend(self.graph.numeric_block(
                        sys.clone(),
                        std::slice::from_ref(u),
                        "delay",
                    ));
                }
                Ok(out)
            }
            Expr::Diag(v) => {
                let mut out = Vec::new();
                let mut at = 0;
                for x in v {
                    let (_, c) = self.dims(x);
                    out.extend(self.lower(x, &inputs[at..at + c])?);
                    at += c;
                }
                Ok(out)
            }
            Expr::Matrix { rows, cols, elems } => {
                let (rows, cols) = (rows as usize, cols as usize);
                let mut parts: Vec<Vec<(String, f64)>> = vec![Vec::new(); rows];
                for i in 0..rows {
                    for j in 0..cols {
                        let x = elems[i * cols + j];
                        if !self.dynamic(x) && eval(m, x, &self.ctx)?.is_zero() {
                            continue;
                        }
                        let y = self.lower(x, &inputs[j..=j])?;
                        parts[i].push((y[0].clone(), 1.0));
                    }
                }
                Ok(parts
                    .into_iter()
                    .map(|terms| {
                        let o = self.graph.fresh(hint);
                        self.graph.sum(o.clone(), terms);
                        o
                    })
                    .collect())
            }
            Expr::Neg(a) => {
                let y = self.lower(a, inputs)?;
                Ok(self.scaled(&y, -1.0, hint))
            }
            Expr::Add(a, b) | Expr::Sub(a, b) => {
                let sign = if matches!(m.exprs.get(e), Expr::Sub(..)) {
                    -1.0
                } else {
                    1.0
                };
                let (rows, _) = self.dims(e);
                let side = |this: &mut Self, x: ExprId| -> Result<Vec<String>, LowerError> {
                    if this.dims(x) == (1, 1) && rows > 1 {
                        // A scalar added to a square matrix: the scalar times I.
                        let mut out = Vec::new();
                        for u in inputs {
                            out.extend(this.lower(x, std::slice::from_ref(u))?);
                        }
                        Ok(out)
                    } else {
                        this.lower(x, inputs)
                    }
                };
                let ya = side(self, a)?;
                let yb = side(self, b)?;
                Ok(ya
                    .into_iter()
                    .zip(yb)
                    .map(|(x, y)| {
                        let o = self.graph.fresh(hint);
                        self.graph.sum(o.clone(), vec![(x, 1.0), (y, sign)]);
                        o
                    })
                    .collect())
            }
            Expr::Mul(a, b) => {
                let (da, db) = (self.dims(a), self.dims(b));
                if da == (1, 1) && db == (1, 1) {
                    if !(self.proper(a)? && self.proper(b)?) {
                        return match self.rational(e)? {
                            Some((n, d)) => self.rational_leaf(n, d, &inputs[0], hint),
                            None => Err(LowerError::Improper),
                        };
                    }
                    let v = self.lower(b, inputs)?;
                    self.lower(a, &v)
                } else if da == (1, 1) {
                    let v = self.lower(b, inputs)?;
                    let mut out = Vec::new();
                    for x in v {
                        out.extend(self.lower(a, &[x])?);
                    }
                    Ok(out)
                } else if db == (1, 1) {
                    let mut w = Vec::new();
                    for u in inputs {
                        w.extend(self.lower(b, std::slice::from_ref(u))?);
                    }
                    self.lower(a, &w)
                } else {
                    let v = self.lower(b, inputs)?;
                    self.lower(a, &v)
                }
            }
            Expr::Div(a, b) => {
                if self.dims(b) != (1, 1) {
                    return Err(LowerError::NotSiso("division by a matrix"));
                }
                if !self.dynamic(b) {
                    let g = eval(m, b, &self.ctx)?
                        .inv()
                        .map_err(|_| EvalError::Infinite)?;
                    let v = self.lower(a, inputs)?;
                    let mut out = Vec::new();
                    for x in v {
                        out.extend(self.gain(&[vec![g.clone()]], &[x], hint)?);
                    }
                    return Ok(out);
                }
                let Some((nb, db)) = self.rational(b)? else {
                    return Err(LowerError::TunableUse);
                };
                let v = self.lower(a, inputs)?;
                let mut out = Vec::new();
                for x in v {
                    out.extend(self.rational_leaf(db.clone(), nb.clone(), &x, hint)?);
                }
                Ok(out)
            }
            Expr::Powi(a, k) if k > 0 => {
                let mut u = inputs.to_vec();
                for _ in 0..k {
                    u = self.lower(a, &u)?;
                }
                Ok(u)
            }
            Expr::Powi(..) => Err(LowerError::TunableUse),
            Expr::Laplace => Err(LowerError::Improper),
            _ => {
                let g = eval(m, e, &self.ctx)?;
                self.gain(&[vec![g]], inputs, hint)
            }
        }
    }

    /// An instance of a `tf`: tunable ones stay open, others are inlined.
    pub(super) fn tf_instance(
        &mut self,
        id: TfId,
        inputs: &[String],
    ) -> Result<Vec<String>, LowerError> {
        let tf = &self.module.tfs[id.index()];
        if let Some(t) = self.tunable_tf[id.index()] {
            let (w, z) = (
                self.graph.fresh(&format!("{}.out", tf.name)),
                self.graph.fresh(&format!("{}.in", tf.name)),
            );
            self.graph.sum(z.clone(), vec![(inputs[0].clone(), 1.0)]);
            self.graph.tunable_tfs.push(TunableChannel {
                tunable: t,
                w: w.clone(),
                z,
            });
            return Ok(vec![w]);
        }
        self.lower(tf.value, inputs)
    }

    /// Runs `f` with the states of the blocks it creates named after the instance `name`
    /// (`name.x1`, `name.x2`, … over the whole instance). Inside another instance (a `tf`
    /// used in a `tf`) the outer name is kept, so the numbering stays unique.
    pub fn named<T>(&mut self, name: &str, f: impl FnOnce(&mut Self) -> T) -> T {
        let outer = self.graph.scope.is_none();
        if outer {
            self.graph.scope = Some((name.to_string(), 0));
        }
        let out = f(self);
        if outer {
            self.graph.scope = None;
        }
        out
    }

    /// A `delay` instance on `inputs` (one Padé block per channel).
    pub fn delay(&mut self, delay: usize, inputs: &[String]) -> Result<Vec<String>, LowerError> {
        let sys = self
            .pade(delay)?
            .to_state_space()
            .map_err(|e| LowerError::Lfr(e.to_string()))?;
        let mut out = Vec::new();
        for u in inputs {
            out.extend(
                self.graph
                    .numeric_block(sys.clone(), std::slice::from_ref(u), "delay"),
            );
        }
        Ok(out)
    }

    /// A static gain block of rational entries on `inputs` (the gimbal's `P`).
    pub fn gain_block(
        &mut self,
        rows: &[Vec<Rational>],
        inputs: &[String],
        hint: &str,
    ) -> Result<Vec<String>, LowerError> {
        self.gain(rows, inputs, hint)
    }
}
