//! The checker: parsed files → [`Module`]. It resolves names across the root file and its
//! imports, converts values to SI with their dimensions, checks ranges, signs, kinds and the
//! signal graph, and reports every problem it finds as a [`Diagnostic`].
//!
//! Stages: `load` (files and imports), declaration collection (duplicates), then on-demand
//! resolution of every declaration with cycle detection (`values` for numbers and
//! parameters, `mechanics` for bodies, joints and gimbals, `transfer` for transfer
//! functions and delays, `signals` for ports, connections and requirements).

pub mod interval;
mod load;
mod mechanics;
mod signals;
mod stages;
mod transfer;
mod values;

use std::collections::HashMap;
use std::path::Path;

use crate::ast::{Ident, Span, Statement, StmtKind};
use crate::diagnostic::Diagnostic;
use crate::ir::{self, Module};
use crate::source::{Loader, SourceMap};

/// What a check produces: the sources (for rendering), the module when there are no errors,
/// and every diagnostic (errors and warnings).
pub struct CheckOutput {
    pub sources: SourceMap,
    pub module: Option<Module>,
    pub diagnostics: Vec<Diagnostic>,
}

impl CheckOutput {
    pub fn has_errors(&self) -> bool {
        self.diagnostics.iter().any(|d| d.is_error())
    }
    pub fn render(&self) -> String {
        crate::diagnostic::render(&self.sources, &self.diagnostics)
    }
}

/// Checks the file at `root` and everything it imports.
pub fn check_file(root: &Path, loader: &dyn Loader) -> Result<CheckOutput, String> {
    let text = loader
        .load(root)
        .map_err(|e| format!("cannot read {}: {e}", root.display()))?;
    Ok(check_source(root, text, loader))
}

/// Checks `text` as the file `root`; imports are read through `loader`.
pub fn check_source(root: &Path, text: String, loader: &dyn Loader) -> CheckOutput {
    let mut sources = SourceMap::default();
    let mut diagnostics = Vec::new();
    let statements = load::load_all(root, text, loader, &mut sources, &mut diagnostics);
    let syntax_errors = diagnostics.iter().any(|d: &Diagnostic| d.is_error());
    let mut checker = Checker::new(&statements);
    checker.incomplete = syntax_errors;
    checker.run();
    diagnostics.extend(checker.diags);
    diagnostics.sort_by_key(|d| (d.span.file, d.span.start, d.code));
    diagnostics.dedup();
    let errors = syntax_errors || diagnostics.iter().any(|d| d.is_error());
    let module = if errors { None } else { Some(checker.m) };
    CheckOutput {
        sources,
        module,
        diagnostics,
    }
}

/// What a name declares.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Kind {
    Const,
    Let,
    Param,
    Tunable,
    TunableTf,
    Tf,
    Delay,
    Body,
    Bifilar,
    Joint,
    Gimbal,
    Input,
    Load,
    Output,
    Signal,
    Requirement,
    Stage,
}

impl Kind {
    pub(crate) fn describe(self) -> &'static str {
        match self {
            Kind::Const => "constant",
            Kind::Let => "derived quantity",
            Kind::Param => "parameter",
            Kind::Tunable => "tunable parameter",
            Kind::TunableTf => "tunable transfer function",
            Kind::Tf => "transfer function",
            Kind::Delay => "delay",
            Kind::Body => "body",
            Kind::Bifilar => "bi-filar suspension",
            Kind::Joint => "joint",
            Kind::Gimbal => "gimbal",
            Kind::Input => "input",
            Kind::Load => "load",
            Kind::Output => "output",
            Kind::Signal => "signal",
            Kind::Requirement => "requirement",
            Kind::Stage => "tuning stage",
        }
    }
    /// "a body", "an input".
    pub(crate) fn with_article(self) -> String {
        let d = self.describe();
        let article = if d.starts_with(['a', 'e', 'i', 'o', 'u']) {
            "an"
        } else {
            "a"
        };
        format!("{article} {d}")
    }
    pub(crate) fn is_numeric(self) -> bool {
        matches!(self, Kind::Const | Kind::Let | Kind::Param | Kind::Tunable)
    }
}

