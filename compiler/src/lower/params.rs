//! The uncertain parameters of a checked module and their maps to the normalised δ.

use skychain_dsl::diagnostic::Diagnostic;
use skychain_dsl::ir::{Module, ParamKind};
use skychain_runtime::uncertain::UncertainParameter;

use crate::symbolic::ParamMap;

/// The uncertain parameters of a module and their maps to δ.
#[derive(Debug, Clone)]
pub struct Parameters {
    /// δ index of each IR parameter (uncertain and angle kinds only).
    pub(super) delta: Vec<Option<usize>>,
    /// The runtime description, in δ order.
    pub uncertain: Vec<UncertainParameter>,
    pub(super) maps: Vec<ParamMap>,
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
