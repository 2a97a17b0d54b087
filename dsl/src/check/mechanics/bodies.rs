//! Bodies and bi-filar suspensions: their dynamics (a `forward` or `fixed` body is a root),
//! mass, inertia, CoG, buoyancy, added mass, damping and named points.

use std::collections::HashMap;

use crate::ast::{Expr as A, ExprKind, Ident, Item, ItemKind, Span};
use crate::check::Checker;
use crate::diagnostic::Diagnostic;
use crate::ir::{Bifilar, Body, Dynamics, Point, Value};
use crate::units::Dim;

use super::{BIFILAR, BODY, Root, Shape};

impl Checker<'_> {
    pub(super) fn body(
        &mut self,
        name: &Ident,
        items: &[Item],
        fields: &HashMap<&str, (&Ident, &A)>,
    ) {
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

    pub(super) fn bifilar(&mut self, name: &Ident, fields: &HashMap<&str, (&Ident, &A)>) {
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
}
