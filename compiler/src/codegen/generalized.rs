//! The generated module's whole closed loop: the model's generalized plant (what
//! [`crate::lower::generalized_plant`] builds in process) as constants, `PLANT`, and
//! `generalized_plant()`, which rebuilds the runtime value bit for bit; plus
//! `SOURCE_FINGERPRINT`, the fingerprint of the source texts
//! ([`skychain_dsl::source::SourceMap::fingerprint`]) that tells a tool whether a file on
//! disk is the model the module was generated from.

use proc_macro2::TokenStream;
use quote::quote;
use skychain_dsl::ir;
use skychain_runtime::plant::{GeneralizedPlant, SignalGroup, TunableKind};

use super::items::{lft_matrices, parameter_info};
use super::tokens::{float, index};
use crate::lower::generalized_plant;

/// `SOURCE_FINGERPRINT`, `PLANT` (when the closed loop can be built) and
/// `generalized_plant()`.
pub fn items(module: &ir::Module, fingerprint: u64) -> Result<TokenStream, String> {
    let fp = proc_macro2::Literal::u64_suffixed(fingerprint);
    let header = quote! {
        /// Fingerprint of the source texts this module was generated from (the file and its
        /// imports, `skychain_dsl::source::SourceMap::fingerprint`): a file whose check
        /// gives the same value is this model.
        pub const SOURCE_FINGERPRINT: u64 = #fp;
    };
    let plant = match generalized_plant(module) {
        Ok(plant) => plant,
        Err(diagnostics) => {
            let why = diagnostics
                .first()
                .map_or_else(String::new, |d| d.message.clone());
            let doc = format!(
                " `None`: the model's closed loop cannot be built ({why}); `skychain analyze` shows the diagnostic."
            );
            return Ok(quote! {
                #header

                /// The model's generalized plant.
                #[doc = ""]
                #[doc = #doc]
                pub fn generalized_plant() -> Option<&'static GeneralizedPlant> {
                    None
                }
            });
        }
    };
    let constants = plant_constants(&plant)?;
    Ok(quote! {
        #header

        /// The whole closed loop as constants: the interconnection `M` (inputs
        /// `[w_Δ; exogenous; w_K]`, outputs `[z_Δ; regulated; z_K]`), its parameters, signal
        /// groups, tunable elements (at the model's values) and requirements.
        #[allow(clippy::approx_constant)]
        pub const PLANT: PlantMatrices = #constants;

        /// The model's generalized plant (built once): the same value as the in-process
        /// lowering of the source (`skychain_compiler::lower::generalized_plant`).
        pub fn generalized_plant() -> Option<&'static GeneralizedPlant> {
            static PLANT_SYSTEM: ::std::sync::LazyLock<GeneralizedPlant> =
                ::std::sync::LazyLock::new(|| {
                    ::skychain_runtime::compiled::plant_system(&PLANT)
                        .expect("invariant: the plant was validated when the model was compiled")
                });
            Some(&PLANT_SYSTEM)
        }
    })
}

fn literal(v: f64, what: impl FnOnce() -> String) -> Result<TokenStream, String> {
    float(v).ok_or_else(what)
}

fn groups(groups: &[SignalGroup]) -> Vec<TokenStream> {
    groups
        .iter()
        .map(|g| {
            let (name, start, len) = (&g.name, index(g.start), index(g.len));
            quote!(SignalGroupInfo { name: #name, start: #start, len: #len })
        })
        .collect()
}

fn coefficients(c: &[f64], what: &str) -> Result<Vec<TokenStream>, String> {
    c.iter()
        .enumerate()
        .map(|(i, &v)| literal(v, || format!("coefficient {i} of {what}")))
        .collect()
}

fn plant_constants(plant: &GeneralizedPlant) -> Result<TokenStream, String> {
    let system = lft_matrices(&plant.system, "generalized plant")?;
    let reps = plant.system.repetitions();
    let parameters = plant
        .system
        .parameters()
        .iter()
        .zip(&reps)
        .map(|(p, &r)| parameter_info(p, r).map(|(info, _)| info))
        .collect::<Result<Vec<_>, _>>()?;
    let exogenous = groups(&plant.exogenous);
    let regulated = groups(&plant.regulated);
    let mut tunables = Vec::new();
    for t in &plant.tunables {
        let kind = match &t.kind {
            TunableKind::Scalar {
                initial,
                value,
                lower,
                upper,
            } => {
                let what = |k: &'static str| {
                    let name = t.name.clone();
                    move || format!("the {k} of tunable `{name}`")
                };
                let initial = literal(*initial, what("initial value"))?;
                let value = literal(*value, what("value"))?;
                let lower = literal(*lower, what("lower bound"))?;
                let upper = literal(*upper, what("upper bound"))?;
                quote!(PlantTunableKind::Scalar {
                    initial: #initial, value: #value, lower: #lower, upper: #upper,
                })
            }
            TunableKind::Tf {
                order,
                num,
                den,
                stable,
            } => {
                let num = coefficients(num, &format!("the numerator of `{}`", t.name))?;
                let den = coefficients(den, &format!("the denominator of `{}`", t.name))?;
                let order = index(*order);
                quote!(PlantTunableKind::Tf {
                    order: #order, num: &[#(#num),*], den: &[#(#den),*], stable: #stable,
                })
            }
        };
        let (name, repeats) = (&t.name, index(t.repeats));
        tunables.push(quote!(PlantTunableInfo {
            name: #name, kind: #kind, repeats: #repeats,
        }));
    }
    let mut requirements = Vec::new();
    for r in &plant.requirements {
        let bound = match r.bound {
            Some(b) => {
                let b = literal(b, || format!("the bound of requirement `{}`", r.name))?;
                quote!(Some(#b))
            }
            None => quote!(None),
        };
        let (name, objective) = (&r.name, r.objective);
        let inputs = r.inputs.iter().map(|&i| index(i));
        let outputs = r.outputs.iter().map(|&i| index(i));
        requirements.push(quote!(PlantRequirementInfo {
            name: #name, objective: #objective, bound: #bound,
            inputs: &[#(#inputs),*], outputs: &[#(#outputs),*],
        }));
    }
    Ok(quote! {
        PlantMatrices {
            system: #system,
            parameters: &[#(#parameters),*],
            exogenous: &[#(#exogenous),*],
            regulated: &[#(#regulated),*],
            tunables: &[#(#tunables),*],
            requirements: &[#(#requirements),*],
        }
    })
}
