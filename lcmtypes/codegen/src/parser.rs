//! Recursive-descent parser for the lcm-gen 1.5 type language, with the per-struct checks
//! lcm-gen makes (duplicate names, array dimensions, const values).

use crate::ast::*;
use crate::error::{Error, ErrorKind};
use crate::lexer::{Comment, Tok, Token, lex};
use std::path::{Path, PathBuf};

/// Reads and parses one `.lcm` file.
pub fn parse_file(path: &Path) -> Result<LcmFile, Error> {
    let src = std::fs::read_to_string(path).map_err(|e| {
        Error::new(
            ErrorKind::Io,
            path,
            Pos { line: 0, column: 0 },
            format!("cannot read: {e}"),
        )
    })?;
    parse_str(&src, path)
}

/// Parses `.lcm` source; `path` is used in error messages and recorded on each struct.
pub fn parse_str(src: &str, path: &Path) -> Result<LcmFile, Error> {
    let lexed = lex(src, path)?;
    let mut p = Parser {
        tokens: lexed.tokens,
        comments: lexed.comments,
        i: 0,
        file: path.to_path_buf(),
        package: String::new(),
    };
    let mut structs = Vec::new();
    loop {
        let t = p.peek().clone();
        match &t.tok {
            Tok::Eof => break,
            Tok::Ident(w) if w == "package" => {
                p.bump();
                let (name, pos) = p.ident("a package name")?;
                if name.split('.').any(|part| !is_legal_name(part)) {
                    return Err(p.err(
                        ErrorKind::Syntax,
                        pos,
                        format!("invalid package name '{name}'"),
                    ));
                }
                p.expect(';')?;
                p.package = name;
            }
            Tok::Ident(w) if w == "struct" => structs.push(p.parse_struct()?),
            Tok::Ident(w) if w == "enum" => {
                return Err(p.err(
                    ErrorKind::Unsupported,
                    t.pos,
                    "enums are deprecated in LCM and not supported; use an integer member with consts",
                ));
            }
            _ => {
                return Err(p.err(
                    ErrorKind::Syntax,
                    t.pos,
                    format!("expected 'package' or 'struct', found {}", describe(&t.tok)),
                ));
            }
        }
    }
    Ok(LcmFile {
        path: path.to_path_buf(),
        structs,
    })
}

