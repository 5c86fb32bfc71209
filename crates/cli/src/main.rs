//! The `slung` binary.
fn main() {}
