//! A checked set of structs from one or more files: every referenced type exists, names are
//! unique, nothing contains itself inline. Answers fingerprints and minimum encoded sizes.

use crate::ast::*;
use crate::error::{Error, ErrorKind};
use std::collections::HashMap;

#[derive(Debug, Clone)]
pub struct Schema {
    structs: Vec<Struct>,
    index: HashMap<String, usize>,
}

impl Schema {
    /// Checks the structs of all `files` together (types may refer across files and packages).
    pub fn new(files: Vec<LcmFile>) -> Result<Self, Error> {
        let mut structs: Vec<Struct> = Vec::new();
        let mut index = HashMap::new();
        for f in files {
            for s in f.structs {
                let full = s.name.full();
                if let Some(&prev) = index.get(&full) {
                    let p: &Struct = &structs[prev];
                    return Err(Error::new(
                        ErrorKind::DuplicateType,
                        &s.file,
                        s.pos,
                        format!(
                            "type {full} is already defined at {}:{}:{}",
                            p.file.display(),
                            p.pos.line,
                            p.pos.column
                        ),
                    ));
                }
                index.insert(full, structs.len());
                structs.push(s);
            }
        }
        let schema = Schema { structs, index };
        for s in &schema.structs {
            for m in &s.members {
                if let TypeRef::Struct(tn) = &m.ty {
                    if schema.get(tn).is_none() {
                        return Err(Error::new(
                            ErrorKind::UnknownType,
                            &s.file,
                            m.pos,
                            format!("unknown type '{}' for member '{}'", tn.full(), m.name),
                        ));
                    }
                }
            }
        }
        for s in &schema.structs {
            schema.check_finite(s, &mut Vec::new())?;
        }
        Ok(schema)
    }

    pub fn structs(&self) -> &[Struct] {
        &self.structs
    }

    pub fn get(&self, name: &TypeName) -> Option<&Struct> {
        self.index.get(&name.full()).map(|&i| &self.structs[i])
    }

    /// lcm-gen's fingerprint of a struct in this schema.
    pub fn fingerprint(&self, s: &Struct) -> u64 {
        crate::fingerprint::fingerprint(s, &|tn| self.get(tn))
    }

    /// Members whose type is held inline (no variable dimension): these must not form a cycle.
    fn inline_children<'a>(
        &'a self,
        s: &'a Struct,
    ) -> impl Iterator<Item = (&'a Member, &'a Struct)> + 'a {
        s.members.iter().filter_map(move |m| match &m.ty {
            TypeRef::Struct(tn) if m.dims.iter().all(|d| matches!(d, Dim::Fixed { .. })) => {
                self.get(tn).map(|c| (m, c))
            }
            _ => None,
        })
    }

    fn check_finite<'a>(&'a self, s: &'a Struct, path: &mut Vec<&'a Struct>) -> Result<(), Error> {
        if path.iter().any(|p| p.name == s.name) {
            let root = path[0];
            let m = self
                .inline_children(root)
                .find(|(_, c)| path.get(1).map_or(c.name == s.name, |n| c.name == n.name))
                .map(|(m, _)| m);
            let pos = m.map_or(root.pos, |m| m.pos);
            return Err(Error::new(
                ErrorKind::InfiniteSize,
                &root.file,
                pos,
                format!(
                    "{} contains itself without a variable-length array in between (infinite size); use a variable-length array",
                    root.name.full()
                ),
            ));
        }
        path.push(s);
        for (_, c) in self.inline_children(s) {
            if path[0].name == c.name || !path.iter().any(|p| p.name == c.name) {
                self.check_finite(c, path)?;
            }
        }
        path.pop();
        Ok(())
    }

    /// Smallest number of bytes an encoded value occupies (variable arrays count as empty).
    pub fn min_size(&self, s: &Struct) -> usize {
        s.members
            .iter()
            .map(|m| {
                if m.dims.iter().any(|d| matches!(d, Dim::Variable { .. })) {
                    return 0;
                }
                let n: usize = m
                    .dims
                    .iter()
                    .map(|d| match d {
                        Dim::Fixed { size, .. } => *size,
                        Dim::Variable { .. } => 0,
                    })
                    .fold(1usize, |a, b| a.saturating_mul(b));
                n.saturating_mul(self.type_min_size(&m.ty))
            })
            .fold(0usize, |a, b| a.saturating_add(b))
    }

    pub fn type_min_size(&self, t: &TypeRef) -> usize {
        match t {
            TypeRef::Primitive(p) => p.min_size(),
            // finite (checked in `new`), so this recursion terminates
            TypeRef::Struct(tn) => self.get(tn).map_or(0, |c| self.min_size(c)),
        }
    }
}
