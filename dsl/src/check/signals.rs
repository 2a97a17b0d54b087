//! The signal graph: named signals, ports and their widths, connections (each input port
//! driven exactly once) and requirements.

use std::collections::HashMap;

use crate::ast::{self, BoundOp, Path, SigTermKind, Sign, Span, StmtKind};
use crate::diagnostic::Diagnostic;
use crate::ir::{
    DelayId, GimbalId, InputId, LoadId, OutputId, Port, Requirement, SigExpr, SigSource, SignalId,
    TfId,
};

use super::{Checker, Kind, State};

impl Checker<'_> {
    /// Resolves a `signal` once: its width, detecting cycles among signals.
    pub(crate) fn resolve_signal(&mut self, stmt: usize) -> Option<usize> {
        match self.signal_state.get(&stmt) {
            Some(State::Done(w)) => return *w,
            Some(State::InProgress) => return None,
            None => {}
        }
        let stmts = self.stmts;
        let StmtKind::Signal { name, value } = &stmts[stmt].kind else {
            return None;
        };
        if self
            .decls
            .get(name.name.as_str())
            .is_none_or(|d| d.stmt != stmt)
        {
            return None;
        }
        if self.too_deep(stmt) {
            self.signal_state.insert(stmt, State::Done(None));
            return None;
        }
        self.signal_state.insert(stmt, State::InProgress);
        self.stack.push(stmt);
        let mut used = HashMap::new();
        let v = self.sig_expr(value, &mut used);
        for (port, span) in used {
            self.signal_reads.entry(port).or_insert(span);
        }
        self.stack.pop();
        let w = v.as_ref().map(|v| v.width);
        if let Some(v) = v {
            let i = self.id(stmt) as usize;
            self.m.signals[i].value = v;
        }
        self.signal_state.insert(stmt, State::Done(w));
        w
    }

    /// A source port (something that can be read) and its width.
    fn source(&mut self, p: &Path) -> Option<(Port, usize)> {
        let head = &p.segments[0];
        let (kind, stmt) = self.lookup(head)?;
        let i = self.id(stmt);
        let port = p.segments.get(1).map(|s| s.name.as_str());
        let extra = p.segments.len() > 2;
        let r = match (kind, port) {
            (Kind::Input, None) => Some((Port::Input(InputId(i)), self.m.inputs[i as usize].width)),
            (Kind::Signal, None) => {
                if matches!(self.signal_state.get(&stmt), Some(State::InProgress)) {
                    self.cycle(stmt, head.span);
                    return None;
                }
                let w = self.resolve_signal(stmt)?;
                Some((Port::Signal(SignalId(i)), w))
            }
            (Kind::Output, None) => {
                let w = self.m.outputs.get(i as usize).map_or(0, |o| o.axes.len());
                if w == 0 {
                    return None; // the output itself is in error, already reported
                }
                Some((Port::Output(OutputId(i)), w))
            }
            (Kind::Tf | Kind::TunableTf, None | Some("out")) => {
                let rows = self.m.tfs[i as usize].rows;
                Some((Port::TfOut(TfId(i)), rows))
            }
            (Kind::Delay, None | Some("out")) => {
                Some((Port::DelayOut(DelayId(i)), self.m.delays[i as usize].width))
            }
            (Kind::Gimbal, Some("angles")) => Some((Port::GimbalAngles(GimbalId(i)), 3)),
            (Kind::Gimbal, Some("los")) => Some((Port::GimbalLos(GimbalId(i)), 3)),
            (Kind::Gimbal, Some("est_los")) => Some((Port::GimbalEstLos(GimbalId(i)), 3)),
            (Kind::Load, _)
            | (Kind::Tf | Kind::TunableTf | Kind::Delay, Some("in"))
            | (Kind::Gimbal, Some("accel" | "est_platform" | "est_angles")) => {
                self.err(
                    Diagnostic::error(
                        "E0504",
                        format!("`{}` is an input port; it cannot be read", p.text()),
                        p.span,
                    )
                    .label("driven by a `connect`, not a source")
                    .hint("read the signal that drives it instead"),
                );
                return None;
            }
            (k, _)
                if port.is_none()
                    || !matches!(k, Kind::Tf | Kind::TunableTf | Kind::Delay | Kind::Gimbal) =>
            {
                self.wrong_kind(head, kind, stmt, "a signal or a port");
                return None;
            }
            _ => None,
        };
        if r.is_none() || extra {
            self.bad_port(p, kind);
            return None;
        }
        r
    }

    fn bad_port(&mut self, p: &Path, kind: Kind) {
        let ports = match kind {
            Kind::Gimbal => {
                "accel, est_platform, est_angles (inputs), angles, los, est_los (outputs)"
            }
            _ => "in and out",
        };
        self.err(
            Diagnostic::error("E0108", format!("`{}` is not a port", p.text()), p.span)
                .label("no such port")
                .hint(format!("the ports of a {} are {ports}", kind.describe())),
        );
    }

    /// A destination port (something that can be driven) and its width.
    fn destination(&mut self, p: &Path) -> Option<(Port, usize)> {
        let head = &p.segments[0];
        let (kind, stmt) = self.lookup(head)?;
        let i = self.id(stmt);
        let port = p.segments.get(1).map(|s| s.name.as_str());
        let r = match (kind, port) {
            (Kind::Load, None) => {
                let w = self.m.loads.get(i as usize).map_or(0, |l| l.axes.len());
                if w == 0 {
                    return None; // the load itself is in error, already reported
                }
                Some((Port::Load(LoadId(i)), w))
            }
            (Kind::Tf | Kind::TunableTf, None | Some("in")) => {
                Some((Port::TfIn(TfId(i)), self.m.tfs[i as usize].cols))
            }
            (Kind::Delay, None | Some("in")) => {
                Some((Port::DelayIn(DelayId(i)), self.m.delays[i as usize].width))
            }
            (Kind::Gimbal, Some("accel")) => Some((Port::GimbalAccel(GimbalId(i)), 3)),
            (Kind::Gimbal, Some("est_platform")) => Some((Port::GimbalEstPlatform(GimbalId(i)), 3)),
            (Kind::Gimbal, Some("est_angles")) => Some((Port::GimbalEstAngles(GimbalId(i)), 3)),
            (Kind::Input | Kind::Output | Kind::Signal, None)
            | (Kind::Tf | Kind::TunableTf | Kind::Delay, Some("out"))
            | (Kind::Gimbal, Some("angles" | "los" | "est_los")) => {
                self.err(
                    Diagnostic::error(
                        "E0504",
                        format!("`{}` is a source; it cannot be driven", p.text()),
                        p.span,
                    )
                    .label(format!("{} is read, not driven", kind.with_article()))
                    .hint("connect to an input port: a load, a block's `in`, a gimbal's `accel`"),
                );
                return None;
            }
            (Kind::Tf | Kind::TunableTf | Kind::Delay | Kind::Gimbal, _) => None,
            _ => {
                self.wrong_kind(head, kind, stmt, "an input port");
                return None;
            }
        };
        if r.is_none() || p.segments.len() > 2 {
            self.bad_port(p, kind);
            return None;
        }
        r
    }

    fn sig_expr(&mut self, e: &ast::SigExpr, used: &mut HashMap<Port, Span>) -> Option<SigExpr> {
        let mut terms = Vec::new();
        let mut width: Option<(usize, Span)> = None;
        let mut ok = true;
        for t in &e.terms {
            let sign = if t.sign == Some(Sign::Minus) {
                -1.0
            } else {
                1.0
            };
            let (src, w) = match &t.kind {
                SigTermKind::Ref { path, index } => {
                    let Some((port, full)) = self.source(path) else {
                        ok = false;
                        continue;
                    };
                    used.entry(port).or_insert(path.span);
                    let select = match index {
                        None => (0, full),
                        Some((a, b)) => {
                            let (lo, hi) = (
                                a.value as usize,
                                b.as_ref().map_or(a.value as usize, |b| b.value as usize),
                            );
                            let span = b.as_ref().map_or(a.span, |b| a.span.to(b.span));
                            if lo == 0 || lo > hi || hi > full {
                                self.err(
                                    Diagnostic::error(
                                        "E0505",
                                        format!(
                                            "selection out of range: `{}` has {full} channels",
                                            path.text()
                                        ),
                                        span,
                                    )
                                    .label("channels are numbered from 1")
                                    .with(path.span, channels(full)),
                                );
                                ok = false;
                                continue;
                            }
                            (lo - 1, hi)
                        }
                    };
                    (SigSource::Port { port, select }, select.1 - select.0)
                }
                SigTermKind::Concat(parts) => {
                    let mut out = Vec::new();
                    for p in parts {
                        match self.sig_expr(p, used) {
                            Some(x) => out.push(x),
                            None => ok = false,
                        }
                    }
                    let w = out.iter().map(|x| x.width).sum();
                    (SigSource::Concat(out), w)
                }
            };
            match width {
                None => width = Some((w, t.span)),
                Some((w0, s0)) if w0 != w => {
                    self.err(
                        Diagnostic::error(
                            "E0503",
                            format!("width mismatch in a sum: {w0} and {w}"),
                            t.span,
                        )
                        .label(channels(w))
                        .with(s0, channels(w0)),
                    );
                    ok = false;
                }
                _ => {}
            }
            terms.push((sign, src));
        }
        (ok && !terms.is_empty()).then(|| SigExpr {
            terms,
            width: width.map_or(0, |w| w.0),
        })
    }

    pub(crate) fn check_connect(
        &mut self,
        stmt: usize,
        driven: &mut HashMap<Port, Span>,
        used: &mut HashMap<Port, Span>,
    ) {
        let stmts = self.stmts;
        let StmtKind::Connect { from, to } = &stmts[stmt].kind else {
            return;
        };
        let src = self.sig_expr(from, used);
        let Some((port, w)) = self.destination(to) else {
            return;
        };
        if let Some(first) = driven.get(&port) {
            self.err(
                Diagnostic::error("E0502", format!("`{}` is driven twice", to.text()), to.span)
                    .label("driven again here")
                    .with(*first, "first driven here")
                    .hint("sum the sources in one connect: `connect a + b -> port`"),
            );
            return;
        }
        driven.insert(port, to.span);
        let Some(src) = src else { return };
        if src.width != w {
            self.err(
                Diagnostic::error(
                    "E0503",
                    format!("width mismatch: {} into a port of {w}", channels(src.width)),
                    from.span,
                )
                .label(channels(src.width))
                .with(to.span, channels(w)),
            );
            return;
        }
        self.m.connections.push(crate::ir::Connection {
            from: src,
            to: port,
            span: stmts[stmt].span,
        });
    }

    pub(crate) fn check_requirement(&mut self, stmt: usize, used: &mut HashMap<Port, Span>) {
        let stmts = self.stmts;
        let StmtKind::Requirement {
            name,
            minimize,
            inputs,
            output,
            weight,
            bound,
        } = &stmts[stmt].kind
        else {
            return;
        };
        if !self.is_decl(stmt) {
            return;
        }
        let mut ins = Vec::new();
        for p in inputs {
            let Some((kind, s)) = self.lookup(&p.segments[0]) else {
                continue;
            };
            if kind != Kind::Input || p.segments.len() > 1 {
                self.wrong_kind(&p.segments[0], kind, s, "an exogenous input (`input`)");
                continue;
            }
            let id = InputId(self.id(s));
            used.entry(Port::Input(id)).or_insert(p.span);
            ins.push(id);
        }
        let out = self.source(output);
        if let Some((port, _)) = out {
            used.entry(port).or_insert(output.span);
        }
        let w = weight.as_ref().and_then(|p| {
            let (kind, s) = self.lookup(&p.segments[0])?;
            if !matches!(kind, Kind::Tf | Kind::TunableTf) || p.segments.len() > 1 {
                self.wrong_kind(&p.segments[0], kind, s, "a transfer function (the weight)");
                return None;
            }
            let id = TfId(self.id(s));
            if let Some((_, width)) = out {
                let cols = self.m.tfs[id.index()].cols;
                if cols != width {
                    self.err(
                        Diagnostic::error(
                            "E0503",
                            format!(
                                "the weight takes {cols} channels, `{}` has {width}",
                                output.text()
                            ),
                            p.span,
                        )
                        .label(format!("{cols} inputs"))
                        .with(output.span, channels(width)),
                    );
                }
            }
            Some(id)
        });
        let b = bound.as_ref().and_then(|(_, e)| {
            let (d, v) = self.constant(e, "a bound")?;
            if !d.is_none() || v <= 0.0 {
                self.err(
                    Diagnostic::error(
                        "E0703",
                        "a bound on a weighted gain is a positive number",
                        e.span,
                    )
                    .label(if d.is_none() {
                        format!("{v}")
                    } else {
                        format!("{v} {d}")
                    }),
                );
                return None;
            }
            Some(v)
        });
        if !minimize && bound.is_none() {
            self.err(
                Diagnostic::error(
                    "E0702",
                    format!(
                        "requirement `{}` is neither an objective nor bounded",
                        name.name
                    ),
                    name.span,
                )
                .label("no `minimize` and no `<= bound`")
                .hint("add `<= 1` for a hard constraint, or `minimize` for the objective"),
            );
        }
        if *minimize && let Some(first) = self.m.requirements.iter().find(|r| r.objective) {
            let first = first.span;
            self.err(
                Diagnostic::error("E0701", "a second objective", name.span)
                    .label("only one requirement may be minimised")
                    .with(first, "the objective is here")
                    .hint("make this one a constraint with `<= bound`"),
            );
        }
        if let Some((port, _)) = out {
            self.m.requirements.push(Requirement {
                name: name.name.clone(),
                objective: *minimize,
                inputs: ins,
                output: port,
                weight: w,
                bound: b,
                strict: bound.as_ref().is_some_and(|(op, _)| *op == BoundOp::Lt),
                span: name.span,
            });
        }
    }

    /// Every input port of a block that takes part in the graph is driven; loads and gimbal
    /// accelerations always are; unused exogenous inputs are reported.
    pub(crate) fn check_graph(&mut self, driven: &HashMap<Port, Span>, used: &HashMap<Port, Span>) {
        let stmts = self.stmts;
        let report = |c: &mut Self, port: Port, decl: Span, what: String, hint: String| {
            if !driven.contains_key(&port) {
                c.err(
                    Diagnostic::error(
                        "E0501",
                        format!("unconnected port: {what} is never driven"),
                        decl,
                    )
                    .label("declared here")
                    .hint(hint),
                );
            }
        };
        for (i, s) in stmts.iter().enumerate() {
            let Some(name) = s.kind.name() else { continue };
            if self
                .decls
                .get(name.name.as_str())
                .is_none_or(|d| d.stmt != i)
            {
                continue;
            }
            let id = self.id(i);
            let n = &name.name;
            match &s.kind {
                StmtKind::Load { .. }
                    if self
                        .m
                        .loads
                        .get(id as usize)
                        .is_some_and(|l| !l.axes.is_empty()) =>
                {
                    report(
                        self,
                        Port::Load(LoadId(id)),
                        name.span,
                        format!("load `{n}`"),
                        format!("add `connect ... -> {n}`"),
                    )
                }
                StmtKind::Block {
                    kind: ast::BlockKind::Gimbal,
                    ..
                } => {
                    let g = GimbalId(id);
                    let hint =
                        format!("drive the actuator accelerations: `connect A -> {n}.accel`");
                    report(
                        self,
                        Port::GimbalAccel(g),
                        name.span,
                        format!("`{n}.accel`"),
                        hint,
                    );
                    if used.contains_key(&Port::GimbalEstLos(g)) {
                        for (port, p) in [
                            (Port::GimbalEstPlatform(g), "est_platform"),
                            (Port::GimbalEstAngles(g), "est_angles"),
                        ] {
                            let hint = format!("`{n}.est_los` is read: drive `{n}.{p}`");
                            report(self, port, name.span, format!("`{n}.{p}`"), hint);
                        }
                    }
                }
                StmtKind::Tf { .. } | StmtKind::TunableTf { .. } => {
                    let (inp, out) = (Port::TfIn(TfId(id)), Port::TfOut(TfId(id)));
                    if used.contains_key(&out) && !driven.contains_key(&inp) {
                        report(
                            self,
                            inp,
                            name.span,
                            format!("`{n}.in`"),
                            format!(
                                "add `connect ... -> {n}`, or use `{n}` only in other transfer functions"
                            ),
                        );
                    } else if driven.contains_key(&inp) && !used.contains_key(&out) {
                        self.err(
                            Diagnostic::warning(
                                "W0502",
                                format!("the output of `{n}` is never used"),
                                name.span,
                            )
                            .label("driven but never read"),
                        );
                    }
                }
                StmtKind::Delay { .. } => {
                    let (inp, out) = (Port::DelayIn(DelayId(id)), Port::DelayOut(DelayId(id)));
                    if used.contains_key(&out) && !driven.contains_key(&inp) {
                        report(
                            self,
                            inp,
                            name.span,
                            format!("`{n}.in`"),
                            format!("add `connect ... -> {n}`"),
                        );
                    }
                }
                StmtKind::Input { .. } if !used.contains_key(&Port::Input(InputId(id))) => {
                    self.err(
                        Diagnostic::warning(
                            "W0501",
                            format!("input `{n}` is never used"),
                            name.span,
                        )
                        .label("not read by any connect or requirement"),
                    );
                }
                _ => {}
            }
        }
    }
}

fn channels(n: usize) -> String {
    if n == 1 {
        "1 channel".to_string()
    } else {
        format!("{n} channels")
    }
}
