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
//! - Loads of kind `acceleration` and everything of the pointing gimbal belong to the
//!   pointing system, not to the chain's mechanics, and are left out here.
//!
//! Every failure is a [`Diagnostic`] with the span of the entity at fault.

use std::collections::HashMap;

use skychain_dsl::ast::Span;
use skychain_dsl::diagnostic::Diagnostic;
use skychain_dsl::ir::{
    self, Attach, Dynamics, Expr, ExprId, LoadKind, Module, OutputKind, ParamId, ParamKind, Value,
};
use skychain_runtime::uncertain::UncertainParameter;

use crate::mechanics::Scalar;
use crate::mechanics::assembly::{AssemblyError, Magnitude, SecondOrderModel, assemble};
use crate::mechanics::chain::{
    self, Buoyancy, Chain, Element, ElementKind, Joint, Load, Measure, Measured, Output, PointRef,
};
use crate::symbolic::{ParamMap, Rational};

/// The uncertain parameters of a module and their maps to δ.
#[derive(Debug, Clone)]
pub struct Parameters {
    /// δ index of each IR parameter (uncertain and angle kinds only).
    delta: Vec<Option<usize>>,
    /// The runtime description, in δ order.
    pub uncertain: Vec<UncertainParameter>,
    maps: Vec<ParamMap>,
}

impl Parameters {
    /// Collects the module's uncertain parameters.
    pub fn new(module: &Module) -> Result<Self, Vec<Diagnostic>> {
        let mut delta = Vec::with_capacity(module.params.len());
        let mut uncertain = Vec::new();
        let mut maps = Vec::new();
        let mut errors = Vec::new();
        for p in &module.params {
            let angle = match p.kind {
                ParamKind::Uncertain => false,
                ParamKind::TanHalfAngle => true,
                ParamKind::Fixed | ParamKind::Tunable => {
                    delta.push(None);
                    continue;
                }
            };
            match ParamMap::new(maps.len(), p.nominal, p.lower, p.upper, angle) {
                Ok(m) => {
                    delta.push(Some(maps.len()));
                    maps.push(m);
                    uncertain.push(UncertainParameter {
                        name: p.name.clone(),
                        unit: match (angle, p.dim.to_string()) {
                            (true, _) => "rad".into(),
                            (false, d) if d == "1" => String::new(),
                            (false, d) => d,
                        },
                        nominal: p.nominal,
                        lower: p.lower,
                        upper: p.upper,
                        angle,
                    });
                }
                Err(e) => {
                    delta.push(None);
                    errors.push(
                        Diagnostic::error("E0901", format!("parameter `{}` cannot be normalised: {e}", p.name), p.span)
                            .label("this range")
                            .hint("an uncertain parameter needs a nominal strictly inside a range of positive width"),
                    );
                }
            }
        }
        if errors.is_empty() {
            Ok(Self {
                delta,
                uncertain,
                maps,
            })
        } else {
            Err(errors)
        }
    }

    /// Nominal physical values, in δ order.
    pub fn nominal(&self) -> Vec<f64> {
        self.uncertain.iter().map(|p| p.nominal).collect()
    }

    /// δ index of parameter `name`.
    pub fn index(&self, name: &str) -> Option<usize> {
        self.uncertain.iter().position(|p| p.name == name)
    }
}

/// Why an expression has no value of the requested kind.
enum EvalError {
    /// A transfer-function node where a number is needed.
    TransferFunction,
    /// An angle parameter outside sin/cos/tan, or a non-rational function of an uncertain one.
    Irrational(String),
    /// A division by zero, or a non-finite result.
    Infinite,
}

/// How parameter leaves and non-rational nodes are evaluated.
trait Context<S> {
    fn param(&self, module: &Module, p: ParamId) -> Result<S, EvalError>;
    /// `sqrt`, real powers and trigonometric nodes.
    fn transcendental(&self, module: &Module, id: ExprId) -> Result<S, EvalError>;
}

