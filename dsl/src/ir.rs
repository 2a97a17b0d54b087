//! The checked IR (specified in the crate documentation): the typed ids, the entities of a
//! [`Module`] (parameters, bodies, bi-filars, joints, gimbals, signals, requirements) and the
//! module itself. The expressions ([`Expr`], [`ExprArena`], [`Value`]) are in `ir/expr.rs`,
//! the stable text dump ([`Module::dump`]) in `ir/dump.rs`.

mod dump;
mod expr;

pub use expr::{Expr, ExprArena, Value};

use crate::ast::Span;
use crate::units::Dim;

macro_rules! id {
    ($($name:ident),*) => {$(
        /// Index into the matching vector of [`Module`].
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
        pub struct $name(pub u32);
        impl $name {
            pub fn index(self) -> usize { self.0 as usize }
        }
    )*};
}
id!(
    ExprId, ParamId, BodyId, BifilarId, JointId, GimbalId, InputId, LoadId, OutputId, SignalId,
    TfId, DelayId
);

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ParamKind {
    /// Known exactly (`param x = 3 kg`).
    Fixed,
    /// Uncertain real in `[lower, upper]`.
    Uncertain,
    /// Uncertain angle θ in `[lower, upper]` (rad), realised by the compiler through the
    /// rational substitution t = tan(θ/2); `sin θ = 2t/(1+t²)`, `cos θ = (1−t²)/(1+t²)`.
    TanHalfAngle,
    /// Tuned by the synthesis within `[lower, upper]`, starting at `nominal`.
    Tunable,
}

/// A parameter leaf; `nominal`, `lower`, `upper` in SI.
#[derive(Clone, Debug, PartialEq)]
pub struct Param {
    pub name: String,
    pub dim: Dim,
    pub kind: ParamKind,
    pub nominal: f64,
    pub lower: f64,
    pub upper: f64,
    pub span: Span,
}

/// A named derived quantity (`let`), kept symbolic.
#[derive(Clone, Debug, PartialEq)]
pub struct Let {
    pub name: String,
    pub value: Value,
    pub span: Span,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dynamics {
    /// Free-floating root body, integrated forward (the balloon).
    Forward,
    /// Body whose motion is imposed by its parent joint (inverse dynamics).
    Inverse,
    /// Root body held fixed in R0 (the ground a pendulum hangs from): it does not move, so its
    /// mass and inertia play no part; the reactions at its joints are not states.
    Fixed,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Point {
    pub name: String,
    /// Position in R0 at equilibrium, m (3-vector).
    pub position: Value,
    pub span: Span,
}

/// A rigid body. Positions are in R0 at equilibrium; inertia about the CoG in R0 axes.
#[derive(Clone, Debug, PartialEq)]
pub struct Body {
    pub name: String,
    pub dynamics: Dynamics,
    /// kg, scalar.
    pub mass: Value,
    /// kg·m², 3×3.
    pub inertia: Value,
    /// m, 3-vector.
    pub cog: Value,
    pub points: Vec<Point>,
    /// Buoyancy force (N, vertical, scalar) and its centre (m, 3-vector).
    pub buoyancy: Option<(Value, Value)>,
    /// Translational added mass (kg), applied at the buoyancy centre, inertia only.
    pub added_mass: Option<Value>,
    /// Absolute rotational damping, N·m·s/rad, 3×3.
    pub damping: Option<Value>,
    pub span: Span,
}

/// A bi-filar suspension: two wires of `length` between radii `top_radius` and
/// `bottom_radius`; ports `top` and `bottom`; CoG at mid-length; twist stiffness k = W a b / h.
#[derive(Clone, Debug, PartialEq)]
pub struct Bifilar {
    pub name: String,
    pub length: Value,
    pub top_radius: Value,
    pub bottom_radius: Value,
    pub mass: Value,
    pub inertia: Value,
    /// N·m·s/rad about z, scalar.
    pub twist_damping: Option<Value>,
    pub span: Span,
}

/// Where a joint, load or output attaches.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Attach {
    /// A named point of a body (index into `Body::points`), or its CoG when `None`.
    Body(BodyId, Option<usize>),
    /// The top (`false`) or bottom (`true`) port of a bi-filar.
    Bifilar(BifilarId, bool),
    Joint(JointId),
    Gimbal(GimbalId),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Axis {
    X,
    Y,
    Z,
}

impl std::fmt::Display for Axis {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Axis::X => "x",
            Axis::Y => "y",
            Axis::Z => "z",
        })
    }
}

