//! Builds a Verilog design plus its generated shim into a cached, loadable shared library.

use crate::error::{io_err, BuildFailure, Result, TbError};
use crate::ports::{validate_internals, InternalSignal, TopInterface};
use crate::shim::shim_source_with_internals;
use sha2::{Digest, Sha256};
use std::ffi::OsString;
use std::fs::{self, OpenOptions};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

/// Env var that overrides the cache root directory.
pub const CACHE_ENV: &str = "AVC_VERILATOR_CACHE";

/// Fixed Verilator arguments (part of the cache key).
const BASE_ARGS: &[&str] = &[
    "--cc",
    "--exe",
    "--build",
    "-O3",
    "--x-assign",
    "fast",
    "--x-initial",
    "fast",
    "-CFLAGS",
    "-fPIC -O2 -fvisibility=hidden -fvisibility-inlines-hidden",
    "-LDFLAGS",
    "-shared -Wl,-Bsymbolic",
    // verilated.mk appends OPT_FAST (-Os by default) after CFLAGS; make -O2 win.
    "-MAKEFLAGS",
    "OPT_FAST=-O2 OPT_GLOBAL=-O2",
];

/// Bump to invalidate every cached build after a change to how builds are done.
const CACHE_FORMAT: &str = "avc-testbench-build-v1";

/// How to build.
#[derive(Debug, Clone, Default)]
pub struct BuildOptions {
    /// Extra Verilator arguments, e.g. `-Wno-fatal` or `-GN=4`; part of the cache key.
    pub extra_flags: Vec<String>,
    /// Build with `--trace` so the VCD shim functions exist (separate cache entry).
    pub trace: bool,
    /// Cache root; `None` means [`default_cache_root`].
    pub cache_root: Option<PathBuf>,
    /// Internal signals of the top module to read (see [`crate::RtlSim::get_internal`]).
    /// When not empty the build adds `--public-flat-rw` and the shim gets readers for them;
    /// both (so the names, widths and signedness) are part of the cache key. Empty: the
    /// default build, with its usual optimisation and cache entry.
    pub internal_signals: Vec<InternalSignal>,
    /// How [`BuildOptions::internal_signals`] are made readable (part of the cache key).
    pub internal_access: InternalAccess,
}

/// How a build with internal signals makes them readable from C++. Either way the Verilog is
/// untouched and the shim reads `rootp-><top>__DOT__<name>`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum InternalAccess {
    /// `--public-flat-rw`: every signal of the design public (Verilator must keep them all,
    /// which costs the model much of its speed).
    PublicFlatRw,
    /// A Verilator configuration file (`.vlt`) marking only the listed signals
    /// `public_flat_rd`; the rest of the model is optimised as in a default build.
    #[default]
    ConfigFile,
}

/// The Verilator flag that keeps internal signals readable from C++.
pub const PUBLIC_FLAT_RW: &str = "--public-flat-rw";

/// Verilator flags for a netlist another tool wrote (GHDL, Yosys, a user's file): its lint
/// warnings are not ours to fix.
pub const TOOL_NETLIST_FLAGS: [&str; 3] = ["-Wno-fatal", "-Wno-lint", "-Wno-style"];

impl BuildOptions {
    /// Options for a netlist another tool wrote ([`TOOL_NETLIST_FLAGS`]).
    pub fn tool_netlist() -> Self {
        Self::with_flags(TOOL_NETLIST_FLAGS)
    }

    /// Options with these extra Verilator flags and everything else default.
    pub fn with_flags<I, S>(flags: I) -> Self
    where
        I: IntoIterator<Item = S>,
        S: Into<String>,
    {
        BuildOptions {
            extra_flags: flags.into_iter().map(Into::into).collect(),
            ..Default::default()
        }
    }
}

/// A built (or cache-hit) shared library ready for [`crate::RtlSim::new`].
#[derive(Debug, Clone)]
pub struct BuiltLib {
    /// Path of `lib<top>.so`.
    pub path: PathBuf,
    /// The cache entry directory holding the library, sources and build log.
    pub cache_dir: PathBuf,
    /// The interface the shim was generated from.
    pub interface: TopInterface,
    /// Whether the shim has the VCD trace functions.
    pub trace: bool,
    /// The options it was built with.
    pub options: BuildOptions,
    /// True when the library came from the cache and Verilator was not run.
    pub cache_hit: bool,
    /// Wall time of this call (including waiting for another builder's lock).
    pub elapsed: Duration,
    /// First 16 hex digits of the cache key.
    pub key: String,
}

