//! Python values in: array-likes of floats checked against the shapes the learner expects,
//! ids and counts. Every refusal names the argument and what was given.

use numpy::{PyArrayDyn, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict};

use crate::error::{Kind, raise};

/// `obj` as a float64 numpy array (`numpy.asarray(obj, dtype=float64)`), or `ConfigError`.
fn float_array<'py>(obj: &Bound<'py, PyAny>, what: &str) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let py = obj.py();
    let kwargs = PyDict::new(py);
    kwargs.set_item("dtype", "float64")?;
    let arr = py
        .import("numpy")?
        .getattr("asarray")?
        .call((obj,), Some(&kwargs))
        .map_err(|e| raise(Kind::Config, format!("{what}: not an array of numbers ({e})")))?;
    arr.cast_into::<PyArrayDyn<f64>>()
        .map_err(|_| raise(Kind::Config, format!("{what}: not an array of numbers")))
}

/// The elements of a float array in row-major order.
fn elements(arr: &Bound<'_, PyArrayDyn<f64>>, what: &str) -> PyResult<Vec<f64>> {
    let view = arr
        .try_readonly()
        .map_err(|e| raise(Kind::Config, format!("{what}: cannot be read ({e})")))?;
    Ok(view.as_array().iter().copied().collect())
}

/// A matrix of `cols` columns, flat (row-major), and its number of rows. Accepted: a 2-d array
/// of shape (rows, cols); a 1-d array of rows · cols values when one of them is 1 (a single row,
/// or one value per row); a scalar when both are 1. `rows`: the number required, if known.
pub(crate) fn rows(
    obj: &Bound<'_, PyAny>,
    rows: Option<usize>,
    cols: usize,
    what: &str,
) -> PyResult<(Vec<f64>, usize)> {
    let arr = float_array(obj, what)?;
    let shape = arr.shape().to_vec();
    let got = match shape.as_slice() {
        [r, c] if *c == cols => Some(*r),
        [len] if cols == 1 => Some(*len),
        [len] if *len == cols && rows.is_none_or(|r| r == 1) => Some(1),
        [] if cols == 1 => Some(1),
        _ => None,
    };
    let want = rows.map_or_else(|| "k".to_owned(), |r| r.to_string());
    match got {
        Some(r) if rows.is_none_or(|want| want == r) => Ok((elements(&arr, what)?, r)),
        _ => Err(raise(
            Kind::Config,
            format!("{what}: expected shape ({want}, {cols}), got shape {}", shape_text(&shape)),
        )),
    }
}

/// A vector, of `len` values if given: a 1-d array, or a scalar for one value.
pub(crate) fn vector(obj: &Bound<'_, PyAny>, len: Option<usize>, what: &str) -> PyResult<Vec<f64>> {
    let arr = float_array(obj, what)?;
    let shape = arr.shape().to_vec();
    let got = match shape.as_slice() {
        [n] => Some(*n),
        [] => Some(1),
        _ => None,
    };
    match got {
        Some(n) if len.is_none_or(|l| l == n) => elements(&arr, what),
        _ => Err(raise(
            Kind::Config,
            format!(
                "{what}: expected shape ({},), got shape {}",
                len.map_or_else(|| "k".to_owned(), |l| l.to_string()),
                shape_text(&shape)
            ),
        )),
    }
}

fn shape_text(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        s => format!("({})", s.iter().map(usize::to_string).collect::<Vec<_>>().join(", ")),
    }
}

/// A pair `(lower, upper)` of vectors of one length.
pub(crate) fn pair(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<(Vec<f64>, Vec<f64>)> {
    let two = obj.len().ok() == Some(2) && !obj.is_instance_of::<pyo3::types::PyString>();
    if !two {
        return Err(raise(
            Kind::Config,
            format!("{what}: expected a pair (lower, upper), got {}", short_repr(obj)),
        ));
    }
    let lower = vector(&obj.get_item(0)?, None, &format!("{what} lower"))?;
    let upper = vector(&obj.get_item(1)?, None, &format!("{what} upper"))?;
    Ok((lower, upper))
}

/// An integer, as Python gives it (not a bool, not a float).
fn integer(obj: &Bound<'_, PyAny>) -> Option<i128> {
    if obj.is_instance_of::<PyBool>() {
        return None;
    }
    obj.extract::<i128>().ok()
}

/// `v` as a count of at least `min`, or `ConfigError` naming `what`.
pub(crate) fn at_least(v: i128, what: &str, min: u64) -> PyResult<u64> {
    if v >= i128::from(min) && v <= i128::from(u64::MAX) {
        Ok(v as u64)
    } else {
        Err(raise(Kind::Config, format!("{what} = {v}: must be an integer >= {min}")))
    }
}

/// Proposal ids: an integer or a sequence (or 1-d array) of integers. A value that is not a
/// positive integer is an id no proposal has (`ProposalError`); a non-integer `ConfigError`.
pub(crate) fn ids(obj: &Bound<'_, PyAny>) -> PyResult<Vec<u64>> {
    let items: Vec<Bound<'_, PyAny>> = if integer(obj).is_some() {
        vec![obj.clone()]
    } else {
        let iter = obj.try_iter().map_err(|_| {
            raise(Kind::Config, format!("ids: expected integers, got {}", short_repr(obj)))
        })?;
        iter.collect::<PyResult<_>>()?
    };
    let mut out = Vec::with_capacity(items.len());
    for item in &items {
        match integer(item) {
            Some(v) if v >= 1 && v <= i128::from(u64::MAX) => out.push(v as u64),
            Some(v) => {
                return Err(raise(Kind::Proposal, format!("no proposal {v}: ids start at 1")));
            }
            None => {
                return Err(raise(
                    Kind::Config,
                    format!("ids: expected integers, got {}", short_repr(item)),
                ));
            }
        }
    }
    if out.is_empty() {
        return Err(raise(Kind::Config, "ids: empty (tell at least one outcome)"));
    }
    Ok(out)
}

/// Reasons of failures: `None` (no reason), one text for all, or one per id.
pub(crate) fn reasons(obj: Option<&Bound<'_, PyAny>>, k: usize) -> PyResult<Vec<String>> {
    let Some(obj) = obj else { return Ok(vec![String::new(); k]) };
    if obj.is_none() {
        return Ok(vec![String::new(); k]);
    }
    if let Ok(s) = obj.extract::<String>() {
        return Ok(vec![s; k]);
    }
    let out: Vec<String> = obj.extract().map_err(|_| {
        raise(
            Kind::Config,
            format!("reasons: expected a text or a sequence of texts, got {}", short_repr(obj)),
        )
    })?;
    if out.len() != k {
        return Err(raise(
            Kind::Config,
            format!("reasons: {} given for {k} ids (give one per id, or one text)", out.len()),
        ));
    }
    Ok(out)
}

/// `repr(obj)`, cut to 200 characters.
pub(crate) fn short_repr(obj: &Bound<'_, PyAny>) -> String {
    let r = obj.repr().map_or_else(|_| "<unrepresentable>".to_owned(), |r| r.to_string());
    if r.chars().count() > 200 {
        format!("{}...", r.chars().take(200).collect::<String>())
    } else {
        r
    }
}
