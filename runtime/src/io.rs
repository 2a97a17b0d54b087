//! Reading and writing state-space systems as JSON: an object with keys `A`, `B`, `C`, `D`,
//! each an array of rows (the layout of the SLICOT reference files). Other keys are ignored.
//!
//! Floats are parsed with serde_json's `float_roundtrip` feature, so a value written with
//! Python's `repr` comes back bit for bit.

use std::fmt;

use serde_json::Value;

use crate::{LtiError, StateSpace};

/// Why a state-space JSON document could not be read. Each variant names the key and,
/// where it applies, the row and column.
#[derive(Debug, Clone, PartialEq)]
pub enum SystemFileError {
    /// The text is not JSON (serde's message, with line and column).
    Syntax(String),
    /// The top level is not an object.
    NotAnObject,
    /// A required key is absent.
    MissingKey(&'static str),
    /// A key's value is not an array of arrays.
    NotAMatrix { key: &'static str },
    /// An entry is not a number (or is out of the f64 range).
    NotANumber {
        key: &'static str,
        row: usize,
        col: usize,
        found: String,
    },
    /// Rows of one matrix have different lengths.
    Ragged {
        key: &'static str,
        row: usize,
        len: usize,
        expected: usize,
    },
    /// The four matrices do not fit together.
    Inconsistent(LtiError),
}

impl fmt::Display for SystemFileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Syntax(m) => write!(f, "not valid JSON: {m}"),
            Self::NotAnObject => write!(f, "expected a JSON object with keys A, B, C, D"),
            Self::MissingKey(k) => write!(f, "missing key `{k}` (expected keys A, B, C, D)"),
            Self::NotAMatrix { key } => {
                write!(
                    f,
                    "`{key}` must be an array of rows, each an array of numbers"
                )
            }
            Self::NotANumber {
                key,
                row,
                col,
                found,
            } => write!(f, "`{key}[{row}][{col}]` is not a number: {found}"),
            Self::Ragged {
                key,
                row,
                len,
                expected,
            } => write!(
                f,
                "`{key}` has ragged rows: row {row} has {len} entries, row 0 has {expected}"
            ),
            Self::Inconsistent(e) => write!(f, "matrices do not fit together: {e}"),
        }
    }
}

impl std::error::Error for SystemFileError {}

fn matrix(
    obj: &serde_json::Map<String, Value>,
    key: &'static str,
) -> Result<Vec<Vec<f64>>, SystemFileError> {
    let value = obj.get(key).ok_or(SystemFileError::MissingKey(key))?;
    let rows = value
        .as_array()
        .ok_or(SystemFileError::NotAMatrix { key })?;
    let mut out = Vec::with_capacity(rows.len());
    for (i, row) in rows.iter().enumerate() {
        let row = row.as_array().ok_or(SystemFileError::NotAMatrix { key })?;
        let mut r = Vec::with_capacity(row.len());
        for (j, x) in row.iter().enumerate() {
            let v = x.as_f64().filter(|v| v.is_finite()).ok_or_else(|| {
                SystemFileError::NotANumber {
                    key,
                    row: i,
                    col: j,
                    found: x.to_string(),
                }
            })?;
            r.push(v);
        }
        if let Some(first) = out.first().map(Vec::len)
            && r.len() != first
        {
            return Err(SystemFileError::Ragged {
                key,
                row: i,
                len: r.len(),
                expected: first,
            });
        }
        out.push(r);
    }
    Ok(out)
}

/// Parses a state-space system from JSON text.
pub fn system_from_json(text: &str) -> Result<StateSpace, SystemFileError> {
    let value: Value =
        serde_json::from_str(text).map_err(|e| SystemFileError::Syntax(e.to_string()))?;
    let obj = value.as_object().ok_or(SystemFileError::NotAnObject)?;
    let a = matrix(obj, "A")?;
    let b = matrix(obj, "B")?;
    let c = matrix(obj, "C")?;
    let d = matrix(obj, "D")?;
    StateSpace::from_rows(&a, &b, &c, &d).map_err(SystemFileError::Inconsistent)
}

/// Writes a system as a JSON object with keys `A`, `B`, `C`, `D` (arrays of rows).
pub fn system_to_json(sys: &StateSpace) -> Value {
    let rows = |m: faer::MatRef<'_, f64>| -> Value {
        Value::Array(
            (0..m.nrows())
                .map(|i| Value::Array((0..m.ncols()).map(|j| Value::from(m[(i, j)])).collect()))
                .collect(),
        )
    };
    serde_json::json!({ "A": rows(sys.a()), "B": rows(sys.b()), "C": rows(sys.c()), "D": rows(sys.d()) })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_is_exact() {
        let text = r#"{"A": [[-0.1, 0.30000000000000004], [-1e-300, -2.5]], "B": [[1], [0]], "C": [[0.1, 7]], "D": [[0]]}"#;
        let sys = system_from_json(text).unwrap();
        assert_eq!(sys.a()[(0, 1)], 0.30000000000000004);
        let back = system_from_json(&system_to_json(&sys).to_string()).unwrap();
        assert_eq!(back, sys);
    }

    #[test]
    fn errors_name_the_place() {
        let e = system_from_json(r#"{"A": [[1]], "B": [[1]], "C": [[1]]}"#).unwrap_err();
        assert_eq!(e, SystemFileError::MissingKey("D"));
        let e =
            system_from_json(r#"{"A": [[1, 2], [3]], "B": [[1],[1]], "C": [[1, 1]], "D": [[0]]}"#)
                .unwrap_err();
        assert!(
            matches!(
                e,
                SystemFileError::Ragged {
                    key: "A",
                    row: 1,
                    ..
                }
            ),
            "{e}"
        );
        let e =
            system_from_json(r#"{"A": [[1]], "B": [["x"]], "C": [[1]], "D": [[0]]}"#).unwrap_err();
        assert!(
            matches!(
                e,
                SystemFileError::NotANumber {
                    key: "B",
                    row: 0,
                    col: 0,
                    ..
                }
            ),
            "{e}"
        );
        let e =
            system_from_json(r#"{"A": [[1]], "B": [[1, 2]], "C": [[1]], "D": [[0]]}"#).unwrap_err();
        assert!(matches!(e, SystemFileError::Inconsistent(_)), "{e}");
        let e = system_from_json("[1, 2]").unwrap_err();
        assert_eq!(e, SystemFileError::NotAnObject);
        assert!(matches!(
            system_from_json("{").unwrap_err(),
            SystemFileError::Syntax(_)
        ));
    }

    #[test]
    fn static_gain_without_states() {
        let sys =
            system_from_json(r#"{"A": [], "B": [], "C": [], "D": [[2, 0], [0, 3]]}"#).unwrap();
        assert_eq!((sys.nstates(), sys.ninputs(), sys.noutputs()), (0, 2, 2));
    }
}
