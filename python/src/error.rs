//! Python exceptions for [`GfiError`] and for what the bindings check themselves.
//!
//! The exception classes are defined in Python (`gfi/_errors.py`), so that they can derive from
//! two bases (`ConfigError` is a `ValueError` too) and carry docstrings; the bindings look them
//! up by name when they raise one.

use gfi_core::GfiError;
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::types::PyType;

/// The exception classes of `gfi._errors`, by the family of the error.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Kind {
    /// A configuration, a shape or an input value out of range (also a `ValueError`).
    Config,
    /// A result or effort that no plant may report (NaN, infinite, negative effort; also a
    /// `ValueError`).
    Outcome,
    /// An id that is not pending, told twice, or a proposal pending where none may be.
    Proposal,
    /// A saved state that cannot be read.
    State,
    /// A table with no successful entry, where one is needed.
    EmptyTable,
}

impl Kind {
    fn class_name(self) -> &'static str {
        match self {
            Kind::Config => "ConfigError",
            Kind::Outcome => "OutcomeError",
            Kind::Proposal => "ProposalError",
            Kind::State => "StateError",
            Kind::EmptyTable => "EmptyTableError",
        }
    }
}

/// The Python exception of `kind` with `message`.
pub(crate) fn raise(kind: Kind, message: impl Into<String>) -> PyErr {
    let message = message.into();
    Python::attach(|py| match class(py, kind.class_name()) {
        Ok(ty) => PyErr::from_type(ty, message),
        Err(e) => e,
    })
}

/// The exception class `name` of `gfi._errors`.
pub(crate) fn class<'py>(py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyType>> {
    let module = py.import("gfi._errors")?;
    let attr = module.getattr(name)?;
    attr.cast_into::<PyType>().map_err(|_| {
        PyRuntimeError::new_err(format!("gfi._errors.{name} is not an exception class"))
    })
}

/// The family of a core error.
pub(crate) fn kind_of(e: &GfiError) -> Kind {
    match e {
        GfiError::NonFiniteOutcome { .. } | GfiError::NegativeEffort { .. } => Kind::Outcome,
        GfiError::UnknownProposal { .. }
        | GfiError::StaleProposal { .. }
        | GfiError::AlreadyRecorded { .. }
        | GfiError::ProposalPending { .. } => Kind::Proposal,
        GfiError::BadMagic
        | GfiError::UnsupportedVersion { .. }
        | GfiError::Truncated { .. }
        | GfiError::ChecksumMismatch { .. }
        | GfiError::Decode { .. }
        | GfiError::InvalidEntry { .. }
        | GfiError::IterationMismatch { .. }
        | GfiError::InvalidSensitivity { .. } => Kind::State,
        GfiError::EmptyTable => Kind::EmptyTable,
        // InvalidConfig, DimensionMismatch, NonFinite, ActionOutOfBounds, GoalOutOfRange,
        // InvalidBounds, TooLarge, and whatever a later gfi-core adds.
        _ => Kind::Config,
    }
}

/// The message of a core error, made plainer where the core's speaks of its own API.
fn message_of(e: &GfiError) -> String {
    match e {
        GfiError::UnknownProposal { id, pending: None } => {
            format!("no proposal {id} is pending: ask() for one before telling its outcome")
        }
        GfiError::UnknownProposal { id, pending: Some(p) } => {
            format!("no proposal {id} was asked for (pending: {p})")
        }
        GfiError::StaleProposal { id, pending } => {
            format!("proposal {id} was never asked for or is stale (pending: {pending})")
        }
        GfiError::AlreadyRecorded { id } => format!("proposal {id} was already told"),
        GfiError::ProposalPending { id } => {
            format!("proposal {id} is pending: tell() or tell_failure() its outcome first")
        }
        GfiError::EmptyTable => "the table has no successful entry: seed() it first \
                                 (GFI and Moore's learner propose from successful entries)"
            .to_owned(),
        other => other.to_string(),
    }
}

/// The Python exception of a core error.
pub(crate) fn to_py(e: GfiError) -> PyErr {
    raise(kind_of(&e), message_of(&e))
}

/// `Result<T, GfiError>` into `PyResult<T>`.
pub(crate) trait IntoPy<T> {
    /// The Python exception of the error, if any.
    fn py_err(self) -> PyResult<T>;
}

impl<T> IntoPy<T> for Result<T, GfiError> {
    fn py_err(self) -> PyResult<T> {
        self.map_err(to_py)
    }
}
