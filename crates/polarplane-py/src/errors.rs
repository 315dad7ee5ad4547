//! The one exhaustive mapping from the core's [`Error`] to Python exceptions.
//!
//! The exception classes live in `polarplane.errors` (Python), so users catch
//! the same classes whether an error was raised in Python or in Rust.

use polarplane_core::Error;
use pyo3::exceptions::{PyKeyboardInterrupt, PyRuntimeError};
use pyo3::prelude::*;

/// Builds the Python exception of class `polarplane.errors.<class>` with `message`.
fn raise(py: Python<'_>, class: &str, message: String) -> PyErr {
    match py
        .import("polarplane.errors")
        .and_then(|m| m.getattr(class))
    {
        Ok(cls) => match cls.call1((message.clone(),)) {
            Ok(instance) => PyErr::from_value(instance),
            Err(e) => e,
        },
        Err(_) => PyRuntimeError::new_err(message),
    }
}

/// Converts a core error into the matching Python exception.
pub fn to_py(err: Error) -> PyErr {
    Python::attach(|py| {
        let message = err.to_string();
        match err {
            Error::Parameter { .. } => raise(py, "ParameterError", message),
            Error::Geometry { .. } => raise(py, "GeometryError", message),
            Error::Parse { .. } => raise(py, "LSystemSyntaxError", message),
            Error::Limit { .. } => raise(py, "LimitError", message),
            Error::Interrupted => PyKeyboardInterrupt::new_err(message),
        }
    })
}

/// `Result` of the core into `PyResult`.
pub trait PyResultExt<T> {
    fn py_err(self) -> PyResult<T>;
}

impl<T> PyResultExt<T> for polarplane_core::Result<T> {
    fn py_err(self) -> PyResult<T> {
        self.map_err(to_py)
    }
}
