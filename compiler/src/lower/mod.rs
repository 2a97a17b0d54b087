//! Lowering of the checked IR's mechanics to a [`Chain`]: in plain numbers at given
//! physical parameter values (the direct model), or in exact rational functions of the
//! normalised uncertain parameters δ (the model the LFT is realised from).
//!
//! Semantics added here (the checker does not interpret the topology):
//! - The root is the body with `dynamics = forward` (free-floating) or `fixed` (the ground).
//! - A joint's location is its parent point; the child's point must coincide with it at the
//!   nominal point. A bi-filar hangs from its `top` port: its ports and its CoG follow from
//!   the joint above it and its `length` (top at the joint, bottom `length` below, CoG at
//!   mid-length).
//! - Uncertain parameters become δ in declaration order; fixed ones are constants; tunable
//!   ones (control parameters) keep their initial value in the mechanics. Angle parameters
//!   may appear only inside `sin`, `cos`, `tan` of an integer multiple plus a constant.
//! - A pointing gimbal adds to the chain the reaction of its mirror on the platform (one
//!   torque input `NAME.reaction.k` per mirror axis, per unit angular acceleration) and
//!   the platform's angles (output `NAME.platform`); its kinematics ([`gimbal`]) and the
//!   actuated joints' double integrators belong to the pointing system (`crate::plant`).
//!   Loads of kind `acceleration` are left out here.
//!
//! Every failure is a [`Diagnostic`] with the span of the entity at fault.

mod build;
mod eval;
pub mod gimbal;
mod params;
mod plant;
mod signal;

pub use params::Parameters;
pub use plant::generalized_plant;

use skychain_dsl::ast::Span;
use skychain_dsl::diagnostic::Diagnostic;
use skychain_dsl::ir::Module;

use crate::mechanics::Scalar;
use crate::mechanics::assembly::{AssemblyError, Magnitude, SecondOrderModel, assemble};
use crate::symbolic::Rational;
use build::{build, entity_span};
use eval::{Context, Numeric, Symbolic};

/// An [`AssemblyError`] as a diagnostic on the entity it names.
fn assembly_diagnostic(module: &Module, e: &AssemblyError, fallback: Span) -> Diagnostic {
    let (name, hint) = match e {
        AssemblyError::Unattached { element } => (
            Some(element.as_str()),
            "add a joint whose `to` is a point of this body",
        ),
        AssemblyError::TwoParents { element, .. } => (
            Some(element.as_str()),
            "each body hangs from one joint; a closed loop is not a chain",
        ),
        AssemblyError::RootIsChild { joint, .. } => (
            Some(joint.as_str()),
            "the root (forward or fixed) cannot hang from a joint",
        ),
        AssemblyError::Loop { element } => (
            Some(element.as_str()),
            "joints must form a tree hanging from the root",
        ),
        AssemblyError::ZeroLength { element } => {
            (Some(element.as_str()), "a bi-filar needs a positive length")
        }
        AssemblyError::NotInEquilibrium { .. } => (
            None,
            "buoyancy must equal the total weight, and every centre of mass hang on the vertical of its pivot",
        ),
        _ => (None, "check the joints and loads of the chain"),
    };
    let span = name
        .and_then(|n| entity_span(module, n))
        .unwrap_or(fallback);
    Diagnostic::error("E0907", e.to_string(), span)
        .label("here")
        .hint(hint)
}

/// The mechanics of a checked module: parameters, the symbolic second-order model and
/// the direct numeric path.
pub struct Mechanics<'m> {
    module: &'m Module,
    pub parameters: Parameters,
    /// The exact model in δ.
    pub symbolic: SecondOrderModel<Rational>,
}

impl<'m> Mechanics<'m> {
    /// Lowers and assembles the module's chain.
    pub fn new(module: &'m Module) -> Result<Self, Vec<Diagnostic>> {
        let parameters = Parameters::new(module)?;
        let symbolic = assemble_in(
            module,
            &Symbolic {
                params: &parameters,
                tunables: &[],
            },
        )?;
        Ok(Self {
            module,
            parameters,
            symbolic,
        })
    }

    /// The plain numeric model at physical values of the uncertain parameters (δ order, SI;
    /// radians for angles); the other parameters at their values.
    pub fn numeric(&self, values: &[f64]) -> Result<SecondOrderModel<f64>, Vec<Diagnostic>> {
        let mut all: Vec<f64> = self.module.params.iter().map(|p| p.nominal).collect();
        for (i, d) in self.parameters.delta.iter().enumerate() {
            if let Some(k) = d {
                all[i] = values[*k];
            }
        }
        assemble_in(self.module, &Numeric { values: all })
    }

    /// The plain numeric model with some parameters (of any kind) set by name to physical
    /// values (SI; radians for angles), the others nominal. An unknown name is an error.
    pub fn numeric_with(
        &self,
        overrides: &[(String, f64)],
    ) -> Result<SecondOrderModel<f64>, String> {
        let values = self.values_with(overrides)?;
        assemble_in(self.module, &Numeric { values }).map_err(|d| messages(&d))
    }

    /// Every IR parameter's physical value: nominal, except those set by name.
    fn values_with(&self, overrides: &[(String, f64)]) -> Result<Vec<f64>, String> {
        let mut all: Vec<f64> = self.module.params.iter().map(|p| p.nominal).collect();
        for (name, v) in overrides {
            let i = self
                .module
                .params
                .iter()
                .position(|p| &p.name == name)
                .ok_or_else(|| format!("no parameter named `{name}`"))?;
            all[i] = *v;
        }
        Ok(all)
    }
}

/// Diagnostics as one line of messages.
fn messages(d: &[Diagnostic]) -> String {
    d.iter()
        .map(|d| d.message.clone())
        .collect::<Vec<_>>()
        .join("; ")
}

impl Mechanics<'_> {
    /// The chain itself, exact in δ (what [`crate::twoport`] assembles element by element).
    pub fn chain(&self) -> Result<crate::mechanics::chain::Chain<Rational>, Vec<Diagnostic>> {
        let ctx = Symbolic {
            params: &self.parameters,
            tunables: &[],
        };
        build(self.module, &ctx).map(|(chain, _)| chain)
    }

    /// The kinematics of each gimbal, exact in δ (declaration order).
    pub fn gimbals(&self) -> Result<Vec<gimbal::GimbalKinematics<Rational>>, Vec<Diagnostic>> {
        let ctx = Symbolic {
            params: &self.parameters,
            tunables: &[],
        };
        self.module
            .gimbals
            .iter()
            .map(|g| gimbal::kinematics(self.module, g, &ctx))
            .collect()
    }

    /// The kinematics of each gimbal in plain numbers, with some parameters set by name to
    /// physical values (SI; radians for angles), the others nominal.
    pub fn gimbals_numeric(
        &self,
        overrides: &[(String, f64)],
    ) -> Result<Vec<gimbal::GimbalKinematics<f64>>, String> {
        let ctx = Numeric {
            values: self.values_with(overrides)?,
        };
        self.module
            .gimbals
            .iter()
            .map(|g| gimbal::kinematics(self.module, g, &ctx))
            .collect::<Result<_, _>>()
            .map_err(|d| messages(&d))
    }
}

fn assemble_in<S: Scalar + Magnitude>(
    module: &Module,
    ctx: &dyn Context<S>,
) -> Result<SecondOrderModel<S>, Vec<Diagnostic>> {
    let (chain, layout) = build(module, ctx)?;
    assemble(&chain).map_err(|e| vec![assembly_diagnostic(module, &e, layout.root_span)])
}
