//! Source files: a [`SourceMap`] owns every file's name and text, and a [`Loader`] reads imports
//! (from the file system, or from memory in tests).

use std::collections::HashMap;
use std::ops::Range;
use std::path::{Path, PathBuf};

use codespan_reporting::files::{self, Files, SimpleFile};

use crate::ast::FileId;

/// Reads the text of a file given its path. Paths of imports are joined to the importing file's
/// directory before they reach the loader.
pub trait Loader {
    fn load(&self, path: &Path) -> Result<String, String>;
}

/// Reads from the file system.
pub struct FsLoader;

impl Loader for FsLoader {
    fn load(&self, path: &Path) -> Result<String, String> {
        std::fs::read_to_string(path).map_err(|e| e.to_string())
    }
}

/// Serves files from memory, for tests and fuzzing.
#[derive(Default)]
pub struct MemoryLoader {
    pub files: HashMap<PathBuf, String>,
}

impl Loader for MemoryLoader {
    fn load(&self, path: &Path) -> Result<String, String> {
        self.files
            .get(path)
            .cloned()
            .ok_or_else(|| "no such file".to_string())
    }
}

/// All the files of one check, indexed by [`FileId`].
#[derive(Default)]
pub struct SourceMap {
    files: Vec<SimpleFile<String, String>>,
    paths: Vec<PathBuf>,
}

impl SourceMap {
    pub fn add(&mut self, path: PathBuf, text: String) -> FileId {
        self.files
            .push(SimpleFile::new(path.display().to_string(), text));
        self.paths.push(path);
        self.files.len() - 1
    }
    pub fn text(&self, id: FileId) -> &str {
        self.files[id].source()
    }
    pub fn path(&self, id: FileId) -> &Path {
        &self.paths[id]
    }
    pub fn len(&self) -> usize {
        self.files.len()
    }
    pub fn is_empty(&self) -> bool {
        self.files.is_empty()
    }
    /// A fingerprint of the model these files make: 64-bit FNV-1a over every file's text in
    /// load order (the root first, then its imports), each followed by a `0xFF` byte (never
    /// in UTF-8), so that moving text from one file to the next changes it. Paths are not
    /// hashed: the same texts are the same model wherever they live. Stable across
    /// platforms and releases; code generated from a model carries it (`SOURCE_FINGERPRINT`)
    /// so that a tool can tell whether a file on disk is the model it was compiled from.
    pub fn fingerprint(&self) -> u64 {
        const OFFSET: u64 = 0xcbf2_9ce4_8422_2325;
        const PRIME: u64 = 0x0100_0000_01b3;
        let mut h = OFFSET;
        for file in &self.files {
            for &b in file.source().as_bytes().iter().chain(&[0xFF]) {
                h ^= u64::from(b);
                h = h.wrapping_mul(PRIME);
            }
        }
        h
    }
    /// The id of an already loaded file with this path.
    pub fn find(&self, path: &Path) -> Option<FileId> {
        self.paths.iter().position(|p| p == path)
    }
    /// 1-based line and column of a byte offset.
    pub fn line_col(&self, id: FileId, offset: usize) -> (usize, usize) {
        let text = self.text(id);
        let offset = offset.min(text.len());
        let before = &text[..floor_char_boundary(text, offset)];
        let line = before.matches('\n').count() + 1;
        let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
        (line, col)
    }
}

fn floor_char_boundary(text: &str, mut i: usize) -> usize {
    while i > 0 && !text.is_char_boundary(i) {
        i -= 1;
    }
    i
}

impl<'a> Files<'a> for SourceMap {
    type FileId = FileId;
    type Name = String;
    type Source = &'a str;

    fn name(&'a self, id: FileId) -> Result<String, files::Error> {
        Ok(self
            .files
            .get(id)
            .ok_or(files::Error::FileMissing)?
            .name()
            .clone())
    }
    fn source(&'a self, id: FileId) -> Result<&'a str, files::Error> {
        Ok(self
            .files
            .get(id)
            .ok_or(files::Error::FileMissing)?
            .source()
            .as_str())
    }
    fn line_index(&'a self, id: FileId, byte_index: usize) -> Result<usize, files::Error> {
        self.files
            .get(id)
            .ok_or(files::Error::FileMissing)?
            .line_index((), byte_index)
    }
    fn line_range(&'a self, id: FileId, line_index: usize) -> Result<Range<usize>, files::Error> {
        self.files
            .get(id)
            .ok_or(files::Error::FileMissing)?
            .line_range((), line_index)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn map(texts: &[&str]) -> SourceMap {
        let mut m = SourceMap::default();
        for (i, t) in texts.iter().enumerate() {
            m.add(PathBuf::from(format!("f{i}.chain")), t.to_string());
        }
        m
    }

    #[test]
    fn fingerprint_is_fnv1a_with_separators() {
        // The published FNV-1a 64 test vector: "a" → 0xaf63dc4c8601ec8c; then one 0xFF.
        let after_a: u64 = 0xaf63_dc4c_8601_ec8c;
        let expected = (after_a ^ 0xFF).wrapping_mul(0x0100_0000_01b3);
        assert_eq!(map(&["a"]).fingerprint(), expected);
        assert_eq!(map(&[]).fingerprint(), 0xcbf2_9ce4_8422_2325);
    }

    #[test]
    fn fingerprint_sees_file_boundaries_not_paths() {
        assert_ne!(
            map(&["ab", "c"]).fingerprint(),
            map(&["a", "bc"]).fingerprint()
        );
        let mut other = SourceMap::default();
        other.add(PathBuf::from("/elsewhere/x.chain"), "ab".into());
        other.add(PathBuf::from("/elsewhere/y.chain"), "c".into());
        assert_eq!(other.fingerprint(), map(&["ab", "c"]).fingerprint());
    }
}
