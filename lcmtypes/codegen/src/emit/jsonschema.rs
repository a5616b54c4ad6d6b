//! A JSON Schema (draft 2020-12) per LCM type, describing the JSON form `Message::to_json`
//! produces, for tools that carry LCM messages as JSON (the MCAP export, the Foxglove bridge).
//!
//! Every member is a required property. Integers are `integer` with their range (`byte` is
//! 0–255); `boolean` and `string` are themselves; nested types are inlined as `object`; arrays
//! are arrays of their element (a fixed size gives `minItems` = `maxItems`), except that the
//! innermost dimension of a `byte` array is one base64 string (`contentEncoding`).
//!
//! Floats: JSON has no NaN or infinity. The strict schema says `number`, the only form
//! Foxglove's schema reader accepts for a float; the relaxed schema also allows the strings
//! `"NaN"`, `"inf"` and `"-inf"` (the form `to_json` writes non-finite values in), for the
//! messages that hold one. A type that contains itself (through a variable array) is given by
//! `$defs` and `$ref`, which Foxglove does not read; no fluentpick type does.

use crate::ast::{Dim, Member, Primitive, Struct, TypeRef};
use crate::schema::Schema;

/// Which float form the schema allows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Floats {
    /// Finite numbers only.
    Strict,
    /// Numbers, or `"NaN"`, `"inf"`, `"-inf"`.
    Relaxed,
}

/// The schema of `s` as JSON text.
pub fn json_schema(schema: &Schema, s: &Struct, floats: Floats) -> String {
    let mut e = Emitter {
        schema,
        floats,
        stack: Vec::new(),
        defs: Vec::new(),
        recursive: Vec::new(),
    };
    let body = e.object(s);
    let mut out = format!(
        "{{\"$schema\":\"https://json-schema.org/draft/2020-12/schema\",\"$id\":{},\"title\":{},",
        string(&format!("lcm:{}", s.name.full())),
        string(&s.name.full())
    );
    // The root's own fields follow; `body` starts with `{`.
    out.push_str(&body[1..body.len() - 1]);
    if !e.defs.is_empty() {
        out.push_str(",\"$defs\":{");
        let defs: Vec<String> = e
            .defs
            .iter()
            .map(|(name, def)| format!("{}:{def}", string(name)))
            .collect();
        out.push_str(&defs.join(","));
        out.push('}');
    }
    out.push('}');
    out
}

struct Emitter<'a> {
    schema: &'a Schema,
    floats: Floats,
    /// Types being inlined, outermost first.
    stack: Vec<String>,
    /// Definitions of the types met inside themselves.
    defs: Vec<(String, String)>,
    recursive: Vec<String>,
}

impl Emitter<'_> {
    fn object(&mut self, s: &Struct) -> String {
        self.stack.push(s.name.full());
        let props: Vec<String> = s
            .members
            .iter()
            .map(|m| format!("{}:{}", string(&m.name), self.member(m)))
            .collect();
        let required: Vec<String> = s.members.iter().map(|m| string(&m.name)).collect();
        self.stack.pop();
        let mut out = String::from("{\"type\":\"object\",");
        let doc = s.doc.join(" ");
        if !doc.trim().is_empty() {
            out.push_str(&format!("\"description\":{},", string(doc.trim())));
        }
        out.push_str(&format!(
            "\"properties\":{{{}}},\"required\":[{}],\"additionalProperties\":false}}",
            props.join(","),
            required.join(",")
        ));
        out
    }

    fn member(&mut self, m: &Member) -> String {
        let mut out = self.dims(m, &m.dims);
        let doc = m.doc.join(" ");
        if !doc.trim().is_empty() {
            // Insert the description after the opening brace.
            out.insert_str(1, &format!("\"description\":{},", string(doc.trim())));
        }
        out
    }

    fn dims(&mut self, m: &Member, dims: &[Dim]) -> String {
        let Some((first, rest)) = dims.split_first() else {
            return self.element(&m.ty);
        };
        if rest.is_empty() && m.ty == TypeRef::Primitive(Primitive::Byte) {
            return "{\"type\":\"string\",\"contentEncoding\":\"base64\"}".to_string();
        }
        let items = self.dims(m, rest);
        match first {
            Dim::Fixed { size, .. } => format!(
                "{{\"type\":\"array\",\"items\":{items},\"minItems\":{size},\"maxItems\":{size}}}"
            ),
            Dim::Variable { .. } => format!("{{\"type\":\"array\",\"items\":{items}}}"),
        }
    }

    fn element(&mut self, ty: &TypeRef) -> String {
        let p = match ty {
            TypeRef::Primitive(p) => *p,
            TypeRef::Struct(tn) => {
                let full = tn.full();
                if self.stack.contains(&full) {
                    if !self.recursive.contains(&full) {
                        self.recursive.push(full.clone());
                        if let Some(s) = self.schema.get(tn) {
                            // Defined once, outside the inlining that met it.
                            let saved = std::mem::take(&mut self.stack);
                            self.stack.push(full.clone());
                            let def = self.object(s);
                            self.stack = saved;
                            self.defs.push((full.clone(), def));
                        }
                    }
                    return format!("{{\"$ref\":{}}}", string(&format!("#/$defs/{full}")));
                }
                return match self.schema.get(tn) {
                    Some(s) => self.object(s),
                    None => "{}".to_string(),
                };
            }
        };
        let int = |lo: i64, hi: i64| {
            format!("{{\"type\":\"integer\",\"minimum\":{lo},\"maximum\":{hi}}}")
        };
        match p {
            Primitive::Int8 => int(i8::MIN.into(), i8::MAX.into()),
            Primitive::Int16 => int(i16::MIN.into(), i16::MAX.into()),
            Primitive::Int32 => int(i32::MIN.into(), i32::MAX.into()),
            Primitive::Int64 => int(i64::MIN, i64::MAX),
            Primitive::Byte => int(0, 255),
            Primitive::Boolean => "{\"type\":\"boolean\"}".to_string(),
            Primitive::String => "{\"type\":\"string\"}".to_string(),
            Primitive::Float | Primitive::Double => match self.floats {
                Floats::Strict => "{\"type\":\"number\"}".to_string(),
                Floats::Relaxed => "{\"anyOf\":[{\"type\":\"number\"},{\"type\":\"string\",\"enum\":[\"NaN\",\"inf\",\"-inf\"]}]}".to_string(),
            },
        }
    }
}