fn eval<S: Scalar>(module: &Module, id: ExprId, ctx: &dyn Context<S>) -> Result<S, EvalError> {
    let e = |x: ExprId| eval(module, x, ctx);
    Ok(match module.exprs.get(id) {
        Expr::Literal(b) => S::constant(f64::from_bits(*b)),
        Expr::Param(p) => ctx.param(module, *p)?,
        Expr::Neg(a) => e(*a)?.scaled(-1.0),
        Expr::Add(a, b) => e(*a)?.plus(&e(*b)?),
        Expr::Sub(a, b) => e(*a)?.minus(&e(*b)?),
        Expr::Mul(a, b) => e(*a)?.times(&e(*b)?),
        Expr::Div(a, b) => e(*a)?.times(&e(*b)?.reciprocal().ok_or(EvalError::Infinite)?),
        Expr::Powi(a, k) => {
            let base = e(*a)?;
            let mut out = S::constant(1.0);
            for _ in 0..k.unsigned_abs() {
                out = out.times(&base);
            }
            if *k < 0 {
                out.reciprocal().ok_or(EvalError::Infinite)?
            } else {
                out
            }
        }
        Expr::Pow(..) | Expr::Sqrt(_) | Expr::Sin(_) | Expr::Cos(_) | Expr::Tan(_) => {
            ctx.transcendental(module, id)?
        }
        Expr::Laplace
        | Expr::Tf(_)
        | Expr::Delay(_)
        | Expr::Diag(_)
        | Expr::Eye(_)
        | Expr::Matrix { .. } => {
            return Err(EvalError::TransferFunction);
        }
    })
}

/// Plain numbers: every IR parameter at a given physical value.
struct Numeric {
    values: Vec<f64>,
}

impl Numeric {
    fn value(&self, module: &Module, id: ExprId) -> Result<f64, EvalError> {
        let v = eval(module, id, self)?;
        if v.is_finite() {
            Ok(v)
        } else {
            Err(EvalError::Infinite)
        }
    }
}

impl Context<f64> for Numeric {
    fn param(&self, _module: &Module, p: ParamId) -> Result<f64, EvalError> {
        Ok(self.values[p.index()])
    }
    fn transcendental(&self, module: &Module, id: ExprId) -> Result<f64, EvalError> {
        Ok(match module.exprs.get(id) {
            Expr::Pow(a, b) => self.value(module, *a)?.powf(self.value(module, *b)?),
            Expr::Sqrt(a) => self.value(module, *a)?.sqrt(),
            Expr::Sin(a) => self.value(module, *a)?.sin(),
            Expr::Cos(a) => self.value(module, *a)?.cos(),
            Expr::Tan(a) => self.value(module, *a)?.tan(),
            _ => unreachable!("invariant: transcendental() is called on transcendental nodes only"),
        })
    }
}

/// Exact rational functions of δ.
struct Symbolic<'a> {
    params: &'a Parameters,
}

/// Does the subtree depend on an uncertain (or angle) parameter?
fn is_uncertain(module: &Module, params: &Parameters, id: ExprId) -> bool {
    let u = |x: &ExprId| is_uncertain(module, params, *x);
    match module.exprs.get(id) {
        Expr::Param(p) => params.delta[p.index()].is_some(),
        Expr::Literal(_) | Expr::Laplace | Expr::Eye(_) | Expr::Tf(_) | Expr::Delay(_) => false,
        Expr::Neg(a)
        | Expr::Powi(a, _)
        | Expr::Sqrt(a)
        | Expr::Sin(a)
        | Expr::Cos(a)
        | Expr::Tan(a) => u(a),
        Expr::Add(a, b) | Expr::Sub(a, b) | Expr::Mul(a, b) | Expr::Div(a, b) | Expr::Pow(a, b) => {
            u(a) || u(b)
        }
        Expr::Diag(v) => v.iter().any(u),
        Expr::Matrix { elems, .. } => elems.iter().any(u),
    }
}

