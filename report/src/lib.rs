//! The report as a library: resources and timing measured with the real tools, the experiments run, and the result rendered as Markdown, HTML, JSON and SVG.
//!
//! Measuring and rendering are apart, so a stored result renders without measuring again:
//!
//! - Measuring: [`measure()`] (`measure::measure`) runs the chain once ([`avc_flow::Flow`]),
//!   the tools ([`tools`]: Yosys and nextpnr, cached by Verilog hash; [`baseline`]: the one-word
//!   baseline) and the experiments (`avc_experiments`; [`robustness`] groups the sweep, the LQR
//!   weights and the spectra) and returns [`ReportData`] ([`data`]: report.json's figures and
//!   the curves the plots are drawn from).
//! - Rendering: [`render()`] (`files::render`) turns a [`ReportData`] into the files:
//!   [`document`] (the text, section by section) printed by [`mod@render`] as Markdown and
//!   HTML, [`plots`], [`spectra`], [`sweep`] (plotters' SVG), report.json.
//! - [`make`]: [`report()`] = measure, render, write all or none; [`make::headline`].
//! - [`text`], [`steps_text`]: what `design`, `simulate --sweep` and `simulate` with a
//!   frequency schedule print.
//! - [`svg_plot`]: the closed-loop plots of `simulate` and `run`; [`steps_plot`]: the
//!   frequency-step experiment's CSV and plot.

pub mod baseline;
pub mod data;
pub mod document;
pub mod error;
pub mod files;
pub mod make;
pub mod measure;
pub mod plots;
pub mod render;
pub mod robustness;
pub mod spectra;
pub mod steps_plot;
pub mod steps_text;
pub mod svg_plot;
pub mod sweep;
pub mod text;
pub mod tools;

pub use data::ReportData;
pub use error::{ReportError, Result};
pub use files::render;
pub use make::{report, Written};
pub use measure::{measure, Progress, ReportOptions};
pub use plots::decimate;
pub use sweep::plot as sweep_plot;
