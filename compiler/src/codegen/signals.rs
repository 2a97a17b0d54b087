//! The typed form of a model's transfer functions, tunables and requirements: names,
//! nominal coefficient arrays, bounds. Only a description: what they mean in a closed loop
//! is the synthesis' business.
//!
//! A transfer function's entries are evaluated at the nominal parameter values (tunable
//! parameters at their initial values) as unsimplified ratios of polynomials in `s`
//! (descending powers), delays by their Padé approximation (`skychain_runtime::tf::pade`).

use proc_macro2::TokenStream;
use quote::quote;
use skychain_dsl::ir::{Expr, ExprId, Module, ParamKind};
use skychain_runtime::tf::{Polynomial, pade};

use super::tokens::{float, index};

/// A scalar `num/den` in `s`.
#[derive(Clone, Debug)]
struct Ratio {
    num: Polynomial,
    den: Polynomial,
}

impl Ratio {
    fn constant(c: f64) -> Self {
        Self {
            num: Polynomial::constant(c),
            den: Polynomial::constant(1.0),
        }
    }
    fn add(&self, o: &Self) -> Self {
        if self.den == o.den {
            return Self {
                num: &self.num + &o.num,
                den: self.den.clone(),
            };
        }
        Self {
            num: &(&self.num * &o.den) + &(&o.num * &self.den),
            den: &self.den * &o.den,
        }
    }
    fn neg(&self) -> Self {
        Self {
            num: -&self.num,
            den: self.den.clone(),
        }
    }
    fn mul(&self, o: &Self) -> Self {
        Self {
            num: &self.num * &o.num,
            den: &self.den * &o.den,
        }
    }
    fn inv(&self) -> Option<Self> {
        (!self.num.is_zero()).then(|| Self {
            num: self.den.clone(),
            den: self.num.clone(),
        })
    }
}

/// A `rows × cols` matrix of ratios, row-major.
#[derive(Clone, Debug)]
struct TfMatrix {
    rows: usize,
    cols: usize,
    elems: Vec<Ratio>,
}

impl TfMatrix {
    fn scalar(r: Ratio) -> Self {
        Self {
            rows: 1,
            cols: 1,
            elems: vec![r],
        }
    }
    fn diag(blocks: &[TfMatrix]) -> Self {
        let rows = blocks.iter().map(|b| b.rows).sum();
        let cols = blocks.iter().map(|b| b.cols).sum();
        let mut elems = vec![Ratio::constant(0.0); rows * cols];
        let (mut r0, mut c0) = (0, 0);
        for b in blocks {
            for i in 0..b.rows {
                for j in 0..b.cols {
                    elems[(r0 + i) * cols + c0 + j] = b.elems[i * b.cols + j].clone();
                }
            }
            r0 += b.rows;
            c0 += b.cols;
        }
        Self { rows, cols, elems }
    }
    fn eye(n: usize) -> Self {
        Self::diag(&vec![Self::scalar(Ratio::constant(1.0)); n])
    }
    fn is_scalar(&self) -> bool {
        self.rows == 1 && self.cols == 1
    }
    fn map(&self, f: impl Fn(&Ratio) -> Ratio) -> Self {
        Self {
            rows: self.rows,
            cols: self.cols,
            elems: self.elems.iter().map(f).collect(),
        }
    }
    fn add(&self, o: &Self) -> Option<Self> {
        ((self.rows, self.cols) == (o.rows, o.cols)).then(|| Self {
            rows: self.rows,
            cols: self.cols,
            elems: self
                .elems
                .iter()
                .zip(&o.elems)
                .map(|(a, b)| a.add(b))
                .collect(),
        })
    }
    fn mul(&self, o: &Self) -> Option<Self> {
        if self.is_scalar() {
            return Some(o.map(|e| self.elems[0].mul(e)));
        }
        if o.is_scalar() {
            return Some(self.map(|e| e.mul(&o.elems[0])));
        }
        if self.cols != o.rows {
            return None;
        }
        let mut elems = Vec::with_capacity(self.rows * o.cols);
        for i in 0..self.rows {
            for j in 0..o.cols {
                let mut acc: Option<Ratio> = None;
                for k in 0..self.cols {
                    let (a, b) = (&self.elems[i * self.cols + k], &o.elems[k * o.cols + j]);
                    if a.num.is_zero() || b.num.is_zero() {
                        continue;
                    }
                    let t = a.mul(b);
                    acc = Some(acc.map_or(t.clone(), |x| x.add(&t)));
                }
                elems.push(acc.unwrap_or(Ratio::constant(0.0)));
            }
        }
        Some(Self {
            rows: self.rows,
            cols: o.cols,
            elems,
        })
    }
}

