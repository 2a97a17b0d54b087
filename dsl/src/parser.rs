//! Source text → [`crate::ast::File`], with statement-level error recovery: every statement is parsed
//! with the pest rule `stmt`; on a syntax error the diagnostic is recorded and parsing resumes at
//! the next line that starts with a statement keyword, so one run reports every syntax error.
//!
//! This file owns the entry point, the recovery, the syntax-error diagnostics and the tokens
//! (names, numbers, strings); statements are built in `parser/statement.rs`, expressions
//! (values, transfer functions, signals) and units in `parser/expr.rs`.

mod expr;
mod statement;

use pest::Parser as _;
use pest::error::{ErrorVariant, InputLocation};
use pest::iterators::Pair;
use pest_derive::Parser;

use crate::ast::*;
use crate::diagnostic::Diagnostic;

#[derive(Parser)]
#[grammar = "chain.pest"]
struct ChainParser;

/// Deepest bracket nesting accepted; deeper input is rejected before pest recurses into it.
const MAX_NESTING: usize = 48;
/// Deepest expression tree accepted (long chains of operators).
const MAX_EXPR_DEPTH: usize = 200;

/// The statement keywords, as they start a line (used for recovery and by the docs).
pub const STATEMENT_KEYWORDS: &[&str] = &[
    "model",
    "import",
    "const",
    "let",
    "param",
    "tunable",
    "gravity",
    "body",
    "bifilar",
    "joint",
    "gimbal",
    "input",
    "load",
    "output",
    "signal",
    "tf",
    "delay",
    "connect",
    "requirement",
];

/// The words the grammar reserves (`keyword` in chain.pest): they cannot be names.
fn is_keyword(word: &str) -> bool {
    STATEMENT_KEYWORDS.contains(&word)
        || matches!(
            word,
            "in" | "as" | "pade" | "order" | "stable" | "minimize" | "weighted" | "point"
        )
}

/// Parses one file. Never panics; syntax errors come back as diagnostics next to the statements
/// that did parse.
pub fn parse(file: FileId, src: &str) -> (File, Vec<Diagnostic>) {
    let comments = scan_comments(file, src);
    let mut diagnostics = Vec::new();
    let mut statements = Vec::new();
    if let Some(at) = too_deep(src) {
        let d = Diagnostic::error(
            "E0002",
            "brackets nested too deeply",
            Span::new(file, at, at + 1),
        )
        .label(format!("more than {MAX_NESTING} levels of brackets"))
        .hint("name the inner expressions with `let`");
        return (
            File {
                statements,
                comments,
            },
            vec![d],
        );
    }
    pest::set_error_detail(true);
    let mut pos = skip_trivia(src, 0);
    while pos < src.len() {
        match ChainParser::parse(Rule::stmt, &src[pos..]) {
            Ok(mut pairs) => {
                let Some(pair) = pairs.next() else { break };
                let end = pos + pair.as_span().end();
                let mut b = Builder {
                    src,
                    file,
                    base: pos,
                    depth_error: None,
                };
                let stmt = b.statement(pair);
                match b.depth_error {
                    Some(at) => diagnostics.push(
                        Diagnostic::error(
                            "E0003",
                            "expression nested too deeply",
                            Span::new(file, at, at + 1),
                        )
                        .label(format!("more than {MAX_EXPR_DEPTH} operators deep"))
                        .hint("split the expression with `let`"),
                    ),
                    None => statements.push(stmt),
                }
                pos = skip_trivia(src, end.max(pos + 1));
            }
            Err(e) => {
                let at = pos
                    + match e.location {
                        InputLocation::Pos(p) => p,
                        InputLocation::Span((s, _)) => s,
                    };
                let positives = match &e.variant {
                    ErrorVariant::ParsingError { positives, .. } => positives.clone(),
                    ErrorVariant::CustomError { .. } => Vec::new(),
                };
                // punctuation pest expected at the furthest position: `)`, `}`, `=`, ...
                let tokens: Vec<String> = e
                    .parse_attempts()
                    .map(|a| a.expected_tokens())
                    .unwrap_or_default()
                    .into_iter()
                    .map(|t| t.to_string())
                    .filter(|t| is_punctuation(t))
                    .map(|t| format!("`{t}`"))
                    .collect();
                diagnostics.push(syntax_error(file, src, at, &positives, &tokens));
                match next_statement_line(src, pos) {
                    Some(next) => pos = next,
                    None => break,
                }
            }
        }
    }
    (
        File {
            statements,
            comments,
        },
        diagnostics,
    )
}

