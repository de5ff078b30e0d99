//! The flow from a spec to checked artifacts: design, plan and generate once, then everything the commands check or write.
//!
//! - [`flow`]: [`Flow`] (the spec designed, planned and generated once), spec loading with the
//!   error pointed at its line ([`spec_location`]), the plans, the family's member sets, the
//!   files written all or none, the variants of `generated/`.
//! - [`coefficients`]: the coefficient image of a new design for hardware already built, from
//!   its manifest read back and checked ([`manifest`]).
//! - [`verify`], [`verify_sim`]: the design under test built (Verilog, VHDL, a given file, a
//!   Yosys netlist) and the lock-step runs on it.
//! - [`output_names`]: output names that must not collide; [`numbers`]: the one formatter of
//!   printed numbers.
//!
//! Every crate above it (the experiments, the report, the command line) calls these steps;
//! none re-implements one.

pub mod coefficients;
pub mod error;
pub mod flow;
pub mod manifest;
pub mod numbers;
pub mod output_names;
pub mod spec_location;
pub mod verify;
pub mod verify_sim;

pub use error::{Context, FlowError, Result};
pub use flow::{
    closed_loop_codes, design_of, family_plan, generated_variants, load_design, load_spec, lqr_of,
    plan_of, write_all, Flow, Hdl, MemberSet,
};
