//! The report as a library: resources and timing measured with the real tools, the experiments run, and the result rendered as Markdown, HTML, JSON and SVG.
//!
//! - [`make`]: [`make::report`] runs the chain once ([`avc_flow::Flow`]), measures
//!   ([`tools`]: Yosys and nextpnr, cached by Verilog hash; [`baseline`]: the one-word baseline),
//!   runs the experiments (`avc_experiments`, [`robustness`], [`spectra`], [`sweep`]) and writes
//!   the files; [`make::headline`] is its summary.
//! - Rendering: [`render`] (one document model printed as Markdown and as HTML), [`plots`] (the
//!   report's plots, plotters' SVG backend), [`svg_plot`] (the closed-loop plots of `simulate`
//!   and `run`).

pub mod baseline;
pub mod error;
pub mod make;
pub mod plots;
pub mod render;
pub mod robustness;
pub mod spectra;
pub mod svg_plot;
pub mod sweep;
pub mod tools;

pub use error::{ReportError, Result};
pub use make::{report, ReportOptions, Written};
pub use plots::decimate;
pub use sweep::plot as sweep_plot;
