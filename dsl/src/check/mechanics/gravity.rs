//! The gravity and the root of the chain: `gravity = EXPR` (one per model, a positive
//! acceleration), and the checks that a model with mechanics has a gravity and exactly one
//! root body (`dynamics = forward` or `fixed`).

use crate::ast::{BlockKind, Ident, Span, StmtKind};
use crate::check::Checker;
use crate::diagnostic::Diagnostic;
use crate::ir::Dynamics;
use crate::units::Dim;

use super::Shape;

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
}
