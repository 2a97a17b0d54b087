//! The generalized plant of a module: the flight chain's LFT, the gimbal, every transfer
//! function, delay, signal and connection, and the weighted requirement outputs, wired
//! into one `runtime::plant::GeneralizedPlant` (Δ above, tunables below).
//!
//! Semantics:
//! - The mechanics (if the model has bodies) is the exact LFT of `crate::lft_model`; its
//!   inputs are the loads (`NAME.axis`) and the gimbals' mirror reactions, its outputs the
//!   declared outputs and the gimbals' platform angles.
//! - A gimbal's actuated joints are driven by angular acceleration (inverse dynamics):
//!   `θ^a = accel / s²` per axis; `los = P θ^p + R θ^a` and `est_los = P est_platform +
//!   R est_angles`, with the exact `P(δ)` of [`super::gimbal`].
//! - A `tf` or `delay` whose input is driven is one instance; a `tf` used inside another is
//!   a fresh instance there (a `tf` used twice is realised twice). A requirement's weight is
//!   an instance of its own on the requirement's output.
//! - Tunable scalars become variables `p = initial (1 + v)` of the LFT (channels of the
//!   tunable block); tunable transfer functions stay open, one channel pair per use.
//! - Exogenous inputs are the `input`s in declaration order; regulated outputs are the
//!   requirements' (weighted) outputs, then the declared outputs, the gimbals' `angles`
//!   and `los`, and the named signals (for simulation).

use std::collections::HashMap;

use skychain_dsl::ast::Span;
use skychain_dsl::diagnostic::Diagnostic;
use skychain_dsl::ir::{Module, ParamKind, Port, SigExpr, SigSource};
use skychain_runtime::StateSpace;
use skychain_runtime::interconnect::connect;
use skychain_runtime::plant::{GeneralizedPlant, Requirement, SignalGroup, Tunable, TunableKind};
use skychain_runtime::scaling::equilibrate;
use skychain_runtime::uncertain::UncertainSystem;

use super::Mechanics;
use super::eval::Symbolic;
use super::params::Parameters;
use super::signal::{Graph, TfLowering};
use crate::lft_model::realize;
use crate::symbolic::Rational;

fn axis_name(a: skychain_dsl::ir::Axis) -> &'static str {
    match a {
        skychain_dsl::ir::Axis::X => "x",
        skychain_dsl::ir::Axis::Y => "y",
        skychain_dsl::ir::Axis::Z => "z",
    }
}

fn indexed(prefix: &str, n: usize) -> Vec<String> {
    (1..=n).map(|i| format!("{prefix}[{i}]")).collect()
}

/// The signal names a port reads (as an input port) or drives (as a source).
struct Ports<'m> {
    module: &'m Module,
}

