//! Lowering of the checked IR's mechanics to a [`Chain`](crate::mechanics::chain::Chain):
//! in plain numbers at given physical parameter values (the direct model), or in exact
//! rational functions of the normalised uncertain parameters δ (the model the LFT is
//! realised from).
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

/// Relative singular value (of the mass matrix scaled to a unit diagonal) under which a
/// combination of coordinates has no inertia.
const ZERO_INERTIA_TOL: f64 = 1e-10;

/// The coordinates of a combination without inertia, if the nominal mass matrix (scaled to a
/// unit diagonal, so that a small body beside a balloon still counts) is singular: as a
/// diagnostic on the first joint or bi-filar they belong to. The typical cause is a bi-filar
/// whose bottom port carries a joint about z directly: the bi-filar's twist and the joint's
/// z rotation then turn the same bodies, and their difference turns only the massless port.
fn zero_inertia(module: &Module, model: &SecondOrderModel<Rational>) -> Option<Diagnostic> {
    let n = model.coordinates.len();
    if n == 0 {
        return None;
    }
    let m0 = faer::Mat::from_fn(n, n, |i, j| model.mass[i][j].at_nominal());
    let diag: Vec<f64> = (0..n).map(|i| m0[(i, i)]).collect();
    let null: Vec<usize> = if let Some(i) = diag.iter().position(|d| !(d.is_finite() && *d > 0.0)) {
        vec![i]
    } else {
        let scaled = faer::Mat::from_fn(n, n, |i, j| m0[(i, j)] / (diag[i] * diag[j]).sqrt());
        let svd = scaled.svd().ok()?;
        let s = svd.S().column_vector();
        let (hi, lo) = (s[0], s[n - 1]);
        if lo > ZERO_INERTIA_TOL * hi {
            return None;
        }
        let v = svd.V().col(n - 1);
        let top = (0..n).map(|i| v[i].abs()).fold(0.0, f64::max);
        (0..n).filter(|&i| v[i].abs() > 0.1 * top).collect()
    };
    let names: Vec<&str> = null
        .iter()
        .map(|&i| model.coordinates[i].as_str())
        .collect();
    // The joints and bi-filars the coordinates belong to, each with its coordinates.
    let mut owners: Vec<(Span, Vec<&str>)> = Vec::new();
    for c in &names {
        let owner = c.rsplit_once('.').map_or(*c, |(e, _)| e);
        let Some(span) = entity_span(module, owner) else {
            continue;
        };
        match owners.iter_mut().find(|(s, _)| *s == span) {
            Some((_, cs)) => cs.push(c),
            None => owners.push((span, vec![c])),
        }
    }
    let quoted = |cs: &[&str]| {
        cs.iter()
            .map(|c| format!("`{c}`"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let list = quoted(&names);
    let twist_and_z =
        names.iter().any(|c| c.ends_with(".twist")) && names.iter().any(|c| c.ends_with(".rz"));
    let hint = if twist_and_z {
        "a bi-filar's twist and a z axis of the joint below it turn the same bodies: put a body with inertia between the bi-filar and the joint (as a pivot head), or remove the joint's z axis"
    } else {
        "every coordinate must move some mass or inertia: give the element below it a positive mass and inertia, or remove the joint axis"
    };
    let message = if names.len() == 1 {
        format!(
            "coordinate {list} has no inertia: the mass matrix is singular at the nominal point"
        )
    } else {
        format!(
            "coordinates {list} together have no inertia (a combination of them moves nothing with mass): the mass matrix is singular at the nominal point"
        )
    };
    let mut owners = owners.into_iter();
    let (span, first) = owners.next()?;
    let mut d = Diagnostic::error("E0909", message, span)
        .label(format!("{}: a coordinate without inertia", quoted(&first)))
        .hint(hint);
    for (span, cs) in owners {
        d = d.with(span, format!("{}: turns the same bodies", quoted(&cs)));
    }
    Some(d)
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
    /// Lowers and assembles the module's chain. A mass matrix singular at the nominal
    /// point is a diagnostic naming the coordinates that move nothing with inertia.
    pub fn new(module: &'m Module) -> Result<Self, Vec<Diagnostic>> {
        let parameters = Parameters::new(module)?;
        let symbolic = assemble_in(
            module,
            &Symbolic {
                params: &parameters,
                tunables: &[],
            },
        )?;
        if let Some(d) = zero_inertia(module, &symbolic) {
            return Err(vec![d]);
        }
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
