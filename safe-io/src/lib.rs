//! Careful file I/O for every crate that writes: inputs read bounded, outputs written atomically, scratch removed on Ctrl-C.
//!
//! - [`write`]: read a spec, manifest or RTL file only from a bounded regular UTF-8 file, and
//!   write every output as a new temporary renamed over a regular file (never a link, a device
//!   or a file this run read).
//! - [`interrupt`]: Ctrl-C / SIGTERM stop every child process and remove this run's scratch.

pub mod error;
pub mod interrupt;
pub mod write;

pub use error::{Result, SafeIoError};
pub use write::{
    read_manifest_file, read_rtl_file, read_spec_file, set_force, write_file_atomic,
    write_files_atomic, MAX_MANIFEST_BYTES, MAX_RTL_BYTES, MAX_SPEC_BYTES,
};
