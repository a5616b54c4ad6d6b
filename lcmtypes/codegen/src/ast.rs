//! The parsed form of `.lcm` files.

use std::path::PathBuf;

/// A 1-based position in a source file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Pos {
    pub line: u32,
    pub column: u32,
}

/// The primitive LCM types.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Primitive {
    Int8,
    Int16,
    Int32,
    Int64,
    Byte,
    Float,
    Double,
    String,
    Boolean,
}

impl Primitive {
    pub const ALL: [Primitive; 9] = [
        Primitive::Int8,
        Primitive::Int16,
        Primitive::Int32,
        Primitive::Int64,
        Primitive::Byte,
        Primitive::Float,
        Primitive::Double,
        Primitive::String,
        Primitive::Boolean,
    ];

    /// The name as written in `.lcm` files (and hashed into fingerprints).
    pub fn lcm_name(self) -> &'static str {
        match self {
            Primitive::Int8 => "int8_t",
            Primitive::Int16 => "int16_t",
            Primitive::Int32 => "int32_t",
            Primitive::Int64 => "int64_t",
            Primitive::Byte => "byte",
            Primitive::Float => "float",
            Primitive::Double => "double",
            Primitive::String => "string",
            Primitive::Boolean => "boolean",
        }
    }

    pub fn from_lcm_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|p| p.lcm_name() == name)
    }

    /// Types allowed as array length members and for integer consts.
    pub fn is_integer(self) -> bool {
        matches!(
            self,
            Primitive::Int8 | Primitive::Int16 | Primitive::Int32 | Primitive::Int64
        )
    }

    /// Smallest encoded size in bytes (a string is at least its 4-byte length).
    pub fn min_size(self) -> usize {
        match self {
            Primitive::Int8 | Primitive::Byte | Primitive::Boolean => 1,
            Primitive::Int16 => 2,
            Primitive::Int32 | Primitive::Float | Primitive::String => 4,
            Primitive::Int64 | Primitive::Double => 8,
        }
    }
}

/// A member's type: primitive or a struct named by package and short name.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum TypeRef {
    Primitive(Primitive),
    Struct(TypeName),
}

/// A fully qualified struct name; `package` is empty for types outside any package.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct TypeName {
    pub package: String,
    pub name: String,
}

impl TypeName {
    /// `package.name`, or just `name` without a package.
    pub fn full(&self) -> String {
        if self.package.is_empty() {
            self.name.clone()
        } else {
            format!("{}.{}", self.package, self.name)
        }
    }

    /// Splits `a.b.name_t` at the last dot; without a dot the type is in `default_package`.
    pub fn parse(text: &str, default_package: &str) -> Self {
        match text.rsplit_once('.') {
            Some((pkg, name)) => TypeName {
                package: pkg.to_string(),
                name: name.to_string(),
            },
            None => TypeName {
                package: default_package.to_string(),
                name: text.to_string(),
            },
        }
    }
}

/// One array dimension.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Dim {
    /// A fixed size: a literal or a const. `text` is what lcm-gen hashes (the literal as
    /// written, or the const's value as written).
    Fixed {
        size: usize,
        text: String,
        const_name: Option<String>,
    },
    /// A variable size given by an earlier integer member.
    Variable { member: String },
}

/// A data member (encoded).
#[derive(Debug, Clone, PartialEq)]
pub struct Member {
    pub name: String,
    pub ty: TypeRef,
    pub dims: Vec<Dim>,
    pub pos: Pos,
    pub doc: Vec<String>,
}

/// A const's value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ConstValue {
    Int(i64),
    Float(f64),
}

/// A const member (not encoded).
#[derive(Debug, Clone, PartialEq)]
pub struct Const {
    pub name: String,
    pub ty: Primitive,
    pub value: ConstValue,
    /// The value as written (lcm-gen hashes this text when the const sizes an array).
    pub text: String,
    pub pos: Pos,
    pub doc: Vec<String>,
}

/// A struct definition.
#[derive(Debug, Clone, PartialEq)]
pub struct Struct {
    pub name: TypeName,
    pub members: Vec<Member>,
    pub consts: Vec<Const>,
    pub file: PathBuf,
    pub pos: Pos,
    pub doc: Vec<String>,
}

impl Struct {
    pub fn member(&self, name: &str) -> Option<&Member> {
        self.members.iter().find(|m| m.name == name)
    }

    /// Names of members used as a variable array length somewhere in this struct.
    pub fn length_members(&self) -> Vec<&str> {
        let mut out: Vec<&str> = Vec::new();
        for m in &self.members {
            for d in &m.dims {
                if let Dim::Variable { member } = d {
                    if !out.contains(&member.as_str()) {
                        out.push(member);
                    }
                }
            }
        }
        out
    }
}

/// One parsed `.lcm` file.
#[derive(Debug, Clone, PartialEq)]
pub struct LcmFile {
    pub path: PathBuf,
    pub structs: Vec<Struct>,
}
