//! The syntax tree of one `.chain` file, as written: every node carries the byte [`Span`] of its
//! text. Nothing is resolved here; [`crate::check`] turns a set of files into the checked IR.

use std::fmt;

/// Index of a source file in a [`crate::source::SourceMap`].
pub type FileId = usize;

/// A byte range `start..end` in file `file`.
#[derive(Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct Span {
    pub file: FileId,
    pub start: usize,
    pub end: usize,
}

impl Span {
    pub fn new(file: FileId, start: usize, end: usize) -> Self {
        Span { file, start, end }
    }
    /// The smallest span covering `self` and `other` (same file).
    pub fn to(self, other: Span) -> Span {
        Span {
            file: self.file,
            start: self.start.min(other.start),
            end: self.end.max(other.end),
        }
    }
}

impl fmt::Debug for Span {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Span({}..{}@{})", self.start, self.end, self.file)
    }
}

/// A name as written, with its span.
#[derive(Clone, Debug, PartialEq)]
pub struct Ident {
    pub name: String,
    pub span: Span,
}

/// A parsed file: its statements in order and its comments (kept for the formatter).
#[derive(Clone, Debug, PartialEq)]
pub struct File {
    pub statements: Vec<Statement>,
    pub comments: Vec<Comment>,
}

/// A `// ...` comment; `text` includes the slashes.
#[derive(Clone, Debug, PartialEq)]
pub struct Comment {
    pub text: String,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Statement {
    pub kind: StmtKind,
    pub span: Span,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BlockKind {
    Body,
    Bifilar,
    Joint,
    Gimbal,
}

impl BlockKind {
    pub fn keyword(self) -> &'static str {
        match self {
            BlockKind::Body => "body",
            BlockKind::Bifilar => "bifilar",
            BlockKind::Joint => "joint",
            BlockKind::Gimbal => "gimbal",
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub enum StmtKind {
    /// `model NAME "title"`
    Model { name: Ident, title: Option<StrLit> },
    /// `import "relative/path.chain"`
    Import { path: StrLit },
    /// `const NAME = EXPR`: a constant (may not depend on parameters).
    Const { name: Ident, value: Expr },
    /// `let NAME = EXPR`: a derived quantity, kept symbolic.
    Let { name: Ident, value: Expr },
    /// `param NAME [= EXPR] [± P% | ± EXPR | in [LO, HI] UNIT] [as angle]`
    Param {
        name: Ident,
        nominal: Option<Expr>,
        uncertainty: Option<Uncertainty>,
        angle: bool,
    },
    /// `tunable NAME = EXPR in [LO, HI] UNIT`
    TunableScalar {
        name: Ident,
        nominal: Expr,
        range: Uncertainty,
    },
    /// `tunable tf NAME order N = TF [stable]`
    TunableTf {
        name: Ident,
        order: Integer,
        value: Expr,
        stable: bool,
    },
    /// `gravity = EXPR`: the gravitational acceleration (m/s², positive), downwards along −z of
    /// R0. `keyword` is the span of the word `gravity`.
    Gravity { keyword: Span, value: Expr },
    /// `body|bifilar|joint|gimbal NAME { ITEM* }`
    Block {
        kind: BlockKind,
        name: Ident,
        items: Vec<Item>,
    },
    /// `input NAME [N]`: an exogenous signal of width N (default 1).
    Input { name: Ident, width: Option<Integer> },
    /// `load NAME = force(body.point, [x, y])` and the like: a mechanical input port.
    Load { name: Ident, value: Expr },
    /// `output NAME = angle(body)` and the like: a mechanical measurement.
    Output { name: Ident, value: Expr },
    /// `signal NAME = SIGNAL_EXPR`: a named summing junction.
    Signal { name: Ident, value: SigExpr },
    /// `tf NAME = TF`
    Tf { name: Ident, value: Expr },
    /// `delay NAME [N] = EXPR pade K`
    Delay {
        name: Ident,
        width: Option<Integer>,
        time: Expr,
        order: Integer,
    },
    /// `connect SIGNAL_EXPR -> PORT`
    Connect { from: SigExpr, to: Path },
    /// `requirement NAME: [minimize] [IN, ...] -> OUT [weighted W] [<= BOUND]`
    Requirement {
        name: Ident,
        minimize: bool,
        inputs: Vec<Path>,
        output: Path,
        weight: Option<Path>,
        bound: Option<(BoundOp, Expr)>,
    },
    /// `stage NAME [: (fix|start) TUNABLE [= EXPR], ...]`: one step of the tuning procedure.
    Stage { name: Ident, items: Vec<StageItem> },
}

/// `fix NAME [= EXPR]` (held during the stage, at EXPR if given) or `start NAME = EXPR`
/// (the stage starts from EXPR) in a `stage` statement.
#[derive(Clone, Debug, PartialEq)]
pub struct StageItem {
    pub fix: bool,
    pub name: Ident,
    pub value: Option<Expr>,
    pub span: Span,
}

impl StmtKind {
    /// The declared name, for the statements that declare one.
    pub fn name(&self) -> Option<&Ident> {
        match self {
            StmtKind::Model { .. }
            | StmtKind::Import { .. }
            | StmtKind::Gravity { .. }
            | StmtKind::Connect { .. } => None,
            StmtKind::Const { name, .. }
            | StmtKind::Let { name, .. }
            | StmtKind::Param { name, .. }
            | StmtKind::TunableScalar { name, .. }
            | StmtKind::TunableTf { name, .. }
            | StmtKind::Block { name, .. }
            | StmtKind::Input { name, .. }
            | StmtKind::Load { name, .. }
            | StmtKind::Output { name, .. }
            | StmtKind::Signal { name, .. }
            | StmtKind::Tf { name, .. }
            | StmtKind::Delay { name, .. }
            | StmtKind::Requirement { name, .. }
            | StmtKind::Stage { name, .. } => Some(name),
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BoundOp {
    Le,
    Lt,
}

#[derive(Clone, Debug, PartialEq)]
pub struct StrLit {
    pub value: String,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Integer {
    pub value: u32,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum Uncertainty {
    /// `± 5%`: `percent` is the written number (5).
    Percent { percent: Number, span: Span },
    /// `± 0.1 m`
    PlusMinus { delta: Expr, span: Span },
    /// `in [LO, HI] UNIT`: the unit applies to both bounds.
    Range {
        lower: Expr,
        upper: Expr,
        unit: Option<Unit>,
        span: Span,
    },
}

impl Uncertainty {
    pub fn span(&self) -> Span {
        match self {
            Uncertainty::Percent { span, .. }
            | Uncertainty::PlusMinus { span, .. }
            | Uncertainty::Range { span, .. } => *span,
        }
    }
}

/// A line inside a block: `point NAME = EXPR` or `KEY = EXPR`.
#[derive(Clone, Debug, PartialEq)]
pub struct Item {
    pub kind: ItemKind,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum ItemKind {
    Point { name: Ident, value: Expr },
    Field { key: Ident, value: Expr },
}

/// A number as written (the text is kept so that formatting never changes it).
#[derive(Clone, Debug, PartialEq)]
pub struct Number {
    pub text: String,
    pub value: f64,
    pub span: Span,
}

/// A dotted name: `gondola`, `balloon.P1`, `C1.out`.
#[derive(Clone, Debug, PartialEq)]
pub struct Path {
    pub segments: Vec<Ident>,
    pub span: Span,
}

impl Path {
    pub fn text(&self) -> String {
        self.segments
            .iter()
            .map(|s| s.name.as_str())
            .collect::<Vec<_>>()
            .join(".")
    }
}

/// A unit as written: `N*m*s/rad` is `[N^1, *m^1, *s^1, /rad^1]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Unit {
    pub factors: Vec<UnitFactor>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct UnitFactor {
    pub name: String,
    pub power: i32,
    /// Written after a `/`.
    pub divide: bool,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum BinOp {
    Add,
    Sub,
    Mul,
    Div,
    /// Multiplication by juxtaposition, in transfer functions: `3043 s^2`.
    Juxt,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Expr {
    pub kind: ExprKind,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum ExprKind {
    Number(Number),
    Path(Path),
    Call {
        func: Ident,
        args: Vec<Expr>,
    },
    /// `[a, b, c]` (one row) or `[a, b; c, d]`.
    Matrix(Vec<Vec<Expr>>),
    Paren(Box<Expr>),
    /// `EXPR UNIT`: the unit applies to the numbers written in EXPR.
    WithUnit(Box<Expr>, Unit),
    Neg(Box<Expr>),
    Binary(BinOp, Box<Expr>, Box<Expr>),
    Pow(Box<Expr>, Box<Expr>),
}

/// A signal expression: signed terms summed.
#[derive(Clone, Debug, PartialEq)]
pub struct SigExpr {
    pub terms: Vec<SigTerm>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct SigTerm {
    /// `None` for a first term written without a sign.
    pub sign: Option<Sign>,
    pub kind: SigTermKind,
    pub span: Span,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sign {
    Plus,
    Minus,
}

#[derive(Clone, Debug, PartialEq)]
pub enum SigTermKind {
    /// `port` or `port[i]` or `port[i:j]` (1-based, inclusive).
    Ref {
        path: Path,
        index: Option<(Integer, Option<Integer>)>,
    },
    /// `[a, b]`: stacks signals.
    Concat(Vec<SigExpr>),
}
