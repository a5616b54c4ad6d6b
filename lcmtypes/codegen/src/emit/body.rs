//! Method bodies: encode, decode, JSON, sampling and defaults, generated per member by walking
//! its dimensions outside-in. Loop variables carry the dimension depth (`e0`, `n1`, `x2`) so
//! nested loops never shadow each other; members are always reached through `self.`/`s.`, so
//! member names cannot collide with locals.

use super::Ctx;
use crate::ast::{Dim, Member, Primitive, Struct, TypeRef};

const RT: &str = "::fluentpick_lcm";

pub(super) fn rust_type(ctx: &Ctx<'_>, ty: &TypeRef, dims: &[Dim]) -> String {
    match dims.split_first() {
        None => match ty {
            TypeRef::Primitive(p) => prim_type(*p).to_string(),
            TypeRef::Struct(tn) => ctx.type_path(tn),
        },
        Some((Dim::Fixed { size, .. }, rest)) => format!("[{}; {size}]", rust_type(ctx, ty, rest)),
        Some((Dim::Variable { .. }, rest)) => {
            format!("::std::vec::Vec<{}>", rust_type(ctx, ty, rest))
        }
    }
}

pub(super) fn prim_type(p: Primitive) -> &'static str {
    match p {
        Primitive::Int8 => "i8",
        Primitive::Int16 => "i16",
        Primitive::Int32 => "i32",
        Primitive::Int64 => "i64",
        Primitive::Byte => "u8",
        Primitive::Float => "f32",
        Primitive::Double => "f64",
        Primitive::String => "::std::string::String",
        Primitive::Boolean => "bool",
    }
}

/// The `put::` / `Reader` method for a primitive.
fn prim_fn(p: Primitive) -> &'static str {
    match p {
        Primitive::Int8 => "i8",
        Primitive::Int16 => "i16",
        Primitive::Int32 => "i32",
        Primitive::Int64 => "i64",
        Primitive::Byte => "u8",
        Primitive::Float => "f32",
        Primitive::Double => "f64",
        Primitive::String => "string",
        Primitive::Boolean => "boolean",
    }
}

pub(super) fn default_expr(ctx: &Ctx<'_>, ty: &TypeRef, dims: &[Dim]) -> String {
    match dims.split_first() {
        None => match ty {
            TypeRef::Primitive(Primitive::String) => "::std::string::String::new()".into(),
            TypeRef::Primitive(Primitive::Boolean) => "false".into(),
            TypeRef::Primitive(Primitive::Float) => "0.0f32".into(),
            TypeRef::Primitive(Primitive::Double) => "0.0f64".into(),
            TypeRef::Primitive(p) => format!("0{}", prim_type(*p)),
            TypeRef::Struct(tn) => format!(
                "<{} as ::core::default::Default>::default()",
                ctx.type_path(tn)
            ),
        },
        Some((Dim::Variable { .. }, _)) => "::std::vec::Vec::new()".into(),
        Some((Dim::Fixed { size, .. }, rest)) => {
            let copy = matches!(ty, TypeRef::Primitive(p) if *p != Primitive::String)
                && rest.iter().all(|d| matches!(d, Dim::Fixed { .. }));
            let inner = default_expr(ctx, ty, rest);
            if copy {
                format!("[{inner}; {size}]")
            } else {
                format!("::core::array::from_fn(|_| {inner})")
            }
        }
    }
}

fn len_expr(owner: &str, member: &str) -> String {
    format!("{owner}.{}", super::names::ident(member))
}

/// `place` as a method receiver: auto-deref makes `*e0` unnecessary there.
fn recv(place: &str) -> &str {
    place.strip_prefix('*').unwrap_or(place)
}

/// The `Reader` method that decodes a whole innermost fixed-size array of a number type at once
/// (strings and booleans go element by element).
fn numeric_array_fn(ty: &TypeRef, rest: &[Dim]) -> Option<String> {
    use Primitive::*;
    match ty {
        TypeRef::Primitive(p @ (Int8 | Int16 | Int32 | Int64 | Float | Double))
            if rest.is_empty() =>
        {
            Some(format!("{}s", prim_fn(*p)))
        }
        _ => None,
    }
}