/// Does the subtree contain `s`, a transfer function, a delay or a matrix?
fn is_dynamic(module: &Module, id: ExprId) -> bool {
    let d = |x: &ExprId| is_dynamic(module, *x);
    match module.exprs.get(id) {
        Expr::Laplace | Expr::Tf(_) | Expr::Delay(_) | Expr::Diag(_) | Expr::Eye(_) => true,
        Expr::Matrix { .. } => true,
        Expr::Literal(_) | Expr::Param(_) => false,
        Expr::Neg(a)
        | Expr::Powi(a, _)
        | Expr::Sqrt(a)
        | Expr::Sin(a)
        | Expr::Cos(a)
        | Expr::Tan(a) => d(a),
        Expr::Add(a, b) | Expr::Sub(a, b) | Expr::Mul(a, b) | Expr::Div(a, b) | Expr::Pow(a, b) => {
            d(a) || d(b)
        }
    }
}

/// The transfer-function matrix of an expression at the nominal point; `None` where it is
/// not rational in `s` or not well formed.
fn eval(module: &Module, id: ExprId, depth: usize) -> Option<TfMatrix> {
    if depth > 64 {
        return None;
    }
    let e = |x: ExprId| eval(module, x, depth + 1);
    if !is_dynamic(module, id) {
        let v = module.eval_nominal(id);
        return v.is_finite().then(|| TfMatrix::scalar(Ratio::constant(v)));
    }
    Some(match module.exprs.get(id) {
        Expr::Laplace => TfMatrix::scalar(Ratio {
            num: Polynomial::s(),
            den: Polynomial::constant(1.0),
        }),
        Expr::Tf(t) => e(module.tfs.get(t.index())?.value)?,
        Expr::Delay(d) => {
            let d = module.delays.get(d.index())?;
            let tau = module.eval_nominal(*d.time.elems.first()?);
            let p = pade(tau, d.order as usize).ok()?;
            let r = Ratio {
                num: p.num().clone(),
                den: p.den().clone(),
            };
            TfMatrix::diag(&vec![TfMatrix::scalar(r); d.width.max(1)])
        }
        Expr::Eye(n) => TfMatrix::eye(*n as usize),
        Expr::Diag(items) => {
            let blocks: Option<Vec<_>> = items.iter().map(|&x| e(x)).collect();
            TfMatrix::diag(&blocks?)
        }
        Expr::Matrix { rows, cols, elems } => {
            let mut out = Vec::with_capacity(elems.len());
            for &x in elems {
                let m = e(x)?;
                if !m.is_scalar() {
                    return None;
                }
                out.push(m.elems[0].clone());
            }
            TfMatrix {
                rows: *rows as usize,
                cols: *cols as usize,
                elems: out,
            }
        }
        Expr::Neg(a) => e(*a)?.map(Ratio::neg),
        Expr::Add(a, b) => e(*a)?.add(&e(*b)?)?,
        Expr::Sub(a, b) => e(*a)?.add(&e(*b)?.map(Ratio::neg))?,
        Expr::Mul(a, b) => e(*a)?.mul(&e(*b)?)?,
        Expr::Div(a, b) => {
            let b = e(*b)?;
            if !b.is_scalar() {
                return None;
            }
            let inv = b.elems[0].inv()?;
            e(*a)?.map(|x| x.mul(&inv))
        }
        Expr::Powi(a, k) => {
            let a = e(*a)?;
            if !a.is_scalar() {
                return None;
            }
            let base = if *k < 0 {
                a.elems[0].inv()?
            } else {
                a.elems[0].clone()
            };
            let mut out = Ratio::constant(1.0);
            for _ in 0..k.unsigned_abs() {
                out = out.mul(&base);
            }
            TfMatrix::scalar(out)
        }
        Expr::Literal(_)
        | Expr::Param(_)
        | Expr::Pow(..)
        | Expr::Sqrt(_)
        | Expr::Sin(_)
        | Expr::Cos(_)
        | Expr::Tan(_) => return None,
    })
}

fn floats(v: &[f64], what: &dyn Fn() -> String) -> Result<Vec<TokenStream>, String> {
    v.iter().map(|&x| float(x).ok_or_else(what)).collect()
}

