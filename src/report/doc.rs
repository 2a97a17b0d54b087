//! The report's document model and its two renderings: a list of [`Block`]s (headings,
//! paragraphs, tables, figures, code) written once, rendered as Markdown (figures linked as
//! files) and as one self-contained HTML page (figures inlined as SVG, no external
//! resource: it opens offline and can be mailed as a single file).

use std::fmt::Write as _;
use std::path::Path;

/// One block of the report.
pub enum Block {
    /// A heading of level 1 to 3.
    Heading(u8, String),
    /// A paragraph of plain text.
    Para(String),
    /// A table: header cells, then rows of cells.
    Table(Vec<String>, Vec<Vec<String>>),
    /// A figure: an SVG file (path relative to the report's directory) and its caption.
    Figure(String, String),
    /// Preformatted text (commands).
    Code(String),
}

/// Markdown (GitHub flavour): tables with pipes, figures as image links.
pub fn markdown(blocks: &[Block]) -> String {
    let mut out = String::new();
    for b in blocks {
        match b {
            Block::Heading(level, text) => {
                let _ = writeln!(out, "{} {text}\n", "#".repeat(usize::from(*level)));
            }
            Block::Para(text) => {
                let _ = writeln!(out, "{text}\n");
            }
            Block::Table(head, rows) => {
                let cell = |c: &String| c.replace('|', "\\|");
                let _ = writeln!(
                    out,
                    "| {} |",
                    head.iter().map(cell).collect::<Vec<_>>().join(" | ")
                );
                let _ = writeln!(out, "|{}", "---|".repeat(head.len()));
                for r in rows {
                    let _ = writeln!(
                        out,
                        "| {} |",
                        r.iter().map(cell).collect::<Vec<_>>().join(" | ")
                    );
                }
                out.push('\n');
            }
            Block::Figure(path, caption) => {
                let _ = writeln!(out, "![{caption}]({path})\n\n*{caption}*\n");
            }
            Block::Code(text) => {
                let _ = writeln!(out, "```sh\n{text}\n```\n");
            }
        }
    }
    out
}

/// `&`, `<`, `>` and `"` as HTML entities.
fn escape(text: &str) -> String {
    let mut s = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => s.push_str("&amp;"),
            '<' => s.push_str("&lt;"),
            '>' => s.push_str("&gt;"),
            '"' => s.push_str("&quot;"),
            _ => s.push(c),
        }
    }
    s
}

/// `text` escaped, with its `code spans` (Markdown backticks) as `<code>` elements.
fn inline_code(text: &str) -> String {
    let parts: Vec<&str> = text.split('`').collect();
    if parts.len().is_multiple_of(2) {
        return escape(text); // an unpaired backtick: plain text
    }
    let mut s = String::with_capacity(text.len() + 16);
    for (i, part) in parts.iter().enumerate() {
        if i % 2 == 1 {
            s.push_str("<code>");
            s.push_str(&escape(part));
            s.push_str("</code>");
        } else {
            s.push_str(&escape(part));
        }
    }
    s
}

/// The SVG file `dir/path` as an inline element scaled to the page width, or an error
/// paragraph naming the file when it cannot be read.
fn inline_svg(dir: &Path, path: &str) -> String {
    match std::fs::read_to_string(dir.join(path)) {
        Ok(svg) => {
            let svg = svg.trim_start();
            let body = svg
                .strip_prefix("<?xml")
                .and_then(|rest| rest.split_once("?>").map(|(_, r)| r.trim_start()))
                .unwrap_or(svg);
            // plotters writes `<svg width=".." height=".." viewBox=".."`: keep the viewBox,
            // let the page set the size.
            match body.split_once('>') {
                Some((open, rest)) if open.starts_with("<svg") => {
                    let mut tag = String::new();
                    for attr in open.split(' ') {
                        if attr.starts_with("width=") || attr.starts_with("height=") {
                            continue;
                        }
                        if !tag.is_empty() {
                            tag.push(' ');
                        }
                        tag.push_str(attr);
                    }
                    format!(
                        "{tag} role=\"img\" style=\"width:100%;height:auto\">{rest}",
                        rest = rest
                    )
                }
                _ => format!(
                    "<p class=\"missing\">figure {} is not SVG</p>",
                    escape(path)
                ),
            }
        }
        Err(e) => format!(
            "<p class=\"missing\">figure {} could not be read: {}</p>",
            escape(path),
            escape(&e.to_string())
        ),
    }
}