/// `arg = k θ + c` with θ one angle parameter and constants `k`, `c`.
fn affine_in_angle(
    module: &Module,
    params: &Parameters,
    id: ExprId,
) -> Option<(Option<ParamId>, f64, f64)> {
    let nominal = |x: ExprId| module.eval_nominal(x);
    let rec = |x: ExprId| affine_in_angle(module, params, x);
    let merge = |a: Option<ParamId>, b: Option<ParamId>| match (a, b) {
        (Some(x), Some(y)) if x != y => None,
        (x, y) => Some(x.or(y)),
    };
    match module.exprs.get(id) {
        Expr::Param(p) if module.params[p.index()].kind == ParamKind::TanHalfAngle => {
            Some((Some(*p), 1.0, 0.0))
        }
        _ if !is_uncertain(module, params, id) => Some((None, 0.0, nominal(id))),
        Expr::Neg(a) => rec(*a).map(|(p, k, c)| (p, -k, -c)),
        Expr::Add(a, b) | Expr::Sub(a, b) => {
            let sign = if matches!(module.exprs.get(id), Expr::Sub(..)) {
                -1.0
            } else {
                1.0
            };
            let (pa, ka, ca) = rec(*a)?;
            let (pb, kb, cb) = rec(*b)?;
            Some((merge(pa, pb)?, ka + sign * kb, ca + sign * cb))
        }
        Expr::Mul(a, b) => {
            let (pa, ka, ca) = rec(*a)?;
            let (pb, kb, cb) = rec(*b)?;
            match (pa, pb) {
                (Some(_), Some(_)) => None,
                (Some(p), None) => Some((Some(p), ka * cb, ca * cb)),
                (None, Some(p)) => Some((Some(p), kb * ca, cb * ca)),
                (None, None) => Some((None, 0.0, ca * cb)),
            }
        }
        _ => None,
    }
}

impl Context<Rational> for Symbolic<'_> {
    fn param(&self, module: &Module, p: ParamId) -> Result<Rational, EvalError> {
        let param = &module.params[p.index()];
        match self.params.delta[p.index()] {
            Some(k) => self.params.maps[k].value().map_err(|_| {
                EvalError::Irrational(format!(
                    "the angle `{}` is realised through tan(θ/2): use it inside sin, cos or tan",
                    param.name
                ))
            }),
            None => Ok(Rational::from(param.nominal)),
        }
    }
    fn transcendental(&self, module: &Module, id: ExprId) -> Result<Rational, EvalError> {
        if !is_uncertain(module, self.params, id) {
            let v = module.eval_nominal(id);
            return if v.is_finite() {
                Ok(Rational::from(v))
            } else {
                Err(EvalError::Infinite)
            };
        }
        let trig = match module.exprs.get(id) {
            Expr::Sin(a) | Expr::Cos(a) | Expr::Tan(a) => Some(*a),
            _ => None,
        };
        let not_rational = || {
            EvalError::Irrational(
                "sqrt or a real power of an uncertain quantity is not rational in δ".into(),
            )
        };
        let arg = trig.ok_or_else(not_rational)?;
        let (p, k, c) = affine_in_angle(module, self.params, arg).ok_or_else(|| {
            EvalError::Irrational("a trigonometric function of an uncertain parameter must take an angle parameter times an integer plus a constant".into())
        })?;
        let p = p.ok_or_else(not_rational)?;
        let map = &self.params.maps[self.params.delta[p.index()].ok_or_else(not_rational)?];
        if (k - k.round()).abs() > 1e-12 {
            return Err(EvalError::Irrational(format!(
                "sin/cos of {k} × an angle: the multiple must be an integer"
            )));
        }
        let k = k.round() as i32;
        let bad = |_| not_rational();
        Ok(match module.exprs.get(id) {
            Expr::Sin(_) => map.sin(k, c).map_err(bad)?,
            Expr::Cos(_) => map.cos(k, c).map_err(bad)?,
            _ => {
                let s = map.sin(k, c).map_err(bad)?;
                let co = map.cos(k, c).map_err(bad)?;
                s.div(&co).map_err(|_| EvalError::Infinite)?
            }
        })
    }
}

