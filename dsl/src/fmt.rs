//! The formatter: an [`ast::File`](crate::ast::File) printed in the one canonical layout.
//!
//! One statement per line, block items indented by four spaces, single spaces around binary
//! operators, `±` for uncertainties, units right after their number. Comments are kept: a
//! comment on its own line stays before the statement or item that follows it, a comment at the
//! end of a line stays there, a comment inside a multi-line expression moves before its
//! statement. One blank line is kept where the source had one or more. Numbers keep their
//! spelling, parentheses are kept as written: formatting never changes the syntax tree.

use crate::ast::*;

/// Formats a parsed file; `src` is its text (to find blank lines).
pub fn format(file: &File, src: &str) -> String {
    let mut f = Formatter {
        src,
        comments: &file.comments,
        next: 0,
        out: String::new(),
    };
    let mut prev_end = None;
    for stmt in &file.statements {
        // a block's inner comments belong to its items
        let inner_end = if matches!(stmt.kind, StmtKind::Block { .. }) {
            stmt.span.start
        } else {
            stmt.span.end
        };
        f.leading(prev_end, stmt.span.start, inner_end, "");
        f.statement(stmt);
        f.trailing(stmt.span.end);
        prev_end = Some(f.last_end(stmt.span.end));
    }
    if f.next < f.comments.len() {
        f.leading(prev_end, usize::MAX, usize::MAX, "");
    }
    f.out
}

struct Formatter<'a> {
    src: &'a str,
    comments: &'a [Comment],
    next: usize,
    out: String,
}

