//! Mapping Rust errors to Python exceptions, and the panic guard.
//!
//! The exception classes are the ones of `flexarm.errors` (one hierarchy under
//! `flexarm.FlexarmError`; each class is also the built-in exception it means):
//! `ParamError` -> `ParameterError` (a `ValueError` naming the field and value), a wrong type ->
//! `ParameterTypeError` (a `TypeError`), `ModelError` -> `NumericalError` (a `RuntimeError`), a
//! panic -> `InternalError` with the panic message. PyO3 would already turn a panic into
//! `PanicException`, a `BaseException` that `except Exception` does not catch; we stop panics at
//! every entry point instead.

use flexcore::{ModelError, ParamError};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::PyType;
use std::panic::{catch_unwind, AssertUnwindSafe};

/// The classes of `flexarm.errors`, imported once (the module is pure Python and imports
/// nothing from flexarm, so this works while `flexarm/__init__.py` is still running).
static PARAMETER_ERROR: PyOnceLock<Py<PyType>> = PyOnceLock::new();
static PARAMETER_TYPE_ERROR: PyOnceLock<Py<PyType>> = PyOnceLock::new();
static NUMERICAL_ERROR: PyOnceLock<Py<PyType>> = PyOnceLock::new();
static INTERNAL_ERROR: PyOnceLock<Py<PyType>> = PyOnceLock::new();

const ERRORS_MODULE: &str = "flexarm.errors";

fn raise(cell: &'static PyOnceLock<Py<PyType>>, name: &str, message: String) -> PyErr {
    Python::attach(|py| match cell.import(py, ERRORS_MODULE, name) {
        Ok(ty) => PyErr::from_type(ty.clone(), message),
        // Only if `flexarm.errors` is missing from the installation: still an error, not a panic.
        Err(import_error) => import_error,
    })
}

/// Adds the exception classes to the native module (`_flexpy.NumericalError`, ...).
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    for (cell, name) in [
        (&PARAMETER_ERROR, "ParameterError"),
        (&PARAMETER_TYPE_ERROR, "ParameterTypeError"),
        (&NUMERICAL_ERROR, "NumericalError"),
        (&INTERNAL_ERROR, "InternalError"),
    ] {
        m.add(name, cell.import(py, ERRORS_MODULE, name)?)?;
    }
    m.add(
        "FlexarmError",
        py.import(ERRORS_MODULE)?.getattr("FlexarmError")?,
    )?;
    Ok(())
}

/// `flexarm.ParameterError` (a `ValueError`) with `message`, which names the field and value.
pub fn value_error(message: impl Into<String>) -> PyErr {
    raise(&PARAMETER_ERROR, "ParameterError", message.into())
}

/// `flexarm.ParameterTypeError` (a `TypeError`) with `message`, which names the argument.
pub fn type_error(message: impl Into<String>) -> PyErr {
    raise(&PARAMETER_TYPE_ERROR, "ParameterTypeError", message.into())
}

pub fn param_err(e: ParamError) -> PyErr {
    value_error(e.to_string())
}

pub fn model_err(e: ModelError) -> PyErr {
    raise(&NUMERICAL_ERROR, "NumericalError", e.to_string())
}

/// `flexarm.InternalError` with `message`: a bug in flexarm.
pub fn internal_error(message: impl Into<String>) -> PyErr {
    raise(&INTERNAL_ERROR, "InternalError", message.into())
}

/// Runs `f`, turning a panic into `InternalError`.
pub fn guard<T>(f: impl FnOnce() -> PyResult<T>) -> PyResult<T> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(payload) => Err(internal_error(format!(
            "internal error (Rust panic): {}",
            panic_message(&*payload)
        ))),
    }
}

/// The message of a caught panic (`&str` or `String` payloads; others are named as such).
pub fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".to_string())
}