const STYLE: &str = "body{font-family:system-ui,-apple-system,'Segoe UI',sans-serif;max-width:1000px;\
margin:2em auto;padding:0 1em;color:#222;line-height:1.45}\
h1{border-bottom:2px solid #444;padding-bottom:.2em}h2{border-bottom:1px solid #bbb;margin-top:2em}\
table{border-collapse:collapse;margin:1em 0;font-size:.92em}\
th,td{border:1px solid #ccc;padding:.25em .6em;text-align:right}\
th{background:#f0f0f0}td:first-child,th:first-child{text-align:left}\
figure{margin:1.5em 0}figcaption{font-size:.9em;color:#555;text-align:center}\
pre{background:#f6f6f6;padding:.8em;overflow-x:auto;font-size:.85em}\
.missing{color:#a00}code{background:#f3f3f3;padding:0 .2em;font-size:.92em}";

/// One HTML5 page; `dir` is where the figures' relative paths start.
pub fn html(title: &str, blocks: &[Block], dir: &Path) -> String {
    let mut out = String::new();
    let _ = write!(
        out,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n\
         <title>{}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n",
        escape(title)
    );
    for b in blocks {
        match b {
            Block::Heading(level, text) => {
                let _ = writeln!(out, "<h{level}>{}</h{level}>", escape(text));
            }
            Block::Para(text) => {
                let _ = writeln!(out, "<p>{}</p>", inline_code(text));
            }
            Block::Table(head, rows) => {
                out.push_str("<table>\n<thead><tr>");
                for h in head {
                    let _ = write!(out, "<th>{}</th>", escape(h));
                }
                out.push_str("</tr></thead>\n<tbody>\n");
                for r in rows {
                    out.push_str("<tr>");
                    for c in r {
                        let _ = write!(out, "<td>{}</td>", escape(c));
                    }
                    out.push_str("</tr>\n");
                }
                out.push_str("</tbody>\n</table>\n");
            }
            Block::Figure(path, caption) => {
                let _ = writeln!(
                    out,
                    "<figure>\n{}\n<figcaption>{}</figcaption>\n</figure>",
                    inline_svg(dir, path),
                    escape(caption)
                );
            }
            Block::Code(text) => {
                let _ = writeln!(out, "<pre><code>{}</code></pre>", escape(text));
            }
        }
    }
    out.push_str("</body>\n</html>\n");
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn html_escapes_text_and_inlines_svg_scaled_to_the_page() {
        let dir = std::env::temp_dir().join(format!("skychain-doc-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(
            dir.join("f.svg"),
            "<svg width=\"960\" height=\"600\" viewBox=\"0 0 960 600\" xmlns=\"http://www.w3.org/2000/svg\">\n<rect/></svg>",
        )
        .unwrap();
        let blocks = vec![
            Block::Heading(1, "a < b & c".into()),
            Block::Para("run `x < y` now".into()),
            Block::Table(vec!["x".into()], vec![vec!["1 | 2".into()]]),
            Block::Figure("f.svg".into(), "caption".into()),
            Block::Figure("missing.svg".into(), "gone".into()),
        ];
        let page = html("t", &blocks, &dir);
        assert!(page.contains("<h1>a &lt; b &amp; c</h1>"));
        assert!(page.contains("<p>run <code>x &lt; y</code> now</p>"));
        assert!(page.contains(
            "<svg viewBox=\"0 0 960 600\" xmlns=\"http://www.w3.org/2000/svg\" role=\"img\" style=\"width:100%;height:auto\">"
        ));
        assert!(!page.contains("width=\"960\""));
        assert!(page.contains("class=\"missing\">figure missing.svg could not be read"));
        let md = markdown(&blocks);
        assert!(md.contains("| 1 \\| 2 |"));
        assert!(md.contains("![caption](f.svg)"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
