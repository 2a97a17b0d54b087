//! Mechanics: bodies, bi-filar suspensions, joints and gimbals (fields, dimensions, shapes,
//! signs), and the attachments of loads and outputs. The topology's meaning (loops, trim) is
//! the compiler's.
//!
//! This file owns the block fields common to every kind: the field tables, unknown, repeated
//! and missing keys, and typed, shaped, positive field values. The kinds are built in
//! `mechanics/bodies.rs` (bodies, bi-filars) and `mechanics/joints.rs` (joints, gimbals, loads,
//! outputs); `gravity` and the root of the chain are checked in `mechanics/gravity.rs`.

mod bodies;
mod gravity;
mod joints;

pub(crate) use gravity::Root;

use std::collections::HashMap;

use crate::ast::{BlockKind, Expr as A, Ident, Item, ItemKind, Span, StmtKind};
use crate::diagnostic::Diagnostic;
use crate::ir::{ExprId, Value};
use crate::units::Dim;

use super::Checker;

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

    fn placeholder(&mut self, dim: Dim) -> Value {
        let z = self.m.exprs.literal(0.0);
        Value::scalar(dim, z)
    }
}
