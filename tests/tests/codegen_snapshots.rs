//! The generated observer code, pinned by insta snapshots (glam/wrenfold style: a change in
//! the generator shows up as a reviewable diff of readable code). Update with
//! `INSTA_UPDATE=always cargo test -p tests --test codegen_snapshots` and review the diff.

use codegen::Float;
use tests::{generated_source, snapshot_designs};

#[test]
fn generated_code_snapshots() {
    for (name, ty, spec) in snapshot_designs() {
        for float in [Float::F64, Float::F32] {
            let src = generated_source(&spec, ty, float);
            insta::assert_snapshot!(format!("{name}_{}", float.rust_name()), src);
        }
    }
}

#[test]
fn operation_count_is_in_the_docs_and_matches_the_code() {
    for ((_, ty, spec), float) in snapshot_designs()
        .into_iter()
        .flat_map(|d| [(d.clone(), Float::F64), (d, Float::F32)])
    {
        let design = observer_design::Design::new(&spec).unwrap();
        let g = codegen::generate_float(&design, ty, float).unwrap();
        let src = codegen::to_source(&g).unwrap();
        // count the multiplications in the bodies of correct and predict
        let body = |f: &str| {
            let start = src.find(&format!("pub fn {f}(")).unwrap();
            let end = start + src[start..].find("\n    }\n").unwrap();
            src[start..end].matches(" * ").count()
        };
        let muls = body("correct") + body("predict");
        assert_eq!(muls, g.ops.multiplications, "{ty} {float:?}");
        assert!(src.contains(&format!(
            "{} multiplications, {} additions",
            g.ops.multiplications, g.ops.additions
        )));
    }
}