/// Tokens worth naming in "expected ...": brackets and separators, not operators or whitespace.
fn is_punctuation(token: &str) -> bool {
    matches!(
        token,
        ")" | "]" | "}" | "{" | "(" | "[" | "=" | "," | ":" | "->" | "\"" | "%"
    )
}

fn syntax_error(
    file: FileId,
    src: &str,
    at: usize,
    positives: &[Rule],
    tokens: &[String],
) -> Diagnostic {
    let mut expected: Vec<&str> = positives.iter().filter_map(|r| describe(*r)).collect();
    let expression = expected
        .iter()
        .any(|e| *e == "an expression" || *e == "a transfer function" || *e == "a signal");
    expected.extend(
        tokens
            .iter()
            .map(String::as_str)
            .filter(|t| !(expression && (*t == "`(`" || *t == "`[`"))),
    );
    expected.sort_unstable();
    expected.dedup();
    let at = at.min(src.len());
    let rest = &src[at..];
    let token_len = match rest.chars().next() {
        None => 0,
        Some(c) if c.is_alphanumeric() || c == '_' => rest
            .find(|c: char| !(c.is_alphanumeric() || c == '_'))
            .unwrap_or(rest.len()),
        Some(c) => c.len_utf8(),
    };
    let found = if token_len == 0 {
        "end of file".to_string()
    } else {
        format!("`{}`", &rest[..token_len])
    };
    let expected_text = match expected.len() {
        0 => "unexpected input".to_string(),
        1 => format!("expected {}", expected[0]),
        n => format!(
            "expected {} or {}",
            expected[..n - 1].join(", "),
            expected[n - 1]
        ),
    };
    let span = Span::new(file, at, at + token_len);
    let mut d = Diagnostic::error(
        "E0001",
        format!("syntax error: {expected_text}, found {found}"),
        span,
    )
    .label(expected_text);
    if found == "`+`" && src[at..].starts_with("+-") {
        d = d.hint("`+-` is the ± of an uncertainty; write `+ -x` for a sum");
    } else if token_len > 0 && is_keyword(&rest[..token_len]) {
        let line_start = src[..at].rfind('\n').map_or(0, |i| i + 1);
        if src[line_start..at].trim().is_empty() {
            if STATEMENT_KEYWORDS.contains(&&rest[..token_len]) {
                d = d.hint("the previous statement is not finished");
            }
        } else if expected.contains(&"a name") {
            d = d.hint(format!(
                "`{}` is a keyword, not a name; choose another name",
                &rest[..token_len]
            ));
        }
    }
    d
}

/// What a rule looks like to a user, or `None` for rules too internal to mention.
fn describe(rule: Rule) -> Option<&'static str> {
    Some(match rule {
        Rule::stmt_keyword | Rule::stmt => "a statement",
        Rule::ident | Rule::path | Rule::port_name => "a name",
        Rule::integer => "an integer",
        Rule::number => "a number",
        Rule::string => "a string",
        Rule::unit | Rule::unit_name | Rule::unit_factor => "a unit",
        Rule::expr
        | Rule::product
        | Rule::unary
        | Rule::power
        | Rule::quantity
        | Rule::call
        | Rule::matrix
        | Rule::paren
        | Rule::neg
        | Rule::row => "an expression",
        Rule::tf_expr
        | Rule::tf_product
        | Rule::tf_unary
        | Rule::tf_power
        | Rule::tf_atom
        | Rule::tf_call
        | Rule::tf_paren
        | Rule::tf_juxt
        | Rule::tf_matrix
        | Rule::tf_row => "a transfer function",
        Rule::sig_expr | Rule::sig_term | Rule::sig_ref | Rule::sig_concat => "a signal",
        Rule::sig_sign => "`+` or `-`",
        Rule::add_op => "an operator",
        Rule::mul_op => "an operator",
        Rule::item | Rule::point_item | Rule::field_item => "a `key = value` line",
        Rule::uncertainty | Rule::percent | Rule::plus_minus => {
            "an uncertainty (`± 5%`, `± 0.1 m`)"
        }
        Rule::range => "a range `in [lo, hi]`",
        Rule::as_angle => "`as angle`",
        Rule::width | Rule::sig_index => "`[`",
        Rule::group => "a signal group `[a, b]`",
        Rule::stable => "`stable`",
        Rule::minimize => "`minimize`",
        Rule::bound_op => "`<=`",
        Rule::block_kind => "a block",
        _ => return None,
    })
}

/// The first byte at or after `pos` that is not whitespace or a comment.
fn skip_trivia(src: &str, mut pos: usize) -> usize {
    let bytes = src.as_bytes();
    while pos < bytes.len() {
        match bytes[pos] {
            b' ' | b'\t' | b'\r' | b'\n' => pos += 1,
            b'/' if bytes.get(pos + 1) == Some(&b'/') => {
                while pos < bytes.len() && bytes[pos] != b'\n' {
                    pos += 1;
                }
            }
            _ => break,
        }
    }
    pos
}