fn is_bytes(ty: &TypeRef, rest: &[Dim]) -> bool {
    rest.is_empty() && *ty == TypeRef::Primitive(Primitive::Byte)
}

/// Statements appending `place` (of the type `ty` with `dims`) to `buf`.
pub(super) fn encode(m: &Member, place: &str, dims: &[Dim], depth: usize, out: &mut String) {
    let ind = "    ".repeat(depth + 3);
    let field = &m.name;
    match dims.split_first() {
        None => match &m.ty {
            TypeRef::Primitive(Primitive::String) => out.push_str(&format!(
                "{ind}{RT}::codec::put::string(buf, \"{field}\", &{place})?;\n"
            )),
            TypeRef::Primitive(p) => out.push_str(&format!(
                "{ind}{RT}::codec::put::{}(buf, {place});\n",
                prim_fn(*p)
            )),
            TypeRef::Struct(_) => out.push_str(&format!(
                "{ind}{RT}::Message::encode_body(&{place}, buf)?;\n"
            )),
        },
        Some((d, rest)) => {
            if let Dim::Variable { member } = d {
                let len = len_expr("self", member);
                out.push_str(&format!(
                    "{ind}{RT}::codec::put::check_len(\"{field}\", {len} as i64, {r}.len())?;\n",
                    r = recv(place)
                ));
            }
            if is_bytes(&m.ty, rest) {
                out.push_str(&format!(
                    "{ind}buf.extend_from_slice(&{r}[..]);\n",
                    r = recv(place)
                ));
                return;
            }
            let e = format!("e{depth}");
            out.push_str(&format!("{ind}for {e} in {r}.iter() {{\n", r = recv(place)));
            encode(m, &format!("*{e}"), rest, depth + 1, out);
            out.push_str(&format!("{ind}}}\n"));
        }
    }
}

#[derive(Clone, Copy, PartialEq)]
pub(super) enum Fill {
    /// from a `Reader` named `r`
    Decode,
    /// from a sampler named `g`
    Sample,
}

/// Statements filling `place` (already holding a default value) by decoding or sampling.
pub(super) fn fill(
    ctx: &Ctx<'_>,
    m: &Member,
    place: &str,
    dims: &[Dim],
    depth: usize,
    mode: Fill,
    out: &mut String,
) {
    let ind = "    ".repeat(depth + 2);
    let field = &m.name;
    match dims.split_first() {
        None => {
            out.push_str(&format!("{ind}{place} = {};\n", base_value(ctx, m, mode)));
        }
        Some((Dim::Fixed { size, .. }, rest)) => {
            if mode == Fill::Decode && is_bytes(&m.ty, rest) {
                out.push_str(&format!(
                    "{ind}{r}.copy_from_slice(r.take({size})?);\n",
                    r = recv(place)
                ));
                return;
            }
            if let (Fill::Decode, Some(array_fn)) = (mode, numeric_array_fn(&m.ty, rest)) {
                out.push_str(&format!(
                    "{ind}r.{array_fn}(&mut {r}[..])?;\n",
                    r = recv(place)
                ));
                return;
            }
            let e = format!("e{depth}");
            out.push_str(&format!(
                "{ind}for {e} in {r}.iter_mut() {{\n",
                r = recv(place)
            ));
            fill(ctx, m, &format!("*{e}"), rest, depth + 1, mode, out);
            out.push_str(&format!("{ind}}}\n"));
        }
        Some((Dim::Variable { member }, rest)) => {
            let n = format!("n{depth}");
            let len = len_expr("s", member);
            match mode {
                Fill::Decode => {
                    let min = element_min_size(ctx, &m.ty, rest);
                    out.push_str(&format!(
                        "{ind}let {n} = r.array_len_sized(\"{field}\", {len} as i64, {min})?;\n"
                    ));
                    if is_bytes(&m.ty, rest) {
                        out.push_str(&format!("{ind}{place} = r.take({n})?.to_vec();\n"));
                        return;
                    }
                    // capacity grows with what is actually decoded, not with a claimed count
                    out.push_str(&format!(
                        "{ind}{place} = ::std::vec::Vec::with_capacity({n}.min(4096));\n"
                    ));
                }
                Fill::Sample => {
                    out.push_str(&format!("{ind}let {n} = ({len}).max(0) as usize;\n"));
                    out.push_str(&format!(
                        "{ind}{place} = ::std::vec::Vec::with_capacity({n});\n"
                    ));
                }
            }
            let x = format!("x{depth}");
            let r = recv(place);
            out.push_str(&format!("{ind}for _ in 0..{n} {{\n"));
            match rest.first() {
                None => {
                    out.push_str(&format!(
                        "{ind}    {r}.push({});\n",
                        base_value(ctx, m, mode)
                    ));
                }
                Some(inner) => {
                    // a variable inner dimension assigns its Vec first; a fixed one fills in place
                    let init = match inner {
                        Dim::Variable { .. } => String::new(),
                        Dim::Fixed { .. } => format!(" = {}", default_expr(ctx, &m.ty, rest)),
                    };
                    out.push_str(&format!(
                        "{ind}    let mut {x}: {}{init};\n",
                        rust_type(ctx, &m.ty, rest)
                    ));
                    fill(ctx, m, &x, rest, depth + 1, mode, out);
                    out.push_str(&format!("{ind}    {r}.push({x});\n"));
                }
            }
            out.push_str(&format!("{ind}}}\n"));
        }
    }
}

