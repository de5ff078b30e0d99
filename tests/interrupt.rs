//! Ctrl-C (SIGINT) or SIGTERM during `verify`: the children stop, no `tmp-PID-*` build folder stays, exit 128 + signal.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// The processes whose parent is `pid`, and theirs (from /proc).
fn descendants(pid: u32) -> Vec<u32> {
    let mut pairs = Vec::new();
    for e in std::fs::read_dir("/proc").unwrap().flatten() {
        let Ok(p) = e.file_name().to_string_lossy().parse::<u32>() else {
            continue;
        };
        let Ok(stat) = std::fs::read_to_string(e.path().join("stat")) else {
            continue;
        };
        let rest = &stat[stat.rfind(')').unwrap() + 1..];
        let ppid: u32 = rest.split_whitespace().nth(1).unwrap().parse().unwrap();
        pairs.push((p, ppid));
    }
    let mut out = vec![pid];
    let mut k = 0;
    while k < out.len() {
        let p = out[k];
        out.extend(pairs.iter().filter(|(_, pp)| *pp == p).map(|(c, _)| *c));
        k += 1;
    }
    out.remove(0);
    out
}

/// A running (not zombie) process.
fn alive(pid: u32) -> bool {
    std::fs::read_to_string(format!("/proc/{pid}/stat"))
        .map(|s| !s.rsplit(')').next().unwrap().trim_start().starts_with('Z'))
        .unwrap_or(false)
}

/// Build folders of `pid` under the Verilator cache `root`.
fn tmp_dirs(root: &Path, pid: u32) -> Vec<PathBuf> {
    let mut v = Vec::new();
    for d in std::fs::read_dir(root).into_iter().flatten().flatten() {
        for e in std::fs::read_dir(d.path()).into_iter().flatten().flatten() {
            if e.file_name()
                .to_string_lossy()
                .starts_with(&format!("tmp-{pid}-"))
            {
                v.push(e.path());
            }
        }
    }
    v
}

fn interrupt_verify(signal: &str, code: i32) {
    let cache = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("interrupt-cache-{signal}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&cache);
    let mut child = Command::new(env!("CARGO_BIN_EXE_avc-hdl"))
        .args(["verify", "--samples", "1000"])
        .env("AVC_VERILATOR_CACHE", &cache)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let pid = child.id();
    // Wait until the Verilator build runs: its folder exists and it has children.
    let t = Instant::now();
    let kids = loop {
        let kids = descendants(pid);
        if !tmp_dirs(&cache, pid).is_empty() && kids.len() >= 2 {
            break kids;
        }
        assert!(
            t.elapsed() < Duration::from_secs(60),
            "no Verilator build started"
        );
        assert!(
            child.try_wait().unwrap().is_none(),
            "verify ended before the build"
        );
        std::thread::sleep(Duration::from_millis(20));
    };
    let sent = Command::new("kill")
        .args([&format!("-{signal}"), &pid.to_string()])
        .status()
        .unwrap();
    assert!(sent.success());
    let t = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        assert!(
            t.elapsed() < Duration::from_secs(15),
            "verify did not stop on {signal}"
        );
        std::thread::sleep(Duration::from_millis(20));
    };
    let mut err = String::new();
    std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut err).unwrap();
    assert_eq!(status.code(), Some(code), "{err}");
    assert!(err.contains("children stopped, scratch removed"), "{err}");
    let left: Vec<u32> = kids.into_iter().filter(|&k| alive(k)).collect();
    assert!(
        left.is_empty(),
        "children still running after {signal}: {left:?}"
    );
    assert!(
        tmp_dirs(&cache, pid).is_empty(),
        "{:?}",
        tmp_dirs(&cache, pid)
    );
    let _ = std::fs::remove_dir_all(&cache);
}

#[test]
fn sigterm_during_a_verilator_build_stops_it_and_cleans_up() {
    interrupt_verify("TERM", 143);
}

#[test]
fn ctrl_c_during_a_verilator_build_stops_it_and_cleans_up() {
    interrupt_verify("INT", 130);
}
