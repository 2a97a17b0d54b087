//! The MATLAB writer of `skychain export --format mat`: a Level 5 MAT-file (the format of
//! MATLAB's `save -v6`/`-v7` without compression), readable by MATLAB `load` and by
//! `scipy.io.loadmat`.
//!
//! Layout: the 128-byte header (text, no subsystem data, version 0x0100, `IM` = little
//! endian), then one `miMATRIX` element per variable. Each matrix holds its array flags,
//! dimensions, name and data, every sub-element padded to 8 bytes. [`Value`] kinds: double
//! matrices (data column-major, `miDOUBLE`), logical matrices (`mxUINT8` with the logical
//! flag), char row vectors (`miUTF8`, as scipy writes them), cell columns and 1×k struct
//! arrays (fields written element by element, in field order).

/// A MATLAB value.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// A `rows × cols` double matrix; `data` row-major.
    Double {
        rows: usize,
        cols: usize,
        data: Vec<f64>,
    },
    /// A `rows × cols` logical matrix; `data` row-major.
    Logical {
        rows: usize,
        cols: usize,
        data: Vec<bool>,
    },
    /// A char row vector (`''` is 0×0).
    Char(String),
    /// An n×1 cell array.
    Cell(Vec<Value>),
    /// A 1×k struct array: field names, then each element's values in field order.
    Struct {
        fields: Vec<String>,
        elements: Vec<Vec<Value>>,
    },
}

const MI_INT8: u32 = 1;
const MI_UINT8: u32 = 2;
const MI_INT32: u32 = 5;
const MI_UINT32: u32 = 6;
const MI_DOUBLE: u32 = 9;
const MI_MATRIX: u32 = 14;
const MI_UTF8: u32 = 16;

const MX_CELL: u32 = 1;
const MX_STRUCT: u32 = 2;
const MX_CHAR: u32 = 4;
const MX_DOUBLE: u32 = 6;
const MX_UINT8: u32 = 9;
const LOGICAL_FLAG: u32 = 0x02;

/// Longest struct field name MATLAB accepts (`namelengthmax`).
const MAX_FIELD: usize = 63;

/// Appends a data element: tag (type, byte count), data, zero padding to 8 bytes.
fn element(out: &mut Vec<u8>, kind: u32, data: &[u8]) {
    let n = u32::try_from(data.len()).expect("invariant: exported arrays are below 4 GiB");
    out.extend_from_slice(&kind.to_le_bytes());
    out.extend_from_slice(&n.to_le_bytes());
    out.extend_from_slice(data);
    out.extend(std::iter::repeat_n(0u8, (8 - data.len() % 8) % 8));
}

fn i32s(v: &[usize]) -> Vec<u8> {
    v.iter()
        .flat_map(|&d| {
            i32::try_from(d)
                .expect("invariant: dimensions fit in i32")
                .to_le_bytes()
        })
        .collect()
}

/// Column-major order of a row-major `rows × cols` buffer.
fn column_major<T: Copy>(rows: usize, cols: usize, data: &[T]) -> Vec<T> {
    (0..cols)
        .flat_map(|j| (0..rows).map(move |i| data[i * cols + j]))
        .collect()
}

