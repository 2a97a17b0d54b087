//! The items of a generated model module: the parameter and δ structs, metadata constants,
//! signal index constants, the constant LFT and the straight-line second-order plant (the
//! closed loop's constants are [`super::generalized`]'s).

use std::cell::Cell;

use faer::MatRef;
use proc_macro2::TokenStream;
use quote::{format_ident, quote};
use skychain_dsl::ir;

use super::tokens::{constants, field, float, horner, index, rational};
use super::{generalized, signals};
use crate::lft_model::LftModel;
use crate::lower::Mechanics;
use crate::symbolic::Rational;
use skychain_runtime::uncertain::{UncertainParameter, UncertainSystem};

/// A literal or the name of what is not finite.
fn lit(v: f64, what: impl FnOnce() -> String) -> Result<TokenStream, String> {
    float(v).ok_or_else(what)
}

/// The whole module.
pub fn module(
    module: &ir::Module,
    source_name: &str,
    mechanics: &Mechanics<'_>,
    lft: &LftModel,
    fingerprint: u64,
) -> Result<TokenStream, String> {
    let name = module.name.clone().unwrap_or_default();
    let title = module.title.clone().unwrap_or_default();
    let header = quote! {
        #[allow(unused_imports)]
        use ::skychain_runtime::compiled::{
            LftMatrices, ParameterInfo, PlantMatrices, PlantRequirementInfo, PlantTunableInfo,
            PlantTunableKind, RequirementInfo, SecondOrderMatrices, SecondOrderNames,
            SignalGroupInfo, SparseMatrix, TfEntry, TfInfo, TunableInfo,
        };
        #[allow(unused_imports)]
        use ::skychain_runtime::plant::GeneralizedPlant;
        #[allow(unused_imports)]
        use ::skychain_runtime::uncertain::{UncertainParameter, UncertainSystem};
        #[allow(unused_imports)]
        use ::skychain_runtime::{LtiError, StateSpace};

        /// The model's name (`model NAME`).
        pub const NAME: &str = #name;
        /// The model's title.
        pub const TITLE: &str = #title;
        /// The `.chain` file this module was generated from.
        pub const SOURCE: &str = #source_name;
    };
    let parameters = parameters(lft)?;
    let indices = indices(
        &mechanics.symbolic.coordinates,
        &mechanics.symbolic.inputs,
        &mechanics.symbolic.outputs,
    );
    let lft_items = lft_constants(lft)?;
    let plant = plant(mechanics)?;
    let signal_items = signals::items(module)?;
    let closed_loop = generalized::items(module, fingerprint)?;
    Ok(quote! {
        #header
        #parameters
        #indices
        #lft_items
        #plant
        #signal_items
        #closed_loop
    })
}

/// One `ParameterInfo { … }` literal and the nominal's literal.
pub(super) fn parameter_info(
    p: &UncertainParameter,
    r: usize,
) -> Result<(TokenStream, TokenStream), String> {
    let what = |k: &str| {
        let name = p.name.clone();
        let k = k.to_string();
        move || format!("the {k} of parameter `{name}`")
    };
    let nominal = lit(p.nominal, what("nominal"))?;
    let lower = lit(p.lower, what("lower bound"))?;
    let upper = lit(p.upper, what("upper bound"))?;
    let (name, unit, angle, r) = (&p.name, &p.unit, p.angle, index(r));
    let info = quote! {
        ParameterInfo {
            name: #name,
            unit: #unit,
            nominal: #nominal,
            lower: #lower,
            upper: #upper,
            angle: #angle,
            repetitions: #r,
        }
    };
    Ok((info, nominal))
}