impl Formatter<'_> {
    fn blank_between(&self, a: usize, b: usize) -> bool {
        let (a, b) = (a.min(self.src.len()), b.min(self.src.len()));
        if a >= b || !self.src.is_char_boundary(a) || !self.src.is_char_boundary(b) {
            return false;
        }
        let between = &self.src[a..b];
        between.lines().skip(1).any(|l| l.trim().is_empty()) && between.matches('\n').count() >= 2
    }

    /// The end of the code or trailing comment last emitted.
    fn last_end(&self, end: usize) -> usize {
        if self.next > 0 {
            end.max(self.comments[self.next - 1].span.end)
        } else {
            end
        }
    }

    /// Emits the comments before `start` (and those inside `start..end`), with blank lines.
    fn leading(&mut self, prev_end: Option<usize>, start: usize, end: usize, indent: &str) {
        let mut cursor = prev_end;
        while self.next < self.comments.len() && self.comments[self.next].span.start < end {
            let c = &self.comments[self.next];
            if let Some(p) = cursor
                && self.blank_between(p, c.span.start)
            {
                self.out.push('\n');
            }
            self.out.push_str(indent);
            self.out.push_str(&c.text);
            self.out.push('\n');
            cursor = Some(c.span.end);
            self.next += 1;
        }
        if let Some(p) = cursor
            && start != usize::MAX
            && self.blank_between(p, start)
        {
            self.out.push('\n');
        }
    }

    /// Appends a comment that follows `end` on the same line; ends the line.
    fn trailing(&mut self, end: usize) {
        if let Some(c) = self.comments.get(self.next)
            && c.span.start >= end
            && !self
                .src
                .get(end..c.span.start)
                .is_none_or(|s| s.contains('\n'))
        {
            self.out.push_str("  ");
            self.out.push_str(&c.text);
            self.next += 1;
        }
        self.out.push('\n');
    }

    fn statement(&mut self, s: &Statement) {
        let text = match &s.kind {
            StmtKind::Model { name, title } => match title {
                Some(t) => format!("model {} \"{}\"", name.name, t.value),
                None => format!("model {}", name.name),
            },
            StmtKind::Import { path } => format!("import \"{}\"", path.value),
            StmtKind::Const { name, value } => format!("const {} = {}", name.name, expr(value)),
            StmtKind::Let { name, value } => format!("let {} = {}", name.name, expr(value)),
            StmtKind::Gravity { value, .. } => format!("gravity = {}", expr(value)),
            StmtKind::Param {
                name,
                nominal,
                uncertainty,
                angle,
            } => {
                let mut t = format!("param {}", name.name);
                if let Some(n) = nominal {
                    t.push_str(&format!(" = {}", expr(n)));
                }
                if let Some(u) = uncertainty {
                    t.push(' ');
                    t.push_str(&uncertainty_text(u));
                }
                if *angle {
                    t.push_str(" as angle");
                }
                t
            }
            StmtKind::TunableScalar {
                name,
                nominal,
                range,
            } => {
                format!(
                    "tunable {} = {} {}",
                    name.name,
                    expr(nominal),
                    uncertainty_text(range)
                )
            }
            StmtKind::TunableTf {
                name,
                order,
                value,
                stable,
            } => format!(
                "tunable tf {} order {} = {}{}",
                name.name,
                order.value,
                expr(value),
                if *stable { " stable" } else { "" }
            ),
            StmtKind::Block { kind, name, items } => {
                self.out
                    .push_str(&format!("{} {} {{", kind.keyword(), name.name));
                let has_inner_comment = self
                    .comments
                    .get(self.next)
                    .is_some_and(|c| c.span.end <= s.span.end);
                if items.is_empty() && !has_inner_comment {
                    self.out.push('}');
                    return;
                }
                self.out.push('\n');
                let mut prev = None;
                for item in items {
                    self.leading(prev, item.span.start, item.span.end, "    ");
                    self.out.push_str("    ");
                    self.out.push_str(&match &item.kind {
                        ItemKind::Point { name, value } => {
                            format!("point {} = {}", name.name, expr(value))
                        }
                        ItemKind::Field { key, value } => format!("{} = {}", key.name, expr(value)),
                    });
                    self.trailing(item.span.end);
                    prev = Some(self.last_end(item.span.end));
                }
                // comments after the last item, before the closing brace
                let close = s.span.end.saturating_sub(1);
                self.leading(prev, close, close, "    ");
                self.out.push('}');
                return;
            }
            StmtKind::Input { name, width } => match width {
                Some(w) => format!("input {}[{}]", name.name, w.value),
                None => format!("input {}", name.name),
            },
            StmtKind::Load { name, value } => format!("load {} = {}", name.name, expr(value)),
            StmtKind::Output { name, value } => format!("output {} = {}", name.name, expr(value)),
            StmtKind::Signal { name, value } => format!("signal {} = {}", name.name, sig(value)),
            StmtKind::Tf { name, value } => format!("tf {} = {}", name.name, expr(value)),
            StmtKind::Delay {
                name,
                width,
                time,
                order,
            } => format!(
                "delay {}{} = {} pade {}",
                name.name,
                width
                    .as_ref()
                    .map_or(String::new(), |w| format!("[{}]", w.value)),
                expr(time),
                order.value
            ),
            StmtKind::Connect { from, to } => format!("connect {} -> {}", sig(from), to.text()),
            StmtKind::Requirement {
                name,
                minimize,
                inputs,
                output,
                weight,
                bound,
            } => {
                let inputs: Vec<String> = inputs.iter().map(Path::text).collect();
                let mut t = format!(
                    "requirement {}: {}[{}] -> {}",
                    name.name,
                    if *minimize { "minimize " } else { "" },
                    inputs.join(", "),
                    output.text()
                );
                if let Some(w) = weight {
                    t.push_str(&format!(" weighted {}", w.text()));
                }
                if let Some((op, b)) = bound {
                    t.push_str(&format!(
                        " {} {}",
                        if *op == BoundOp::Lt { "<" } else { "<=" },
                        expr(b)
                    ));
                }
                t
            }
            StmtKind::Stage { name, items } => {
                let items: Vec<String> = items
                    .iter()
                    .map(|i| {
                        let kw = if i.fix { "fix" } else { "start" };
                        match &i.value {
                            Some(v) => format!("{kw} {} = {}", i.name.name, expr(v)),
                            None => format!("{kw} {}", i.name.name),
                        }
                    })
                    .collect();
                if items.is_empty() {
                    format!("stage {}", name.name)
                } else {
                    format!("stage {}: {}", name.name, items.join(", "))
                }
            }
        };
        self.out.push_str(&text);
    }
}