/// Cache root: `$AVC_VERILATOR_CACHE`; else, run by cargo (`cargo test`, `cargo run`: it sets
/// `CARGO_TARGET_DIR` or `CARGO_MANIFEST_DIR` at run time), `<target dir>/verilator-cache`;
/// else the user's cache, `$XDG_CACHE_HOME/avc-hdl/verilator` or `~/.cache/avc-hdl/verilator`;
/// else `<system temp>/avc-verilator-cache`. No path is compiled in: a moved or installed
/// binary never writes into the build tree it came from.
pub fn default_cache_root() -> PathBuf {
    cache_root_from(|k| std::env::var_os(k))
}

/// [`default_cache_root`] over an environment given as a lookup (testable without `set_var`).
pub fn cache_root_from(env: impl Fn(&str) -> Option<std::ffi::OsString>) -> PathBuf {
    let var = |k: &str| env(k).filter(|v| !v.is_empty()).map(PathBuf::from);
    if let Some(p) = var(CACHE_ENV) {
        return p;
    }
    if let Some(p) = var("CARGO_TARGET_DIR") {
        return p.join("verilator-cache");
    }
    if let Some(root) = var("CARGO_MANIFEST_DIR").and_then(|d| workspace_root(&d)) {
        return root.join("target").join("verilator-cache");
    }
    // XDG: a relative XDG_CACHE_HOME is invalid and ignored.
    let user_cache = var("XDG_CACHE_HOME")
        .filter(|p| p.is_absolute())
        .or_else(|| var("HOME").map(|h| h.join(".cache")));
    match user_cache {
        Some(c) => c.join("avc-hdl").join("verilator"),
        None => std::env::temp_dir().join("avc-verilator-cache"),
    }
}

/// The outermost ancestor of `start` whose Cargo.toml has a `[workspace]` table,
/// or the innermost one with any Cargo.toml.
fn workspace_root(start: &Path) -> Option<PathBuf> {
    let mut found = None;
    for dir in start.ancestors() {
        let manifest = dir.join("Cargo.toml");
        if let Ok(text) = fs::read_to_string(&manifest) {
            if text.lines().any(|l| l.trim() == "[workspace]") {
                return Some(dir.to_path_buf());
            }
            found.get_or_insert_with(|| dir.to_path_buf());
        }
    }
    found
}

/// `verilator --version` output, run once per process.
fn verilator_version() -> Result<String> {
    static VERSION: OnceLock<std::result::Result<String, (String, std::io::ErrorKind)>> =
        OnceLock::new();
    let r = VERSION.get_or_init(
        || match Command::new("verilator").arg("--version").output() {
            Ok(out) if out.status.success() => {
                Ok(String::from_utf8_lossy(&out.stdout).trim().to_string())
            }
            Ok(out) => Err((
                format!(
                    "exit status {}; stdout: {}; stderr: {}",
                    out.status,
                    String::from_utf8_lossy(&out.stdout).trim(),
                    String::from_utf8_lossy(&out.stderr).trim()
                ),
                std::io::ErrorKind::Other,
            )),
            Err(e) => Err((e.to_string(), e.kind())),
        },
    );
    r.clone().map_err(|(msg, kind)| TbError::VerilatorMissing {
        program: "verilator".into(),
        source: std::io::Error::new(kind, msg),
    })
}

fn cache_key(verilog: &str, shim: &str, flags: &[String], version: &str) -> String {
    let mut h = Sha256::new();
    let mut field = |bytes: &[u8]| {
        h.update((bytes.len() as u64).to_le_bytes());
        h.update(bytes);
    };
    field(CACHE_FORMAT.as_bytes());
    field(verilog.as_bytes());
    field(shim.as_bytes());
    for a in BASE_ARGS {
        field(a.as_bytes());
    }
    field(b"--extra--");
    for f in flags {
        field(f.as_bytes());
    }
    field(version.as_bytes());
    h.finalize()
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect::<String>()
}

