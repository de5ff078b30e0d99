//! Controller spec, the design maths of the saturated output-regulation controller, the float controller and the workpiece.
//!
//! Layering: `spec` (TOML, validated) -> `design` (f64 design, discretised) -> `controller`
//! (per-sample interface and the float reference) -> `workpiece` (closed-loop simulation).

pub mod controller;
pub mod design;
pub mod discrete;
pub mod error;
pub mod family;
pub mod linalg;
pub mod lqr;
pub mod lqr_design;
pub use spec::self_tuning;
pub mod spec;
pub mod workpiece;

pub use controller::{Controller, FloatController, Status};
pub use design::{design, Design};
pub use error::DesignError;
pub use spec::Spec;
