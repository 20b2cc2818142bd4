//! Generation of unrolled fixed-size GESO code from a design.
//!
//! This crate is a placeholder in the workspace layout of `DESIGN.md`: the generator arrives
//! with its own issue. It has no content yet.
