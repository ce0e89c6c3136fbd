//! Shared test helpers: the reference fixture (numbers copied from the reference notes; see
//! `fixtures/README.md`) and small numeric helpers.
#![allow(dead_code)] // each test binary uses a different subset.

use serde_json::Value;

/// The reference numbers (`fixtures/flex_reference.json`).
pub(crate) fn reference() -> Value {
    serde_json::from_str(include_str!("../../../../fixtures/flex_reference.json")).unwrap()
}

/// A JSON array of numbers.
pub(crate) fn nums(v: &Value) -> Vec<f64> {
    v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()
}

/// A JSON number.
pub(crate) fn num(v: &Value) -> f64 {
    v.as_f64().unwrap()
}

/// |a − b| / |b|.
pub(crate) fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}