fn kind_of(s: &StmtKind) -> Option<Kind> {
    use crate::ast::BlockKind;
    Some(match s {
        StmtKind::Model { .. }
        | StmtKind::Import { .. }
        | StmtKind::Gravity { .. }
        | StmtKind::Connect { .. } => return None,
        StmtKind::Const { .. } => Kind::Const,
        StmtKind::Let { .. } => Kind::Let,
        StmtKind::Param { .. } => Kind::Param,
        StmtKind::TunableScalar { .. } => Kind::Tunable,
        StmtKind::TunableTf { .. } => Kind::TunableTf,
        StmtKind::Tf { .. } => Kind::Tf,
        StmtKind::Delay { .. } => Kind::Delay,
        StmtKind::Block {
            kind: BlockKind::Body,
            ..
        } => Kind::Body,
        StmtKind::Block {
            kind: BlockKind::Bifilar,
            ..
        } => Kind::Bifilar,
        StmtKind::Block {
            kind: BlockKind::Joint,
            ..
        } => Kind::Joint,
        StmtKind::Block {
            kind: BlockKind::Gimbal,
            ..
        } => Kind::Gimbal,
        StmtKind::Input { .. } => Kind::Input,
        StmtKind::Load { .. } => Kind::Load,
        StmtKind::Output { .. } => Kind::Output,
        StmtKind::Signal { .. } => Kind::Signal,
        StmtKind::Requirement { .. } => Kind::Requirement,
        StmtKind::Stage { .. } => Kind::Stage,
    })
}

/// Resolution state of one declaration.
#[derive(Clone, Debug)]
pub(crate) enum State<T> {
    InProgress,
    Done(Option<T>),
}

pub(crate) struct Decl {
    pub kind: Kind,
    pub stmt: usize,
    pub name: Ident,
}

pub(crate) struct Checker<'a> {
    pub stmts: &'a [Statement],
    pub decls: HashMap<&'a str, Decl>,
    pub m: Module,
    pub diags: Vec<Diagnostic>,
    /// Numeric declarations (const, let, param, tunable) → their value.
    pub values: HashMap<usize, State<values::Lowered>>,
    /// The typed id of every declaration, by statement index.
    pub ids: HashMap<usize, u32>,
    /// Transfer functions and delays being resolved (cycle detection) or done.
    pub tf_state: HashMap<usize, State<()>>,
    pub signal_state: HashMap<usize, State<usize>>,
    /// Ports read by `signal` definitions.
    pub signal_reads: HashMap<ir::Port, Span>,
    /// The declaration chain being resolved, for cycle messages.
    pub stack: Vec<usize>,
    /// A file failed to parse or load: statements may be missing, so the checks that a model
    /// has something (`gravity`, a root body) are skipped.
    pub incomplete: bool,
    /// Where the model is named (`model NAME`).
    pub model_span: Option<Span>,
    /// The bodies with `forward` or `fixed` dynamics, in declaration order.
    pub roots: Vec<mechanics::Root>,
    /// A body has an unknown `dynamics` (already reported; it might have been meant as the root).
    pub dynamics_error: bool,
}

impl<'a> Checker<'a> {
    fn new(stmts: &'a [Statement]) -> Self {
        Checker {
            stmts,
            decls: HashMap::new(),
            m: Module::default(),
            diags: Vec::new(),
            values: HashMap::new(),
            ids: HashMap::new(),
            tf_state: HashMap::new(),
            signal_state: HashMap::new(),
            signal_reads: HashMap::new(),
            stack: Vec::new(),
            incomplete: false,
            model_span: None,
            roots: Vec::new(),
            dynamics_error: false,
        }
    }

    pub(crate) fn err(&mut self, d: Diagnostic) {
        self.diags.push(d);
    }

    fn run(&mut self) {
        self.collect();
        self.allocate();
        for i in 0..self.stmts.len() {
            let stmts = self.stmts;
            match &stmts[i].kind {
                StmtKind::Const { .. }
                | StmtKind::Let { .. }
                | StmtKind::Param { .. }
                | StmtKind::TunableScalar { .. }
                    if self.is_decl(i) =>
                {
                    self.resolve_value(i);
                }
                StmtKind::Tf { .. } | StmtKind::TunableTf { .. } | StmtKind::Delay { .. } => {
                    self.resolve_tf(i)
                }
                _ => {}
            }
        }
        self.check_gravity();
        for i in 0..self.stmts.len() {
            if let StmtKind::Block { .. } = &self.stmts[i].kind {
                self.check_block(i);
            }
        }
        self.check_gravity_present_and_root();
        for i in 0..self.stmts.len() {
            if let StmtKind::Load { .. } | StmtKind::Output { .. } = &self.stmts[i].kind {
                self.check_load_output(i);
            }
        }
        for i in 0..self.stmts.len() {
            if let StmtKind::Signal { .. } = &self.stmts[i].kind {
                self.resolve_signal(i);
            }
        }
        let mut driven = HashMap::new();
        let mut used = HashMap::new();
        for i in 0..self.stmts.len() {
            if let StmtKind::Connect { .. } = &self.stmts[i].kind {
                self.check_connect(i, &mut driven, &mut used);
            }
        }
        for i in 0..self.stmts.len() {
            if let StmtKind::Requirement { .. } = &self.stmts[i].kind {
                self.check_requirement(i, &mut used);
            }
        }
        for i in 0..self.stmts.len() {
            if let StmtKind::Stage { .. } = &self.stmts[i].kind {
                self.check_stage(i);
            }
        }
        for (port, span) in std::mem::take(&mut self.signal_reads) {
            used.entry(port).or_insert(span);
        }
        self.check_graph(&driven, &used);
        self.m.lets.sort_by_key(|l| (l.span.file, l.span.start));
        self.m.consts.sort_by_key(|l| (l.span.file, l.span.start));
    }

