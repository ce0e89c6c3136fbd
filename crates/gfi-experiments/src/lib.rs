//! Reproduction of the GFI paper's tables and figures. The only library crate that touches the
//! file system.
//!
//! Status: not built yet (see the issue "gfi-experiments and `cargo xtask reproduce-table2`").
