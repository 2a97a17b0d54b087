//! The stable, diffable text dump of a [`Module`] ([`Module::dump`], used by the golden tests)
//! and the text forms of its values, expressions, attachments, ports and signals.

use std::collections::HashMap;
use std::fmt::Write as _;

use super::{Attach, Axis, Expr, ExprId, Module, ParamKind, Port, SigExpr, SigSource, Value};

impl Module {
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
        for st in &self.stages {
            let items: Vec<String> = st
                .items
                .iter()
                .map(|i| {
                    let kw = if i.fixed { "fix" } else { "start" };
                    match (i.value, &i.transfer) {
                        (Some(v), _) => format!("{kw} {} = {v:?}", i.tunable),
                        (None, Some((num, den))) => {
                            format!("{kw} {} = tf({num:?}, {den:?})", i.tunable)
                        }
                        (None, None) => format!("{kw} {}", i.tunable),
                    }
                })
                .collect();
            let _ = writeln!(o, "stage {}: [{}]", st.name, items.join(", "));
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