    /// Declarations: one per name; a second one is an error pointing at the first.
    fn collect(&mut self) {
        let stmts = self.stmts;
        let mut model: Option<Span> = None;
        for (i, s) in stmts.iter().enumerate() {
            if let StmtKind::Model { name, title } = &s.kind {
                if let Some(first) = model {
                    self.err(
                        Diagnostic::error("E0102", "a second `model` statement", name.span)
                            .label("second model name")
                            .with(first, "the model is named here"),
                    );
                } else {
                    model = Some(name.span);
                    self.model_span = Some(name.span);
                    self.m.name = Some(name.name.clone());
                    self.m.title = title.as_ref().map(|t| t.value.clone());
                }
                continue;
            }
            let (Some(kind), Some(name)) = (kind_of(&s.kind), s.kind.name()) else {
                continue;
            };
            if let Some(first) = self.decls.get(name.name.as_str()) {
                let d = Diagnostic::error(
                    "E0102",
                    format!("`{}` is defined twice", name.name),
                    name.span,
                )
                .label("defined again here")
                .with(first.name.span, "first defined here")
                .hint("rename one of them; names are global across imported files");
                self.err(d);
                continue;
            }
            if name.name == "s" {
                self.err(
                    Diagnostic::error(
                        "E0102",
                        "`s` is reserved for the Laplace variable",
                        name.span,
                    )
                    .label("reserved name"),
                );
                continue;
            }
            self.decls.insert(
                name.name.as_str(),
                Decl {
                    kind,
                    stmt: i,
                    name: name.clone(),
                },
            );
        }
    }

    /// Gives every declaration its typed id, in declaration order, so the IR order is stable.
    fn allocate(&mut self) {
        let stmts = self.stmts;
        let mut counts: HashMap<&'static str, u32> = HashMap::new();
        for (i, s) in stmts.iter().enumerate() {
            let Some(name) = s.kind.name() else { continue };
            let Some(decl) = self.decls.get(name.name.as_str()) else {
                continue;
            };
            if decl.stmt != i {
                continue;
            }
            let table = match decl.kind {
                Kind::Param | Kind::Tunable => "param",
                Kind::Tf | Kind::TunableTf => "tf",
                Kind::Delay => "delay",
                Kind::Body => "body",
                Kind::Bifilar => "bifilar",
                Kind::Joint => "joint",
                Kind::Gimbal => "gimbal",
                Kind::Input => "input",
                Kind::Load => "load",
                Kind::Output => "output",
                Kind::Signal => "signal",
                Kind::Const | Kind::Let | Kind::Requirement | Kind::Stage => continue,
            };
            let n = counts.entry(table).or_insert(0);
            self.ids.insert(i, *n);
            *n += 1;
            let span = name.span;
            let name = name.name.clone();
            use crate::units::Dim;
            match table {
                "param" => self.m.params.push(ir::Param {
                    name,
                    dim: Dim::NONE,
                    kind: ir::ParamKind::Fixed,
                    nominal: 0.0,
                    lower: 0.0,
                    upper: 0.0,
                    span,
                }),
                "tf" => {
                    let zero = self.m.exprs.literal(0.0);
                    self.m.tfs.push(ir::Tf {
                        name,
                        value: zero,
                        rows: 1,
                        cols: 1,
                        tunable: None,
                        span,
                    });
                }
                "delay" => {
                    let zero = self.m.exprs.literal(0.0);
                    self.m.delays.push(ir::Delay {
                        name,
                        time: ir::Value::scalar(Dim::TIME, zero),
                        order: 1,
                        width: 1,
                        span,
                    });
                }
                "input" => {
                    let width = match &s.kind {
                        StmtKind::Input { width: Some(w), .. } if (1..=1000).contains(&w.value) => {
                            w.value as usize
                        }
                        StmtKind::Input { width: Some(w), .. } => {
                            self.err(
                                Diagnostic::error("E0202", "a width is between 1 and 1000", w.span)
                                    .label("bad width"),
                            );
                            1
                        }
                        _ => 1,
                    };
                    self.m.inputs.push(ir::Input { name, width, span })
                }
                "signal" => self.m.signals.push(ir::Signal {
                    name,
                    value: ir::SigExpr {
                        terms: Vec::new(),
                        width: 1,
                    },
                    span,
                }),
                // bodies, bi-filars, joints, gimbals, loads and outputs are pushed in order by
                // their checks, which run in declaration order; a failed one pushes a placeholder.
                _ => {}
            }
        }
    }

