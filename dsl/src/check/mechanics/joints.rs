//! Joints, gimbals, loads and outputs: axis lists, attachments (body points, bi-filar ports,
//! bodies, joints, gimbals), and the kinds and axes of loads and measurements.

use std::collections::HashMap;

use crate::ast::{Expr as A, ExprKind, Ident, ItemKind, Path, Span, StmtKind};
use crate::check::{Checker, Kind};
use crate::diagnostic::Diagnostic;
use crate::ir::{
    Attach, Axis, BifilarId, BodyId, Gimbal, GimbalId, Joint, JointId, Load, LoadKind, Output,
    OutputKind, Value,
};
use crate::units::Dim;

use super::GIMBAL;

impl Checker<'_> {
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

    pub(super) fn joint(&mut self, name: &Ident, fields: &HashMap<&str, (&Ident, &A)>) {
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

    pub(super) fn gimbal(&mut self, name: &Ident, fields: &HashMap<&str, (&Ident, &A)>) {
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
