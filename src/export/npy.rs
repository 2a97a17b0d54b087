//! The numpy writer of `skychain export --format npz`: `.npy` arrays (format 1.0,
//! little-endian, C order) of the [`Array`] kinds, and the `.npz` archive that
//! `numpy.load(path)` opens — a zip of `NAME.npy` entries, stored uncompressed as
//! `numpy.savez` does. No pickled objects: strings are fixed-width unicode arrays (`<U`),
//! so `allow_pickle=False` (numpy's default) reads everything.

use std::io::{Cursor, Write};

use super::Array;

/// `.npy` header (format 1.0): magic, version, header length, then the dict padded with
/// spaces and a newline so that the data starts at a multiple of 64 bytes.
fn header(descr: &str, shape: &[usize]) -> Vec<u8> {
    let shape = match shape {
        [] => "()".to_string(),
        [n] => format!("({n},)"),
        dims => format!(
            "({})",
            dims.iter()
                .map(usize::to_string)
                .collect::<Vec<_>>()
                .join(", ")
        ),
    };
    let mut dict = format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape}, }}");
    let unpadded = 10 + dict.len() + 1;
    dict.push_str(&" ".repeat((64 - unpadded % 64) % 64));
    dict.push('\n');
    let mut out = Vec::with_capacity(10 + dict.len());
    out.extend_from_slice(b"\x93NUMPY\x01\x00");
    let len = u16::try_from(dict.len()).expect("invariant: npy headers are short");
    out.extend_from_slice(&len.to_le_bytes());
    out.extend_from_slice(dict.as_bytes());
    out
}

/// Fixed-width little-endian UTF-32 strings (`<U{width}`), NUL-padded.
fn unicode(strings: &[String], shape: &[usize]) -> Vec<u8> {
    let width = strings
        .iter()
        .map(|s| s.chars().count())
        .max()
        .unwrap_or(0)
        .max(1);
    let mut out = header(&format!("<U{width}"), shape);
    for s in strings {
        let n = s.chars().count();
        for c in s.chars() {
            out.extend_from_slice(&u32::from(c).to_le_bytes());
        }
        out.extend(std::iter::repeat_n(0u8, 4 * (width - n)));
    }
    out
}

/// One array as the bytes of a `.npy` file.
pub fn npy(array: &Array) -> Vec<u8> {
    match array {
        Array::Matrix { rows, cols, data } => {
            let mut out = header("<f8", &[*rows, *cols]);
            for x in data {
                out.extend_from_slice(&x.to_le_bytes());
            }
            out
        }
        Array::Reals(v) => {
            let mut out = header("<f8", &[v.len()]);
            for x in v {
                out.extend_from_slice(&x.to_le_bytes());
            }
            out
        }
        Array::Int(k) => {
            let mut out = header("<i8", &[]);
            out.extend_from_slice(&(*k as i64).to_le_bytes());
            out
        }
        Array::Ints(v) => {
            let mut out = header("<i8", &[v.len()]);
            for &k in v {
                out.extend_from_slice(&(k as i64).to_le_bytes());
            }
            out
        }
        Array::Bools { rows, cols, data } => {
            let shape: &[usize] = match cols {
                Some(c) => &[*rows, *c],
                None => &[*rows],
            };
            let mut out = header("|b1", shape);
            out.extend(data.iter().map(|&b| u8::from(b)));
            out
        }
        Array::Str(s) => unicode(std::slice::from_ref(s), &[]),
        Array::Strings(v) => unicode(v, &[v.len()]),
    }
}

/// The `.npz` archive of named arrays (entry `NAME.npy` per array), as bytes.
pub fn npz(arrays: &[(&str, Array)]) -> Result<Vec<u8>, String> {
    let mut zip = zip::ZipWriter::new(Cursor::new(Vec::new()));
    let options = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Stored)
        .large_file(false);
    for (name, array) in arrays {
        zip.start_file(format!("{name}.npy"), options)
            .map_err(|e| format!("npz entry `{name}`: {e}"))?;
        zip.write_all(&npy(array))
            .map_err(|e| format!("npz entry `{name}`: {e}"))?;
    }
    let cursor = zip.finish().map_err(|e| format!("npz archive: {e}"))?;
    Ok(cursor.into_inner())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_is_aligned_and_parsable() {
        for shape in [&[][..], &[3][..], &[2, 5][..], &[100_000, 7][..]] {
            let h = header("<f8", shape);
            assert_eq!(h.len() % 64, 0);
            assert_eq!(*h.last().unwrap(), b'\n');
            let len = u16::from_le_bytes([h[8], h[9]]) as usize;
            assert_eq!(len + 10, h.len());
        }
        assert!(String::from_utf8_lossy(&header("<f8", &[4])).contains("'shape': (4,), }"));
    }

    #[test]
    fn strings_are_fixed_width_utf32() {
        let bytes = npy(&Array::Strings(vec!["ab".into(), "Δ".into()]));
        let start = 10 + u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
        let h = String::from_utf8_lossy(&bytes[..start]).to_string();
        assert!(h.contains("'descr': '<U2'"), "{h}");
        let data = &bytes[start..];
        assert_eq!(data.len(), 16);
        assert_eq!(&data[..4], &u32::from('a').to_le_bytes());
        assert_eq!(&data[8..12], &0x394u32.to_le_bytes());
        assert_eq!(&data[12..], &[0, 0, 0, 0]);
    }
}