impl Ports<'_> {
    fn names(&self, port: Port) -> Vec<String> {
        let m = self.module;
        match port {
            Port::Input(i) => indexed(
                &format!("in:{}", m.inputs[i.index()].name),
                m.inputs[i.index()].width,
            ),
            Port::Signal(s) => {
                let sig = &m.signals[s.index()];
                indexed(&format!("sig:{}", sig.name), sig.value.width)
            }
            Port::Output(o) => {
                let o = &m.outputs[o.index()];
                o.axes
                    .iter()
                    .map(|&a| format!("mech:{}.{}", o.name, axis_name(a)))
                    .collect()
            }
            Port::Load(l) => {
                let l = &m.loads[l.index()];
                l.axes
                    .iter()
                    .map(|&a| format!("mech:{}.{}", l.name, axis_name(a)))
                    .collect()
            }
            Port::TfIn(t) => indexed(
                &format!("tf:{}.in", m.tfs[t.index()].name),
                m.tfs[t.index()].cols,
            ),
            Port::TfOut(t) => indexed(
                &format!("tf:{}.out", m.tfs[t.index()].name),
                m.tfs[t.index()].rows,
            ),
            Port::DelayIn(d) => indexed(
                &format!("dl:{}.in", m.delays[d.index()].name),
                m.delays[d.index()].width,
            ),
            Port::DelayOut(d) => indexed(
                &format!("dl:{}.out", m.delays[d.index()].name),
                m.delays[d.index()].width,
            ),
            Port::GimbalAccel(g) => indexed(&format!("gim:{}.accel", m.gimbals[g.index()].name), 3),
            Port::GimbalAngles(g) => {
                indexed(&format!("gim:{}.angles", m.gimbals[g.index()].name), 3)
            }
            Port::GimbalLos(g) => indexed(&format!("gim:{}.los", m.gimbals[g.index()].name), 3),
            Port::GimbalEstPlatform(g) => indexed(
                &format!("gim:{}.est_platform", m.gimbals[g.index()].name),
                3,
            ),
            Port::GimbalEstAngles(g) => {
                indexed(&format!("gim:{}.est_angles", m.gimbals[g.index()].name), 3)
            }
            Port::GimbalEstLos(g) => {
                indexed(&format!("gim:{}.est_los", m.gimbals[g.index()].name), 3)
            }
        }
    }

    /// Per channel, the signed terms of a signal expression.
    fn terms(&self, e: &SigExpr) -> Vec<Vec<(String, f64)>> {
        let mut out = vec![Vec::new(); e.width];
        for (gain, src) in &e.terms {
            let chans: Vec<Vec<(String, f64)>> = match src {
                SigSource::Port { port, select } => self.names(*port)[select.0..select.1]
                    .iter()
                    .map(|n| vec![(n.clone(), 1.0)])
                    .collect(),
                SigSource::Concat(parts) => parts.iter().flat_map(|p| self.terms(p)).collect(),
            };
            for (i, c) in chans.into_iter().enumerate() {
                if let Some(slot) = out.get_mut(i) {
                    slot.extend(c.into_iter().map(|(n, g)| (n, g * gain)));
                }
            }
        }
        out
    }
}

fn fail(span: Span, msg: String, hint: &str) -> Vec<Diagnostic> {
    vec![
        Diagnostic::error("E0915", msg, span)
            .label("here")
            .hint(hint.to_string()),
    ]
}

