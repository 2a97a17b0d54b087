//! The checked IR (specified in the crate documentation) and its stable text dump.

use std::collections::HashMap;
use std::fmt::Write as _;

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

/// A node of an expression tree. Values are SI; trees are hash-consed in [`ExprArena`], so equal
/// sub-expressions share one [`ExprId`].
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum Expr {
    /// An SI number, stored as `f64::to_bits`.
    Literal(u64),
    /// A parameter leaf (fixed, uncertain, angle or tunable).
    Param(ParamId),
    Neg(ExprId),
    Add(ExprId, ExprId),
    Sub(ExprId, ExprId),
    Mul(ExprId, ExprId),
    Div(ExprId, ExprId),
    /// Integer power.
    Powi(ExprId, i32),
    /// Real power `a^b` (dimensionless `a` and `b`).
    Pow(ExprId, ExprId),
    Sqrt(ExprId),
    Sin(ExprId),
    Cos(ExprId),
    Tan(ExprId),
    /// The Laplace variable `s` (transfer functions only).
    Laplace,
    /// The transfer function of a `tf` (transfer functions only).
    Tf(TfId),
    /// The Padé approximation of a `delay` (transfer functions only).
    Delay(DelayId),
    /// Block-diagonal matrix of transfer functions (transfer functions only).
    Diag(Vec<ExprId>),
    /// Identity matrix of size n (transfer functions only).
    Eye(u32),
    /// A matrix of scalar transfer functions (gains), row-major (transfer functions only).
    Matrix {
        rows: u32,
        cols: u32,
        elems: Vec<ExprId>,
    },
}

/// Hash-consing arena of [`Expr`].
#[derive(Clone, Debug, Default)]
pub struct ExprArena {
    nodes: Vec<Expr>,
    lookup: HashMap<Expr, ExprId>,
}

impl ExprArena {
    pub fn add(&mut self, e: Expr) -> ExprId {
        if let Some(&id) = self.lookup.get(&e) {
            return id;
        }
        let id = ExprId(self.nodes.len() as u32);
        self.nodes.push(e.clone());
        self.lookup.insert(e, id);
        id
    }
    pub fn literal(&mut self, v: f64) -> ExprId {
        // -0.0 and 0.0 are one node
        self.add(Expr::Literal(if v == 0.0 {
            0.0f64.to_bits()
        } else {
            v.to_bits()
        }))
    }
    pub fn get(&self, id: ExprId) -> &Expr {
        &self.nodes[id.index()]
    }
    pub fn len(&self) -> usize {
        self.nodes.len()
    }
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }
    /// The literal value of a node, if it is a literal.
    pub fn as_literal(&self, id: ExprId) -> Option<f64> {
        match self.get(id) {
            Expr::Literal(b) => Some(f64::from_bits(*b)),
            _ => None,
        }
    }
}

/// A scalar, vector or matrix of expressions of one dimension; `elems` is row-major, `rows × cols`.
#[derive(Clone, Debug, PartialEq)]
pub struct Value {
    pub dim: Dim,
    pub rows: usize,
    pub cols: usize,
    pub elems: Vec<ExprId>,
}

