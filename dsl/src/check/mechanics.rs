//! Mechanics: bodies, bi-filar suspensions, joints and gimbals (fields, dimensions, shapes,
//! signs), and the attachments of loads and outputs. The topology's meaning (loops, trim) is
//! the compiler's.

use std::collections::HashMap;

use crate::ast::{BlockKind, Expr as A, ExprKind, Ident, Item, ItemKind, Path, Span, StmtKind};
use crate::diagnostic::Diagnostic;
use crate::ir::{
    Attach, Axis, Bifilar, BifilarId, Body, BodyId, Dynamics, ExprId, Gimbal, GimbalId, Joint,
    JointId, Load, LoadKind, Output, OutputKind, Point, Value,
};
use crate::units::Dim;

use super::{Checker, Kind};

#[derive(Clone, Copy, PartialEq)]
enum Shape {
    Scalar,
    Vec3,
    /// 3×3, or a 3-vector taken as its diagonal.
    Mat3,
}

/// The fields of each block kind: name, required, dimension, shape, must be positive.
const BODY: &[(&str, bool, Dim, Shape, bool)] = &[
    ("mass", true, Dim::MASS, Shape::Scalar, true),
    ("inertia", true, Dim::INERTIA, Shape::Mat3, true),
    ("cog", false, Dim::LENGTH, Shape::Vec3, false),
    ("buoyancy", false, Dim::FORCE, Shape::Scalar, true),
    ("buoyancy_centre", false, Dim::LENGTH, Shape::Vec3, false),
    ("added_mass", false, Dim::MASS, Shape::Scalar, true),
    ("damping", false, Dim::ROT_DAMPING, Shape::Mat3, false),
];
const BIFILAR: &[(&str, bool, Dim, Shape, bool)] = &[
    ("length", true, Dim::LENGTH, Shape::Scalar, true),
    ("top_radius", true, Dim::LENGTH, Shape::Scalar, true),
    ("bottom_radius", true, Dim::LENGTH, Shape::Scalar, true),
    ("mass", true, Dim::MASS, Shape::Scalar, true),
    ("inertia", true, Dim::INERTIA, Shape::Mat3, true),
    (
        "twist_damping",
        false,
        Dim::ROT_DAMPING,
        Shape::Scalar,
        false,
    ),
];
const GIMBAL: &[(&str, bool, Dim, Shape, bool)] = &[
    ("equilibrium", true, Dim::NONE, Shape::Vec3, false),
    ("reflection", true, Dim::NONE, Shape::Mat3, false),
    ("offset", false, Dim::NONE, Shape::Vec3, false),
    ("inertia", false, Dim::INERTIA, Shape::Mat3, true),
];

/// A root body: `forward` or `fixed` dynamics.
pub(crate) struct Root {
    pub name: String,
    pub dynamics: Dynamics,
    /// The value of its `dynamics` field.
    pub dynamics_span: Span,
}

impl Root {
    fn dynamics_word(&self) -> &'static str {
        match self.dynamics {
            Dynamics::Fixed => "fixed",
            _ => "forward",
        }
    }
}

