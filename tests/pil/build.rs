//! The firmware build (a `thumb*` target) links with cortex-m-rt's `link.x` and the MPS2
//! memory map in `memory.x`; the host build links as an ordinary program.

use std::path::PathBuf;

fn main() {
    println!("cargo:rerun-if-changed=memory.x");
    let target = std::env::var("TARGET").unwrap_or_default();
    if !target.starts_with("thumb") {
        return;
    }
    let out = PathBuf::from(std::env::var("OUT_DIR").expect("cargo sets OUT_DIR"));
    std::fs::copy("memory.x", out.join("memory.x")).expect("memory.x is next to build.rs");
    println!("cargo:rustc-link-search={}", out.display());
    println!("cargo:rustc-link-arg-bins=-Tlink.x");
}