fn unit(dim: skychain_dsl::units::Dim) -> String {
    let d = dim.to_string();
    if d == "1" { String::new() } else { d }
}

/// `TRANSFER_FUNCTIONS`, `TUNABLES`, `REQUIREMENTS`.
pub fn items(module: &Module) -> Result<TokenStream, String> {
    let mut tfs = Vec::new();
    for t in &module.tfs {
        let entries = match eval(module, t.value, 0) {
            Some(m) if (m.rows, m.cols) == (t.rows, t.cols) => {
                let mut es = Vec::new();
                for r in &m.elems {
                    let what = || format!("a coefficient of transfer function `{}`", t.name);
                    let num = floats(r.num.coeffs(), &what)?;
                    let den = floats(r.den.coeffs(), &what)?;
                    es.push(quote!(TfEntry { num: &[#(#num),*], den: &[#(#den),*] }));
                }
                quote!(Some(&[#(#es),*]))
            }
            _ => quote!(None),
        };
        let tunable = match t.tunable {
            Some((order, stable)) => {
                let order = proc_macro2::Literal::u32_unsuffixed(order);
                quote!(Some((#order, #stable)))
            }
            None => quote!(None),
        };
        let (name, rows, cols) = (&t.name, index(t.rows), index(t.cols));
        let expression = module.expr(t.value);
        tfs.push(quote! {
            TfInfo {
                name: #name,
                rows: #rows,
                cols: #cols,
                tunable: #tunable,
                expression: #expression,
                entries: #entries,
            }
        });
    }
    let mut tunables = Vec::new();
    for p in module
        .params
        .iter()
        .filter(|p| p.kind == ParamKind::Tunable)
    {
        let what = || format!("the range of tunable `{}`", p.name);
        let v = floats(&[p.nominal, p.lower, p.upper], &what)?;
        let (name, unit, initial, lower, upper) = (&p.name, unit(p.dim), &v[0], &v[1], &v[2]);
        tunables.push(quote! {
            TunableInfo { name: #name, unit: #unit, initial: #initial, lower: #lower, upper: #upper }
        });
    }
    let mut requirements = Vec::new();
    for r in &module.requirements {
        let inputs: Vec<&str> = r
            .inputs
            .iter()
            .filter_map(|i| module.inputs.get(i.index()).map(|x| x.name.as_str()))
            .collect();
        let output = module.port_name(r.output);
        let weight = match r.weight.and_then(|w| module.tfs.get(w.index())) {
            Some(w) => {
                let n = &w.name;
                quote!(Some(#n))
            }
            None => quote!(None),
        };
        let bound = match r.bound {
            Some(b) => {
                let b = float(b).ok_or_else(|| format!("the bound of requirement `{}`", r.name))?;
                quote!(Some(#b))
            }
            None => quote!(None),
        };
        let (name, objective, strict) = (&r.name, r.objective, r.strict);
        requirements.push(quote! {
            RequirementInfo {
                name: #name,
                objective: #objective,
                inputs: &[#(#inputs),*],
                output: #output,
                weight: #weight,
                bound: #bound,
                strict: #strict,
            }
        });
    }
    let (nt, nu, nr) = (
        index(tfs.len()),
        index(tunables.len()),
        index(requirements.len()),
    );
    Ok(quote! {
        /// The transfer functions (`tf`, `tunable tf`), with their entries at the nominal
        /// parameter values.
        #[allow(clippy::approx_constant)]
        pub const TRANSFER_FUNCTIONS: [TfInfo; #nt] = [#(#tfs),*];
        /// The tunable scalars (synthesis variables).
        #[allow(clippy::approx_constant)]
        pub const TUNABLES: [TunableInfo; #nu] = [#(#tunables),*];
        /// The requirements `‖inputs → weight · output‖∞`.
        #[allow(clippy::approx_constant)]
        pub const REQUIREMENTS: [RequirementInfo; #nr] = [#(#requirements),*];
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ratio_arithmetic() {
        let s = Ratio {
            num: Polynomial::s(),
            den: Polynomial::constant(1.0),
        };
        // 1 / (s + 2) + 1 = (s + 3) / (s + 2)
        let r = s
            .add(&Ratio::constant(2.0))
            .inv()
            .unwrap()
            .add(&Ratio::constant(1.0));
        assert_eq!(r.num.coeffs(), [1.0, 3.0]);
        assert_eq!(r.den.coeffs(), [1.0, 2.0]);
    }
}
