//! Ctrl-C and SIGTERM: stop every child (Verilator builds, Yosys, nextpnr), remove this run's scratch, exit 130 / 143.
//!
//! The signals are blocked in every thread of this process and taken by one thread with
//! `sigwait`, so the clean-up runs as ordinary code (not in a signal handler). Children start
//! with an empty signal mask (the standard library resets it at spawn), so they can be stopped.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

/// Where this run's scratch lives, named by the program that installs the handler.
#[derive(Debug, Clone, Default)]
pub struct ScratchRoots {
    /// The Verilator cache: its design folders hold `tmp-PID-*` build folders.
    pub verilator_cache: PathBuf,
    /// The tool cache (the report's): `*.tmpPID` files.
    pub tool_cache: PathBuf,
}

/// Set once a signal is taken: the main thread then leaves the exit to the handler.
static INTERRUPTED: AtomicBool = AtomicBool::new(false);

/// Called by `main` before it exits: after a signal, a step failing because its child was
/// stopped must not end the process (and print that failure) before the clean-up is done.
pub fn wait_if_interrupted() {
    while INTERRUPTED.load(Ordering::SeqCst) {
        std::thread::park();
    }
}

/// Blocks SIGINT and SIGTERM and starts the thread that handles them. Call first in `main`,
/// before any other thread exists (a thread inherits the mask it is started with).
#[cfg(target_os = "linux")]
pub fn install(scratch: ScratchRoots) {
    // SAFETY: plain libc calls on a local sigset_t; no Rust state is touched by a handler.
    unsafe {
        let mut set: libc::sigset_t = std::mem::zeroed();
        libc::sigemptyset(&mut set);
        libc::sigaddset(&mut set, libc::SIGINT);
        libc::sigaddset(&mut set, libc::SIGTERM);
        if libc::pthread_sigmask(libc::SIG_BLOCK, &set, std::ptr::null_mut()) != 0 {
            return;
        }
        std::thread::spawn(move || {
            let mut signal: libc::c_int = 0;
            if libc::sigwait(&set, &mut signal) == 0 {
                INTERRUPTED.store(true, Ordering::SeqCst);
                stop_children();
                remove_scratch(&scratch);
                eprintln!(
                    "\navc-hdl: interrupted ({}): children stopped, scratch removed",
                    if signal == libc::SIGINT {
                        "SIGINT"
                    } else {
                        "SIGTERM"
                    }
                );
                std::process::exit(128 + signal);
            }
        });
    }
}

#[cfg(not(target_os = "linux"))]
pub fn install(_scratch: ScratchRoots) {}

/// Every process descended from this one, read from /proc (parents before children).
#[cfg(target_os = "linux")]
pub fn descendants(root: u32) -> Vec<u32> {
    let mut parent_of: Vec<(u32, u32)> = Vec::new();
    if let Ok(entries) = std::fs::read_dir("/proc") {
        for e in entries.flatten() {
            let Ok(pid) = e.file_name().to_string_lossy().parse::<u32>() else {
                continue;
            };
            // /proc/PID/stat: "pid (comm) state ppid ..."; comm may hold spaces and ')'.
            let Ok(stat) = std::fs::read_to_string(e.path().join("stat")) else {
                continue;
            };
            let Some(rest) = stat.rfind(')').map(|i| &stat[i + 1..]) else {
                continue;
            };
            if let Some(ppid) = rest.split_whitespace().nth(1).and_then(|p| p.parse().ok()) {
                parent_of.push((pid, ppid));
            }
        }
    }
    let mut out = vec![root];
    let mut k = 0;
    while k < out.len() {
        let p = out[k];
        out.extend(parent_of.iter().filter(|(_, pp)| *pp == p).map(|(c, _)| *c));
        k += 1;
    }
    out.remove(0);
    out
}

/// SIGTERM to every descendant, scanning again for those started meanwhile (a `make` starts
/// compilers), then SIGKILL to every one seen that is still there after two seconds.
#[cfg(target_os = "linux")]
fn stop_children() {
    let me = std::process::id();
    let alive = |pid: u32| {
        std::fs::read_to_string(format!("/proc/{pid}/stat"))
            .map(|s| {
                !s.rsplit(')')
                    .next()
                    .unwrap_or("")
                    .trim_start()
                    .starts_with('Z')
            })
            .unwrap_or(false)
    };
    let mut seen: Vec<u32> = Vec::new();
    let t = std::time::Instant::now();
    loop {
        // Orphans are re-parented away from us: the seen ones are kept and signalled again.
        let now = descendants(me);
        for &pid in &now {
            if !seen.contains(&pid) {
                seen.push(pid);
            }
        }
        for &pid in seen.iter().filter(|&&p| alive(p)) {
            // SAFETY: kill(2) on a pid read from /proc as our descendant.
            unsafe { libc::kill(pid as libc::pid_t, libc::SIGTERM) };
        }
        if !seen.iter().any(|&p| alive(p)) || t.elapsed().as_secs_f64() > 2.0 {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    for &pid in seen.iter().filter(|&&p| alive(p)) {
        // SAFETY: as above.
        unsafe { libc::kill(pid as libc::pid_t, libc::SIGKILL) };
    }
}

/// Removes this run's scratch: `tmp-PID-*` build folders in the Verilator cache, the
/// `avc-*-PID` folders in the system temp dir, the report cache's `*.tmpPID` files.
fn remove_scratch(scratch: &ScratchRoots) {
    let pid = std::process::id().to_string();
    if let Ok(designs) = std::fs::read_dir(&scratch.verilator_cache) {
        for d in designs.flatten() {
            remove_matching(&d.path(), |name| name.starts_with(&format!("tmp-{pid}-")));
        }
    }
    remove_matching(&std::env::temp_dir(), |name| {
        name.starts_with("avc-") && name.ends_with(&format!("-{pid}"))
    });
    remove_matching(&scratch.tool_cache, |name| {
        name.ends_with(&format!(".tmp{pid}"))
    });
}

fn remove_matching(dir: &Path, wanted: impl Fn(&str) -> bool) {
    if let Ok(entries) = std::fs::read_dir(dir) {
        for e in entries.flatten() {
            if wanted(&e.file_name().to_string_lossy()) {
                let p = e.path();
                let _ = std::fs::remove_dir_all(&p).or_else(|_| std::fs::remove_file(&p));
            }
        }
    }
}
