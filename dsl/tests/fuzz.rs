//! Property tests: arbitrary bytes, token soups and mutated models never make the parser, the
//! checker or the formatter panic or hang; whatever parses formats to text that parses to the
//! same tree. 4,500 + 4,500 + 1,000 = 10,000 cases.

use std::path::Path;

use proptest::prelude::*;
use skychain_dsl::parser::STATEMENT_KEYWORDS;
use skychain_dsl::source::MemoryLoader;

const FIREBALL: &str = include_str!("../../models/fireball.chain");
const POINTING: &str = include_str!("../../models/examples/pointing_loop.chain");

/// Words and symbols of the language other than the statement keywords (those come from
/// the parser's own list, so a new keyword is fuzzed without a second edit).
const OTHER_TOKENS: &[&str] = &[
    "in",
    "as",
    "angle",
    "pade",
    "order",
    "stable",
    "minimize",
    "weighted",
    "point",
    "mass",
    "inertia",
    "cog",
    "from",
    "to",
    "axes",
    "damping",
    "dynamics",
    "forward",
    "inverse",
    "fixed",
    "platform",
    "sequence",
    "equilibrium",
    "reflection",
    "x",
    "y",
    "z",
    "s",
    "a",
    "b",
    "g",
    "m1",
    "C1",
    "b.p",
    "C1.in",
    "C1.out",
    "0",
    "1",
    "2.5",
    "1e-3",
    "-1",
    "180",
    "kg",
    "m",
    "ms",
    "deg",
    "N*m*s/rad",
    "kg*m^2",
    "m/s^2",
    "%",
    "±",
    "+-",
    "+",
    "-",
    "*",
    "/",
    "^",
    "=",
    "(",
    ")",
    "[",
    "]",
    "{",
    "}",
    ",",
    ";",
    ":",
    "->",
    "<=",
    "<",
    "diag",
    "eye",
    "sqrt",
    "sin",
    "force",
    "torque",
    "angle",
    "rate",
    "\"lib.chain\"",
    "\"t\"",
    "\n",
    "\n",
    "// c\n",
    ".",
    "é",
];

fn run(text: &str) {
    let mut loader = MemoryLoader::default();
    loader.files.insert(
        "lib.chain".into(),
        "const shared = 1\nimport \"fuzz.chain\"\n".into(),
    );
    let out = skychain_dsl::check_source(Path::new("fuzz.chain"), text.to_string(), &loader);
    let _ = out.render();
    if let Some(m) = &out.module {
        let _ = m.dump();
    }
    let (ast, errors) = skychain_dsl::parser::parse(0, text);
    if errors.is_empty() {
        let once = skychain_dsl::fmt::format(&ast, text);
        let (again, errors) = skychain_dsl::parser::parse(0, &once);
        assert!(
            errors.is_empty(),
            "formatted text does not parse:\n{text}\n---\n{once}"
        );
        assert_eq!(
            strip(&format!("{:?}", ast.statements)),
            strip(&format!("{:?}", again.statements)),
            "{text}"
        );
        assert_eq!(
            once,
            skychain_dsl::fmt::format(&again, &once),
            "not idempotent: {text}"
        );
    }
}

fn strip(debug: &str) -> String {
    let mut out = String::new();
    let mut rest = debug;
    while let Some(i) = rest.find("Span(") {
        out.push_str(&rest[..i]);
        rest = &rest[i..];
        rest = &rest[rest.find(')').map_or(rest.len(), |j| j + 1)..];
    }
    out.push_str(rest);
    out
}

fn tokens() -> Vec<&'static str> {
    STATEMENT_KEYWORDS
        .iter()
        .chain(OTHER_TOKENS)
        .copied()
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 4500, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_bytes(bytes in proptest::collection::vec(any::<u8>(), 0..300)) {
        run(&String::from_utf8_lossy(&bytes));
    }

    #[test]
    fn token_soup(tokens in proptest::collection::vec(proptest::sample::select(tokens()), 0..60)) {
        run(&tokens.join(" "));
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 1000, failure_persistence: None, ..ProptestConfig::default() })]

    /// A real model with a few bytes deleted, duplicated or replaced by a token.
    #[test]
    fn mutated_models(
        which in any::<bool>(),
        edits in proptest::collection::vec((any::<prop::sample::Index>(), 0usize..8, proptest::sample::select(tokens())), 1..4),
    ) {
        let mut text = if which { FIREBALL.to_string() } else { POINTING.to_string() };
        for (at, len, token) in edits {
            let mut i = at.index(text.len().max(1)).min(text.len());
            while !text.is_char_boundary(i) {
                i -= 1;
            }
            let mut j = (i + len).min(text.len());
            while !text.is_char_boundary(j) {
                j -= 1;
            }
            text.replace_range(i..j, token);
        }
        run(&text);
    }
}
