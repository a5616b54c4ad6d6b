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

/// Reads, parses and validates a file.
pub fn load<T: NodeConfig>(path: &Path) -> Result<T, T::Error> {
    let origin = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
        path: origin.clone(),
        source,
    })?;
    from_toml_str(&text, &origin)
}

#[cfg(test)]
mod tests {
    use super::*;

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
