//! trybuild: bad `#[geso]` attributes are compile errors with a span at the offending token
//! (the `.stderr` files pin message and span), and good ones compile.
//! Update the `.stderr` files with `TRYBUILD=overwrite cargo test -p gpio-macros --test compile`
//! and review the diff.

#[test]
fn attributes() {
    let t = trybuild::TestCases::new();
    t.compile_fail("tests/ui/*.rs");
    t.pass("tests/pass/*.rs");
}