/// One `miMATRIX` element named `name` (empty inside cells and structs).
fn matrix(out: &mut Vec<u8>, name: &str, value: &Value) {
    let mut body = Vec::new();
    let flags = |class: u32, extra: u32| -> Vec<u8> {
        let mut f = (class | (extra << 8)).to_le_bytes().to_vec();
        f.extend_from_slice(&0u32.to_le_bytes());
        f
    };
    match value {
        Value::Double { rows, cols, data } => {
            element(&mut body, MI_UINT32, &flags(MX_DOUBLE, 0));
            element(&mut body, MI_INT32, &i32s(&[*rows, *cols]));
            element(&mut body, MI_INT8, name.as_bytes());
            let bytes: Vec<u8> = column_major(*rows, *cols, data)
                .iter()
                .flat_map(|x| x.to_le_bytes())
                .collect();
            element(&mut body, MI_DOUBLE, &bytes);
        }
        Value::Logical { rows, cols, data } => {
            element(&mut body, MI_UINT32, &flags(MX_UINT8, LOGICAL_FLAG));
            element(&mut body, MI_INT32, &i32s(&[*rows, *cols]));
            element(&mut body, MI_INT8, name.as_bytes());
            let bytes: Vec<u8> = column_major(*rows, *cols, data)
                .iter()
                .map(|&b| u8::from(b))
                .collect();
            element(&mut body, MI_UINT8, &bytes);
        }
        Value::Char(s) => {
            let n = s.chars().count();
            let dims = if n == 0 { [0, 0] } else { [1, n] };
            element(&mut body, MI_UINT32, &flags(MX_CHAR, 0));
            element(&mut body, MI_INT32, &i32s(&dims));
            element(&mut body, MI_INT8, name.as_bytes());
            element(&mut body, MI_UTF8, s.as_bytes());
        }
        Value::Cell(items) => {
            element(&mut body, MI_UINT32, &flags(MX_CELL, 0));
            element(&mut body, MI_INT32, &i32s(&[items.len(), 1]));
            element(&mut body, MI_INT8, name.as_bytes());
            for item in items {
                matrix(&mut body, "", item);
            }
        }
        Value::Struct { fields, elements } => {
            element(&mut body, MI_UINT32, &flags(MX_STRUCT, 0));
            element(&mut body, MI_INT32, &i32s(&[1, elements.len()]));
            element(&mut body, MI_INT8, name.as_bytes());
            let width = fields.iter().map(String::len).max().unwrap_or(0) + 1;
            assert!(
                width <= MAX_FIELD + 1,
                "invariant: struct field names are short"
            );
            // The field name length, in the small data element format (as MATLAB writes it).
            body.extend_from_slice(&((4u32 << 16) | MI_INT32).to_le_bytes());
            body.extend_from_slice(&i32s(&[width]));
            let mut names = Vec::with_capacity(width * fields.len());
            for f in fields {
                names.extend_from_slice(f.as_bytes());
                names.extend(std::iter::repeat_n(0u8, width - f.len()));
            }
            element(&mut body, MI_INT8, &names);
            for e in elements {
                assert_eq!(e.len(), fields.len(), "invariant: one value per field");
                for v in e {
                    matrix(&mut body, "", v);
                }
            }
        }
    }
    element(out, MI_MATRIX, &body);
}

/// A MAT-file of named variables, as bytes. `description` goes into the header text.
pub fn mat_file(description: &str, variables: &[(&str, Value)]) -> Vec<u8> {
    let mut out = format!("MATLAB 5.0 MAT-file, {description}").into_bytes();
    out.resize(116, b' ');
    out.extend_from_slice(&[0u8; 8]);
    out.extend_from_slice(&0x0100u16.to_le_bytes());
    out.extend_from_slice(b"IM");
    for (name, value) in variables {
        matrix(&mut out, name, value);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_and_alignment() {
        let bytes = mat_file(
            "test",
            &[
                (
                    "A",
                    Value::Double {
                        rows: 2,
                        cols: 3,
                        data: vec![1., 2., 3., 4., 5., 6.],
                    },
                ),
                ("s", Value::Char("abc".into())),
            ],
        );
        assert_eq!(&bytes[..10], b"MATLAB 5.0");
        assert_eq!(&bytes[124..128], &[0x00, 0x01, b'I', b'M']);
        assert_eq!((bytes.len() - 128) % 8, 0);
        // The first variable: miMATRIX tag, then its byte count matches what follows.
        let kind = u32::from_le_bytes(bytes[128..132].try_into().unwrap());
        let n = u32::from_le_bytes(bytes[132..136].try_into().unwrap()) as usize;
        assert_eq!(kind, MI_MATRIX);
        // flags (16) + dims (16) + name "A" (16) + 6 doubles (8 + 48).
        assert_eq!(n, 16 + 16 + 16 + 56);
        // Column-major data: 1, 4, 2, 5, 3, 6.
        let data = &bytes[136 + 48 + 8..136 + 48 + 8 + 48];
        let v: Vec<f64> = data
            .chunks(8)
            .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
            .collect();
        assert_eq!(v, [1., 4., 2., 5., 3., 6.]);
    }
}