/// The start of the first line after the line of `pos` whose first word is a statement keyword.
fn next_statement_line(src: &str, pos: usize) -> Option<usize> {
    let mut line_start = src[pos..].find('\n')? + pos + 1;
    loop {
        let line_end = src[line_start..]
            .find('\n')
            .map_or(src.len(), |i| line_start + i);
        let line = src[line_start..line_end].trim_start();
        let word: String = line
            .chars()
            .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
            .collect();
        if STATEMENT_KEYWORDS.contains(&word.as_str()) {
            return Some(line_start + (line_end - line_start - line.len()));
        }
        if line_end >= src.len() {
            return None;
        }
        line_start = line_end + 1;
    }
}

/// The offset of the first bracket that is nested more than [`MAX_NESTING`] deep.
fn too_deep(src: &str) -> Option<usize> {
    let mut depth = 0usize;
    for (i, c) in src.char_indices() {
        match c {
            '(' | '[' | '{' => {
                depth += 1;
                if depth > MAX_NESTING {
                    return Some(i);
                }
            }
            ')' | ']' | '}' => depth = depth.saturating_sub(1),
            _ => {}
        }
    }
    None
}

/// The end of the last byte of `start..end` that is not whitespace or inside a comment.
fn content_end(src: &str, start: usize, end: usize) -> usize {
    let b = src.as_bytes();
    let end = end.min(b.len());
    let (mut i, mut last) = (start, start);
    while i < end {
        match b[i] {
            b' ' | b'\t' | b'\r' | b'\n' => i += 1,
            b'/' if b.get(i + 1) == Some(&b'/') => {
                while i < end && b[i] != b'\n' {
                    i += 1;
                }
            }
            b'"' => {
                i += 1;
                while i < end && b[i] != b'"' && b[i] != b'\n' {
                    i += 1;
                }
                i = (i + 1).min(end);
                last = i;
            }
            _ => {
                i += 1;
                last = i;
            }
        }
    }
    last
}

/// All `//` comments, skipping string literals.
fn scan_comments(file: FileId, src: &str) -> Vec<Comment> {
    let mut comments = Vec::new();
    let bytes = src.as_bytes();
    let mut i = 0;
    let mut in_string = false;
    while i < bytes.len() {
        match bytes[i] {
            b'"' => in_string = !in_string,
            b'\n' => in_string = false,
            b'/' if !in_string && bytes.get(i + 1) == Some(&b'/') => {
                let end = src[i..].find('\n').map_or(src.len(), |e| i + e);
                let text = src[i..end].trim_end().to_string();
                comments.push(Comment {
                    span: Span::new(file, i, i + text.len()),
                    text,
                });
                i = end;
                continue;
            }
            _ => {}
        }
        i += 1;
    }
    comments
}

/// Builds AST nodes from the pest pairs of one statement; `base` is the statement's offset in
/// `src`, `depth_error` the first expression deeper than [`MAX_EXPR_DEPTH`].
struct Builder<'s> {
    src: &'s str,
    file: FileId,
    base: usize,
    depth_error: Option<usize>,
}

type P<'a> = Pair<'a, Rule>;

impl Builder<'_> {
    /// The span of a pair, without the whitespace and comments pest lets trail into it.
    fn span(&self, p: &P) -> Span {
        let s = p.as_span();
        let (start, end) = (self.base + s.start(), self.base + s.end());
        Span::new(self.file, start, content_end(self.src, start, end))
    }

    fn ident(&self, p: P) -> Ident {
        Ident {
            name: p.as_str().to_string(),
            span: self.span(&p),
        }
    }

    fn integer(&self, p: P) -> Integer {
        Integer {
            value: p.as_str().parse().unwrap_or(u32::MAX),
            span: self.span(&p),
        }
    }

    fn number(&self, p: P) -> Number {
        Number {
            text: p.as_str().to_string(),
            value: p.as_str().parse().unwrap_or(f64::NAN),
            span: self.span(&p),
        }
    }

    fn string(&self, p: P) -> StrLit {
        let span = self.span(&p);
        let value = p
            .into_inner()
            .next()
            .map_or(String::new(), |i| i.as_str().to_string());
        StrLit { value, span }
    }

    fn path(&self, p: P) -> Path {
        let span = self.span(&p);
        Path {
            segments: p.into_inner().map(|s| self.ident(s)).collect(),
            span,
        }
    }
}
