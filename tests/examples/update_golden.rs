//! Regenerates the golden code files checked by `tests/tests/codegen_golden.rs`:
//! `cargo run -p tests --example update_golden`, then review the diff.

fn main() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    for (file, name, spec) in tests::golden_designs() {
        std::fs::write(root.join(file), tests::golden_source(&spec, name))
            .expect("writes the golden file");
        println!("wrote tests/{file}");
    }
}
