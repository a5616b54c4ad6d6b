//! Rust names for LCM names: CamelCase types without `_t`, raw identifiers for keywords.

/// Strict and reserved Rust keywords (2024 edition) that need `r#` as identifiers.
const KEYWORDS: &[&str] = &[
    "as", "async", "await", "break", "const", "continue", "dyn", "else", "enum", "extern", "false",
    "fn", "for", "gen", "if", "impl", "in", "let", "loop", "match", "mod", "move", "mut", "pub",
    "ref", "return", "static", "struct", "trait", "true", "type", "unsafe", "use", "where",
    "while", "abstract", "become", "box", "do", "final", "macro", "override", "priv", "try",
    "typeof", "unsized", "virtual", "yield",
];

/// Keywords that cannot be raw identifiers: these get a trailing underscore instead.
const NOT_RAW: &[&str] = &["self", "Self", "super", "crate", "_"];

/// A field, const or module name as a Rust identifier.
pub fn ident(name: &str) -> String {
    if NOT_RAW.contains(&name) {
        format!("{name}_")
    } else if KEYWORDS.contains(&name) {
        format!("r#{name}")
    } else {
        name.to_string()
    }
}

/// `franka_state_t` -> `FrankaState`; `None` when nothing usable is left.
pub fn type_ident(lcm_name: &str) -> Option<String> {
    let base = lcm_name.strip_suffix("_t").unwrap_or(lcm_name);
    let mut out = String::new();
    for part in base.split('_').filter(|p| !p.is_empty()) {
        let mut cs = part.chars();
        if let Some(c) = cs.next() {
            out.extend(c.to_uppercase());
            out.push_str(cs.as_str());
        }
    }
    let first = out.chars().next()?;
    if !first.is_ascii_alphabetic() || NOT_RAW.contains(&out.as_str()) {
        return None;
    }
    Some(if KEYWORDS.contains(&out.as_str()) {
        format!("r#{out}")
    } else {
        out
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names() {
        assert_eq!(type_ident("franka_state_t").unwrap(), "FrankaState");
        assert_eq!(type_ident("example_t").unwrap(), "Example");
        assert_eq!(type_ident("RGB_image_t").unwrap(), "RGBImage");
        assert_eq!(type_ident("pose3d").unwrap(), "Pose3d");
        assert_eq!(type_ident("self_t"), None);
        assert_eq!(type_ident("_3d_t"), None);
        assert_eq!(ident("type"), "r#type");
        assert_eq!(ident("self"), "self_");
        assert_eq!(ident("utime"), "utime");
    }
}