/// `Parameters`, `Delta`, `PARAMETERS`, `NPARAMS`.
fn parameters(lft: &LftModel) -> Result<TokenStream, String> {
    let params = lft.system.parameters();
    let reps = lft.system.repetitions();
    let n = index(params.len());
    let fields: Vec<_> = params.iter().map(|p| field(&p.name)).collect();
    let idx: Vec<_> = (0..params.len()).map(index).collect();
    let mut docs = Vec::new();
    let mut delta_docs = Vec::new();
    let mut nominals = Vec::new();
    let mut infos = Vec::new();
    for (p, &r) in params.iter().zip(&reps) {
        let unit = if p.unit.is_empty() { "1" } else { &p.unit };
        let angle = if p.angle {
            ", an angle realised through tan(θ/2)"
        } else {
            ""
        };
        docs.push(format!(
            " `{}`: {unit}, nominal {:?}, range [{:?}, {:?}]{angle}; {r} Δ channel(s).",
            p.name, p.nominal, p.lower, p.upper
        ));
        delta_docs.push(format!(
            " Normalised `{}`: −1 at {:?}, 0 at {:?}, +1 at {:?} {unit}.",
            p.name, p.lower, p.nominal, p.upper
        ));
        let (info, nominal) = parameter_info(p, r)?;
        infos.push(info);
        nominals.push(nominal);
    }
    Ok(quote! {
        /// Number of uncertain parameters.
        pub const NPARAMS: usize = #n;

        /// The uncertain parameters (δ order): name, SI unit, nominal, range, repetitions.
        #[allow(clippy::approx_constant)]
        pub const PARAMETERS: [ParameterInfo; #n] = [#(#infos),*];

        /// The runtime descriptions of [`PARAMETERS`] (built once).
        pub fn uncertain_parameters() -> &'static [UncertainParameter] {
            static P: ::std::sync::LazyLock<Vec<UncertainParameter>> =
                ::std::sync::LazyLock::new(|| PARAMETERS.iter().map(ParameterInfo::uncertain).collect());
            &P
        }

        /// Physical values of the uncertain parameters (SI units, radians for angles).
        #[allow(non_snake_case)]
        #[derive(Debug, Clone, Copy, PartialEq)]
        pub struct Parameters {
            #(#[doc = #docs] pub #fields: f64,)*
        }

        #[allow(clippy::approx_constant)]
        impl Parameters {
            /// Every parameter at its nominal value.
            pub const NOMINAL: Self = Self { #(#fields: #nominals,)* };

            /// From values in δ order.
            pub fn from_array(v: [f64; #n]) -> Self {
                Self { #(#fields: v[#idx],)* }
            }

            /// The values in δ order.
            pub fn to_array(self) -> [f64; #n] {
                [#(self.#fields),*]
            }

            /// The normalised parameters (the runtime's maps).
            pub fn to_delta(self) -> Delta {
                let _p = uncertain_parameters();
                Delta { #(#fields: _p[#idx].to_delta(self.#fields),)* }
            }
        }

        impl Default for Parameters {
            fn default() -> Self {
                Self::NOMINAL
            }
        }

        /// The normalised parameters δ ∈ [−1, 1] (0 is nominal).
        #[allow(non_snake_case)]
        #[derive(Debug, Clone, Copy, PartialEq, Default)]
        pub struct Delta {
            #(#[doc = #delta_docs] pub #fields: f64,)*
        }

        impl Delta {
            /// From values in δ order.
            pub fn from_array(v: [f64; #n]) -> Self {
                Self { #(#fields: v[#idx],)* }
            }

            /// The values in δ order.
            pub fn to_array(self) -> [f64; #n] {
                [#(self.#fields),*]
            }

            /// The physical values (the runtime's maps).
            pub fn to_physical(self) -> Parameters {
                let _p = uncertain_parameters();
                Parameters { #(#fields: _p[#idx].to_physical(self.#fields),)* }
            }
        }
    })
}

/// One `pub mod NAME { pub const X: usize = i; …; pub const NAMES: [&str; n] }`.
fn index_module(module: &str, doc: &str, names: &[String]) -> TokenStream {
    let m = format_ident!("{module}");
    let consts = constants(names.iter().map(String::as_str));
    let idx: Vec<_> = (0..names.len()).map(index).collect();
    let docs: Vec<_> = names.iter().map(|n| format!(" `{n}`.")).collect();
    let n = index(names.len());
    quote! {
        #[doc = #doc]
        pub mod #m {
            #(#[doc = #docs] pub const #consts: usize = #idx;)*
            /// The names, by index.
            pub const NAMES: [&str; #n] = [#(#names),*];
            /// How many.
            pub const COUNT: usize = #n;
        }
    }
}

fn indices(coordinates: &[String], inputs: &[String], outputs: &[String]) -> TokenStream {
    let c = index_module(
        "coordinates",
        " Generalised coordinates `q`; the state is `[q; q̇]`, the rate of coordinate `i` is state `COUNT + i`.",
        coordinates,
    );
    let i = index_module(
        "inputs",
        " Inputs `u` of the plant (one per load axis).",
        inputs,
    );
    let o = index_module(
        "outputs",
        " Outputs `y` of the plant (one per measured axis).",
        outputs,
    );
    quote! {
        #c
        #i
        #o
        /// The plant's signal names.
        pub const SIGNALS: SecondOrderNames = SecondOrderNames {
            coordinates: &coordinates::NAMES,
            inputs: &inputs::NAMES,
            outputs: &outputs::NAMES,
        };
    }
}

fn sparse(m: MatRef<'_, f64>, what: &str) -> Result<TokenStream, String> {
    let mut entries = Vec::new();
    for i in 0..m.nrows() {
        for j in 0..m.ncols() {
            let v = m[(i, j)];
            if v != 0.0 || v.is_sign_negative() {
                let v = lit(v, || format!("{what}, entry [{i}, {j}],"))?;
                let (i, j) = (index(i), index(j));
                entries.push(quote!((#i, #j, #v)));
            }
        }
    }
    let (r, c) = (index(m.nrows()), index(m.ncols()));
    Ok(quote! {
        SparseMatrix { nrows: #r, ncols: #c, entries: &[#(#entries),*] }
    })
}

/// The `LftMatrices { … }` literal of an uncertain system (`what` names it in errors).
pub(super) fn lft_matrices(system: &UncertainSystem, what: &str) -> Result<TokenStream, String> {
    let m = system.interconnection();
    let a = sparse(m.a(), &format!("A of the {what}"))?;
    let b = sparse(m.b(), &format!("B of the {what}"))?;
    let c = sparse(m.c(), &format!("C of the {what}"))?;
    let d = sparse(m.d(), &format!("D of the {what}"))?;
    let inputs = m.inputs();
    let outputs = m.outputs();
    let states = m.states();
    let channels: Vec<_> = system.channels().iter().map(|&k| index(k)).collect();
    Ok(quote! {
        LftMatrices {
            a: #a,
            b: #b,
            c: #c,
            d: #d,
            inputs: &[#(#inputs),*],
            outputs: &[#(#outputs),*],
            states: &[#(#states),*],
            channels: &[#(#channels),*],
        }
    })
}

/// `LFT` and `uncertain_system()`.
fn lft_constants(lft: &LftModel) -> Result<TokenStream, String> {
    let matrices = lft_matrices(&lft.system, "LFT")?;
    let q = index(lft.system.nchannels());
    Ok(quote! {
        /// Number of Δ channels `q = Σ r_i`.
        pub const NCHANNELS: usize = #q;

        /// The interconnection `M(s)` of `F_u(M, Δ)`: its first `q` inputs are the Δ outputs
        /// `w`, its first `q` outputs the Δ inputs `z`, `w = Δ z`; `channels[j]` is the
        /// parameter of Δ channel `j`.
        #[allow(clippy::approx_constant)]
        pub const LFT: LftMatrices = #matrices;

        /// The uncertain model `F_u(M(s), Δ)` over the whole parameter box (built once).
        pub fn uncertain_system() -> &'static UncertainSystem {
            static SYSTEM: ::std::sync::LazyLock<UncertainSystem> = ::std::sync::LazyLock::new(|| {
                ::skychain_runtime::compiled::lft_system(&LFT, &PARAMETERS)
                    .expect("invariant: the LFT was validated when the model was compiled")
            });
            &SYSTEM
        }
    })
}

/// `second_order(p)` and `plant(p)`.
fn plant(mechanics: &Mechanics<'_>) -> Result<TokenStream, String> {
    let model = &mechanics.symbolic;
    let used = Cell::new(false);
    let delta = |k: usize| {
        used.set(true);
        let k = index(k);
        quote!(d[#k])
    };
    let mut assignments = Vec::new();
    let blocks: [(&str, &Vec<Vec<Rational>>); 6] = [
        ("mass", &model.mass),
        ("damping", &model.damping),
        ("stiffness", &model.stiffness),
        ("input", &model.input),
        ("output_position", &model.output_position),
        ("output_rate", &model.output_rate),
    ];
    for (name, rows) in blocks {
        let target = format_ident!("{name}");
        for (i, row) in rows.iter().enumerate() {
            for (j, e) in row.iter().enumerate() {
                if e.is_zero() {
                    continue;
                }
                let value = if e.is_polynomial() {
                    let c = e.den().as_constant().unwrap_or(1.0);
                    if c == 1.0 {
                        horner(e.num(), &delta)
                    } else {
                        horner(&e.num().scale(1.0 / c), &delta)
                    }
                } else {
                    rational(e, &delta)
                };
                let value =
                    value.ok_or_else(|| format!("{name}[{i}, {j}] of the second-order model"))?;
                let (i, j) = (index(i), index(j));
                assignments.push(quote!(s.#target[(#i, #j)] = #value;));
            }
        }
    }
    let (n, m, p) = (
        index(model.coordinates.len()),
        index(model.inputs.len()),
        index(model.outputs.len()),
    );
    let delta_binding = if used.get() {
        quote!(let d = p.to_delta().to_array();)
    } else {
        quote!(let _ = p;)
    };
    Ok(quote! {
        /// `M q̈ + C q̇ + K q = B u`, `y = Cq q + Cv q̇` at physical parameter values: each
        /// nonzero entry of the exact model in δ, evaluated as emitted arithmetic.
        #[allow(clippy::approx_constant)]
        pub fn second_order(p: &Parameters) -> SecondOrderMatrices {
            #delta_binding
            let mut s = SecondOrderMatrices::zeros(#n, #m, #p);
            #(#assignments)*
            s
        }

        /// The state-space plant `ẋ = A x + B u`, `y = C x` at physical parameter values,
        /// `x = [q; q̇]`. Fails where the mass matrix is singular or a value is not finite
        /// (outside the parameter box).
        pub fn plant(p: &Parameters) -> Result<StateSpace, LtiError> {
            second_order(p).to_state_space(&SIGNALS)
        }
    })
}
