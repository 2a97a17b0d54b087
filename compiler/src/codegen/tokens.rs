//! Token-level building blocks of the emitter: bit-exact float literals, Rust identifiers
//! from model names, and the straight-line (multivariate Horner) evaluation of the exact
//! polynomials and rational functions of δ.

use std::collections::{BTreeMap, HashSet};

use proc_macro2::{Ident, Literal, Span, TokenStream};
use quote::quote;

use crate::symbolic::{Poly, Rational};

/// An `f64` literal that parses back to the same bits: the shortest round-tripping decimal
/// (`{:?}`), with its sign as a separate token. `None` for NaN and infinities.
pub fn float(v: f64) -> Option<TokenStream> {
    if !v.is_finite() {
        return None;
    }
    let text = format!("{:?}", v.abs());
    // `{:?}` gives `1e-7` or `2.5`: both are float literals; make the type explicit-free
    // but unambiguous by always having a `.` or an exponent.
    let text = if text.contains(['.', 'e']) {
        text
    } else {
        format!("{text}.0")
    };
    let lit: Literal = text.parse().ok()?;
    Some(if v.is_sign_negative() {
        quote!(-#lit)
    } else {
        quote!(#lit)
    })
}

/// An unsuffixed integer literal.
pub fn index(i: usize) -> Literal {
    Literal::usize_unsuffixed(i)
}

/// The keywords that cannot even be raw identifiers.
const NOT_RAW: [&str; 5] = ["self", "Self", "super", "crate", "_"];

fn is_keyword(s: &str) -> bool {
    syn::parse_str::<Ident>(s).is_err()
}

/// A field or function name for a model name (`balloon_Jxx`, `type` → `r#type`).
pub fn field(name: &str) -> Ident {
    let cleaned = sanitize(name, false);
    if NOT_RAW.contains(&cleaned.as_str()) {
        Ident::new(&format!("{cleaned}_"), Span::call_site())
    } else if is_keyword(&cleaned) {
        Ident::new_raw(&cleaned, Span::call_site())
    } else {
        Ident::new(&cleaned, Span::call_site())
    }
}

/// `ASCII_UPPER_SNAKE` names for a list of signal names (`wind.x` → `WIND_X`), unique
/// within the list (a clash gets its index appended).
pub fn constants<'a>(names: impl IntoIterator<Item = &'a str>) -> Vec<Ident> {
    let mut seen = HashSet::new();
    names
        .into_iter()
        .enumerate()
        .map(|(i, n)| {
            let mut c = sanitize(n, true).to_ascii_uppercase();
            if c == "NAMES" || c == "COUNT" || !seen.insert(c.clone()) {
                c = format!("{c}_{i}");
                seen.insert(c.clone());
            }
            Ident::new(&c, Span::call_site())
        })
        .collect()
}

/// Replaces every character that cannot appear in an identifier by `_` and makes the first
/// one a letter or `_`.
fn sanitize(name: &str, collapse: bool) -> String {
    let mut out = String::with_capacity(name.len());
    for c in name.chars() {
        let c = if c.is_ascii_alphanumeric() || c == '_' {
            c
        } else {
            '_'
        };
        if !(collapse && c == '_' && out.ends_with('_')) {
            out.push(c);
        }
    }
    let out = if collapse {
        out.trim_matches('_').to_string()
    } else {
        out
    };
    match out.chars().next() {
        None => "_".into(),
        Some(c) if c.is_ascii_digit() => format!("_{out}"),
        Some(_) => out,
    }
}

/// Terms of a polynomial as (exponents, coefficient).
type Terms = Vec<(Vec<u32>, f64)>;

/// `Σ c_α δ^α` as nested Horner schemes: in the lowest-index variable present, with
/// coefficients that are polynomials in the later variables. `delta(k)` is the token of
/// `δ_k`. `None` on a non-finite coefficient.
pub fn horner(poly: &Poly, delta: &dyn Fn(usize) -> TokenStream) -> Option<TokenStream> {
    let terms: Terms = poly
        .terms()
        .map(|(m, c)| (m.exponents().to_vec(), c))
        .collect();
    horner_terms(&terms, 0, delta).map(|(t, _)| t)
}

/// The Horner form of `terms` in the variables `from..`, and whether it is a sum at its top.
fn horner_terms(
    terms: &Terms,
    from: usize,
    delta: &dyn Fn(usize) -> TokenStream,
) -> Option<(TokenStream, bool)> {
    let var = terms
        .iter()
        .filter_map(|(e, _)| (from..e.len()).find(|&k| e[k] > 0))
        .min();
    let Some(k) = var else {
        // Constant: one term at most (monomials are unique).
        let c: f64 = terms.iter().map(|(_, c)| c).sum();
        return float(c).map(|t| (t, false));
    };
    // P = Σ_j δ_k^j P_j(δ_{k+1}, …).
    let mut by_power: BTreeMap<u32, Terms> = BTreeMap::new();
    for (e, c) in terms {
        let mut rest = e.clone();
        let j = rest.get(k).copied().unwrap_or(0);
        if j > 0 {
            rest[k] = 0;
        }
        by_power.entry(j).or_default().push((rest, *c));
    }
    let x = delta(k);
    let mut powers = by_power.into_iter().rev();
    let (mut at, top) = powers.next()?;
    let (mut acc, mut sum) = horner_terms(&top, k + 1, delta)?;
    let times_x = |acc: TokenStream, sum: bool| {
        if sum {
            quote!((#acc) * #x)
        } else {
            quote!(#acc * #x)
        }
    };
    for (j, p) in powers {
        while at > j {
            acc = times_x(acc, sum);
            sum = false;
            at -= 1;
        }
        let (pj, pj_sum) = horner_terms(&p, k + 1, delta)?;
        acc = if pj_sum {
            quote!(#acc + (#pj))
        } else {
            quote!(#acc + #pj)
        };
        sum = true;
    }
    while at > 0 {
        acc = times_x(acc, sum);
        sum = false;
        at -= 1;
    }
    Some((acc, sum))
}

/// A rational function of δ as emitted arithmetic: `num` alone when the denominator is
/// the constant 1, `num / den` otherwise.
pub fn rational(r: &Rational, delta: &dyn Fn(usize) -> TokenStream) -> Option<TokenStream> {
    let num = horner(r.num(), delta)?;
    if r.den().as_constant() == Some(1.0) {
        return Some(num);
    }
    let den = horner(r.den(), delta)?;
    Some(quote!((#num) / (#den)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::symbolic::Monomial;

    #[test]
    fn floats_round_trip_bit_exactly() {
        for v in [
            0.0,
            -0.0,
            1.0,
            -2.5,
            0.1,
            1e-300,
            1.7976931348623157e308,
            5e-324,
            std::f64::consts::PI,
            123456789.0,
        ] {
            let t = float(v).unwrap().to_string().replace(' ', "");
            let back: f64 = t.parse().unwrap();
            assert_eq!(back.to_bits(), v.to_bits(), "{v:?} -> {t}");
        }
        assert!(float(f64::NAN).is_none());
    }

    #[test]
    fn identifiers_are_valid() {
        assert_eq!(field("balloon_Jxx").to_string(), "balloon_Jxx");
        assert_eq!(field("type").to_string(), "r#type");
        assert_eq!(field("self").to_string(), "self_");
        let c: Vec<String> = constants(["wind.x", "wind_x", "d(J1.rx)", "names"])
            .iter()
            .map(ToString::to_string)
            .collect();
        assert_eq!(c, ["WIND_X", "WIND_X_1", "D_J1_RX", "NAMES_3"]);
    }

    #[test]
    fn horner_evaluates_the_polynomial() {
        // 3 + 2 δ0² δ1 − δ0 δ1³ + 0.5 δ1
        let p = Poly::constant(3.0)
            .add(&Poly::monomial(Monomial::from_exponents(vec![2, 1]), 2.0))
            .add(&Poly::monomial(Monomial::from_exponents(vec![1, 3]), -1.0))
            .add(&Poly::monomial(Monomial::from_exponents(vec![0, 1]), 0.5));
        let code = horner(&p, &|k| {
            let i = index(k);
            quote!(d[#i])
        })
        .expect("finite")
        .to_string();
        // δ0 outermost: (2 δ1) δ0² + (−δ1³) δ0 + (0.5 δ1 + 3).
        assert_eq!(
            code,
            "(2.0 * d [1] * d [0] + - 1.0 * d [1] * d [1] * d [1]) * d [0] + (0.5 * d [1] + 3.0)"
        );
        let d = [0.3, -0.7];
        // Written as the emitter writes it, so that the check compares like with like.
        #[allow(clippy::neg_multiply)]
        let horner_value =
            (2.0 * d[1] * d[0] + -1.0 * d[1] * d[1] * d[1]) * d[0] + (0.5 * d[1] + 3.0);
        assert!((p.eval(&d) - horner_value).abs() < 1e-15);
    }
}