/// Builds `verilog` (whose top module is `iface.top`) with Verilator into a shared
/// library, or returns the cached one. Safe to call concurrently from threads and
/// processes: one caller builds under an exclusive file lock, the others wait and hit.
pub fn build(verilog: &str, iface: &TopInterface, opts: &BuildOptions) -> Result<BuiltLib> {
    let start = Instant::now();
    iface.validate()?;
    validate_internals(&iface.top, &opts.internal_signals)?;
    let version = verilator_version()?;
    let shim = shim_source_with_internals(iface, opts.trace, &opts.internal_signals);
    let mut flags = opts.extra_flags.clone();
    let vlt = public_config(&iface.top, opts);
    if !opts.internal_signals.is_empty() && opts.internal_access == InternalAccess::PublicFlatRw {
        flags.insert(0, PUBLIC_FLAT_RW.to_string());
    }
    if opts.trace {
        flags.insert(0, "--trace".to_string());
    }
    let mut key_full = cache_key(verilog, &shim, &flags, &version);
    if let Some(v) = &vlt {
        // Only builds with a config file hash it, so default builds keep their keys.
        key_full = cache_key(&key_full, v, &[], "public_flat_rd config");
    }
    let key = key_full[..16].to_string();
    let root = opts.cache_root.clone().unwrap_or_else(default_cache_root);
    // Verilator runs its make in another directory: every path handed to it must be absolute.
    let root = if root.is_absolute() {
        root
    } else {
        std::env::current_dir()
            .map_err(|e| TbError::Io {
                context: "reading the current directory".into(),
                source: e,
            })?
            .join(root)
    };
    let cache_dir = root.join(format!("{}-{key}", iface.top));
    fs::create_dir_all(&cache_dir).map_err(io_err(format!(
        "creating cache dir {}",
        cache_dir.display()
    )))?;

    let so_name = format!("lib{}.so", iface.top);
    let so_path = cache_dir.join(&so_name);
    let done = cache_dir.join("done");
    let lib = |cache_hit: bool| BuiltLib {
        path: so_path.clone(),
        cache_dir: cache_dir.clone(),
        interface: iface.clone(),
        trace: opts.trace,
        options: opts.clone(),
        cache_hit,
        elapsed: start.elapsed(),
        key: key.clone(),
    };
    if done.is_file() && so_path.is_file() {
        return Ok(lib(true));
    }

    let lock_path = cache_dir.join(".lock");
    let lock = OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(&lock_path)
        .map_err(io_err(format!("opening lock file {}", lock_path.display())))?;
    lock.lock()
        .map_err(io_err(format!("locking {}", lock_path.display())))?;
    // Re-check under the lock: another thread or process may have finished meanwhile.
    if done.is_file() && so_path.is_file() {
        return Ok(lib(true));
    }
    // Leftovers of builders that died are safe to remove while we hold the lock.
    if let Ok(entries) = fs::read_dir(&cache_dir) {
        for e in entries.flatten() {
            if e.file_name().to_string_lossy().starts_with("tmp-") {
                let _ = fs::remove_dir_all(e.path());
            }
        }
    }
    let tmp = cache_dir.join(format!(
        "tmp-{}-{}",
        std::process::id(),
        SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map(|d| d.as_nanos())
            .unwrap_or(0)
    ));
    let result = build_in(
        &tmp,
        verilog,
        &shim,
        vlt.as_deref(),
        iface,
        &flags,
        &so_name,
    )
    .and_then(|log| {
        let built = tmp.join(&so_name);
        fs::rename(&built, &so_path).map_err(io_err(format!(
            "moving {} to {}",
            built.display(),
            so_path.display()
        )))?;
        for f in [
            format!("{}.v", iface.top),
            "tb_shim.cpp".to_string(),
            "tb_public.vlt".to_string(),
        ] {
            let _ = fs::rename(tmp.join(&f), cache_dir.join(&f));
        }
        let _ = fs::write(cache_dir.join("build.log"), log);
        let marker_tmp = tmp.join("done");
        fs::write(
            &marker_tmp,
            format!("key {key_full}\nverilator {version}\nflags {flags:?}\n"),
        )
        .map_err(io_err(format!("writing {}", marker_tmp.display())))?;
        fs::rename(&marker_tmp, &done).map_err(io_err(format!("writing marker {}", done.display())))
    });
    if result.is_ok() {
        // A failed build's directory is kept for inspection (the error names it);
        // the next builder of the same key removes it.
        let _ = fs::remove_dir_all(&tmp);
    }
    drop(lock);
    result.map(|()| lib(false))
}

/// The `.vlt` text marking `opts.internal_signals` of `top` `public_flat_rd`, when the
/// build asks for [`InternalAccess::ConfigFile`].
fn public_config(top: &str, opts: &BuildOptions) -> Option<String> {
    if opts.internal_signals.is_empty() || opts.internal_access != InternalAccess::ConfigFile {
        return None;
    }
    let mut s = String::from("`verilator_config\n");
    let mut seen = std::collections::HashSet::new();
    for sig in opts
        .internal_signals
        .iter()
        .filter(|sig| seen.insert(sig.name.clone()))
    {
        s.push_str(&format!(
            "public_flat_rd -module \"{top}\" -var \"{}\"\n",
            sig.name
        ));
    }
    Some(s)
}

