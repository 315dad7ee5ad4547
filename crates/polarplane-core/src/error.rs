//! The one error type of the core.
//!
//! Every fallible function of the core returns [`Result`]. The binding crate
//! maps each variant to one Python exception (see `polarplane-py/src/errors.rs`),
//! so a user never sees a Rust panic: bad input is refused here, at the edge,
//! with the name of the parameter and the range it must lie in.

use thiserror::Error;

/// Everything that can go wrong in the core.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum Error {
    /// A parameter is out of its range or of the wrong shape.
    /// `name` is the parameter as the user spelled it.
    #[error("{name}: {message}")]
    Parameter { name: String, message: String },

    /// Input geometry that the method cannot use: a degenerate polygon,
    /// a non-finite coordinate. `index` says which element.
    #[error("{what} {index}: {message}")]
    Geometry {
        what: String,
        index: usize,
        message: String,
    },

    /// A text (an L-system grammar) that does not parse; line and column are 1-based.
    #[error("line {line}, column {column}: {message}")]
    Parse {
        line: usize,
        column: usize,
        message: String,
    },

    /// A computation that would exceed a stated limit (modules, memory).
    #[error("{message}")]
    Limit { message: String },

    /// The caller asked the computation to stop (Ctrl-C from Python).
    #[error("interrupted")]
    Interrupted,
}

/// The core's result type.
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    /// A [`Error::Parameter`] for parameter `name`.
    pub fn parameter(name: impl Into<String>, message: impl Into<String>) -> Self {
        Error::Parameter {
            name: name.into(),
            message: message.into(),
        }
    }

    /// A [`Error::Geometry`] for element `index` of kind `what` (e.g. "leaf").
    pub fn geometry(what: impl Into<String>, index: usize, message: impl Into<String>) -> Self {
        Error::Geometry {
            what: what.into(),
            index,
            message: message.into(),
        }
    }
}

/// Refuses `value` unless `lo <= value <= hi`, naming the parameter and its unit.
pub fn check_range(name: &str, value: f64, lo: f64, hi: f64, unit: &str) -> Result<()> {
    if value.is_finite() && value >= lo && value <= hi {
        Ok(())
    } else {
        Err(Error::parameter(
            name,
            format!("must lie in [{lo}, {hi}] {unit}, got {value}")
                .trim_end()
                .to_string(),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn range_check_names_parameter_and_range() {
        assert!(check_range("rings", 32.0, 1.0, 4096.0, "").is_ok());
        let e = check_range("latitude", 91.0, -90.0, 90.0, "deg").unwrap_err();
        assert_eq!(e.to_string(), "latitude: must lie in [-90, 90] deg, got 91");
        assert!(check_range("x", f64::NAN, 0.0, 1.0, "").is_err());
    }
}