/// Builds the generalized plant of a checked module.
pub fn generalized_plant(module: &Module) -> Result<GeneralizedPlant, Vec<Diagnostic>> {
    let parameters = Parameters::new(module)?;
    let k = parameters.uncertain.len();
    // Variables: δ (0..k), tunable scalars v (k..k+t), p = 1/s (k+t).
    let mut tunable_var = vec![None; module.params.len()];
    let mut tunables: Vec<Tunable> = Vec::new();
    for (i, p) in module.params.iter().enumerate() {
        if p.kind == ParamKind::Tunable {
            tunable_var[i] = Some(k + tunables.len());
            tunables.push(Tunable {
                name: p.name.clone(),
                kind: TunableKind::Scalar {
                    initial: p.nominal,
                    value: p.nominal,
                    lower: p.lower,
                    upper: p.upper,
                },
                repeats: 0,
            });
        }
    }
    let nscalars = tunables.len();
    let p_var = k + nscalars;
    let mut tunable_tf = vec![None; module.tfs.len()];
    for (i, tf) in module.tfs.iter().enumerate() {
        if let Some((order, stable)) = tf.tunable {
            let (num, den) = tunable_coefficients(module, tf.value).ok_or_else(|| {
                fail(
                    tf.span,
                    format!(
                        "tunable transfer function `{}` has no numeric coefficients",
                        tf.name
                    ),
                    "write it as a ratio of polynomials in s with numbers",
                )
            })?;
            tunable_tf[i] = Some(tunables.len());
            tunables.push(Tunable {
                name: tf.name.clone(),
                kind: TunableKind::Tf {
                    order: order as usize,
                    num,
                    den,
                    stable,
                },
                repeats: 0,
            });
        }
    }

    let ports = Ports { module };
    let mut low = TfLowering {
        module,
        ctx: Symbolic {
            params: &parameters,
            tunables: &tunable_var,
        },
        p_var,
        tunable_tf,
        graph: Graph::default(),
    };

    // The mechanics.
    if !module.bodies.is_empty() || !module.bifilars.is_empty() {
        let mech = Mechanics::new(module)?;
        let model = realize(&mech.symbolic, mech.parameters.uncertain.clone()).map_err(|e| {
            vec![
                Diagnostic::error(
                    "E0910",
                    format!("the mechanics' LFT cannot be realised: {e}"),
                    module.bodies.first().map_or(Span::default(), |b| b.span),
                )
                .label("in this model"),
            ]
        })?;
        let sys = model.system.interconnection();
        let q = model.system.nchannels();
        let mut ins = Vec::new();
        let mut outs = Vec::new();
        for (j, &var) in model.system.channels().iter().enumerate() {
            let (w, z) = (low.graph.fresh("mech.w"), low.graph.fresh("mech.z"));
            ins.push(w.clone());
            outs.push(z.clone());
            let _ = j;
            low.graph.vars.push(super::signal::VarChannel { var, w, z });
        }
        ins.extend(sys.inputs()[q..].iter().map(|n| format!("mech:{n}")));
        outs.extend(sys.outputs()[q..].iter().map(|n| format!("mech:{n}")));
        let named = sys
            .clone()
            .with_inputs(ins)
            .and_then(|s| s.with_outputs(outs))
            .expect("invariant: renaming keeps sizes");
        low.graph.systems.push(named);

        // Gimbals.
        let kins = mech.gimbals()?;
        for (g, kin) in module.gimbals.iter().zip(kins) {
            let accel = indexed(&format!("gim:{}.accel", g.name), 3);
            let angles = indexed(&format!("gim:{}.angles", g.name), 3);
            let double = StateSpace::from_rows(
                &[vec![0.0, 1.0], vec![0.0, 0.0]],
                &[vec![0.0], vec![1.0]],
                &[vec![1.0, 0.0]],
                &[vec![0.0]],
            )
            .expect("invariant: a double integrator");
            for i in 0..3 {
                // Named as the mechanics' states: the angle, then its rate.
                let angle = format!("{}.angle{}", g.name, i + 1);
                let sys = double
                    .clone()
                    .with_inputs([accel[i].clone()])
                    .and_then(|s| s.with_outputs([angles[i].clone()]))
                    .and_then(|s| s.with_states([angle.clone(), format!("d({angle})")]))
                    .expect("invariant: one input, one output, two states");
                low.graph.systems.push(sys);
            }
            for (axis, _) in &kin.reaction {
                low.graph.sum(
                    format!("mech:{}.reaction.{}", g.name, axis + 1),
                    vec![(accel[*axis].clone(), 1.0)],
                );
            }
            let p_rows: Vec<Vec<Rational>> = kin.los.iter().map(|r| r.to_vec()).collect();
            let platform: Vec<String> = ["x", "y", "z"]
                .iter()
                .map(|a| format!("mech:{}.platform.{a}", g.name))
                .collect();
            let pl = low
                .gain_block(&p_rows, &platform, "P")
                .map_err(|e| vec![e.diagnostic(&format!("gimbal `{}`", g.name), g.span)])?;
            let los = indexed(&format!("gim:{}.los", g.name), 3);
            for i in 0..3 {
                low.graph.sum(
                    los[i].clone(),
                    vec![(pl[i].clone(), 1.0), (angles[i].clone(), kin.reflection[i])],
                );
            }
            let gid = module
                .gimbals
                .iter()
                .position(|x| x.name == g.name)
                .unwrap_or(0);
            let uses_estimation = module.connections.iter().any(|c| {
                matches!(c.to, Port::GimbalEstPlatform(x) | Port::GimbalEstAngles(x) if x.index() == gid)
            });
            if uses_estimation {
                let est_p = indexed(&format!("gim:{}.est_platform", g.name), 3);
                let est_a = indexed(&format!("gim:{}.est_angles", g.name), 3);
                let est = indexed(&format!("gim:{}.est_los", g.name), 3);
                let pe = low
                    .gain_block(&p_rows, &est_p, "P")
                    .map_err(|e| vec![e.diagnostic(&format!("gimbal `{}`", g.name), g.span)])?;
                for i in 0..3 {
                    low.graph.sum(
                        est[i].clone(),
                        vec![(pe[i].clone(), 1.0), (est_a[i].clone(), kin.reflection[i])],
                    );
                }
            }
        }
    } else if let Some(g) = module.gimbals.first() {
        return Err(fail(
            g.span,
            format!("gimbal `{}` needs the mechanics of its platform", g.name),
            "declare the platform body and the chain it hangs from",
        ));
    }
    if let Some(l) = module
        .loads
        .iter()
        .find(|l| l.kind == skychain_dsl::ir::LoadKind::Acceleration)
    {
        return Err(fail(
            l.span,
            format!(
                "acceleration load `{}` is not supported by the closed loop yet",
                l.name
            ),
            "drive actuated axes through a `gimbal` and its `accel` port",
        ));
    }

    // Instances of the driven transfer functions and delays.
    let driven: Vec<Port> = module.connections.iter().map(|c| c.to).collect();
    for (i, tf) in module.tfs.iter().enumerate() {
        let id = skychain_dsl::ir::TfId(i as u32);
        if !driven.contains(&Port::TfIn(id)) {
            continue;
        }
        let inputs = ports.names(Port::TfIn(id));
        // `tf_instance`: a driven tunable transfer function stays an open channel.
        let y = low
            .named(&tf.name, |low| low.tf_instance(id, &inputs))
            .map_err(|e| vec![e.diagnostic(&format!("`{}`", tf.name), tf.span)])?;
        for (name, src) in ports.names(Port::TfOut(id)).into_iter().zip(y) {
            low.graph.sum(name, vec![(src, 1.0)]);
        }
    }
    for (i, d) in module.delays.iter().enumerate() {
        let id = skychain_dsl::ir::DelayId(i as u32);
        if !driven.contains(&Port::DelayIn(id)) {
            continue;
        }
        let y = low
            .named(&d.name, |low| low.delay(i, &ports.names(Port::DelayIn(id))))
            .map_err(|e| vec![e.diagnostic(&format!("`{}`", d.name), d.span)])?;
        for (name, src) in ports.names(Port::DelayOut(id)).into_iter().zip(y) {
            low.graph.sum(name, vec![(src, 1.0)]);
        }
    }
    // Connections and signals.
    for c in &module.connections {
        for (name, terms) in ports.names(c.to).into_iter().zip(ports.terms(&c.from)) {
            low.graph.sum(name, terms);
        }
    }
    for (i, s) in module.signals.iter().enumerate() {
        let id = skychain_dsl::ir::SignalId(i as u32);
        for (name, terms) in ports
            .names(Port::Signal(id))
            .into_iter()
            .zip(ports.terms(&s.value))
        {
            low.graph.sum(name, terms);
        }
    }

    // Exogenous inputs, in declaration order.
    let mut exogenous = Vec::new();
    let mut exo_names: Vec<String> = Vec::new();
    let mut exo_start = HashMap::new();
    for (i, input) in module.inputs.iter().enumerate() {
        exo_start.insert(i, exo_names.len());
        exogenous.push(SignalGroup {
            name: input.name.clone(),
            start: exo_names.len(),
            len: input.width,
        });
        exo_names.extend(ports.names(Port::Input(skychain_dsl::ir::InputId(i as u32))));
    }
    // Requirements (weighted outputs first), then the monitored signals.
    let mut regulated = Vec::new();
    let mut reg_names: Vec<String> = Vec::new();
    let mut requirements = Vec::new();
    for r in &module.requirements {
        let y = ports.names(r.output);
        let y = match r.weight {
            Some(w) => {
                let tf = &module.tfs[w.index()];
                low.named(&format!("{}.{}", r.name, tf.name), |low| {
                    low.lower(tf.value, &y)
                })
                .map_err(|e| vec![e.diagnostic(&format!("weight `{}`", tf.name), tf.span)])?
            }
            None => y,
        };
        let start = reg_names.len();
        for (j, src) in y.into_iter().enumerate() {
            let name = format!("req:{}[{}]", r.name, j + 1);
            low.graph.sum(name.clone(), vec![(src, 1.0)]);
            reg_names.push(name);
        }
        regulated.push(SignalGroup {
            name: r.name.clone(),
            start,
            len: reg_names.len() - start,
        });
        let inputs = r
            .inputs
            .iter()
            .flat_map(|i| {
                let s = exo_start[&i.index()];
                s..s + module.inputs[i.index()].width
            })
            .collect();
        requirements.push(Requirement {
            name: r.name.clone(),
            objective: r.objective,
            bound: r.bound,
            inputs,
            outputs: (start..reg_names.len()).collect(),
        });
    }
    let has_mech = !module.bodies.is_empty() || !module.bifilars.is_empty();
    let mut monitored: Vec<(String, Vec<String>)> = Vec::new();
    if has_mech {
        for (i, o) in module.outputs.iter().enumerate() {
            monitored.push((
                o.name.clone(),
                ports.names(Port::Output(skychain_dsl::ir::OutputId(i as u32))),
            ));
        }
        for (i, g) in module.gimbals.iter().enumerate() {
            let id = skychain_dsl::ir::GimbalId(i as u32);
            monitored.push((
                format!("{}.angles", g.name),
                ports.names(Port::GimbalAngles(id)),
            ));
            monitored.push((format!("{}.los", g.name), ports.names(Port::GimbalLos(id))));
        }
    }
    for (i, s) in module.signals.iter().enumerate() {
        monitored.push((
            s.name.clone(),
            ports.names(Port::Signal(skychain_dsl::ir::SignalId(i as u32))),
        ));
    }
    for (name, names) in monitored {
        regulated.push(SignalGroup {
            name,
            start: reg_names.len(),
            len: names.len(),
        });
        reg_names.extend(names);
    }

    // Every exogenous input must be read for `connect`: a zero-gain reader for unused ones.
    for n in &exo_names {
        low.graph.sum(format!("unused:{n}"), vec![(n.clone(), 0.0)]);
    }

    // Channel order: Δ by parameter, exogenous, tunable scalars, tunable transfer functions.
    let graph = low.graph;
    let mut vars = graph.vars.clone();
    vars.sort_by_key(|v| v.var);
    let deltas: Vec<_> = vars.iter().filter(|v| v.var < k).collect();
    let scalars: Vec<_> = vars
        .iter()
        .filter(|v| v.var >= k && v.var < p_var)
        .collect();
    for v in &scalars {
        tunables[v.var - k].repeats += 1;
    }
    let mut tfs = graph.tunable_tfs.clone();
    tfs.sort_by_key(|t| t.tunable);
    for t in &tfs {
        tunables[t.tunable].repeats += 1;
    }
    let mut inputs: Vec<&str> = deltas.iter().map(|v| v.w.as_str()).collect();
    inputs.extend(exo_names.iter().map(String::as_str));
    inputs.extend(scalars.iter().map(|v| v.w.as_str()));
    inputs.extend(tfs.iter().map(|t| t.w.as_str()));
    let mut outputs: Vec<&str> = deltas.iter().map(|v| v.z.as_str()).collect();
    outputs.extend(reg_names.iter().map(String::as_str));
    outputs.extend(scalars.iter().map(|v| v.z.as_str()));
    outputs.extend(tfs.iter().map(|t| t.z.as_str()));
    let span = module
        .requirements
        .first()
        .map(|r| r.span)
        .or_else(|| module.connections.first().map(|c| c.span))
        .unwrap_or_default();
    let m = connect(&graph.systems, &graph.sums, &inputs, &outputs).map_err(|e| {
        fail(
            span,
            format!("the model's signal graph cannot be closed: {e}"),
            "check the connections around the signals named in the message",
        )
    })?;
    // The series products of the graph leave states scaled by the gains along their path
    // (entries of 1e11 next to 1e-6 in FIREBall): a power-of-two diagonal equilibration,
    // exact and transfer-preserving, keeps later closings and hidden-mode tests accurate.
    let m = equilibrate(&m)
        .map_err(|e| {
            fail(
                span,
                format!("the generalized plant cannot be equilibrated: {e}"),
                "report this",
            )
        })?
        .system;
    let channels: Vec<usize> = deltas.iter().map(|v| v.var).collect();
    let system = UncertainSystem::new(m, parameters.uncertain.clone(), channels).map_err(|e| {
        fail(
            span,
            format!("the generalized plant is inconsistent: {e}"),
            "report this",
        )
    })?;
    Ok(GeneralizedPlant {
        system,
        exogenous,
        regulated,
        tunables,
        requirements,
    })
}

