//! The paper's experiments on the simulated workpiece, each with its inputs, a run and a typed (serialisable) result; nothing printed.
//!
//! | experiment | inputs | run | result |
//! |---|---|---|---|
//! | [`closed_loop`] (one spec, one controller form: attenuation off and on; `run`'s three forms) | spec, design, [`closed_loop::Options`] | [`closed_loop::run`], [`closed_loop::three_forms`] | [`closed_loop::ClosedLoop`] |
//! | [`workpiece_rows`] (attenuation at 10/14/15/17 Hz, clicks, offsets, mismatch, amplitude) | `quick` | [`workpiece_rows::experiments`] | `Vec<Row>` |
//! | [`frequency_steps`] (Fig. 9: design never retuned, host-retuned member, both LQRs) | spec, [`ControllerKind`], amplitude, seconds, retune delay | [`frequency_steps::measure`] | [`frequency_steps::Steps`] |
//! | [`steps_rows`] (Fig. 9 as table rows) | none | [`steps_rows::rows`] | `Vec<Row>` |
//! | [`sweep`] (the frequency-deviation sweep and its band, any spec) | [`sweep::Subject`], [`sweep::SweepRange`], [`sweep::SweepOptions`] | [`sweep::run`] | [`sweep::SweepResult`] |
//! | [`sweep_rows`] (the paper's sweep: the 15 Hz design at 8-22 Hz, its table rows) | `quick`, `rtl` | [`sweep_rows::measure`], [`sweep_rows::rows`] | [`sweep::SweepResult`], `Vec<Row>` |
//! | [`lqr_weights`] (the designed LQR's output weight from 1 to 1e6) | `quick` | [`lqr_weights::weight_study`] | `Vec<WeightPoint>` |
//! | [`spectra`] (Fig. 10: the spectra at 10 and 14 Hz) | `quick` | [`spectra::measure`] | `Vec<(Spectra, SpectrumCurves)>` |
//!
//! A new experiment gets its own module here: an input struct (or arguments), one `run` (or
//! `measure`) function returning a typed result that derives `Serialize`, and no printing; the
//! report renders the result and the command line prints it.

pub mod closed_loop;
pub mod error;
pub mod frequency_steps;
pub mod lqr_weights;
pub mod spectra;
pub mod steps_rows;
pub mod sweep;
pub mod sweep_rows;
pub mod workpiece_rows;

pub use error::{ExperimentError, Result};

/// Which form of the controller runs in an experiment.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ControllerKind {
    /// The designed controller in floating point.
    Float,
    /// The fixed-point model of the analysed plan.
    Fixed,
    /// The generated RTL under Verilator.
    Rtl,
    /// The LQR designed on the plant alone (float).
    Lqr,
}
