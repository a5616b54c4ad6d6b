//! Malformed input: every error names the file, line and column and says what is wrong.

use lcm_codegen::{ErrorKind, Generator};

fn err(src: &str) -> lcm_codegen::Error {
    match Generator::new().source("bad.lcm", src).generate() {
        Ok(_) => panic!("accepted:\n{src}"),
        Err(e) => e,
    }
}

#[track_caller]
fn check(src: &str, kind: ErrorKind, line: u32, column: u32, needle: &str) {
    let e = err(src);
    let shown = e.to_string();
    assert_eq!(e.kind, kind, "{shown}");
    assert_eq!((e.line, e.column), (line, column), "{shown}");
    assert!(
        shown.starts_with(&format!("bad.lcm:{line}:{column}: ")),
        "{shown}"
    );
    assert!(shown.contains(needle), "{shown} lacks {needle:?}");
}

#[test]
fn unknown_type() {
    check(
        "package p;\nstruct a_t {\n    int32_t x;\n    thing_t y;\n}",
        ErrorKind::UnknownType,
        4,
        13,
        "unknown type 'p.thing_t'",
    );
    check(
        "struct a_t { other.b_t y; }",
        ErrorKind::UnknownType,
        1,
        24,
        "other.b_t",
    );
}

#[test]
fn undefined_length_member() {
    check(
        "struct a_t {\n  double v[n];\n  int32_t n;\n}",
        ErrorKind::UndefinedLength,
        2,
        12,
        "unknown array length 'n'",
    );
}

#[test]
fn non_integer_length_member() {
    check(
        "struct a_t { double n; int32_t v[n]; }",
        ErrorKind::NonIntegerLength,
        1,
        34,
        "'n' must be a scalar",
    );
    check(
        "struct a_t { byte n; int32_t v[n]; }",
        ErrorKind::NonIntegerLength,
        1,
        32,
        "'n'",
    );
    check(
        "struct a_t { int32_t n[2]; int32_t v[n]; }",
        ErrorKind::NonIntegerLength,
        1,
        38,
        "'n'",
    );
    check(
        "struct a_t { const double N = 2; int32_t v[N]; }",
        ErrorKind::NonIntegerLength,
        1,
        44,
        "integer",
    );
}

#[test]
fn duplicate_member() {
    check(
        "struct a_t {\n int32_t x;\n double x;\n}",
        ErrorKind::DuplicateMember,
        3,
        9,
        "duplicate member name 'x'",
    );
    check(
        "struct a_t { int32_t x; const int32_t x = 1; }",
        ErrorKind::DuplicateMember,
        1,
        39,
        "'x'",
    );
    check(
        "struct a_t { const int8_t A = 1, A = 2; }",
        ErrorKind::DuplicateMember,
        1,
        34,
        "'A'",
    );
}

#[test]
fn duplicate_type() {
    check(
        "struct a_t { int8_t x; }\nstruct a_t { int8_t y; }",
        ErrorKind::DuplicateType,
        2,
        1,
        "already defined at bad.lcm:1:1",
    );
}

#[test]
fn bad_const_values() {
    check(
        "struct a_t { const int8_t X = 200; }",
        ErrorKind::BadConst,
        1,
        31,
        "out of range for int8_t",
    );
    check(
        "struct a_t { const int32_t X = 0xFFFFFFFF; }",
        ErrorKind::BadConst,
        1,
        32,
        "out of range",
    );
    check(
        "struct a_t { const int16_t X = 1.5; }",
        ErrorKind::BadConst,
        1,
        32,
        "expected an integer",
    );
    check(
        "struct a_t { const float F = 1e40; }",
        ErrorKind::BadConst,
        1,
        30,
        "out of range for float",
    );
    check(
        "struct a_t { const double D = +1; }",
        ErrorKind::Syntax,
        1,
        31,
        "unexpected character '+'",
    );
    check(
        "struct a_t { const string S = 1; }",
        ErrorKind::BadConst,
        1,
        20,
        "invalid type 'string'",
    );
    check(
        "struct a_t { const int32_t X = y; }",
        ErrorKind::BadConst,
        1,
        32,
        "expected a number",
    );
    check(
        "struct a_t { const int32_t X = 12abc; }",
        ErrorKind::BadConst,
        1,
        32,
        "12abc",
    );
}

#[test]
fn bad_array_sizes() {
    check(
        "struct a_t { int32_t x[0]; }",
        ErrorKind::BadArraySize,
        1,
        24,
        "positive",
    );
    check(
        "struct a_t { const int32_t N = -3; int32_t x[N]; }",
        ErrorKind::BadArraySize,
        1,
        46,
        "positive",
    );
    check(
        "struct a_t { int32_t x[]; }",
        ErrorKind::Syntax,
        1,
        24,
        "expected an array size",
    );
}

