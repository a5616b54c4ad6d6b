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

/// Applies `key=value` overrides (`--set franka.address="10.0.0.2"`) to the TOML `text`: `key` is
/// dotted through tables, `value` is a TOML value (`0.5`, `true`, `"text"`, `[1, 2]`), or taken
/// as a string when it is not one (`--set backend=franka`). The result goes through the node's
/// own parsing and checks, so an unknown key or a bad value is refused there by name.
pub fn apply_overrides(
    text: &str,
    origin: &str,
    overrides: &[String],
) -> Result<String, ConfigError> {
    let mut table: toml::Table = toml::from_str(text).map_err(|e| ConfigError::Parse {
        path: origin.to_string(),
        message: e.to_string(),
    })?;
    for o in overrides {
        let bad = |message: &str| ConfigError::Parse {
            path: format!("--set {o}"),
            message: message.to_string(),
        };
        let (key, raw) = o.split_once('=').ok_or_else(|| bad("expected KEY=VALUE"))?;
        let path: Vec<&str> = key.trim().split('.').collect();
        if path.iter().any(|p| p.is_empty()) {
            return Err(bad("empty key"));
        }
        let value = toml::from_str::<toml::Table>(&format!("v = {raw}"))
            .ok()
            .and_then(|mut t| t.remove("v"))
            .unwrap_or_else(|| toml::Value::String(raw.to_string()));
        let (last, tables) = path.split_last().expect("split gives one part at least");
        let mut at = &mut table;
        for (i, part) in tables.iter().enumerate() {
            let entry = at
                .entry(part.to_string())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()));
            at = entry.as_table_mut().ok_or_else(|| {
                bad(&format!(
                    "`{}` is a value, not a table",
                    path[..=i].join(".")
                ))
            })?;
        }
        at.insert(last.to_string(), value);
    }
    Ok(toml::to_string(&table).expect("a TOML table serialises"))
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

    #[test]
    fn overrides_set_nested_keys_with_toml_values_or_strings() {
        let text = "backend = \"sim\"\n[franka]\naddress = \"172.16.0.2\"\n[rates]\nhz = 1.0\n";
        let set = |o: &[&str]| {
            let o: Vec<String> = o.iter().map(|s| s.to_string()).collect();
            apply_overrides(text, "shim.toml", &o)
        };
        let out: toml::Table = toml::from_str(
            &set(&[
                "backend=franka",
                "franka.address=\"10.0.0.2\"",
                "rates.hz=2.5",
                "new.flag=true",
            ])
            .unwrap(),
        )
        .unwrap();
        assert_eq!(out["backend"].as_str(), Some("franka"));
        assert_eq!(out["franka"]["address"].as_str(), Some("10.0.0.2"));
        assert_eq!(out["rates"]["hz"].as_float(), Some(2.5));
        assert_eq!(out["new"]["flag"].as_bool(), Some(true));
        let not_table = set(&["backend.x=1"]).unwrap_err().to_string();
        assert_eq!(
            not_table,
            "--set backend.x=1: `backend` is a value, not a table"
        );
        assert!(
            set(&["backend"])
                .unwrap_err()
                .to_string()
                .contains("KEY=VALUE")
        );
        assert!(
            set(&["a..b=1"])
                .unwrap_err()
                .to_string()
                .contains("empty key")
        );
        // The node's own parsing still refuses what it does not know, by name.
        let unknown = from_toml_str::<Rate>(
            &apply_overrides("hz = 1.0", "a.toml", &["hertz=2".into()]).unwrap(),
            "a.toml --set",
        )
        .unwrap_err()
        .to_string();
        assert!(unknown.contains("hertz"), "{unknown}");
    }
}