/// The expression producing one scalar of the member's base type.
fn base_value(ctx: &Ctx<'_>, m: &Member, mode: Fill) -> String {
    match (&m.ty, mode) {
        (TypeRef::Primitive(p), Fill::Decode) => format!("r.{}()?", prim_fn(*p)),
        (TypeRef::Primitive(p), Fill::Sample) => format!("g.{}()", prim_fn(*p)),
        (TypeRef::Struct(tn), Fill::Decode) => {
            format!("<{} as {RT}::Message>::decode_body(r)?", ctx.type_path(tn))
        }
        (TypeRef::Struct(tn), Fill::Sample) => {
            let t = ctx.opts.sample_module.as_deref().unwrap_or("crate");
            format!("<{} as {t}::Sample>::sample(g)", ctx.type_path(tn))
        }
    }
}

/// A runtime expression for the least bytes one element (of `ty` with dims `rest`) occupies,
/// so a claimed count can be checked against what is left before anything is allocated.
fn element_min_size(ctx: &Ctx<'_>, ty: &TypeRef, rest: &[Dim]) -> String {
    let mut expr = format!("{}usize", ctx.schema.type_min_size(ty));
    for d in rest {
        match d {
            Dim::Fixed { size, .. } => expr = format!("{expr}.saturating_mul({size})"),
            Dim::Variable { member } => {
                expr = format!(
                    "{expr}.saturating_mul(({}).max(0) as usize)",
                    len_expr("s", member)
                )
            }
        }
    }
    expr
}

/// An expression turning `place` into a `serde_json::Value`.
pub(super) fn json(m: &Member, place: &str, dims: &[Dim], depth: usize) -> String {
    match dims.split_first() {
        None => match &m.ty {
            TypeRef::Primitive(Primitive::Float) => format!("{RT}::codec::json::f32({place})"),
            TypeRef::Primitive(Primitive::Double) => format!("{RT}::codec::json::f64({place})"),
            TypeRef::Primitive(Primitive::String) => {
                format!("::serde_json::Value::from({r}.as_str())", r = recv(place))
            }
            TypeRef::Primitive(_) => format!("::serde_json::Value::from({place})"),
            TypeRef::Struct(_) => format!("{RT}::Message::to_json(&{place})"),
        },
        Some((_, rest)) => {
            let e = format!("e{depth}");
            format!(
                "::serde_json::Value::Array({r}.iter().map(|{e}| {}).collect())",
                json(m, &format!("*{e}"), rest, depth + 1),
                r = recv(place)
            )
        }
    }
}

pub(super) fn is_length_member(s: &Struct, m: &Member) -> bool {
    s.length_members().contains(&m.name.as_str())
}
