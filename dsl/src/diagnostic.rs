//! Errors are data: a [`Diagnostic`] has a code, a message, a primary span, secondary labels and a
//! hint. [`render`] prints them with codespan-reporting, without colour (stable for golden tests).

use codespan_reporting::diagnostic::{Diagnostic as CsDiagnostic, Label};
use codespan_reporting::term::{self, Config};

use crate::ast::Span;
use crate::source::SourceMap;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Severity {
    Error,
    Warning,
}

/// One finding of the parser or the checker.
#[derive(Clone, Debug, PartialEq)]
pub struct Diagnostic {
    pub severity: Severity,
    /// Stable code, listed in docs/language.md (`E0101`...).
    pub code: &'static str,
    pub message: String,
    pub span: Span,
    /// The text under the primary span's underline.
    pub label: String,
    /// Secondary labels, e.g. "first defined here".
    pub secondary: Vec<(Span, String)>,
    pub hint: Option<String>,
}

impl Diagnostic {
    pub fn error(code: &'static str, message: impl Into<String>, span: Span) -> Self {
        Diagnostic {
            severity: Severity::Error,
            code,
            message: message.into(),
            span,
            label: String::new(),
            secondary: Vec::new(),
            hint: None,
        }
    }
    pub fn warning(code: &'static str, message: impl Into<String>, span: Span) -> Self {
        Diagnostic {
            severity: Severity::Warning,
            ..Diagnostic::error(code, message, span)
        }
    }
    pub fn label(mut self, label: impl Into<String>) -> Self {
        self.label = label.into();
        self
    }
    pub fn with(mut self, span: Span, label: impl Into<String>) -> Self {
        self.secondary.push((span, label.into()));
        self
    }
    pub fn hint(mut self, hint: impl Into<String>) -> Self {
        self.hint = Some(hint.into());
        self
    }
    pub fn is_error(&self) -> bool {
        self.severity == Severity::Error
    }
}

/// Renders diagnostics as plain text: `error[E0101]: ...`, then `┌─ file:line:col`, the source
/// lines with the spans underlined, and `= hint: ...`.
pub fn render(sources: &SourceMap, diagnostics: &[Diagnostic]) -> String {
    let config = Config::default();
    let mut out = String::new();
    for d in diagnostics {
        let mut labels =
            vec![Label::primary(d.span.file, d.span.start..d.span.end).with_message(&d.label)];
        for (span, message) in &d.secondary {
            labels.push(Label::secondary(span.file, span.start..span.end).with_message(message));
        }
        let base = match d.severity {
            Severity::Error => CsDiagnostic::error(),
            Severity::Warning => CsDiagnostic::warning(),
        };
        let mut cs = base
            .with_code(d.code)
            .with_message(&d.message)
            .with_labels(labels);
        if let Some(hint) = &d.hint {
            cs = cs.with_notes(vec![format!("hint: {hint}")]);
        }
        match term::emit_into_string(&config, sources, &cs) {
            Ok(text) => out.push_str(&text),
            Err(e) => out.push_str(&format!(
                "{}: {} (could not render: {e})\n",
                d.code, d.message
            )),
        }
    }
    out
}