/// `[a-zA-Z_][a-zA-Z0-9_]*`, as lcm-gen requires of member names.
pub fn is_legal_name(s: &str) -> bool {
    let mut chars = s.chars();
    matches!(chars.next(), Some(c) if c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

fn describe(t: &Tok) -> String {
    match t {
        Tok::Ident(s) => format!("'{s}'"),
        Tok::Number(s) => format!("'{s}'"),
        Tok::Punct(c) => format!("'{c}'"),
        Tok::Eof => "end of file".to_string(),
    }
}

struct Parser {
    tokens: Vec<Token>,
    comments: Vec<Comment>,
    i: usize,
    file: PathBuf,
    package: String,
}

impl Parser {
    fn peek(&self) -> &Token {
        &self.tokens[self.i]
    }

    fn bump(&mut self) -> Token {
        let t = self.tokens[self.i].clone();
        if self.i + 1 < self.tokens.len() {
            self.i += 1;
        }
        t
    }

    fn err(&self, kind: ErrorKind, pos: Pos, msg: impl Into<String>) -> Error {
        Error::new(kind, &self.file, pos, msg)
    }

    fn is_punct(&self, c: char) -> bool {
        self.peek().tok == Tok::Punct(c)
    }

    fn expect(&mut self, c: char) -> Result<Pos, Error> {
        let t = self.peek().clone();
        if t.tok == Tok::Punct(c) {
            self.bump();
            Ok(t.pos)
        } else {
            Err(self.err(
                ErrorKind::Syntax,
                t.pos,
                format!("expected '{c}', found {}", describe(&t.tok)),
            ))
        }
    }

    fn ident(&mut self, what: &str) -> Result<(String, Pos), Error> {
        let t = self.peek().clone();
        match t.tok {
            Tok::Ident(s) => {
                self.bump();
                Ok((s, t.pos))
            }
            other => Err(self.err(
                ErrorKind::Syntax,
                t.pos,
                format!("expected {what}, found {}", describe(&other)),
            )),
        }
    }

    /// A plain name (no dots) for members and consts.
    fn name(&mut self, what: &str) -> Result<(String, Pos), Error> {
        let t = self.peek().clone();
        match &t.tok {
            Tok::Ident(s) if is_legal_name(s) => {
                self.bump();
                Ok((s.clone(), t.pos))
            }
            other => Err(self.err(
                ErrorKind::Syntax,
                t.pos,
                format!(
                    "expected {what} (letters, digits and '_', not starting with a digit), found {}",
                    describe(other)
                ),
            )),
        }
    }

    /// Comments directly above `line` (contiguous, own-line) and a trailing comment on it.
    fn doc_for(&self, line: u32) -> Vec<String> {
        let mut lead: Vec<&Comment> = Vec::new();
        let mut want = line.saturating_sub(1);
        for c in self.comments.iter().rev() {
            if c.line >= line {
                continue;
            }
            if c.end_line == want && !c.trailing {
                lead.push(c);
                want = c.line.saturating_sub(1);
            } else if c.end_line < want {
                break;
            }
        }
        lead.reverse();
        let mut out: Vec<String> = lead.iter().flat_map(|c| clean_comment(&c.text)).collect();
        if let Some(c) = self.comments.iter().find(|c| c.trailing && c.line == line) {
            out.extend(clean_comment(&c.text));
        }
        out
    }

    fn parse_struct(&mut self) -> Result<Struct, Error> {
        let kw = self.bump(); // `struct`
        let (raw_name, name_pos) = self.ident("a struct name")?;
        let name = TypeName::parse(&raw_name, &self.package);
        if !is_legal_name(&name.name)
            || name
                .package
                .split('.')
                .any(|p| !p.is_empty() && !is_legal_name(p))
        {
            return Err(self.err(
                ErrorKind::Syntax,
                name_pos,
                format!("invalid struct name '{raw_name}'"),
            ));
        }
        let doc = self.doc_for(kw.pos.line);
        self.expect('{')?;
        let mut s = Struct {
            name,
            members: Vec::new(),
            consts: Vec::new(),
            file: self.file.clone(),
            pos: kw.pos,
            doc,
        };
        while !self.is_punct('}') {
            if self.peek().tok == Tok::Eof {
                let pos = self.peek().pos;
                return Err(self.err(ErrorKind::Syntax, pos, "expected '}' before end of file"));
            }
            if matches!(&self.peek().tok, Tok::Ident(w) if w == "const") {
                self.parse_const(&mut s)?;
            } else {
                self.parse_members(&mut s)?;
            }
        }
        self.expect('}')?;
        Ok(s)
    }

    fn check_unique(&self, s: &Struct, name: &str, pos: Pos) -> Result<(), Error> {
        if s.members.iter().any(|m| m.name == name) || s.consts.iter().any(|c| c.name == name) {
            return Err(self.err(
                ErrorKind::DuplicateMember,
                pos,
                format!("duplicate member name '{name}' in {}", s.name.full()),
            ));
        }
        Ok(())
    }

    fn parse_const(&mut self, s: &mut Struct) -> Result<(), Error> {
        self.bump(); // `const`
        let (ty_name, ty_pos) = self.ident("a const type")?;
        let ty = match Primitive::from_lcm_name(&ty_name) {
            Some(p) if p.is_integer() || matches!(p, Primitive::Float | Primitive::Double) => p,
            _ => {
                return Err(self.err(
                    ErrorKind::BadConst,
                    ty_pos,
                    format!("invalid type '{ty_name}' for a const: use int8_t, int16_t, int32_t, int64_t, float or double"),
                ));
            }
        };
        loop {
            let (name, pos) = self.name("a const name")?;
            self.check_unique(s, &name, pos)?;
            self.expect('=')?;
            let vt = self.peek().clone();
            let text = match &vt.tok {
                Tok::Number(t) => t.clone(),
                other => {
                    return Err(self.err(
                        ErrorKind::BadConst,
                        vt.pos,
                        format!(
                            "expected a number for const '{name}', found {}",
                            describe(other)
                        ),
                    ));
                }
            };
            self.bump();
            let value = const_value(ty, &text).map_err(|why| {
                self.err(
                    ErrorKind::BadConst,
                    vt.pos,
                    format!("const '{name}': {why}"),
                )
            })?;
            let doc = self.doc_for(pos.line);
            s.consts.push(Const {
                name,
                ty,
                value,
                text,
                pos,
                doc,
            });
            if self.is_punct(',') {
                self.bump();
                continue;
            }
            self.expect(';')?;
            return Ok(());
        }
    }

    fn parse_members(&mut self, s: &mut Struct) -> Result<(), Error> {
        let (ty_name, ty_pos) = self.ident("a member type or 'const'")?;
        let ty = match Primitive::from_lcm_name(&ty_name) {
            Some(p) => TypeRef::Primitive(p),
            None => {
                let tn = TypeName::parse(&ty_name, &self.package);
                if !is_legal_name(&tn.name)
                    || tn
                        .package
                        .split('.')
                        .any(|p| !p.is_empty() && !is_legal_name(p))
                {
                    return Err(self.err(
                        ErrorKind::Syntax,
                        ty_pos,
                        format!("invalid type name '{ty_name}'"),
                    ));
                }
                TypeRef::Struct(tn)
            }
        };
        loop {
            let (name, pos) = self.name("a member name")?;
            self.check_unique(s, &name, pos)?;
            let mut dims = Vec::new();
            while self.is_punct('[') {
                self.bump();
                dims.push(self.parse_dim(s)?);
                self.expect(']')?;
            }
            let doc = self.doc_for(pos.line);
            s.members.push(Member {
                name,
                ty: ty.clone(),
                dims,
                pos,
                doc,
            });
            if self.is_punct(',') {
                self.bump();
                continue;
            }
            self.expect(';')?;
            return Ok(());
        }
    }

    fn parse_dim(&mut self, s: &Struct) -> Result<Dim, Error> {
        let t = self.peek().clone();
        match &t.tok {
            Tok::Number(text) => {
                self.bump();
                match parse_int(text) {
                    Some(v) if v > 0 && v <= i32::MAX as i128 => Ok(Dim::Fixed {
                        size: v as usize,
                        text: text.clone(),
                        const_name: None,
                    }),
                    _ => Err(self.err(
                        ErrorKind::BadArraySize,
                        t.pos,
                        format!("array size '{text}' must be a positive integer"),
                    )),
                }
            }
            Tok::Ident(name) if is_legal_name(name) => {
                self.bump();
                if let Some(m) = s.member(name) {
                    let ok = matches!(m.ty, TypeRef::Primitive(p) if p.is_integer());
                    if !m.dims.is_empty() || !ok {
                        return Err(self.err(
                            ErrorKind::NonIntegerLength,
                            t.pos,
                            format!("array length member '{name}' must be a scalar int8_t, int16_t, int32_t or int64_t"),
                        ));
                    }
                    return Ok(Dim::Variable {
                        member: name.clone(),
                    });
                }
                if let Some(c) = s.consts.iter().find(|c| &c.name == name) {
                    return match c.value {
                        ConstValue::Int(v)
                            if c.ty.is_integer() && v > 0 && v <= i32::MAX as i64 =>
                        {
                            Ok(Dim::Fixed {
                                size: v as usize,
                                text: c.text.clone(),
                                const_name: Some(c.name.clone()),
                            })
                        }
                        ConstValue::Int(_) => Err(self.err(
                            ErrorKind::BadArraySize,
                            t.pos,
                            format!("array size const '{name}' must be positive"),
                        )),
                        ConstValue::Float(_) => Err(self.err(
                            ErrorKind::NonIntegerLength,
                            t.pos,
                            format!("array size const '{name}' must be an integer type"),
                        )),
                    };
                }
                Err(self.err(
                    ErrorKind::UndefinedLength,
                    t.pos,
                    format!("unknown array length '{name}': length members and consts must be declared before the array"),
                ))
            }
            other => Err(self.err(
                ErrorKind::Syntax,
                t.pos,
                format!(
                    "expected an array size (a number, a length member or a const), found {}",
                    describe(other)
                ),
            )),
        }
    }
}

fn clean_comment(text: &str) -> Vec<String> {
    text.lines()
        .map(|l| l.trim().trim_start_matches('*').trim().to_string())
        .filter(|l| !l.is_empty())
        .collect()
}

/// An integer as C's `strtoll(.., 0)` reads it: optional '-', then `0x` hex, `0` octal, or decimal.
pub fn parse_int(text: &str) -> Option<i128> {
    let (neg, body) = match text.strip_prefix('-') {
        Some(b) => (true, b),
        None => (false, text),
    };
    let v = if let Some(h) = body.strip_prefix("0x").or_else(|| body.strip_prefix("0X")) {
        i128::from_str_radix(h, 16).ok()?
    } else if body.len() > 1 && body.starts_with('0') {
        i128::from_str_radix(&body[1..], 8).ok()?
    } else {
        if !body.bytes().all(|b| b.is_ascii_digit()) {
            return None;
        }
        body.parse::<i128>().ok()?
    };
    Some(if neg { -v } else { v })
}

fn const_value(ty: Primitive, text: &str) -> Result<ConstValue, String> {
    if ty.is_integer() {
        let v =
            parse_int(text).ok_or_else(|| format!("expected an integer value, found '{text}'"))?;
        let (lo, hi) = match ty {
            Primitive::Int8 => (i8::MIN as i128, i8::MAX as i128),
            Primitive::Int16 => (i16::MIN as i128, i16::MAX as i128),
            Primitive::Int32 => (i32::MIN as i128, i32::MAX as i128),
            _ => (i64::MIN as i128, i64::MAX as i128),
        };
        if v < lo || v > hi {
            return Err(format!("value {text} out of range for {}", ty.lcm_name()));
        }
        Ok(ConstValue::Int(v as i64))
    } else {
        let ok_chars = text
            .chars()
            .all(|c| c.is_ascii_digit() || matches!(c, '.' | 'e' | 'E' | '+' | '-'));
        let v: f64 = match text.parse() {
            Ok(v) if ok_chars => v,
            _ => return Err(format!("expected a floating-point value, found '{text}'")),
        };
        let max = if ty == Primitive::Float {
            f32::MAX as f64
        } else {
            f64::MAX
        };
        if !v.is_finite() || v.abs() > max {
            return Err(format!("value {text} out of range for {}", ty.lcm_name()));
        }
        Ok(ConstValue::Float(v))
    }
}