/// Builds the chain's elements, joints, loads and outputs in one field.
struct Builder<'m, S> {
    module: &'m Module,
    ctx: &'m dyn Context<S>,
    errors: Vec<Diagnostic>,
}

fn eval_error(e: EvalError, what: &str, span: Span) -> Diagnostic {
    let (message, hint) = match e {
        EvalError::TransferFunction => (
            format!("{what} is a transfer function, not a number"),
            "mechanical quantities are numbers".to_string(),
        ),
        EvalError::Irrational(h) => (
            format!("{what} is not a rational function of the uncertain parameters"),
            h,
        ),
        EvalError::Infinite => (
            format!("{what} is not finite at this parameter point"),
            "check for a division by zero".to_string(),
        ),
    };
    Diagnostic::error("E0902", message, span)
        .label("in this definition")
        .hint(hint)
}

impl<S: Scalar> Builder<'_, S> {
    fn scalar(&mut self, v: &Value, what: &str, span: Span) -> S {
        match v.elems.first().map(|&e| eval(self.module, e, self.ctx)) {
            Some(Ok(x)) => x,
            Some(Err(e)) => {
                self.errors.push(eval_error(e, what, span));
                S::constant(0.0)
            }
            None => S::constant(0.0),
        }
    }
    fn elems(&mut self, v: &Value, what: &str, span: Span) -> Vec<S> {
        v.elems
            .iter()
            .map(|&e| {
                eval(self.module, e, self.ctx).unwrap_or_else(|err| {
                    self.errors.push(eval_error(err, what, span));
                    S::constant(0.0)
                })
            })
            .collect()
    }
    fn vec3(&mut self, v: &Value, what: &str, span: Span) -> [S; 3] {
        let e = self.elems(v, what, span);
        match e.len() {
            3 => [e[0].clone(), e[1].clone(), e[2].clone()],
            _ => [S::constant(0.0), S::constant(0.0), S::constant(0.0)],
        }
    }
    /// A 3 × 3 matrix, or a 3-vector taken as its diagonal.
    fn mat3(&mut self, v: &Value, what: &str, span: Span) -> [[S; 3]; 3] {
        let e = self.elems(v, what, span);
        let z = || S::constant(0.0);
        match e.len() {
            9 => std::array::from_fn(|i| std::array::from_fn(|j| e[3 * i + j].clone())),
            3 => std::array::from_fn(|i| {
                std::array::from_fn(|j| if i == j { e[i].clone() } else { z() })
            }),
            1 => std::array::from_fn(|i| {
                std::array::from_fn(|j| if i == j { e[0].clone() } else { z() })
            }),
            _ => std::array::from_fn(|_| std::array::from_fn(|_| z())),
        }
    }
    /// One value per axis from a scalar (every axis) or a vector.
    fn per_axis(&mut self, v: Option<&Value>, n: usize, what: &str, span: Span) -> Vec<S> {
        match v {
            None => vec![S::constant(0.0); n],
            Some(v) => {
                let e = self.elems(v, what, span);
                if e.len() == 1 {
                    vec![e[0].clone(); n]
                } else {
                    e
                }
            }
        }
    }
}

fn axis(a: ir::Axis) -> chain::Axis {
    match a {
        ir::Axis::X => chain::Axis::X,
        ir::Axis::Y => chain::Axis::Y,
        ir::Axis::Z => chain::Axis::Z,
    }
}