#[test]
fn syntax() {
    check(
        "struct a_t {\n  int32_t x\n}",
        ErrorKind::Syntax,
        3,
        1,
        "expected ';'",
    );
    check(
        "struct a_t { int32_t 1x; }",
        ErrorKind::Syntax,
        1,
        22,
        "member name",
    );
    check(
        "package p\nstruct a_t { }",
        ErrorKind::Syntax,
        2,
        1,
        "expected ';'",
    );
    check(
        "struct a_t { int32_t x; };",
        ErrorKind::Syntax,
        1,
        26,
        "expected 'package' or 'struct'",
    );
    check(
        "struct a_t { int32_t x;",
        ErrorKind::Syntax,
        1,
        24,
        "before end of file",
    );
    check(
        "struct a_t { int32_t x; }\n/* never closed",
        ErrorKind::Syntax,
        2,
        1,
        "unterminated /* comment",
    );
    check(
        "struct a_t { int32_t x; @ }",
        ErrorKind::Syntax,
        1,
        25,
        "unexpected character '@'",
    );
}

#[test]
fn infinite_size_and_enums_and_names() {
    check(
        "struct a_t { int8_t v;\n  a_t again; }",
        ErrorKind::InfiniteSize,
        2,
        7,
        "contains itself",
    );
    check(
        "struct a_t { b_t b[2]; }\nstruct b_t { a_t a; }",
        ErrorKind::InfiniteSize,
        1,
        18,
        "a_t contains itself",
    );
    check("enum e_t { A, B }", ErrorKind::Unsupported, 1, 1, "enums");
    check(
        "struct self_t { int8_t v; }",
        ErrorKind::BadName,
        1,
        1,
        "no Rust form",
    );
    check(
        "struct ab_c_t { int8_t v; }\nstruct ab__c_t { int8_t v; }",
        ErrorKind::BadName,
        2,
        1,
        "`AbC`",
    );
}

#[test]
fn error_in_a_file_names_that_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("broken_t.lcm");
    std::fs::write(&path, "struct broken_t {\n  int32_t n;\n  foo_t x[n];\n}\n").unwrap();
    let e = Generator::new().file(&path).generate().unwrap_err();
    assert_eq!(e.file, path);
    assert_eq!((e.line, e.column), (3, 9));
    assert!(
        e.to_string()
            .starts_with(&format!("{}:3:9: unknown type", path.display()))
    );
}

#[test]
fn accepts_the_whole_language() {
    let src = "
        // line comment
        package a.b;
        /* block */ struct every_t {
            const int32_t A = 1, B = 0x2;
            const int64_t NEG = -0x10, OCT = 017;
            const double D = .5, E = -1.5e3, F = 2;
            const float G = 1e-3;
            int8_t i8; int16_t i16; int32_t i32; int64_t i64; byte b; float f; double d;
            string s; boolean t;
            int8_t n;
            double fixed[A][B], var[n], mixed[2][n][3], vv[n][n];
            string names[n];
            every_t children[n];
            c.other_t o;
            int32_t type, match, r#x_like_name_is_not_lcm;
        }";
    // `r#` is not LCM: the last declarator must fail, and the rest above it must be fine
    let e = err(src);
    assert_eq!(e.kind, ErrorKind::Syntax, "{e}");
    let ok = src.replace(", r#x_like_name_is_not_lcm", "") + "\npackage c; struct other_t { }";
    let out = Generator::new().source("ok.lcm", ok).generate().unwrap();
    assert!(out.source.contains("pub mod a {"));
    assert!(out.source.contains("pub mod b {"));
    assert!(out.source.contains("pub struct Every {"));
    assert!(out.source.contains("pub r#type: i32,"));
    assert!(out.source.contains("pub fixed: [[f64; 2]; 1],"));
    assert!(
        out.source
            .contains("pub mixed: [::std::vec::Vec<[f64; 3]>; 2],")
    );
    assert!(out.source.contains("pub o: super::super::c::Other,"));
    assert!(out.source.contains("pub const OCT: i64 = 15;"));
    assert!(out.source.contains("pub const D: f64 = 0.5;"));
    assert!(out.source.contains("pub const G: f32 = 0.001;"));
    let types: Vec<_> = out
        .types
        .iter()
        .map(|t| (t.lcm_name.as_str(), t.rust_path.as_str()))
        .collect();
    assert_eq!(
        types,
        [("a.b.every_t", "a::b::Every"), ("c.other_t", "c::Other")]
    );
}
