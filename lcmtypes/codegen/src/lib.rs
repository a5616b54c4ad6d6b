//! LCM type-definition parser and Rust generator.
//!
//! Parses the language lcm-gen 1.5 accepts (packages; structs; the primitive types `int8_t`,
//! `int16_t`, `int32_t`, `int64_t`, `byte`, `float`, `double`, `string`, `boolean`; fixed,
//! variable and multi-dimensional arrays; consts, also as array sizes; nested, self-referential
//! and other packages' types; `//` and `/* */` comments), computes fingerprints exactly as
//! lcm-gen does, and emits Rust types implementing `fluentpick_lcm::Message`.
//!
//! ```no_run
//! let out = lcm_codegen::Generator::new()
//!     .file("lcmtypes/fluentpick/franka_state_t.lcm")
//!     .generate()
//!     .unwrap();
//! std::fs::write("generated.rs", out.source).unwrap();
//! ```

pub mod ast;
pub mod emit;
mod error;
pub mod fingerprint;
mod lexer;
pub mod parser;
pub mod schema;

pub use emit::{GeneratedType, Options, Output};
pub use error::{Error, ErrorKind};
pub use parser::{parse_file, parse_str};
pub use schema::Schema;

use std::path::{Path, PathBuf};

/// Collects `.lcm` files and settings, then parses, checks and emits them together.
#[derive(Debug, Clone, Default)]
pub struct Generator {
    files: Vec<PathBuf>,
    sources: Vec<(PathBuf, String)>,
    options: Options,
}

impl Generator {
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds one `.lcm` file.
    pub fn file(mut self, path: impl AsRef<Path>) -> Self {
        self.files.push(path.as_ref().to_path_buf());
        self
    }

    /// Adds every `*.lcm` file in `dir` (not recursive), in name order.
    pub fn dir(mut self, dir: impl AsRef<Path>) -> Result<Self, Error> {
        self.files.extend(lcm_files(dir.as_ref())?);
        Ok(self)
    }

    /// Adds source text under a file name used in errors.
    pub fn source(mut self, name: impl AsRef<Path>, text: impl Into<String>) -> Self {
        self.sources
            .push((name.as_ref().to_path_buf(), text.into()));
        self
    }

    /// Puts an attribute line on the module of `package`, e.g. `#[doc(hidden)]`.
    pub fn module_attribute(mut self, package: &str, attr: &str) -> Self {
        self.options
            .module_attributes
            .push((package.to_string(), attr.to_string()));
        self
    }

    /// Emits `impl <module>::Sample` for every type (random valid values for tests).
    pub fn sample_module(mut self, module: &str) -> Self {
        self.options.sample_module = Some(module.to_string());
        self
    }

    /// The checked schema of all added files.
    pub fn schema(&self) -> Result<Schema, Error> {
        let mut files = Vec::new();
        for f in &self.files {
            files.push(parse_file(f)?);
        }
        for (name, text) in &self.sources {
            files.push(parse_str(text, name)?);
        }
        Schema::new(files)
    }

    /// Parses, checks and emits.
    pub fn generate(&self) -> Result<Output, Error> {
        emit::generate(&self.schema()?, &self.options)
    }

    /// The files added so far (for `cargo::rerun-if-changed`).
    pub fn files(&self) -> &[PathBuf] {
        &self.files
    }
}

/// `*.lcm` files directly in `dir`, sorted.
pub fn lcm_files(dir: &Path) -> Result<Vec<PathBuf>, Error> {
    let io = |e: std::io::Error| {
        Error::new(
            ErrorKind::Io,
            dir,
            ast::Pos::default(),
            format!("cannot list directory: {e}"),
        )
    };
    let mut out = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(io)? {
        let p = entry.map_err(io)?.path();
        if p.extension().is_some_and(|e| e == "lcm") {
            out.push(p);
        }
    }
    out.sort();
    Ok(out)
}