/// A revolute joint from `parent` (point) to `child` (point) with rotation DOFs about `axes`.
#[derive(Clone, Debug, PartialEq)]
pub struct Joint {
    pub name: String,
    pub parent: Attach,
    pub child: Attach,
    pub axes: Vec<Axis>,
    /// N·m·s/rad on the relative rate: scalar (every axis) or one per axis.
    pub damping: Option<Value>,
    /// N·m/rad: scalar or one per axis.
    pub stiffness: Option<Value>,
    pub span: Span,
}

/// The pointing gimbal on `platform`: rotations about `sequence` (elevation, cross-elevation,
/// field rotation) by `reflection · θ^a`, plus `offset`, at equilibrium angles `equilibrium`.
#[derive(Clone, Debug, PartialEq)]
pub struct Gimbal {
    pub name: String,
    pub platform: BodyId,
    pub sequence: Vec<Axis>,
    /// rad, 3-vector (may reference angle parameters).
    pub equilibrium: Value,
    /// 3×3 (diag(2, 2, 1) for a mirror on two axes).
    pub reflection: Value,
    /// rad, 3-vector.
    pub offset: Value,
    /// Mirror inertia kg·m², 3×3.
    pub inertia: Option<Value>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Input {
    pub name: String,
    pub width: usize,
    pub span: Span,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LoadKind {
    /// Force (N) at a body point.
    Force,
    /// Torque (N·m) on a body, or across a joint (+ on the child, − on the parent).
    Torque,
    /// Angular acceleration (rad/s²) imposed across a joint.
    Acceleration,
}

/// A mechanical input port, driven by a `connect`.
#[derive(Clone, Debug, PartialEq)]
pub struct Load {
    pub name: String,
    pub kind: LoadKind,
    pub at: Attach,
    pub axes: Vec<Axis>,
    pub span: Span,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OutputKind {
    Angle,
    Rate,
}

/// A mechanical measurement: angles (rad) or rates (rad/s) of a body about `axes`, or of a joint.
#[derive(Clone, Debug, PartialEq)]
pub struct Output {
    pub name: String,
    pub kind: OutputKind,
    pub of: Attach,
    pub axes: Vec<Axis>,
    pub span: Span,
}

/// A transfer function (matrix) of `rows × cols`, as an expression in [`Expr::Laplace`].
#[derive(Clone, Debug, PartialEq)]
pub struct Tf {
    pub name: String,
    pub value: ExprId,
    pub rows: usize,
    pub cols: usize,
    /// For `tunable tf`: the order and whether it is required stable. Its coefficients are
    /// literals: the initial values.
    pub tunable: Option<(u32, bool)>,
    pub span: Span,
}

/// A pure delay of `time` seconds, replaced by a Padé approximation of `order`, on `width` channels.
#[derive(Clone, Debug, PartialEq)]
pub struct Delay {
    pub name: String,
    pub time: Value,
    pub order: u32,
    pub width: usize,
    pub span: Span,
}

/// A port of the signal graph.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Port {
    Input(InputId),
    Signal(SignalId),
    Output(OutputId),
    Load(LoadId),
    TfIn(TfId),
    TfOut(TfId),
    DelayIn(DelayId),
    DelayOut(DelayId),
    GimbalAccel(GimbalId),
    GimbalAngles(GimbalId),
    GimbalLos(GimbalId),
    /// Input: estimated platform angles θ̂^p (3).
    GimbalEstPlatform(GimbalId),
    /// Input: measured actuator angles θ̂^a (3).
    GimbalEstAngles(GimbalId),
    /// Output: the LOS equation applied to the estimates, P(t_el) θ̂^p + R θ̂^a (3).
    GimbalEstLos(GimbalId),
}

/// A signed sum of terms, each `width` wide.
#[derive(Clone, Debug, PartialEq)]
pub struct SigExpr {
    pub terms: Vec<(f64, SigSource)>,
    pub width: usize,
}

#[derive(Clone, Debug, PartialEq)]
pub enum SigSource {
    /// Channels `select.0 .. select.1` (0-based, exclusive end) of a port.
    Port {
        port: Port,
        select: (usize, usize),
    },
    Concat(Vec<SigExpr>),
}

#[derive(Clone, Debug, PartialEq)]
pub struct Signal {
    pub name: String,
    pub value: SigExpr,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Connection {
    pub from: SigExpr,
    pub to: Port,
    pub span: Span,
}

/// `max over Δ ‖inputs → weight · output‖∞`: minimised when `objective`, else `< bound`.
#[derive(Clone, Debug, PartialEq)]
pub struct Requirement {
    pub name: String,
    pub objective: bool,
    pub inputs: Vec<InputId>,
    pub output: Port,
    pub weight: Option<TfId>,
    pub bound: Option<f64>,
    /// `<` rather than `<=` (immaterial for a supremum, kept as written).
    pub strict: bool,
    pub span: Span,
}

/// One step of the tuning procedure (`stage NAME: ...`): the stages run in declaration
/// order, each from the previous one's result.
#[derive(Clone, Debug, PartialEq)]
pub struct Stage {
    pub name: String,
    pub items: Vec<StageItem>,
    pub span: Span,
}

/// What a stage does to one tunable element (a tunable scalar or a `tunable tf`, by name):
/// sets it before the stage — a scalar to `value` (SI units), a transfer function to
/// `transfer` — and holds it during the stage when `fixed`.
#[derive(Clone, Debug, PartialEq)]
pub struct StageItem {
    pub tunable: String,
    pub fixed: bool,
    pub value: Option<f64>,
    /// For a `tunable tf`: the numerator and denominator (descending powers of `s`) of the
    /// declared `tf` it starts from, of an order at most the tunable's (the synthesis pads
    /// a lower order with a cancelling pole–zero pair).
    pub transfer: Option<(Vec<f64>, Vec<f64>)>,
    pub span: Span,
}

/// A checked model: everything of the root file and its imports.
#[derive(Clone, Debug, Default)]
pub struct Module {
    pub name: Option<String>,
    pub title: Option<String>,
    pub exprs: ExprArena,
    pub params: Vec<Param>,
    /// The gravitational acceleration `gravity = ...` (m/s², scalar, positive over the
    /// parameter box), downwards along −z of R0. Present whenever the model has a body or a
    /// bi-filar.
    pub gravity: Option<Value>,
    /// Where `gravity` is declared (the keyword).
    pub gravity_span: Option<Span>,
    /// Constants, folded to literals (listed for reading; uses are already literals).
    pub consts: Vec<Let>,
    pub lets: Vec<Let>,
    pub bodies: Vec<Body>,
    pub bifilars: Vec<Bifilar>,
    pub joints: Vec<Joint>,
    pub gimbals: Vec<Gimbal>,
    pub inputs: Vec<Input>,
    pub loads: Vec<Load>,
    pub outputs: Vec<Output>,
    pub signals: Vec<Signal>,
    pub tfs: Vec<Tf>,
    pub delays: Vec<Delay>,
    pub connections: Vec<Connection>,
    pub requirements: Vec<Requirement>,
    /// The tuning procedure, in order (empty: one stage that tunes everything).
    pub stages: Vec<Stage>,
}

impl Module {
    /// One line: what the model contains.
    pub fn summary(&self) -> String {
        let uncertain = self
            .params
            .iter()
            .filter(|p| matches!(p.kind, ParamKind::Uncertain | ParamKind::TanHalfAngle))
            .count();
        let tunable_tf = self.tfs.iter().filter(|t| t.tunable.is_some()).count();
        let tunable_num = self
            .params
            .iter()
            .filter(|p| p.kind == ParamKind::Tunable)
            .count();
        format!(
            "{} parameters ({uncertain} uncertain), {} bodies, {} bi-filars, {} joints, {} gimbals, {} transfer functions, {} tunables, {} connections, {} requirements",
            self.params.len(),
            self.bodies.len(),
            self.bifilars.len(),
            self.joints.len(),
            self.gimbals.len(),
            self.tfs.len() + self.delays.len(),
            tunable_tf + tunable_num,
            self.connections.len(),
            self.requirements.len()
        )
    }

    /// Nominal value of an expression (parameters at their nominal values); `NaN` where a
    /// transfer-function node makes it meaningless.
    pub fn eval_nominal(&self, id: ExprId) -> f64 {
        crate::check::interval::eval(self, id, &|p: &Param| (p.nominal, p.nominal)).0
    }
}
