//! Verilator harness: builds a generated Verilog top module into a shared library and drives it from Rust.
//!
//! # How it works
//!
//! 1. [`TopInterface`] describes the top module's ports (name, direction, width ≤ 64,
//!    signedness). [`shim::shim_source`] prints a small C++ file from it with
//!    `extern "C"` functions: `tb_new`, `tb_free`, `tb_set`, `tb_get`, `tb_tick`,
//!    `tb_ticks`, `tb_run_sample` (and `tb_trace_open`/`tb_trace_close` for a trace build).
//! 2. [`build()`] runs `verilator --cc --exe --build -O3 --x-assign fast --x-initial fast`
//!    with `-CFLAGS -fPIC` and `-LDFLAGS -shared`, which links the shim, the Verilated
//!    model and Verilator's runtime into one `lib<top>.so`. Results are cached by content
//!    (sha256 of Verilog, shim, flags and `verilator --version`) under
//!    `<target>/verilator-cache/<top>-<hash16>/`, guarded by a file lock so parallel
//!    tests and processes build each design once.
//! 3. [`RtlSim`] loads the library with `libloading` and wraps the handle safely.
//!
//! # Why `libloading` and a custom shim rather than `marlin`
//!
//! Debian 12's Verilator is 5.006, too old for `marlin` 0.21, and a port-by-port FFI
//! interface (about 2 µs per call through heavier wrappers) makes every controller
//! sample cost a dozen set/get calls plus one call per clock. [`RtlSim::run_sample`]
//! does a whole sample (set ADC inputs, pulse `sample`, clock until `busy` falls, read
//! every output) in a single call. The per-port calls exist too ([`RtlSim::set_port`],
//! [`RtlSim::get_port`], [`RtlSim::tick`]) and through this thin shim they are cheap
//! (single-digit nanoseconds on the test fixture), so lock-step debugging stays usable.
//!
//! # Conventions the shim relies on
//!
//! * the clock input is `clk`; one [`RtlSim::tick`] is `clk`=0 eval, `clk`=1 eval;
//! * `run_sample` drives every input whose name starts with `adc_code` (port order),
//!   pulses input `sample` for one clock, then clocks while output `busy` is high;
//!   other inputs (`rst`, `ce`, `enable`, ...) keep whatever was last set;
//! * values cross as `i64`: masked to the port width on input, sign-extended on output
//!   for signed ports.
//!
//! # Internal state
//!
//! [`BuildOptions::internal_signals`] names registers inside the top module; the shim then
//! reads them as `rootp-><top>__DOT__<name>` (`tb_internal_count`, `tb_get_internal`,
//! `tb_get_internals`), without touching the Verilog. [`InternalAccess`] says how they are
//! kept readable: by default a `.vlt` configuration file marks only those signals
//! `public_flat_rd` (the model keeps its speed); [`InternalAccess::PublicFlatRw`] passes
//! `--public-flat-rw` instead (every signal public; measured about 4x slower on the default
//! design). [`state::StateMap`] maps a generated design's state registers (`st_*`,
//! `in_u_applied*`) to the fixed-point model's fields; [`rtl::RtlDesign::from_generated_with_state`]
//! builds with them and [`lockstep::run`] then compares every state word after every sample.
//!
//! Lint warnings are fatal in Verilator by default; pass `-Wno-fatal` (or specific
//! `-Wno-...` flags) in [`BuildOptions::extra_flags`] to relax that. If Verilator is not
//! installed, [`build()`] fails with [`TbError::VerilatorMissing`].

pub mod build;
pub mod check;
pub mod clock_stimulus;
pub mod constants;
pub mod error;
pub mod family_design;
pub mod guard_run;
pub mod hdl_testbench;
pub mod images;
pub mod inspect;
pub mod lockstep;
pub mod lockstep_clock;
pub mod ports;
pub mod protocol;
pub mod rtl;
pub mod self_tuned;
pub mod shim;
pub mod sim;
pub mod simulators;
pub mod state;
pub mod vectors;
pub mod vhdl;

pub use build::{
    build, default_cache_root, BuildOptions, BuiltLib, InternalAccess, CACHE_ENV, PUBLIC_FLAT_RW,
};
pub use error::{BuildFailure, Result, TbError};
pub use ports::{Dir, InternalSignal, Port, TopInterface};
pub use sim::{PortId, RtlSim, DEFAULT_MAX_CLOCKS};
