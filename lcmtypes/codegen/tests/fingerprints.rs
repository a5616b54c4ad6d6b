//! Fingerprints against lcm-gen's own output (test vectors from lcm-gen 1.5).

use lcm_codegen::{Generator, Schema};

fn fingerprints(src: &str) -> Vec<(String, u64)> {
    let schema: Schema = Generator::new().source("t.lcm", src).schema().unwrap();
    schema
        .structs()
        .iter()
        .map(|s| (s.name.full(), schema.fingerprint(s)))
        .collect()
}

fn fp(src: &str, name: &str) -> u64 {
    fingerprints(src)
        .into_iter()
        .find(|(n, _)| n == name)
        .unwrap_or_else(|| panic!("{name} not parsed"))
        .1
}

const EXAMPLE: &str = "package exlcm;
struct example_t
{
    int64_t  timestamp;
    double   position[3];
    double   orientation[4];
    int32_t  num_ranges;
    int16_t  ranges[num_ranges];
    string   name;
    boolean  enabled;
}";

#[test]
fn example_t() {
    assert_eq!(fp(EXAMPLE, "exlcm.example_t"), 0x37553c5361f75516);
}

#[test]
fn point_holder_node_empty() {
    let src = "
        struct point_t { double x, y, z; }
        struct holder_t { point_t origin; }
        struct node_t { int32_t num_children; node_t children[num_children]; }
        struct empty_t { }";
    assert_eq!(fp(src, "point_t"), 0xae7e5fba5eeca11e);
    assert_eq!(fp(src, "holder_t"), 0x69dba447d57d781d);
    assert_eq!(fp(src, "node_t"), 0x31fe946c75d6e4e7);
    assert_eq!(fp(src, "empty_t"), 0x2468acf0);
}

#[test]
fn package_and_struct_name_are_not_hashed() {
    let a = fp("package a; struct x_t { double v; }", "a.x_t");
    let b = fp("package b.c; struct y_t { double v; }", "b.c.y_t");
    assert_eq!(a, b);
    let c = fp("struct x_t { double w; }", "x_t");
    assert_ne!(a, c);
}

#[test]
fn comments_and_layout_do_not_change_fingerprints() {
    let dense = EXAMPLE.replace("\n", " ");
    let commented = EXAMPLE
        .replace("{", "{ // open\n /* block\n comment */")
        .replace(";", "; // c");
    assert_eq!(fp(&dense, "exlcm.example_t"), 0x37553c5361f75516);
    assert_eq!(fp(&commented, "exlcm.example_t"), 0x37553c5361f75516);
}

#[test]
fn consts_are_not_hashed_but_a_const_size_hashes_its_value_text() {
    let plain = fp("struct a_t { double v[3]; }", "a_t");
    let with_const = fp("struct a_t { const int32_t N = 3; double v[N]; }", "a_t");
    assert_eq!(plain, with_const);
    // the value's text, as written, is hashed: 0x3 differs from 3
    let hex = fp("struct a_t { const int32_t N = 0x3; double v[N]; }", "a_t");
    assert_eq!(hex, fp("struct a_t { double v[0x3]; }", "a_t"));
    assert_ne!(hex, plain);
    let unused = fp("struct a_t { const double PI = 3.14; double v[3]; }", "a_t");
    assert_eq!(unused, plain);
}

#[test]
fn multiplicity_of_nested_members_counts() {
    let one = fp("struct p_t { double x; } struct h_t { p_t a; }", "h_t");
    let two = fp(
        "struct p_t { double x; } struct h_t { p_t a; p_t b; }",
        "h_t",
    );
    assert_ne!(one, two);
}
