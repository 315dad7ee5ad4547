//! polarplane-core: the polar-plane method for the natural illumination of
//! plants and trees (Vicent, Rosell, Vivó), in pure Rust.
//!
//! The modules carry the paper's concepts; a reader holding the paper finds
//! each section's code by its name. No module knows about Python: the binding
//! crate `polarplane-py` converts arrays and errors and nothing else.

pub mod dome;
pub mod error;
pub mod geometry;
pub mod heuristics;
pub mod illumination;
pub mod occlusion;
pub mod orientation;
pub mod plant;
pub mod polar_plane;
pub mod raycast;
pub mod render;
pub mod shadow;

pub use error::{Error, Result};

/// The version of the core, as in Cargo.toml.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
