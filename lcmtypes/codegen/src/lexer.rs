//! Tokens of the LCM type language: identifiers (dots allowed, for `pkg.type_t`), numbers,
//! punctuation; `//` and `/* */` comments are kept aside for doc comments.

use crate::ast::Pos;
use crate::error::{Error, ErrorKind};
use std::path::Path;

#[derive(Debug, Clone, PartialEq)]
pub enum Tok {
    Ident(String),
    Number(String),
    Punct(char),
    Eof,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Token {
    pub tok: Tok,
    pub pos: Pos,
}

/// A comment; `trailing` when code precedes it on its line.
#[derive(Debug, Clone, PartialEq)]
pub struct Comment {
    pub line: u32,
    pub end_line: u32,
    pub text: String,
    pub trailing: bool,
}

pub struct Lexed {
    pub tokens: Vec<Token>,
    pub comments: Vec<Comment>,
}

pub fn lex(src: &str, file: &Path) -> Result<Lexed, Error> {
    let chars: Vec<char> = src.chars().collect();
    let mut tokens = Vec::new();
    let mut comments = Vec::new();
    let (mut i, mut line, mut col) = (0usize, 1u32, 1u32);
    // line of the last token, to tell trailing comments from leading ones
    let mut last_token_line = 0u32;
    let at = |line, column| Pos { line, column };

    while i < chars.len() {
        let c = chars[i];
        let next = chars.get(i + 1).copied();
        if c == '\n' {
            i += 1;
            line += 1;
            col = 1;
            continue;
        }
        if c.is_whitespace() {
            i += 1;
            col += 1;
            continue;
        }
        if c == '/' && next == Some('/') {
            let start = i + 2;
            while i < chars.len() && chars[i] != '\n' {
                i += 1;
            }
            comments.push(Comment {
                line,
                end_line: line,
                text: chars[start..i].iter().collect::<String>(),
                trailing: last_token_line == line,
            });
            continue;
        }
        if c == '/' && next == Some('*') {
            let (start_line, start_col) = (line, col);
            let body_start = i + 2;
            i += 2;
            col += 2;
            loop {
                if i >= chars.len() {
                    return Err(Error::new(
                        ErrorKind::Syntax,
                        file,
                        at(start_line, start_col),
                        "unterminated /* comment",
                    ));
                }
                if chars[i] == '*' && chars.get(i + 1) == Some(&'/') {
                    break;
                }
                if chars[i] == '\n' {
                    line += 1;
                    col = 1;
                } else {
                    col += 1;
                }
                i += 1;
            }
            let text: String = chars[body_start..i].iter().collect();
            i += 2;
            col += 2;
            comments.push(Comment {
                line: start_line,
                end_line: line,
                text,
                trailing: last_token_line == start_line,
            });
            continue;
        }
        let pos = at(line, col);
        let start = i;
        let tok = if c.is_ascii_alphabetic() || c == '_' {
            while i < chars.len()
                && (chars[i].is_ascii_alphanumeric() || chars[i] == '_' || chars[i] == '.')
            {
                i += 1;
            }
            Tok::Ident(chars[start..i].iter().collect())
        } else if c.is_ascii_digit()
            || ((c == '-' || c == '.')
                && next.is_some_and(|n| n.is_ascii_digit() || (c == '-' && n == '.')))
        {
            i += 1;
            while i < chars.len() {
                let d = chars[i];
                let prev = chars[i - 1];
                let exponent_sign = (d == '+' || d == '-')
                    && (prev == 'e' || prev == 'E')
                    && !chars[start..i].iter().any(|&x| x == 'x' || x == 'X');
                if d.is_ascii_alphanumeric() || d == '.' || d == '_' || exponent_sign {
                    i += 1;
                } else {
                    break;
                }
            }
            Tok::Number(chars[start..i].iter().collect())
        } else if "{}[];,=".contains(c) {
            i += 1;
            Tok::Punct(c)
        } else {
            return Err(Error::new(
                ErrorKind::Syntax,
                file,
                pos,
                format!("unexpected character '{c}'"),
            ));
        };
        col += (i - start) as u32;
        last_token_line = line;
        tokens.push(Token { tok, pos });
    }
    tokens.push(Token {
        tok: Tok::Eof,
        pos: at(line, col),
    });
    Ok(Lexed { tokens, comments })
}
