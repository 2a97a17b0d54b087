//! The build-script API (in the manner of prost-build): compile `.chain` models into Rust
//! modules under `OUT_DIR`, for `include!` (or `skychain_models::include_model!`).
//!
//! ```no_run
//! // The `main` of the build.rs of a crate that keeps its own models in `models/`:
//! if let Err(e) = skychain_compiler::codegen::compile_models("models") {
//!     eprintln!("{e}"); // the full rendered diagnostic, with the source snippet
//!     std::process::exit(1);
//! }
//! ```
//!
//! For every model it prints `cargo::rerun-if-changed` for the model and every file it
//! imports (not for the directory: cargo would scan it recursively, and an edit of an
//! unrelated file below it would rerun the build), and rewrites `OUT_DIR/<stem>.rs` only
//! when its content changed. A model added to the directory is picked up when the build
//! script next runs (`touch build.rs`).

use std::fmt;
use std::path::{Path, PathBuf};

use skychain_dsl::source::FsLoader;

/// Why a build failed.
#[derive(Debug, Clone, PartialEq)]
pub enum BuildError {
    /// Neither [`Config::out_dir`] nor `OUT_DIR` is set.
    NoOutDir,
    /// A file or directory could not be read or written.
    Io { path: PathBuf, message: String },
    /// A model has errors; `rendered` is the full codespan rendering of its diagnostics.
    Model { path: PathBuf, rendered: String },
}

impl fmt::Display for BuildError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            BuildError::NoOutDir => write!(f, "error: OUT_DIR is not set (not in a build script?)"),
            BuildError::Io { path, message } => write!(f, "error: {}: {message}", path.display()),
            BuildError::Model { path, rendered } => {
                write!(
                    f,
                    "{rendered}error: could not compile model {}",
                    path.display()
                )
            }
        }
    }
}

impl std::error::Error for BuildError {}

/// One compiled model.
#[derive(Debug, Clone, PartialEq)]
pub struct Compiled {
    /// The file stem: the module name (`fireball`).
    pub name: String,
    pub source: PathBuf,
    /// `OUT_DIR/<name>.rs`.
    pub output: PathBuf,
    /// False when the file already had this content (and was left untouched).
    pub changed: bool,
}

/// Options of a model build.
#[derive(Debug, Clone)]
pub struct Config {
    out_dir: Option<PathBuf>,
    copy_to: Option<PathBuf>,
    cargo_directives: bool,
}

impl Default for Config {
    fn default() -> Self {
        Self::new()
    }
}

impl Config {
    /// Output to `OUT_DIR`, with cargo directives.
    pub fn new() -> Self {
        Self {
            out_dir: None,
            copy_to: None,
            cargo_directives: true,
        }
    }

    /// Writes into `dir` instead of `OUT_DIR`.
    pub fn out_dir(mut self, dir: impl Into<PathBuf>) -> Self {
        self.out_dir = Some(dir.into());
        self
    }

    /// Also writes every generated module into `dir` (for reading; e.g. `src/out`).
    pub fn copy_to(mut self, dir: impl Into<PathBuf>) -> Self {
        self.copy_to = Some(dir.into());
        self
    }

    /// Whether to print `cargo::rerun-if-changed` lines (default: yes).
    pub fn cargo_directives(mut self, on: bool) -> Self {
        self.cargo_directives = on;
        self
    }

    /// Compiles every `*.chain` directly in `dir` (not in subdirectories), in name order.
    pub fn compile_dir(&self, dir: impl AsRef<Path>) -> Result<Vec<Compiled>, BuildError> {
        let dir = dir.as_ref();
        let io = |e: std::io::Error| BuildError::Io {
            path: dir.to_path_buf(),
            message: e.to_string(),
        };
        let mut files = Vec::new();
        for entry in std::fs::read_dir(dir).map_err(io)? {
            let path = entry.map_err(io)?.path();
            if path.is_file() && path.extension().is_some_and(|e| e == "chain") {
                files.push(path);
            }
        }
        files.sort();
        self.compile(&files)
    }

    /// Compiles the given model files; every model is compiled and the first failure is
    /// returned (its diagnostics rendered).
    pub fn compile(&self, files: &[PathBuf]) -> Result<Vec<Compiled>, BuildError> {
        let out_dir = match &self.out_dir {
            Some(d) => d.clone(),
            None => std::env::var_os("OUT_DIR")
                .map(PathBuf::from)
                .ok_or(BuildError::NoOutDir)?,
        };
        let mut out = Vec::with_capacity(files.len());
        for path in files {
            out.push(self.compile_one(path, &out_dir)?);
        }
        Ok(out)
    }

    fn compile_one(&self, path: &Path, out_dir: &Path) -> Result<Compiled, BuildError> {
        let checked =
            skychain_dsl::check_file(path, &FsLoader).map_err(|message| BuildError::Io {
                path: path.to_path_buf(),
                message,
            })?;
        if self.cargo_directives {
            println!("cargo::rerun-if-changed={}", path.display());
            for id in 1..checked.sources.len() {
                println!(
                    "cargo::rerun-if-changed={}",
                    checked.sources.path(id).display()
                );
            }
        }
        let model_error = |rendered: String| BuildError::Model {
            path: path.to_path_buf(),
            rendered,
        };
        let Some(module) = checked.module.as_ref() else {
            return Err(model_error(checked.render()));
        };
        if self.cargo_directives && !checked.diagnostics.is_empty() {
            for line in checked.render().lines() {
                println!("cargo::warning={line}");
            }
        }
        let code = super::emit(module, &source_name(path), checked.sources.fingerprint())
            .map_err(|d| model_error(skychain_dsl::diagnostic::render(&checked.sources, &d)))?;
        let name = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        let output = out_dir.join(format!("{name}.rs"));
        let changed = write_if_changed(&output, &code)?;
        if let Some(dir) = &self.copy_to {
            let io = |e: std::io::Error| BuildError::Io {
                path: dir.clone(),
                message: e.to_string(),
            };
            std::fs::create_dir_all(dir).map_err(io)?;
            write_if_changed(&dir.join(format!("{name}.rs")), &code)?;
        }
        Ok(Compiled {
            name,
            source: path.to_path_buf(),
            output,
            changed,
        })
    }
}

/// `models/fireball.chain` for `../models/fireball.chain`: the parent directory's name and
/// the file name, independent of where the build runs (the generated text stays stable).
fn source_name(path: &Path) -> String {
    let file = path
        .file_name()
        .map(|f| f.to_string_lossy().into_owned())
        .unwrap_or_default();
    match path.parent().and_then(Path::file_name) {
        Some(dir) => format!("{}/{file}", dir.to_string_lossy()),
        None => file,
    }
}

/// Writes `text` unless the file already holds it; true when it wrote.
fn write_if_changed(path: &Path, text: &str) -> Result<bool, BuildError> {
    if std::fs::read_to_string(path).is_ok_and(|old| old == text) {
        return Ok(false);
    }
    std::fs::write(path, text).map_err(|e| BuildError::Io {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    Ok(true)
}

/// Compiles every top-level `*.chain` of `dir` into `OUT_DIR` with the default [`Config`].
pub fn compile_models(dir: impl AsRef<Path>) -> Result<Vec<Compiled>, BuildError> {
    Config::new().compile_dir(dir)
}