impl Checker<'_> {
    pub(crate) fn check_block(&mut self, stmt: usize) {
        let stmts = self.stmts;
        let StmtKind::Block { kind, name, items } = &stmts[stmt].kind else {
            return;
        };
        if self
            .decls
            .get(name.name.as_str())
            .is_none_or(|d| d.stmt != stmt)
        {
            return;
        }
        let fields = self.fields(*kind, name, items);
        match kind {
            BlockKind::Body => self.body(name, items, &fields),
            BlockKind::Bifilar => self.bifilar(name, &fields),
            BlockKind::Joint => self.joint(name, &fields),
            BlockKind::Gimbal => self.gimbal(name, &fields),
        }
    }

    /// The `key = value` items by key; unknown and repeated keys are reported.
    fn fields<'i>(
        &mut self,
        kind: BlockKind,
        name: &Ident,
        items: &'i [Item],
    ) -> HashMap<&'i str, (&'i Ident, &'i A)> {
        let known: Vec<&str> = match kind {
            BlockKind::Body => BODY.iter().map(|f| f.0).chain(["dynamics"]).collect(),
            BlockKind::Bifilar => BIFILAR.iter().map(|f| f.0).collect(),
            BlockKind::Joint => vec!["from", "to", "axes", "damping", "stiffness"],
            BlockKind::Gimbal => GIMBAL
                .iter()
                .map(|f| f.0)
                .chain(["platform", "sequence"])
                .collect(),
        };
        let mut out: HashMap<&str, (&Ident, &A)> = HashMap::new();
        for item in items {
            match &item.kind {
                ItemKind::Field { key, value } => {
                    if !known.contains(&key.name.as_str()) {
                        self.err(
                            Diagnostic::error(
                                "E0105",
                                format!(
                                    "unknown field `{}` in {} `{}`",
                                    key.name,
                                    kind.keyword(),
                                    name.name
                                ),
                                key.span,
                            )
                            .label("unknown field")
                            .hint(format!(
                                "the fields of a {} are: {}",
                                kind.keyword(),
                                known.join(", ")
                            )),
                        );
                    } else if let Some((first, _)) = out.get(key.name.as_str()) {
                        self.err(
                            Diagnostic::error(
                                "E0106",
                                format!("field `{}` is given twice", key.name),
                                key.span,
                            )
                            .label("given again here")
                            .with(first.span, "first given here"),
                        );
                    } else {
                        out.insert(key.name.as_str(), (key, value));
                    }
                }
                ItemKind::Point { name: p, .. } if kind != BlockKind::Body => {
                    self.err(
                        Diagnostic::error(
                            "E0105",
                            format!("a {} has no named points", kind.keyword()),
                            p.span,
                        )
                        .label("points belong to bodies")
                        .hint("a bi-filar has the ports `top` and `bottom`"),
                    );
                }
                ItemKind::Point { .. } => {}
            }
        }
        let required: &[&str] = match kind {
            BlockKind::Body => &["mass", "inertia"],
            BlockKind::Bifilar => &["length", "top_radius", "bottom_radius", "mass", "inertia"],
            BlockKind::Joint => &["from", "to", "axes"],
            BlockKind::Gimbal => &["platform", "sequence", "equilibrium", "reflection"],
        };
        for r in required {
            if !out.contains_key(r) {
                self.err(
                    Diagnostic::error(
                        "E0107",
                        format!("{} `{}` has no `{r}`", kind.keyword(), name.name),
                        name.span,
                    )
                    .label(format!("missing `{r} = ...`")),
                );
            }
        }
        out
    }

    /// A field's value with the expected dimension and shape, checked positive if asked.
    fn field(
        &mut self,
        fields: &HashMap<&str, (&Ident, &A)>,
        spec: &[(&str, bool, Dim, Shape, bool)],
        key: &str,
    ) -> Option<Value> {
        let &(_, _, dim, shape, positive) = spec.iter().find(|f| f.0 == key)?;
        let (k, e) = fields.get(key)?;
        self.typed(k, e, dim, shape, positive)
    }

    fn typed(
        &mut self,
        key: &Ident,
        e: &A,
        dim: Dim,
        shape: Shape,
        positive: bool,
    ) -> Option<Value> {
        let l = self.lower(e)?;
        let mut v = l.v;
        if v.dim != dim && !l.zero {
            self.dim_mismatch(
                e.span,
                dim,
                v.dim,
                Some((key.span, &format!("`{}`", key.name))),
            );
            return None;
        }
        v.dim = dim;
        let ok = match shape {
            Shape::Scalar => v.is_scalar(),
            Shape::Vec3 => v.is_vector(3),
            Shape::Mat3 => {
                if v.is_vector(3) {
                    let zero = self.m.exprs.literal(0.0);
                    let mut elems = vec![zero; 9];
                    for i in 0..3 {
                        elems[4 * i] = v.elems[i];
                    }
                    v = Value {
                        dim,
                        rows: 3,
                        cols: 3,
                        elems,
                    };
                }
                v.rows == 3 && v.cols == 3
            }
        };
        if !ok {
            let expected = match shape {
                Shape::Scalar => "a scalar",
                Shape::Vec3 => "a 3-vector",
                Shape::Mat3 => "a 3×3 matrix (or diag(a, b, c))",
            };
            self.err(
                Diagnostic::error(
                    "E0202",
                    format!("`{}` must be {expected}", key.name),
                    e.span,
                )
                .label(format!("this is {}×{}", v.rows, v.cols)),
            );
            return None;
        }
        if positive {
            let diagonal: Vec<_> = if shape == Shape::Mat3 {
                (0..3).map(|i| v.elems[4 * i]).collect()
            } else {
                v.elems.clone()
            };
            for x in diagonal {
                if !self.positive(
                    key,
                    e.span,
                    x,
                    dim,
                    "masses, inertias and lengths are positive",
                ) {
                    return None;
                }
            }
        }
        Some(v)
    }

    /// Whether `x` (the value of `key`, written at `at`) is positive at the nominal point
    /// (else E0401 with `hint`) and over the whole parameter box (else E0402).
    fn positive(&mut self, key: &Ident, at: Span, x: ExprId, dim: Dim, hint: &str) -> bool {
        let nominal = self.m.eval_nominal(x);
        let (lo, _) = super::interval::eval(&self.m, x, &|p| (p.lower, p.upper));
        if nominal <= 0.0 {
            self.err(
                Diagnostic::error("E0401", format!("`{}` must be positive", key.name), at)
                    .label(format!("nominal value {nominal} {dim}"))
                    .hint(hint.to_string()),
            );
            return false;
        }
        if lo <= 0.0 {
            self.err(
                Diagnostic::error(
                    "E0402",
                    format!(
                        "`{}` can be non-positive over the parameter ranges",
                        key.name
                    ),
                    at,
                )
                .label(format!("down to {lo} {dim}"))
                .hint("narrow the ranges of the parameters it depends on"),
            );
            return false;
        }
        true
    }

    /// `gravity = EXPR`: one per model (imports included), an acceleration, positive.
    pub(crate) fn check_gravity(&mut self) {
        let stmts = self.stmts;
        for s in stmts {
            let StmtKind::Gravity { keyword, value } = &s.kind else {
                continue;
            };
            if let Some(first) = self.m.gravity_span {
                self.err(
                    Diagnostic::error("E0102", "`gravity` is defined twice", *keyword)
                        .label("defined again here")
                        .with(first, "first defined here")
                        .hint("a model has one `gravity`, across its imported files"),
                );
                continue;
            }
            self.m.gravity_span = Some(*keyword);
            let key = Ident {
                name: "gravity".to_string(),
                span: *keyword,
            };
            let Some(v) = self.typed(&key, value, Dim::ACCELERATION, Shape::Scalar, false) else {
                continue;
            };
            if self.positive(
                &key,
                value.span,
                v.elems[0],
                Dim::ACCELERATION,
                "gravity is the downward acceleration along −z of R0: positive, e.g. `gravity = 9.81 m/s^2`",
            ) {
                self.m.gravity = Some(v);
            }
        }
    }

    /// A model with mechanics has a `gravity` and exactly one root body (`forward` or `fixed`
    /// dynamics). Skipped when a file did not parse: the missing statement may be the broken one.
    pub(crate) fn check_gravity_present_and_root(&mut self) {
        let stmts = self.stmts;
        let roots = std::mem::take(&mut self.roots);
        if let [first, rest @ ..] = roots.as_slice() {
            for r in rest {
                self.err(
                    Diagnostic::error(
                        "E0404",
                        format!("`{}` is a second root of the chain", r.name),
                        r.dynamics_span,
                    )
                    .label(format!("`dynamics = {}` makes a root", r.dynamics_word()))
                    .with(
                        first.dynamics_span,
                        format!("`{}` is already the root", first.name),
                    )
                    .hint("the chain has one root: the free-floating balloon (`forward`) or the fixed ground (`fixed`); the other bodies are `inverse`, the default"),
                );
            }
        }
        if self.incomplete {
            return;
        }
        let Some(first_body) = stmts.iter().find_map(|s| match &s.kind {
            StmtKind::Block {
                kind: BlockKind::Body | BlockKind::Bifilar,
                name,
                ..
            } => Some(name.span),
            _ => None,
        }) else {
            return;
        };
        if self.m.gravity_span.is_none() {
            self.err(
                Diagnostic::error("E0403", "the model has bodies but no `gravity`", first_body)
                    .label("bodies need a gravity for their weight")
                    .hint("add `gravity = 9.81 m/s^2`"),
            );
        }
        if roots.is_empty() && !self.dynamics_error {
            let no_root = "no body has `dynamics = forward` or `dynamics = fixed`";
            let d = match self.model_span {
                Some(model) => Diagnostic::error("E0404", "the chain has no root body", model)
                    .label(no_root)
                    .with(first_body, "the first body of the chain"),
                None => Diagnostic::error("E0404", "the chain has no root body", first_body)
                    .label(no_root),
            };
            self.err(
                d.hint("mark the balloon `dynamics = forward` or the ground `dynamics = fixed`"),
            );
        }
    }

    fn placeholder(&mut self, dim: Dim) -> Value {
        let z = self.m.exprs.literal(0.0);
        Value::scalar(dim, z)
    }

    fn body(&mut self, name: &Ident, items: &[Item], fields: &HashMap<&str, (&Ident, &A)>) {
        let dynamics = match fields.get("dynamics") {
            None => Dynamics::Inverse,
            Some((_, e)) => {
                let d = match &e.kind {
                    ExprKind::Path(p) if p.text() == "forward" => Some(Dynamics::Forward),
                    ExprKind::Path(p) if p.text() == "inverse" => Some(Dynamics::Inverse),
                    ExprKind::Path(p) if p.text() == "fixed" => Some(Dynamics::Fixed),
                    _ => None,
                };
                match d {
                    Some(d @ (Dynamics::Forward | Dynamics::Fixed)) => {
                        self.roots.push(Root {
                            name: name.name.clone(),
                            dynamics: d,
                            dynamics_span: e.span,
                        });
                        d
                    }
                    Some(d) => d,
                    None => {
                        self.dynamics_error = true;
                        self.err(
                            Diagnostic::error(
                                "E0105",
                                "`dynamics` is `forward`, `inverse` or `fixed`",
                                e.span,
                            )
                            .label("unknown dynamics")
                            .hint("`forward` for a free-floating root (the balloon), `fixed` for a root held in R0 (the ground), `inverse` for the others"),
                        );
                        Dynamics::Inverse
                    }
                }
            }
        };
        let mass = self
            .field(fields, BODY, "mass")
            .unwrap_or_else(|| self.placeholder(Dim::MASS));
        let inertia = self
            .field(fields, BODY, "inertia")
            .unwrap_or_else(|| self.placeholder(Dim::INERTIA));
        let cog = match fields.get("cog") {
            Some(_) => self
                .field(fields, BODY, "cog")
                .unwrap_or_else(|| self.placeholder(Dim::LENGTH)),
            None => {
                let z = self.m.exprs.literal(0.0);
                Value {
                    dim: Dim::LENGTH,
                    rows: 3,
                    cols: 1,
                    elems: vec![z; 3],
                }
            }
        };
        let buoyancy = match (fields.get("buoyancy"), fields.get("buoyancy_centre")) {
            (None, None) => None,
            (Some((k, _)), None) => {
                self.err(
                    Diagnostic::error(
                        "E0107",
                        format!(
                            "body `{}` has a buoyancy but no `buoyancy_centre`",
                            name.name
                        ),
                        k.span,
                    )
                    .label("buoyancy without its centre"),
                );
                None
            }
            (None, Some((k, _))) => {
                self.err(
                    Diagnostic::error(
                        "E0107",
                        format!(
                            "body `{}` has a `buoyancy_centre` but no `buoyancy`",
                            name.name
                        ),
                        k.span,
                    )
                    .label("centre without a force"),
                );
                None
            }
            _ => self.field(fields, BODY, "buoyancy").zip(self.field(
                fields,
                BODY,
                "buoyancy_centre",
            )),
        };
        let added_mass = self.field(fields, BODY, "added_mass");
        let damping = self.field(fields, BODY, "damping");
        let mut points: Vec<Point> = Vec::new();
        let mut seen: HashMap<&str, Span> = HashMap::new();
        for item in items {
            let ItemKind::Point { name: p, value } = &item.kind else {
                continue;
            };
            if let Some(first) = seen.get(p.name.as_str()) {
                self.err(
                    Diagnostic::error(
                        "E0102",
                        format!("point `{}` is defined twice in `{}`", p.name, name.name),
                        p.span,
                    )
                    .label("defined again here")
                    .with(*first, "first defined here"),
                );
                continue;
            }
            seen.insert(p.name.as_str(), p.span);
            let position = self
                .typed(p, value, Dim::LENGTH, Shape::Vec3, false)
                .unwrap_or_else(|| self.placeholder(Dim::LENGTH));
            points.push(Point {
                name: p.name.clone(),
                position,
                span: p.span,
            });
        }
        self.m.bodies.push(Body {
            name: name.name.clone(),
            dynamics,
            mass,
            inertia,
            cog,
            points,
            buoyancy,
            added_mass,
            damping,
            span: name.span,
        });
    }

    fn bifilar(&mut self, name: &Ident, fields: &HashMap<&str, (&Ident, &A)>) {
        let get = |c: &mut Self, key: &str, dim: Dim| {
            c.field(fields, BIFILAR, key)
                .unwrap_or_else(|| c.placeholder(dim))
        };
        let length = get(self, "length", Dim::LENGTH);
        let top_radius = get(self, "top_radius", Dim::LENGTH);
        let bottom_radius = get(self, "bottom_radius", Dim::LENGTH);
        let mass = get(self, "mass", Dim::MASS);
        let inertia = get(self, "inertia", Dim::INERTIA);
        let twist_damping = self.field(fields, BIFILAR, "twist_damping");
        self.m.bifilars.push(Bifilar {
            name: name.name.clone(),
            length,
            top_radius,
            bottom_radius,
            mass,
            inertia,
            twist_damping,
            span: name.span,
        });
    }

    /// `[x, y]` → axes, reported if not a non-empty list of distinct x, y, z.
    fn axes(&mut self, e: &A) -> Option<Vec<Axis>> {
        let bad = |c: &mut Self, span: Span, label: &str| {
            c.err(
                Diagnostic::error("E0105", "expected a list of axes like `[x, y]`", span)
                    .label(label.to_string())
                    .hint("axes are x, y and z of the body frame"),
            );
            None
        };
        let ExprKind::Matrix(rows) = &e.kind else {
            return bad(self, e.span, "not a list of axes");
        };
        if rows.len() != 1 || rows[0].is_empty() {
            return bad(self, e.span, "one row of axes expected");
        }
        let mut out = Vec::new();
        for a in &rows[0] {
            let axis = match &a.kind {
                ExprKind::Path(p) if p.text() == "x" => Axis::X,
                ExprKind::Path(p) if p.text() == "y" => Axis::Y,
                ExprKind::Path(p) if p.text() == "z" => Axis::Z,
                _ => return bad(self, a.span, "not x, y or z"),
            };
            if out.contains(&axis) {
                return bad(self, a.span, "this axis is repeated");
            }
            out.push(axis);
        }
        Some(out)
    }

    /// A path naming a body point, a bi-filar port, a body, a joint or a gimbal.
    pub(crate) fn attach(&mut self, p: &Path, want_point: bool) -> Option<Attach> {
        let head = &p.segments[0];
        let (kind, stmt) = self.lookup(head)?;
        let id = self.id(stmt);
        match (kind, p.segments.get(1), p.segments.len()) {
            (Kind::Body, None, 1) if !want_point => Some(Attach::Body(BodyId(id), None)),
            (Kind::Body, Some(pt), 2) => {
                let StmtKind::Block { items, .. } = &self.stmts[stmt].kind else {
                    return None;
                };
                let found = items
                    .iter()
                    .filter_map(|i| match &i.kind {
                        ItemKind::Point { name, .. } => Some(name),
                        _ => None,
                    })
                    .position(|n| n.name == pt.name);
                match found {
                    Some(k) => Some(Attach::Body(BodyId(id), Some(k))),
                    None => {
                        self.err(
                            Diagnostic::error(
                                "E0108",
                                format!("body `{}` has no point `{}`", head.name, pt.name),
                                pt.span,
                            )
                            .label("no such point")
                            .with(
                                self.decls[head.name.as_str()].name.span,
                                format!("`{}` is defined here", head.name),
                            )
                            .hint(format!(
                                "declare it in the body: `point {} = [x, y, z] m`",
                                pt.name
                            )),
                        );
                        None
                    }
                }
            }
            (Kind::Bifilar, Some(port), 2) if port.name == "top" || port.name == "bottom" => {
                Some(Attach::Bifilar(BifilarId(id), port.name == "bottom"))
            }
            (Kind::Bifilar, _, _) => {
                self.err(
                    Diagnostic::error(
                        "E0108",
                        format!(
                            "a bi-filar is attached by `{}.top` or `{}.bottom`",
                            head.name, head.name
                        ),
                        p.span,
                    )
                    .label("not a bi-filar port"),
                );
                None
            }
            (Kind::Joint, None, 1) if !want_point => Some(Attach::Joint(JointId(id))),
            (Kind::Gimbal, None, 1) if !want_point => Some(Attach::Gimbal(GimbalId(id))),
            (Kind::Body, None, 1) => {
                self.err(
                    Diagnostic::error(
                        "E0108",
                        format!("a joint attaches to a point of `{}`", head.name),
                        p.span,
                    )
                    .label("a body, not one of its points")
                    .hint(format!("write `{}.POINT`", head.name)),
                );
                None
            }
            _ => {
                let expected = if want_point {
                    "a body point or a bi-filar port"
                } else {
                    "a body or a joint"
                };
                self.wrong_kind(head, kind, stmt, expected);
                None
            }
        }
    }

    fn joint(&mut self, name: &Ident, fields: &HashMap<&str, (&Ident, &A)>) {
        let end = |c: &mut Self, key: &str| match fields.get(key) {
            Some((
                _,
                A {
                    kind: ExprKind::Path(p),
                    ..
                },
            )) => c.attach(p, true),
            Some((_, e)) => {
                c.err(
                    Diagnostic::error(
                        "E0105",
                        format!("`{key}` names a point: `body.point`"),
                        e.span,
                    )
                    .label("not a point"),
                );
                None
            }
            None => None,
        };
        let parent = end(self, "from");
        let child = end(self, "to");
        if let (Some(a), Some(b)) = (parent, child) {
            let same = match (a, b) {
                (Attach::Body(x, _), Attach::Body(y, _)) => x == y,
                (Attach::Bifilar(x, _), Attach::Bifilar(y, _)) => x == y,
                _ => false,
            };
            if same {
                let span = fields.get("to").map_or(name.span, |(_, e)| e.span);
                self.err(
                    Diagnostic::error(
                        "E0105",
                        format!("joint `{}` connects an element to itself", name.name),
                        span,
                    )
                    .label("same element as `from`"),
                );
            }
        }
        let axes = fields
            .get("axes")
            .and_then(|(_, e)| self.axes(e))
            .unwrap_or_default();
        let per_axis = |c: &mut Self, key: &str, dim: Dim| -> Option<Value> {
            let (k, e) = fields.get(key)?;
            let l = c.lower(e)?;
            if l.v.dim != dim && !l.zero {
                c.dim_mismatch(e.span, dim, l.v.dim, Some((k.span, &format!("`{key}`"))));
                return None;
            }
            if !(l.v.is_scalar() || l.v.is_vector(axes.len())) {
                c.err(
                    Diagnostic::error(
                        "E0202",
                        format!("`{key}` is one value or one per axis ({})", axes.len()),
                        e.span,
                    )
                    .label(format!("{} values", l.v.elems.len())),
                );
                return None;
            }
            Some(Value { dim, ..l.v })
        };
        let damping = per_axis(self, "damping", Dim::ROT_DAMPING);
        let stiffness = per_axis(self, "stiffness", Dim::TORQUE);
        let dummy = Attach::Body(BodyId(0), None);
        self.m.joints.push(Joint {
            name: name.name.clone(),
            parent: parent.unwrap_or(dummy),
            child: child.unwrap_or(dummy),
            axes,
            damping,
            stiffness,
            span: name.span,
        });
    }

    fn gimbal(&mut self, name: &Ident, fields: &HashMap<&str, (&Ident, &A)>) {
        let platform = match fields.get("platform") {
            Some((
                _,
                A {
                    kind: ExprKind::Path(p),
                    ..
                },
            )) => match self.attach(p, false) {
                Some(Attach::Body(b, None)) => Some(b),
                Some(_) => {
                    self.err(
                        Diagnostic::error("E0103", "the platform of a gimbal is a body", p.span)
                            .label("not a body"),
                    );
                    None
                }
                None => None,
            },
            Some((_, e)) => {
                self.err(
                    Diagnostic::error("E0103", "the platform of a gimbal is a body", e.span)
                        .label("not a body"),
                );
                None
            }
            None => None,
        };
        let sequence = fields
            .get("sequence")
            .and_then(|(_, e)| self.axes(e))
            .unwrap_or_default();
        if let Some((_, e)) = fields.get("sequence")
            && !sequence.is_empty()
            && sequence.len() != 3
        {
            self.err(
                Diagnostic::error("E0202", "a gimbal sequence has three axes", e.span)
                    .label(format!("{} axes", sequence.len()))
                    .hint("elevation, cross-elevation, field rotation: e.g. `[y, x, z]`"),
            );
        }
        let equilibrium = self
            .field(fields, GIMBAL, "equilibrium")
            .unwrap_or_else(|| self.placeholder(Dim::NONE));
        let reflection = self
            .field(fields, GIMBAL, "reflection")
            .unwrap_or_else(|| self.placeholder(Dim::NONE));
        let offset = match fields.get("offset") {
            Some(_) => self
                .field(fields, GIMBAL, "offset")
                .unwrap_or_else(|| self.placeholder(Dim::NONE)),
            None => {
                let z = self.m.exprs.literal(0.0);
                Value {
                    dim: Dim::NONE,
                    rows: 3,
                    cols: 1,
                    elems: vec![z; 3],
                }
            }
        };
        let inertia = self.field(fields, GIMBAL, "inertia");
        self.m.gimbals.push(Gimbal {
            name: name.name.clone(),
            platform: platform.unwrap_or(BodyId(0)),
            sequence,
            equilibrium,
            reflection,
            offset,
            inertia,
            span: name.span,
        });
    }

    /// `load NAME = force(point, [axes])` and `output NAME = angle(body, [axes])`.
    pub(crate) fn check_load_output(&mut self, stmt: usize) {
        let stmts = self.stmts;
        let (name, value, is_load) = match &stmts[stmt].kind {
            StmtKind::Load { name, value } => (name, value, true),
            StmtKind::Output { name, value } => (name, value, false),
            _ => return,
        };
        if self
            .decls
            .get(name.name.as_str())
            .is_none_or(|d| d.stmt != stmt)
        {
            return;
        }
        let parsed = self.load_output(value, is_load);
        let (kind, at, axes) = parsed.unwrap_or((0, Attach::Body(BodyId(0), None), Vec::new()));
        if is_load {
            let kind = [LoadKind::Force, LoadKind::Torque, LoadKind::Acceleration][kind];
            self.m.loads.push(Load {
                name: name.name.clone(),
                kind,
                at,
                axes,
                span: name.span,
            });
        } else {
            let kind = [OutputKind::Angle, OutputKind::Rate][kind];
            self.m.outputs.push(Output {
                name: name.name.clone(),
                kind,
                of: at,
                axes,
                span: name.span,
            });
        }
    }

    fn load_output(&mut self, value: &A, is_load: bool) -> Option<(usize, Attach, Vec<Axis>)> {
        let funcs: &[&str] = if is_load {
            &["force", "torque", "acceleration"]
        } else {
            &["angle", "rate"]
        };
        let usage = if is_load {
            "`force(body.point, [x, y])`, `torque(body, [x, y])`, `torque(joint, [z])` or `acceleration(joint, [y])`"
        } else {
            "`angle(body)`, `rate(body, [x, y])` or `angle(joint)`"
        };
        let bad = |c: &mut Self, span: Span, label: &str| {
            c.err(
                Diagnostic::error("E0105", format!("expected {usage}"), span)
                    .label(label.to_string()),
            );
            None
        };
        let ExprKind::Call { func, args } = &value.kind else {
            return bad(self, value.span, "not a measurement or load");
        };
        let Some(kind) = funcs.iter().position(|f| *f == func.name) else {
            return bad(self, func.span, "unknown kind");
        };
        if args.is_empty() || args.len() > 2 {
            return bad(self, value.span, "one or two arguments");
        }
        let ExprKind::Path(p) = &args[0].kind else {
            return bad(self, args[0].span, "not a body, point or joint");
        };
        let force = is_load && kind == 0;
        let joint_only = is_load && kind == 2;
        let at = self.attach(p, force)?;
        match at {
            Attach::Joint(_) if !force => {}
            Attach::Body(..) if !joint_only => {}
            _ => {
                let what = if force {
                    "a body point"
                } else if joint_only {
                    "a joint"
                } else {
                    "a body or a joint"
                };
                return bad(self, p.span, &format!("expected {what}"));
            }
        }
        let joint_axes = match at {
            Attach::Joint(j) => self.joint_axes(j),
            _ => vec![Axis::X, Axis::Y, Axis::Z],
        };
        let axes = match args.get(1) {
            Some(a) => self.axes(a)?,
            None => joint_axes.clone(),
        };
        if let Attach::Joint(_) = at
            && let Some(missing) = axes.iter().find(|a| !joint_axes.contains(a))
        {
            let span = args.get(1).map_or(p.span, |a| a.span);
            self.err(
                Diagnostic::error(
                    "E0108",
                    format!("joint `{}` does not rotate about {missing}", p.text()),
                    span,
                )
                .label("not an axis of the joint")
                .with(
                    self.decls[p.segments[0].name.as_str()].name.span,
                    "the joint is defined here",
                ),
            );
            return None;
        }
        Some((kind, at, axes))
    }

    fn joint_axes(&self, j: JointId) -> Vec<Axis> {
        self.m
            .joints
            .get(j.index())
            .map(|j| j.axes.clone())
            .unwrap_or_default()
    }
}
