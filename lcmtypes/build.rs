fn main() {
    // Filled in by the generator work: parse fluentpick/*.lcm and write $OUT_DIR/generated.rs.
    println!("cargo::rerun-if-changed=fluentpick");
}