fn uncertainty_text(u: &Uncertainty) -> String {
    match u {
        Uncertainty::Percent { percent, .. } => format!("± {}%", percent.text),
        Uncertainty::PlusMinus { delta, .. } => format!("± {}", expr(delta)),
        Uncertainty::Range {
            lower, upper, unit, ..
        } => match unit {
            Some(u) => format!("in [{}, {}] {}", expr(lower), expr(upper), unit_text(u)),
            None => format!("in [{}, {}]", expr(lower), expr(upper)),
        },
    }
}

/// A unit in canonical spelling: `N*m*s/rad`.
pub fn unit_text(u: &Unit) -> String {
    let mut t = String::new();
    for (i, f) in u.factors.iter().enumerate() {
        if i > 0 {
            t.push(if f.divide { '/' } else { '*' });
        }
        t.push_str(&f.name);
        if f.power != 1 {
            t.push_str(&format!("^{}", f.power));
        }
    }
    t
}

/// An expression in canonical spelling.
pub fn expr(e: &Expr) -> String {
    match &e.kind {
        ExprKind::Number(n) => n.text.clone(),
        ExprKind::Path(p) => p.text(),
        ExprKind::Call { func, args } => {
            format!(
                "{}({})",
                func.name,
                args.iter().map(expr).collect::<Vec<_>>().join(", ")
            )
        }
        ExprKind::Matrix(rows) => {
            let rows: Vec<String> = rows
                .iter()
                .map(|r| r.iter().map(expr).collect::<Vec<_>>().join(", "))
                .collect();
            format!("[{}]", rows.join("; "))
        }
        ExprKind::Paren(inner) => format!("({})", expr(inner)),
        ExprKind::WithUnit(inner, u) => format!("{} {}", expr(inner), unit_text(u)),
        ExprKind::Neg(inner) => format!("-{}", expr(inner)),
        ExprKind::Binary(op, a, b) => {
            let op = match op {
                BinOp::Add => " + ",
                BinOp::Sub => " - ",
                BinOp::Mul => " * ",
                BinOp::Div => " / ",
                BinOp::Juxt => " ",
            };
            format!("{}{op}{}", expr(a), expr(b))
        }
        // `(2 m)^2` is written `2 m ^2`: without the space, `m^2` would be the unit
        ExprKind::Pow(a, b) if matches!(a.kind, ExprKind::WithUnit(..)) => {
            format!("{} ^{}", expr(a), expr(b))
        }
        ExprKind::Pow(a, b) => format!("{}^{}", expr(a), expr(b)),
    }
}

/// A signal expression in canonical spelling.
pub fn sig(e: &SigExpr) -> String {
    let mut t = String::new();
    for (i, term) in e.terms.iter().enumerate() {
        match (i, term.sign) {
            (0, None) => {}
            (0, Some(Sign::Plus)) => t.push('+'),
            (0, Some(Sign::Minus)) => t.push('-'),
            (_, Some(Sign::Minus)) => t.push_str(" - "),
            (_, _) => t.push_str(" + "),
        }
        match &term.kind {
            SigTermKind::Ref { path, index } => {
                t.push_str(&path.text());
                match index {
                    Some((a, Some(b))) => t.push_str(&format!("[{}:{}]", a.value, b.value)),
                    Some((a, None)) => t.push_str(&format!("[{}]", a.value)),
                    None => {}
                }
            }
            SigTermKind::Concat(parts) => {
                t.push_str(&format!(
                    "[{}]",
                    parts.iter().map(sig).collect::<Vec<_>>().join(", ")
                ));
            }
        }
    }
    t
}

/// Parses and formats `src`; syntax errors come back instead (nothing is formatted then).
pub fn format_source(src: &str) -> Result<String, Vec<crate::diagnostic::Diagnostic>> {
    let (file, diagnostics) = crate::parser::parse(0, src);
    if diagnostics.iter().any(|d| d.is_error()) {
        return Err(diagnostics);
    }
    Ok(format(&file, src))
}