fn entity_span(module: &Module, name: &str) -> Option<Span> {
    module
        .bodies
        .iter()
        .find(|b| b.name == name)
        .map(|b| b.span)
        .or_else(|| {
            module
                .bifilars
                .iter()
                .find(|b| b.name == name)
                .map(|b| b.span)
        })
        .or_else(|| {
            module
                .joints
                .iter()
                .find(|j| j.name == name)
                .map(|j| j.span)
        })
}

/// Where each IR entity went in the chain.
struct Layout {
    body_element: Vec<usize>,
    bifilar_element: Vec<usize>,
    root_span: Span,
}

/// Builds the chain in scalar field `S`.
fn build<S: Scalar>(
    module: &Module,
    ctx: &dyn Context<S>,
) -> Result<(Chain<S>, Layout), Vec<Diagnostic>> {
    let mut b = Builder {
        module,
        ctx,
        errors: Vec::new(),
    };
    let model_span = module
        .bodies
        .first()
        .map(|x| x.span)
        .or_else(|| module.bifilars.first().map(|x| x.span));
    let Some(model_span) = model_span else {
        return Err(vec![]);
    };
    // Root first, then the other bodies and the bi-filars in declaration order.
    let roots: Vec<usize> = (0..module.bodies.len())
        .filter(|&i| {
            matches!(
                module.bodies[i].dynamics,
                Dynamics::Forward | Dynamics::Fixed
            )
        })
        .collect();
    let root = match roots.as_slice() {
        [r] => *r,
        [] => {
            return Err(vec![
                Diagnostic::error("E0903", "the chain has no root body", model_span)
                    .label("no body here is the root")
                    .hint(
                        "mark the balloon `dynamics = forward`, or the ground `dynamics = fixed`",
                    ),
            ]);
        }
        [first, second, ..] => {
            return Err(vec![
                Diagnostic::error(
                    "E0903",
                    "the chain has two root bodies",
                    module.bodies[*second].span,
                )
                .label("second root")
                .with(module.bodies[*first].span, "first root")
                .hint("only one body is `forward` (or `fixed`); the others hang from joints"),
            ]);
        }
    };
    let mut body_element = vec![0; module.bodies.len()];
    let mut order = vec![root];
    order.extend((0..module.bodies.len()).filter(|&i| i != root));
    let mut elements: Vec<Element<S>> = Vec::new();
    for (slot, &i) in order.iter().enumerate() {
        let body = &module.bodies[i];
        body_element[i] = slot;
        let what = |f: &str| format!("`{}.{f}`", body.name);
        let mass = b.scalar(&body.mass, &what("mass"), body.span);
        let inertia = b.mat3(&body.inertia, &what("inertia"), body.span);
        let cog = b.vec3(&body.cog, &what("cog"), body.span);
        let points = body
            .points
            .iter()
            .map(|p| (p.name.clone(), b.vec3(&p.position, &what(&p.name), p.span)))
            .collect();
        let buoyancy = body.buoyancy.as_ref().map(|(f, c)| Buoyancy {
            force: b.scalar(f, &what("buoyancy"), body.span),
            centre: b.vec3(c, &what("buoyancy_centre"), body.span),
        });
        let added_mass = body
            .added_mass
            .as_ref()
            .map(|m| b.scalar(m, &what("added_mass"), body.span));
        let damping = body
            .damping
            .as_ref()
            .map(|d| b.mat3(d, &what("damping"), body.span));
        elements.push(Element {
            name: body.name.clone(),
            kind: ElementKind::Rigid,
            mass,
            inertia,
            cog,
            points,
            buoyancy,
            added_mass,
            damping,
        });
    }
    // Bi-filars: ports placed once the joint above is known (below).
    let mut bifilar_element = vec![0; module.bifilars.len()];
    for (i, f) in module.bifilars.iter().enumerate() {
        bifilar_element[i] = elements.len();
        let what = |x: &str| format!("`{}.{x}`", f.name);
        let kind = ElementKind::Bifilar {
            top: 0,
            bottom: 1,
            top_radius: b.scalar(&f.top_radius, &what("top_radius"), f.span),
            bottom_radius: b.scalar(&f.bottom_radius, &what("bottom_radius"), f.span),
            length: b.scalar(&f.length, &what("length"), f.span),
            twist_damping: f.twist_damping.as_ref().map_or(S::constant(0.0), |d| {
                b.scalar(d, &what("twist_damping"), f.span)
            }),
        };
        let zero = || [S::constant(0.0), S::constant(0.0), S::constant(0.0)];
        elements.push(Element {
            name: f.name.clone(),
            kind,
            mass: b.scalar(&f.mass, &what("mass"), f.span),
            inertia: b.mat3(&f.inertia, &what("inertia"), f.span),
            cog: zero(),
            points: vec![("top".into(), zero()), ("bottom".into(), zero())],
            buoyancy: None,
            added_mass: None,
            damping: None,
        });
    }
    let layout = Layout {
        body_element,
        bifilar_element,
        root_span: module.bodies[root].span,
    };
    let point_ref = |a: Attach| -> Option<PointRef> {
        match a {
            Attach::Body(body, p) => Some(PointRef {
                element: layout.body_element[body.index()],
                point: p,
            }),
            Attach::Bifilar(f, bottom) => Some(PointRef {
                element: layout.bifilar_element[f.index()],
                point: Some(usize::from(bottom)),
            }),
            Attach::Joint(_) | Attach::Gimbal(_) => None,
        }
    };
    let mut joints = Vec::new();
    for j in &module.joints {
        let (Some(at), Some(child)) = (point_ref(j.parent), point_ref(j.child)) else {
            b.errors.push(
                Diagnostic::error(
                    "E0904",
                    format!("joint `{}` must join two bodies or bi-filars", j.name),
                    j.span,
                )
                .label("this joint"),
            );
            continue;
        };
        if let Attach::Bifilar(_, true) = j.child {
            b.errors.push(
                Diagnostic::error(
                    "E0904",
                    format!("joint `{}` hangs a bi-filar from its bottom port", j.name),
                    j.span,
                )
                .label("this joint")
                .hint(
                    "a bi-filar hangs from its `top` port; its `bottom` port carries what is below",
                ),
            );
            continue;
        }
        let axes: Vec<chain::Axis> = j.axes.iter().map(|&a| axis(a)).collect();
        let damping = b.per_axis(
            j.damping.as_ref(),
            axes.len(),
            &format!("`{}.damping`", j.name),
            j.span,
        );
        let stiffness = b.per_axis(
            j.stiffness.as_ref(),
            axes.len(),
            &format!("`{}.stiffness`", j.name),
            j.span,
        );
        joints.push((
            j,
            at,
            child,
            Joint {
                name: j.name.clone(),
                at,
                child: child.element,
                axes,
                damping,
                stiffness,
            },
        ));
    }
    // Place the bi-filars top-down: each one's top is its parent joint's point.
    let parent_of: HashMap<usize, usize> = joints
        .iter()
        .enumerate()
        .map(|(k, (_, _, c, _))| (c.element, k))
        .collect();
    let nb = module.bifilars.len();
    let mut placed = vec![false; nb];
    for _ in 0..=nb {
        for (i, f) in module.bifilars.iter().enumerate() {
            let e = layout.bifilar_element[i];
            if placed[i] {
                continue;
            }
            let Some(&k) = parent_of.get(&e) else {
                continue;
            };
            let at = joints[k].1;
            let parent_is_unplaced = layout
                .bifilar_element
                .iter()
                .position(|&x| x == at.element)
                .is_some_and(|pi| !placed[pi]);
            if parent_is_unplaced {
                continue;
            }
            let top = elements[at.element]
                .points
                .get(at.point.unwrap_or(usize::MAX))
                .map_or_else(|| elements[at.element].cog.clone(), |p| p.1.clone());
            let len = match &elements[e].kind {
                ElementKind::Bifilar { length, .. } => length.clone(),
                ElementKind::Rigid => {
                    unreachable!("invariant: bi-filar elements have the bi-filar kind")
                }
            };
            let down = |d: &S| [top[0].clone(), top[1].clone(), top[2].minus(d)];
            elements[e].cog = down(&len.scaled(0.5));
            elements[e].points = vec![("top".into(), top.clone()), ("bottom".into(), down(&len))];
            placed[i] = true;
            let _ = f;
        }
    }
    for (i, f) in module.bifilars.iter().enumerate() {
        if !placed[i] && !parent_of.contains_key(&layout.bifilar_element[i]) {
            b.errors.push(
                Diagnostic::error(
                    "E0905",
                    format!("bi-filar `{}` hangs from nothing", f.name),
                    f.span,
                )
                .label("no joint has this bi-filar's top port as its child")
                .hint(format!("add a joint with `to = {}.top`", f.name)),
            );
        }
    }
    let loads = module
        .loads
        .iter()
        .flat_map(|l| {
            let axes: Vec<chain::Axis> = l.axes.iter().map(|&a| axis(a)).collect();
            let load = match (l.kind, l.at) {
                (LoadKind::Force, at) => {
                    point_ref(at).map(|at| vec![(l.name.clone(), Load::Force { at, axes })])
                }
                (LoadKind::Torque, Attach::Joint(j)) => Some(
                    axes.iter()
                        .map(|&a| {
                            (
                                format!("{}.{}", l.name, a.name()),
                                Load::JointTorque {
                                    joint: j.index(),
                                    axis: a,
                                },
                            )
                        })
                        .collect(),
                ),
                (LoadKind::Torque, at) => point_ref(at).map(|at| {
                    vec![(
                        l.name.clone(),
                        Load::Torque {
                            element: at.element,
                            axes,
                        },
                    )]
                }),
                (LoadKind::Acceleration, _) => Some(vec![]),
            };
            load.unwrap_or_default()
        })
        .collect();
    // Joint torque loads name their channel per axis already; keep the joint's index mapping.
    let outputs = module
        .outputs
        .iter()
        .filter_map(|o| {
            let of = match o.of {
                Attach::Joint(j) => Measured::Joint(j.index()),
                at => Measured::Element(point_ref(at)?.element),
            };
            let measure = match o.kind {
                OutputKind::Angle => Measure::Angle,
                OutputKind::Rate => Measure::Rate,
            };
            Some(Output {
                name: o.name.clone(),
                measure,
                of,
                axes: o.axes.iter().map(|&a| axis(a)).collect(),
            })
        })
        .collect();
    let gravity = match module.gravity.as_ref() {
        Some(g) => b.scalar(g, "`gravity`", layout.root_span),
        None => {
            b.errors.push(
                Diagnostic::error("E0906", "the model has no `gravity`", layout.root_span)
                    .label("a chain needs gravity")
                    .hint("add `gravity = 9.81 m/s^2`"),
            );
            S::constant(0.0)
        }
    };
    if !b.errors.is_empty() {
        return Err(b.errors);
    }
    let chain = Chain {
        gravity,
        fixed_root: module.bodies[root].dynamics == Dynamics::Fixed,
        elements,
        joints: joints.into_iter().map(|(_, _, _, j)| j).collect(),
        loads,
        outputs,
    };
    Ok((chain, layout))
}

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
        assemble_in(self.module, &Numeric { values: all }).map_err(|d| {
            d.iter()
                .map(|d| d.message.clone())
                .collect::<Vec<_>>()
                .join("; ")
        })
    }
}

fn assemble_in<S: Scalar + Magnitude>(
    module: &Module,
    ctx: &dyn Context<S>,
) -> Result<SecondOrderModel<S>, Vec<Diagnostic>> {
    let (chain, layout) = build(module, ctx)?;
    assemble(&chain).map_err(|e| vec![assembly_diagnostic(module, &e, layout.root_span)])
}