impl Value {
    pub fn scalar(dim: Dim, e: ExprId) -> Self {
        Value {
            dim,
            rows: 1,
            cols: 1,
            elems: vec![e],
        }
    }
    pub fn is_scalar(&self) -> bool {
        self.rows == 1 && self.cols == 1
    }
    /// A 1×n or n×1 value has n elements.
    pub fn is_vector(&self, n: usize) -> bool {
        (self.rows == 1 || self.cols == 1) && self.elems.len() == n
    }
}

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

    /// A stable, diffable text dump of the IR.
    pub fn dump(&self) -> String {
        let mut o = String::new();
        if let Some(n) = &self.name {
            let _ = writeln!(o, "model {n} {:?}", self.title.clone().unwrap_or_default());
        }
        for (i, p) in self.params.iter().enumerate() {
            let kind = match p.kind {
                ParamKind::Fixed => "fixed",
                ParamKind::Uncertain => "uncertain",
                ParamKind::TanHalfAngle => "angle(tan-half)",
                ParamKind::Tunable => "tunable",
            };
            if p.kind == ParamKind::Fixed {
                let _ = writeln!(o, "p{i} {}: {} {kind} = {}", p.name, p.dim, p.nominal);
            } else {
                let _ = writeln!(
                    o,
                    "p{i} {}: {} {kind} = {} in [{}, {}]",
                    p.name, p.dim, p.nominal, p.lower, p.upper
                );
            }
        }
        for c in &self.consts {
            let _ = writeln!(
                o,
                "const {}: {} = {}",
                c.name,
                c.value.dim,
                self.value(&c.value)
            );
        }
        for l in &self.lets {
            let _ = writeln!(
                o,
                "let {}: {} = {}",
                l.name,
                l.value.dim,
                self.let_definition(&l.value)
            );
        }
        if let Some(g) = &self.gravity {
            let _ = writeln!(o, "gravity: {} = {}", g.dim, self.value(g));
        }
        for b in &self.bodies {
            let _ = writeln!(o, "body {} ({:?})", b.name, b.dynamics);
            let _ = writeln!(o, "    mass = {}", self.value(&b.mass));
            let _ = writeln!(o, "    inertia = {}", self.value(&b.inertia));
            let _ = writeln!(o, "    cog = {}", self.value(&b.cog));
            if let Some((f, c)) = &b.buoyancy {
                let _ = writeln!(o, "    buoyancy = {} at {}", self.value(f), self.value(c));
            }
            if let Some(m) = &b.added_mass {
                let _ = writeln!(o, "    added_mass = {}", self.value(m));
            }
            if let Some(d) = &b.damping {
                let _ = writeln!(o, "    damping = {}", self.value(d));
            }
            for p in &b.points {
                let _ = writeln!(o, "    point {} = {}", p.name, self.value(&p.position));
            }
        }
        for b in &self.bifilars {
            let _ = writeln!(o, "bifilar {}", b.name);
            let _ = writeln!(o, "    length = {}", self.value(&b.length));
            let _ = writeln!(
                o,
                "    radii = {}, {}",
                self.value(&b.top_radius),
                self.value(&b.bottom_radius)
            );
            let _ = writeln!(o, "    mass = {}", self.value(&b.mass));
            let _ = writeln!(o, "    inertia = {}", self.value(&b.inertia));
            if let Some(d) = &b.twist_damping {
                let _ = writeln!(o, "    twist_damping = {}", self.value(d));
            }
        }
        for j in &self.joints {
            let _ = writeln!(
                o,
                "joint {}: {} -> {} axes {}",
                j.name,
                self.attach(j.parent),
                self.attach(j.child),
                axes(&j.axes)
            );
            if let Some(d) = &j.damping {
                let _ = writeln!(o, "    damping = {}", self.value(d));
            }
            if let Some(k) = &j.stiffness {
                let _ = writeln!(o, "    stiffness = {}", self.value(k));
            }
        }
        for g in &self.gimbals {
            let _ = writeln!(
                o,
                "gimbal {} on {} sequence {}",
                g.name,
                self.bodies[g.platform.index()].name,
                axes(&g.sequence)
            );
            let _ = writeln!(o, "    equilibrium = {}", self.value(&g.equilibrium));
            let _ = writeln!(o, "    reflection = {}", self.value(&g.reflection));
            let _ = writeln!(o, "    offset = {}", self.value(&g.offset));
            if let Some(j) = &g.inertia {
                let _ = writeln!(o, "    inertia = {}", self.value(j));
            }
        }
        for i in &self.inputs {
            let _ = writeln!(o, "input {}[{}]", i.name, i.width);
        }
        for l in &self.loads {
            let _ = writeln!(
                o,
                "load {} = {:?} at {} {}",
                l.name,
                l.kind,
                self.attach(l.at),
                axes(&l.axes)
            );
        }
        for out in &self.outputs {
            let _ = writeln!(
                o,
                "output {} = {:?} of {} {}",
                out.name,
                out.kind,
                self.attach(out.of),
                axes(&out.axes)
            );
        }
        for t in &self.tfs {
            let tunable = match t.tunable {
                Some((n, stable)) => {
                    format!(" tunable order {n}{}", if stable { " stable" } else { "" })
                }
                None => String::new(),
            };
            let _ = writeln!(
                o,
                "tf {} [{}x{}]{tunable} = {}",
                t.name,
                t.rows,
                t.cols,
                self.expr(t.value)
            );
        }
        for d in &self.delays {
            let _ = writeln!(
                o,
                "delay {}[{}] = {} pade {}",
                d.name,
                d.width,
                self.value(&d.time),
                d.order
            );
        }
        for s in &self.signals {
            let _ = writeln!(
                o,
                "signal {}[{}] = {}",
                s.name,
                s.value.width,
                self.sig(&s.value)
            );
        }
        for c in &self.connections {
            let _ = writeln!(o, "connect {} -> {}", self.sig(&c.from), self.port(c.to));
        }
        for r in &self.requirements {
            let inputs: Vec<_> = r
                .inputs
                .iter()
                .map(|i| self.inputs[i.index()].name.clone())
                .collect();
            let weight = r.weight.map_or(String::new(), |w| {
                format!(" weighted {}", self.tfs[w.index()].name)
            });
            let op = if r.strict { "<" } else { "<=" };
            let bound = r.bound.map_or(String::new(), |b| format!(" {op} {b}"));
            let goal = if r.objective { "minimize " } else { "" };
            let _ = writeln!(
                o,
                "requirement {}: {goal}[{}] -> {}{weight}{bound}",
                r.name,
                inputs.join(", "),
                self.port(r.output)
            );
        }
        o
    }

    fn attach(&self, a: Attach) -> String {
        match a {
            Attach::Body(b, None) => self.bodies[b.index()].name.clone(),
            Attach::Body(b, Some(p)) => {
                let body = &self.bodies[b.index()];
                format!("{}.{}", body.name, body.points[p].name)
            }
            Attach::Bifilar(b, bottom) => {
                format!(
                    "{}.{}",
                    self.bifilars[b.index()].name,
                    if bottom { "bottom" } else { "top" }
                )
            }
            Attach::Joint(j) => self.joints[j.index()].name.clone(),
            Attach::Gimbal(g) => self.gimbals[g.index()].name.clone(),
        }
    }

    pub fn port_name(&self, p: Port) -> String {
        self.port(p)
    }

    fn port(&self, p: Port) -> String {
        match p {
            Port::Input(i) => self.inputs[i.index()].name.clone(),
            Port::Signal(i) => self.signals[i.index()].name.clone(),
            Port::Output(i) => self.outputs[i.index()].name.clone(),
            Port::Load(i) => self.loads[i.index()].name.clone(),
            Port::TfIn(i) => format!("{}.in", self.tfs[i.index()].name),
            Port::TfOut(i) => format!("{}.out", self.tfs[i.index()].name),
            Port::DelayIn(i) => format!("{}.in", self.delays[i.index()].name),
            Port::DelayOut(i) => format!("{}.out", self.delays[i.index()].name),
            Port::GimbalAccel(i) => format!("{}.accel", self.gimbals[i.index()].name),
            Port::GimbalAngles(i) => format!("{}.angles", self.gimbals[i.index()].name),
            Port::GimbalLos(i) => format!("{}.los", self.gimbals[i.index()].name),
            Port::GimbalEstPlatform(i) => format!("{}.est_platform", self.gimbals[i.index()].name),
            Port::GimbalEstAngles(i) => format!("{}.est_angles", self.gimbals[i.index()].name),
            Port::GimbalEstLos(i) => format!("{}.est_los", self.gimbals[i.index()].name),
        }
    }

    fn sig(&self, s: &SigExpr) -> String {
        let mut out = String::new();
        for (k, (sign, src)) in s.terms.iter().enumerate() {
            if *sign < 0.0 {
                out.push_str(if k == 0 { "-" } else { " - " });
            } else if k > 0 {
                out.push_str(" + ");
            }
            match src {
                SigSource::Port { port, select } => {
                    out.push_str(&self.port(*port));
                    let _ = write!(out, "[{}:{}]", select.0 + 1, select.1);
                }
                SigSource::Concat(parts) => {
                    let parts: Vec<_> = parts.iter().map(|p| self.sig(p)).collect();
                    let _ = write!(out, "[{}]", parts.join(", "));
                }
            }
        }
        out
    }

    /// A value as text: `e`, `[a, b, c]` or `[a, b; c, d]`.
    pub fn value(&self, v: &Value) -> String {
        if v.is_scalar() {
            return self.expr(v.elems[0]);
        }
        let rows: Vec<String> = (0..v.rows)
            .map(|r| {
                (0..v.cols)
                    .map(|c| self.expr(v.elems[r * v.cols + c]))
                    .collect::<Vec<_>>()
                    .join(", ")
            })
            .collect();
        format!("[{}]", rows.join("; "))
    }

    /// An expression as text, with the parentheses precedence needs; sub-expressions that are
    /// a scalar `let` are printed by name.
    pub fn expr(&self, id: ExprId) -> String {
        let names: HashMap<ExprId, &str> = self
            .lets
            .iter()
            .filter(|l| l.value.is_scalar())
            .map(|l| (l.value.elems[0], l.name.as_str()))
            .collect();
        self.expr_prec(id, 0, &names, false)
    }

    /// The definition of a let: its tree, not its own name.
    fn let_definition(&self, v: &Value) -> String {
        if !v.is_scalar() {
            return self.value(v);
        }
        let names: HashMap<ExprId, &str> = self
            .lets
            .iter()
            .filter(|l| l.value.is_scalar())
            .map(|l| (l.value.elems[0], l.name.as_str()))
            .collect();
        self.expr_prec(v.elems[0], 0, &names, true)
    }

    fn expr_prec(
        &self,
        id: ExprId,
        outer: u8,
        names: &HashMap<ExprId, &str>,
        root: bool,
    ) -> String {
        if !root && let Some(n) = names.get(&id) {
            return n.to_string();
        }
        let sub = |e: ExprId, prec: u8| self.expr_prec(e, prec, names, false);
        let full = |e: ExprId| self.expr_prec(e, 0, names, false);
        let (text, prec) = match self.exprs.get(id) {
            Expr::Literal(b) => {
                let v = f64::from_bits(*b);
                (format!("{v}"), if v < 0.0 { 2 } else { 9 })
            }
            Expr::Param(p) => (self.params[p.index()].name.clone(), 9),
            Expr::Neg(a) => (format!("-{}", sub(*a, 3)), 2),
            Expr::Add(a, b) => (format!("{} + {}", sub(*a, 1), sub(*b, 2)), 1),
            Expr::Sub(a, b) => (format!("{} - {}", sub(*a, 1), sub(*b, 2)), 1),
            Expr::Mul(a, b) => (format!("{} * {}", sub(*a, 3), sub(*b, 4)), 3),
            Expr::Div(a, b) => (format!("{} / {}", sub(*a, 3), sub(*b, 4)), 3),
            Expr::Powi(a, n) => (format!("{}^{n}", sub(*a, 9)), 5),
            Expr::Pow(a, b) => (format!("{}^{}", sub(*a, 9), sub(*b, 9)), 5),
            Expr::Sqrt(a) => (format!("sqrt({})", full(*a)), 9),
            Expr::Sin(a) => (format!("sin({})", full(*a)), 9),
            Expr::Cos(a) => (format!("cos({})", full(*a)), 9),
            Expr::Tan(a) => (format!("tan({})", full(*a)), 9),
            Expr::Laplace => ("s".to_string(), 9),
            Expr::Tf(t) => (self.tfs[t.index()].name.clone(), 9),
            Expr::Delay(d) => (self.delays[d.index()].name.clone(), 9),
            Expr::Diag(items) => {
                let items: Vec<_> = items.iter().map(|i| full(*i)).collect();
                (format!("diag({})", items.join(", ")), 9)
            }
            Expr::Eye(n) => (format!("eye({n})"), 9),
            Expr::Matrix { cols, elems, .. } => {
                let rows: Vec<String> = elems
                    .chunks((*cols as usize).max(1))
                    .map(|r| r.iter().map(|e| full(*e)).collect::<Vec<_>>().join(", "))
                    .collect();
                (format!("[{}]", rows.join("; ")), 9)
            }
        };
        if prec < outer {
            format!("({text})")
        } else {
            text
        }
    }
}

/// `[x, y]`
fn axes(a: &[Axis]) -> String {
    format!(
        "[{}]",
        a.iter().map(Axis::to_string).collect::<Vec<_>>().join(", ")
    )
}