/// Runs Verilator in `tmp`, producing `tmp/<so_name>`; returns the combined log.
fn build_in(
    tmp: &Path,
    verilog: &str,
    shim: &str,
    vlt: Option<&str>,
    iface: &TopInterface,
    flags: &[String],
    so_name: &str,
) -> Result<String> {
    fs::create_dir_all(tmp).map_err(io_err(format!("creating {}", tmp.display())))?;
    let v_path = tmp.join(format!("{}.v", iface.top));
    let shim_path = tmp.join("tb_shim.cpp");
    fs::write(&v_path, verilog).map_err(io_err(format!("writing {}", v_path.display())))?;
    fs::write(&shim_path, shim).map_err(io_err(format!("writing {}", shim_path.display())))?;
    let jobs = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1)
        .min(4);
    let mut args: Vec<OsString> = BASE_ARGS.iter().map(OsString::from).collect();
    args.extend(flags.iter().map(OsString::from));
    if let Some(v) = vlt {
        let vlt_path = tmp.join("tb_public.vlt");
        fs::write(&vlt_path, v).map_err(io_err(format!("writing {}", vlt_path.display())))?;
        args.push(vlt_path.into_os_string());
    }
    args.extend([
        OsString::from("--build-jobs"),
        OsString::from(jobs.to_string()),
        OsString::from("--top-module"),
        OsString::from(&iface.top),
        OsString::from("--Mdir"),
        tmp.join("obj").into_os_string(),
        OsString::from("-o"),
        tmp.join(so_name).into_os_string(),
        v_path.into_os_string(),
        shim_path.into_os_string(),
    ]);
    let command = std::iter::once("verilator".to_string())
        .chain(args.iter().map(|a| shell_quote(&a.to_string_lossy())))
        .collect::<Vec<_>>()
        .join(" ");
    let out = Command::new("verilator")
        .args(&args)
        .current_dir(tmp)
        // A jobserver inherited from cargo/make would confuse Verilator's nested make.
        .env_remove("MAKEFLAGS")
        .env_remove("MFLAGS")
        .env_remove("MAKELEVEL")
        .env_remove("CARGO_MAKEFLAGS")
        .output()
        .map_err(|source| match source.kind() {
            std::io::ErrorKind::NotFound => TbError::VerilatorMissing {
                program: "verilator".into(),
                source,
            },
            _ => TbError::Io {
                context: format!("running {command}"),
                source,
            },
        })?;
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    if !out.status.success() || !tmp.join(so_name).is_file() {
        return Err(TbError::BuildFailed(Box::new(BuildFailure {
            top: iface.top.clone(),
            status: out.status.to_string(),
            dir: tmp.to_path_buf(),
            command,
            stdout,
            stderr,
        })));
    }
    Ok(format!(
        "$ {command}\n--- stdout ---\n{stdout}\n--- stderr ---\n{stderr}"
    ))
}

fn shell_quote(s: &str) -> String {
    if !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_./=+,:".contains(c))
    {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', r"'\''"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::ffi::OsString;

    fn root(vars: &[(&str, &str)]) -> PathBuf {
        cache_root_from(|k| {
            vars.iter()
                .find(|(name, _)| *name == k)
                .map(|(_, v)| OsString::from(v))
        })
    }

    #[test]
    fn the_cache_is_the_users_unless_told_or_run_by_cargo() {
        assert_eq!(
            root(&[("HOME", "/home/u")]),
            PathBuf::from("/home/u/.cache/avc-hdl/verilator")
        );
        assert_eq!(
            root(&[("HOME", "/home/u"), ("XDG_CACHE_HOME", "/c")]),
            PathBuf::from("/c/avc-hdl/verilator")
        );
        // A relative XDG_CACHE_HOME is invalid (XDG base directory spec): ignored.
        assert_eq!(
            root(&[("HOME", "/home/u"), ("XDG_CACHE_HOME", "rel")]),
            PathBuf::from("/home/u/.cache/avc-hdl/verilator")
        );
        assert_eq!(
            root(&[("AVC_VERILATOR_CACHE", "/x"), ("HOME", "/home/u")]),
            PathBuf::from("/x")
        );
        assert_eq!(
            root(&[("CARGO_TARGET_DIR", "/t"), ("HOME", "/home/u")]),
            PathBuf::from("/t/verilator-cache")
        );
        // Nothing set: the system temp dir, never a path compiled into the binary.
        assert_eq!(root(&[]), std::env::temp_dir().join("avc-verilator-cache"));
    }
}