/// Numeric numerator and denominator (descending) of a tunable transfer function.
fn tunable_coefficients(
    module: &Module,
    e: skychain_dsl::ir::ExprId,
) -> Option<(Vec<f64>, Vec<f64>)> {
    use skychain_dsl::ir::Expr;
    // Polynomials in s, ascending.
    fn poly(module: &Module, e: skychain_dsl::ir::ExprId) -> Option<Vec<f64>> {
        let add = |a: Vec<f64>, b: Vec<f64>, sign: f64| {
            let n = a.len().max(b.len());
            (0..n)
                .map(|i| a.get(i).copied().unwrap_or(0.0) + sign * b.get(i).copied().unwrap_or(0.0))
                .collect::<Vec<f64>>()
        };
        let mul = |a: Vec<f64>, b: Vec<f64>| {
            let mut out = vec![0.0; a.len() + b.len() - 1];
            for (i, x) in a.iter().enumerate() {
                for (j, y) in b.iter().enumerate() {
                    out[i + j] += x * y;
                }
            }
            out
        };
        Some(match module.exprs.get(e) {
            Expr::Laplace => vec![0.0, 1.0],
            Expr::Literal(b) => vec![f64::from_bits(*b)],
            Expr::Param(_) => vec![module.eval_nominal(e)],
            Expr::Neg(a) => poly(module, *a)?.into_iter().map(|x| -x).collect(),
            Expr::Add(a, b) => add(poly(module, *a)?, poly(module, *b)?, 1.0),
            Expr::Sub(a, b) => add(poly(module, *a)?, poly(module, *b)?, -1.0),
            Expr::Mul(a, b) => mul(poly(module, *a)?, poly(module, *b)?),
            Expr::Powi(a, k) if *k >= 0 => {
                let base = poly(module, *a)?;
                (0..*k).fold(vec![1.0], |acc, _| mul(acc, base.clone()))
            }
            _ => return None,
        })
    }
    let (n, d) = match module.exprs.get(e) {
        Expr::Div(a, b) => (poly(module, *a)?, poly(module, *b)?),
        _ => (poly(module, e)?, vec![1.0]),
    };
    let desc = |mut p: Vec<f64>| {
        while p.len() > 1 && p.last() == Some(&0.0) {
            p.pop();
        }
        p.reverse();
        p
    };
    Some((desc(n), desc(d)))
}
