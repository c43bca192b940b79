//! The binding's one error type: every library error becomes a `ValueError` with the
//! library's message, a panic a `RuntimeError` (the object it hit is then unusable), and
//! a Python exception passes through unchanged.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::{Mutex, MutexGuard};

use pyo3::PyErr;
use pyo3::exceptions::{PyRuntimeError, PyValueError};

pub enum Error {
    /// Bad input: a `ValueError`.
    Value(String),
    /// A bug on the Rust side: a `RuntimeError`.
    Internal(String),
    Python(PyErr),
}

pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    pub fn value(message: impl std::fmt::Display) -> Self {
        Error::Value(message.to_string())
    }
}

impl From<Error> for PyErr {
    fn from(error: Error) -> PyErr {
        match error {
            Error::Value(message) => PyValueError::new_err(message),
            Error::Internal(message) => PyRuntimeError::new_err(message),
            Error::Python(error) => error,
        }
    }
}

impl From<PyErr> for Error {
    fn from(error: PyErr) -> Self {
        Error::Python(error)
    }
}

macro_rules! value_errors {
    ($($error:ty),*) => {
        $(impl From<$error> for Error {
            fn from(error: $error) -> Self {
                Error::value(error)
            }
        })*
    };
}

value_errors!(
    String,
    skirmish::env::ActionError,
    skirmish::scenario::AssetError,
    skirmish::eval::EvalError
);

/// Runs `f`, turning a panic into an [`Error::Internal`] instead of letting it unwind into
/// Python.
pub fn guarded<T>(f: impl FnOnce() -> Result<T>) -> Result<T> {
    catch_unwind(AssertUnwindSafe(f)).unwrap_or_else(|panic| {
        let message = panic
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| panic.downcast_ref::<&str>().copied())
            .unwrap_or("a panic");
        Err(Error::Internal(format!(
            "internal error in skirmish (please report it): {message}"
        )))
    })
}

/// The object's lock; poisoned by an earlier panic, it says so.
pub fn locked<T>(mutex: &Mutex<T>) -> Result<MutexGuard<'_, T>> {
    mutex.lock().map_err(|_| {
        Error::Internal("this object hit an internal error earlier; make a new one".to_string())
    })
}