/// `text` as a JSON string literal.
fn string(text: &str) -> String {
    let mut out = String::with_capacity(text.len() + 2);
    out.push('"');
    for c in text.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\r' => out.push_str("\\r"),
            '\t' => out.push_str("\\t"),
            c if (c as u32) < 0x20 => out.push_str(&format!("\\u{:04x}", c as u32)),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn schema_of(src: &str) -> Schema {
        let f = crate::parse_str(src, std::path::Path::new("t.lcm")).unwrap();
        Schema::new(vec![f]).unwrap()
    }

    #[test]
    fn describes_every_member_with_its_range_and_shape() {
        let s = schema_of(
            "package p; struct a_t { int8_t i; byte b; double d[3]; int32_t n; \
             float f[n][2]; byte raw[n]; string s; boolean ok; }",
        );
        let out = json_schema(&s, &s.structs()[0], Floats::Strict);
        assert!(out.starts_with("{\"$schema\":"));
        assert!(out.contains("\"title\":\"p.a_t\",\"type\":\"object\""));
        assert!(out.contains("\"i\":{\"type\":\"integer\",\"minimum\":-128,\"maximum\":127}"));
        assert!(out.contains("\"b\":{\"type\":\"integer\",\"minimum\":0,\"maximum\":255}"));
        assert!(out.contains(
            "\"d\":{\"type\":\"array\",\"items\":{\"type\":\"number\"},\"minItems\":3,\"maxItems\":3}"
        ));
        assert!(out.contains("\"f\":{\"type\":\"array\",\"items\":{\"type\":\"array\",\"items\":{\"type\":\"number\"},\"minItems\":2,\"maxItems\":2}}"));
        assert!(out.contains("\"raw\":{\"type\":\"string\",\"contentEncoding\":\"base64\"}"));
        assert!(out.contains("\"required\":[\"i\",\"b\",\"d\",\"n\",\"f\",\"raw\",\"s\",\"ok\"]"));
        let relaxed = json_schema(&s, &s.structs()[0], Floats::Relaxed);
        assert!(relaxed.contains("\"enum\":[\"NaN\",\"inf\",\"-inf\"]"));
        assert!(!out.contains("NaN"));
    }

    #[test]
    fn inlines_nested_types_and_refers_to_recursive_ones() {
        let s = schema_of(
            "package p; struct leaf_t { int16_t v; } \
             struct tree_t { leaf_t leaf; int32_t n; tree_t kids[n]; }",
        );
        let tree = s
            .structs()
            .iter()
            .find(|t| t.name.name == "tree_t")
            .unwrap();
        let out = json_schema(&s, tree, Floats::Strict);
        assert!(out.contains("\"leaf\":{\"type\":\"object\",\"properties\":{\"v\":"));
        assert!(out.contains("\"items\":{\"$ref\":\"#/$defs/p.tree_t\"}"));
        assert!(out.contains("\"$defs\":{\"p.tree_t\":{\"type\":\"object\""));
    }

    #[test]
    fn escapes_descriptions() {
        assert_eq!(string("a\"b\\c\n\u{1}é"), "\"a\\\"b\\\\c\\n\\u0001é\"");
    }
}
