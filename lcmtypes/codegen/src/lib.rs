//! LCM type-definition parser and Rust generator.
