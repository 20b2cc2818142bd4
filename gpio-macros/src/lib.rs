//! The `#[derive(Geso)]` procedural macro shell.
//!
//! This crate is a placeholder in the workspace layout of `DESIGN.md`: the derive macro
//! arrives with the code-generation issue. It has no content yet.