    /// Looks a name up; reports it undefined (with a near-miss hint) when absent.
    pub(crate) fn lookup(&mut self, id: &Ident) -> Option<(Kind, usize)> {
        if let Some(d) = self.decls.get(id.name.as_str()) {
            return Some((d.kind, d.stmt));
        }
        let mut d = Diagnostic::error("E0101", format!("`{}` is not defined", id.name), id.span)
            .label("not defined");
        if let Some(near) = self.near_miss(&id.name) {
            d = d.hint(format!("did you mean `{near}`?"));
        }
        self.err(d);
        None
    }

    fn near_miss(&self, name: &str) -> Option<String> {
        let mut best: Option<(usize, &str)> = None;
        for k in self.decls.keys() {
            let dist = edit_distance(name, k);
            if dist <= 2.max(name.len() / 4)
                && best.is_none_or(|(b, bk)| dist < b || (dist == b && *k < bk))
            {
                best = Some((dist, k));
            }
        }
        best.map(|(_, k)| k.to_string())
    }

    /// Reports a name of the wrong kind.
    pub(crate) fn wrong_kind(&mut self, id: &Ident, found: Kind, stmt: usize, expected: &str) {
        let decl_span = self.stmts[stmt]
            .kind
            .name()
            .map_or(self.stmts[stmt].span, |n| n.span);
        let d = Diagnostic::error(
            "E0103",
            format!(
                "expected {expected}, found {} `{}`",
                found.describe(),
                id.name
            ),
            id.span,
        )
        .label(format!("this is {}", found.with_article()))
        .with(decl_span, format!("`{}` is defined here", id.name));
        self.err(d);
    }

    /// Whether statement `stmt` is the (first) declaration of its name.
    pub(crate) fn is_decl(&self, stmt: usize) -> bool {
        self.stmts[stmt]
            .kind
            .name()
            .and_then(|n| self.decls.get(n.name.as_str()))
            .is_some_and(|d| d.stmt == stmt)
    }

    pub(crate) fn id(&self, stmt: usize) -> u32 {
        self.ids.get(&stmt).copied().unwrap_or(0)
    }

    /// Refuses to follow a chain of definitions deeper than 200 (the checker recurses along it).
    pub(crate) fn too_deep(&mut self, stmt: usize) -> bool {
        if self.stack.len() < 200 {
            return false;
        }
        let at = self.stmts[stmt]
            .kind
            .name()
            .map_or(self.stmts[stmt].span, |n| n.span);
        self.err(
            Diagnostic::error(
                "E0004",
                "definitions depend on each other more than 200 deep",
                at,
            )
            .label("this definition is 200 references away from the first")
            .hint("define the quantities in fewer steps"),
        );
        true
    }

    /// Reports a definition cycle that closes at `stmt`.
    pub(crate) fn cycle(&mut self, stmt: usize, at: Span) {
        let start = self.stack.iter().position(|&s| s == stmt).unwrap_or(0);
        let mut chain: Vec<String> = self.stack[start..]
            .iter()
            .filter_map(|&s| self.stmts[s].kind.name().map(|n| n.name.clone()))
            .collect();
        if let Some(n) = self.stmts[stmt].kind.name() {
            chain.push(n.name.clone());
        }
        let first = self.stmts[stmt].kind.name().map_or(at, |n| n.span);
        self.err(
            Diagnostic::error(
                "E0104",
                format!("cyclic definition: {}", chain.join(" -> ")),
                at,
            )
            .label("refers back to a definition in progress")
            .with(first, "the cycle starts here")
            .hint("a value cannot depend on itself; break the cycle"),
        );
    }
}

fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut cur = vec![i + 1];
        for (j, cb) in b.iter().enumerate() {
            let sub = prev[j] + usize::from(ca != *cb);
            cur.push(sub.min(prev[j + 1] + 1).min(cur[j] + 1));
        }
        prev = cur;
    }
    prev[b.len()]
}
