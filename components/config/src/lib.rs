//! Every node reads its configuration the same way: TOML parsed with serde (types use
//! `deny_unknown_fields` and defaults), then checked by the node's own `validate`. Errors name
//! the file (or `<default ...>`) and, for a bad value, the key.

use serde::de::DeserializeOwned;
use std::borrow::Cow;
use std::path::Path;

/// Why a configuration could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    #[error("{path}: cannot read: {source}")]
    Read {
        path: String,
        #[source]
        source: std::io::Error,
    },
    /// toml's message names the line, the column and the key.
    #[error("{path}: {message}")]
    Parse { path: String, message: String },
    #[error("{path}: `{key}`: {message}")]
    Invalid {
        path: String,
        /// Usually a literal; owned where it is built, e.g. `objects[2].mass`.
        key: Cow<'static, str>,
        message: String,
    },
}

impl ConfigError {
    /// A value out of range: `key` is its dotted name (`&'static str` or `String`).
    pub fn invalid(
        path: &str,
        key: impl Into<Cow<'static, str>>,
        message: impl Into<String>,
    ) -> Self {
        ConfigError::Invalid {
            path: path.to_string(),
            key: key.into(),
            message: message.into(),
        }
    }
}

/// A node's configuration: parsed from TOML, then checked as a whole.
pub trait NodeConfig: DeserializeOwned {
    /// [`ConfigError`], or a node's own error that can carry one (e.g. with a nested file's).
    type Error: From<ConfigError>;
    /// Range and consistency checks; `origin` names the source in errors.
    fn validate(&self, origin: &str) -> Result<(), Self::Error>;
}

/// Parses and validates; `origin` names the source in errors (a path, or `<default>`).
pub fn from_toml_str<T: NodeConfig>(text: &str, origin: &str) -> Result<T, T::Error> {
    let cfg: T = toml::from_str(text).map_err(|e| ConfigError::Parse {
        path: origin.to_string(),
        message: e.to_string(),
    })?;
    cfg.validate(origin)?;
    Ok(cfg)
}

/// The largest configuration or scenario file read, bytes: the shipped ones are a few kB.
pub const MAX_CONFIG_BYTES: u64 = 1 << 20;

/// Reads a whole file of at most `max_bytes`: a larger one (a wrong path, a device, a hostile
/// file) is an `InvalidData` error before more than that is read into memory.
pub fn read_limited(path: &Path, max_bytes: u64) -> std::io::Result<Vec<u8>> {
    use std::io::Read;
    let mut bytes = Vec::new();
    std::fs::File::open(path)?
        .take(max_bytes.saturating_add(1))
        .read_to_end(&mut bytes)?;
    if bytes.len() as u64 > max_bytes {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("larger than the {max_bytes} bytes such a file may have"),
        ));
    }
    Ok(bytes)
}

/// As [`read_limited`], as UTF-8 text.
pub fn read_text_limited(path: &Path, max_bytes: u64) -> std::io::Result<String> {
    String::from_utf8(read_limited(path, max_bytes)?)
        .map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidData, e))
}

/// Reads (at most [`MAX_CONFIG_BYTES`]), parses and validates a file.
pub fn load<T: NodeConfig>(path: &Path) -> Result<T, T::Error> {
    let origin = path.display().to_string();
    let text = read_text_limited(path, MAX_CONFIG_BYTES).map_err(|source| ConfigError::Read {
        path: origin.clone(),
        source,
    })?;
    from_toml_str(&text, &origin)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_larger_than_its_bound_is_refused_before_it_is_read_whole() {
        let dir = std::env::temp_dir().join(format!("fp-config-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("big.toml");
        std::fs::write(&path, vec![b'#'; 2000]).unwrap();
        assert_eq!(read_limited(&path, 2000).unwrap().len(), 2000);
        let e = read_limited(&path, 1999).unwrap_err();
        assert_eq!(e.kind(), std::io::ErrorKind::InvalidData);
        assert!(e.to_string().contains("1999 bytes"), "{e}");
        std::fs::write(&path, [0xff, 0xfe]).unwrap();
        assert!(read_text_limited(&path, 10).is_err(), "not UTF-8");
        // /dev/zero never ends: the bound is what stops the read.
        assert!(read_limited(Path::new("/dev/zero"), 1 << 16).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[derive(Debug, serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Rate {
        hz: f64,
    }

    impl NodeConfig for Rate {
        type Error = ConfigError;
        fn validate(&self, origin: &str) -> Result<(), ConfigError> {
            if self.hz > 0.0 {
                Ok(())
            } else {
                Err(ConfigError::invalid(origin, "hz", "must be positive"))
            }
        }
    }

    #[test]
    fn errors_name_the_file_and_the_key() {
        assert_eq!(
            from_toml_str::<Rate>("hz = 10.0", "a.toml").unwrap().hz,
            10.0
        );
        let bad = from_toml_str::<Rate>("hz = -1.0", "a.toml")
            .unwrap_err()
            .to_string();
        assert_eq!(bad, "a.toml: `hz`: must be positive");
        let unknown = from_toml_str::<Rate>("hz = 1.0\nhertz = 2.0", "a.toml")
            .unwrap_err()
            .to_string();
        assert!(
            unknown.starts_with("a.toml: ")
                && unknown.contains("hertz")
                && unknown.contains("line 2"),
            "{unknown}"
        );
        let missing = load::<Rate>(Path::new("/nonexistent/rate.toml"))
            .unwrap_err()
            .to_string();
        assert!(
            missing.starts_with("/nonexistent/rate.toml: cannot read: "),
            "{missing}"
        );
        let dir = std::env::temp_dir().join(format!("fluentpick-config-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let (bad_value, bad_syntax) = (dir.join("bad-value.toml"), dir.join("bad-syntax.toml"));
        std::fs::write(&bad_value, "hz = 0.0\n").unwrap();
        std::fs::write(&bad_syntax, "hz = 1.0\n\nhz = = 2.0\n").unwrap();
        let value = load::<Rate>(&bad_value).unwrap_err().to_string();
        let syntax = load::<Rate>(&bad_syntax).unwrap_err().to_string();
        std::fs::remove_dir_all(&dir).unwrap();
        assert_eq!(
            value,
            format!("{}: `hz`: must be positive", bad_value.display())
        );
        assert!(
            syntax.starts_with(&format!("{}: ", bad_syntax.display())) && syntax.contains("line 3"),
            "{syntax}"
        );
        let built = ConfigError::invalid("a.toml", format!("rates[{}].hz", 2), "must be positive");
        assert_eq!(built.to_string(), "a.toml: `rates[2].hz`: must be positive");
    }
}
