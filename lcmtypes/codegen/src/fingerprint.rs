//! lcm-gen's fingerprint: a hash of member names, primitive type names and dimensions, plus
//! the fingerprints of nested struct types, rotated left by one.

use crate::ast::{Dim, Struct, TypeRef};

/// `((v << 8) ^ (v >> 55)) + c` on a signed 64-bit value and a signed char, as in lcmgen.c.
fn update(v: i64, c: i8) -> i64 {
    (v.wrapping_shl(8) ^ (v >> 55)).wrapping_add(c as i64)
}

/// A string is hashed as its length (truncated to a char, as C does) and then its bytes.
fn update_str(mut v: i64, s: &str) -> i64 {
    v = update(v, s.len() as u8 as i8);
    for b in s.bytes() {
        v = update(v, b as i8);
    }
    v
}

/// The struct's own hash, before nested types are added: lcm-gen's `hash` for the struct.
pub fn base_hash(s: &Struct) -> u64 {
    let mut v: i64 = 0x12345678;
    for m in &s.members {
        v = update_str(v, &m.name);
        if let TypeRef::Primitive(p) = m.ty {
            v = update_str(v, p.lcm_name());
        }
        v = update(v, m.dims.len() as u8 as i8);
        for d in &m.dims {
            match d {
                Dim::Fixed { text, .. } => {
                    v = update(v, 0);
                    v = update_str(v, text);
                }
                Dim::Variable { member } => {
                    v = update(v, 1);
                    v = update_str(v, member);
                }
            }
        }
    }
    v as u64
}

/// The full fingerprint: `rotl1(base + Σ child)` over non-primitive members, where a type
/// already being hashed (recursion) contributes 0. `lookup` finds nested struct definitions.
pub fn fingerprint<'a>(
    s: &'a Struct,
    lookup: &dyn Fn(&crate::ast::TypeName) -> Option<&'a Struct>,
) -> u64 {
    let mut stack: Vec<String> = Vec::new();
    recursive(s, lookup, &mut stack)
}

fn recursive<'a>(
    s: &'a Struct,
    lookup: &dyn Fn(&crate::ast::TypeName) -> Option<&'a Struct>,
    stack: &mut Vec<String>,
) -> u64 {
    let full = s.name.full();
    if stack.contains(&full) {
        return 0;
    }
    stack.push(full);
    let mut h = base_hash(s);
    for m in &s.members {
        if let TypeRef::Struct(tn) = &m.ty {
            // unknown types are rejected before fingerprints are asked for; 0 keeps this total
            let child = lookup(tn).map_or(0, |c| recursive(c, lookup, stack));
            h = h.wrapping_add(child);
        }
    }
    stack.pop();
    h.rotate_left(1)
}
