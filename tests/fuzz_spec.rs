//! Hostile specs by mutation: no panic, no hang, no NaN or infinity in any output, no file written, exit 0 or 1.

use std::io::Read;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn splitmix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Values that have broken analyses before, or that sit on a boundary.
const HOSTILE: &[&str] = &[
    "0",
    "-0.0",
    "1e308",
    "-1e308",
    "1e-308",
    "nan",
    "inf",
    "-inf",
    "1e6",
    "-1",
    "0.5",
    "3",
    "1e-12",
    "65536",
    "-65537",
    "4294967297",
    "1e19",
    "2.5e-7",
];

/// The default spec with one number (chosen by `seed`) replaced, or one line dropped.
fn mutate(text: &str, seed: u64) -> String {
    let lines: Vec<&str> = text.lines().collect();
    let r = splitmix(seed);
    let numeric: Vec<usize> = (0..lines.len())
        .filter(|&i| {
            let l = lines[i].split('#').next().unwrap();
            l.contains('=') && l.chars().any(|c| c.is_ascii_digit())
        })
        .collect();
    let mut out: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
    if r.is_multiple_of(7) {
        out.remove((r as usize / 7) % out.len());
        return out.join("\n");
    }
    let i = numeric[(r as usize) % numeric.len()];
    let value = HOSTILE[(splitmix(r) as usize) % HOSTILE.len()];
    let line = lines[i].split('#').next().unwrap();
    let (key, rhs) = line.split_once('=').unwrap();
    // Replace one number inside the right-hand side (a scalar or one matrix entry).
    let nums: Vec<(usize, usize)> = {
        let b = rhs.as_bytes();
        let mut v = Vec::new();
        let mut k = 0;
        while k < b.len() {
            if b[k].is_ascii_digit()
                || (b[k] == b'-' && k + 1 < b.len() && b[k + 1].is_ascii_digit())
            {
                let s = k;
                k += 1;
                while k < b.len()
                    && (b[k].is_ascii_alphanumeric()
                        || b[k] == b'.'
                        || b[k] == b'-'
                        || b[k] == b'+')
                {
                    k += 1;
                }
                v.push((s, k));
            } else {
                k += 1;
            }
        }
        v
    };
    if let Some(&(s, e)) = nums.get((splitmix(r ^ 1) as usize) % nums.len().max(1)) {
        out[i] = format!("{key}={}{value}{}", &rhs[..s], &rhs[e..]);
    }
    out.join("\n")
}

/// Runs the CLI with a time limit; returns (exit code, stdout, stderr).
fn run_limited(
    args: &[&str],
    cwd: &std::path::Path,
    limit: Duration,
) -> (Option<i32>, String, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_avc-hdl"))
        .args(args)
        .current_dir(cwd)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let t = Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            let mut out = String::new();
            let mut err = String::new();
            child
                .stdout
                .take()
                .unwrap()
                .read_to_string(&mut out)
                .unwrap();
            child
                .stderr
                .take()
                .unwrap()
                .read_to_string(&mut err)
                .unwrap();
            return (status.code(), out, err);
        }
        if t.elapsed() > limit {
            let _ = child.kill();
            panic!("avc-hdl {args:?} ran longer than {limit:?} (unbounded work)");
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

#[test]
fn mutated_specs_are_refused_cleanly_or_accepted_with_finite_results() {
    let base = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/paper-10hz.toml"
    ))
    .unwrap();
    let dir = std::env::temp_dir().join(format!("avc-fuzz-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let (mut refused, mut accepted) = (0, 0);
    for seed in 0..400u64 {
        let spec = mutate(&base, seed);
        let path = dir.join("spec.toml");
        std::fs::write(&path, &spec).unwrap();
        let mut commands = vec![
            vec!["design", "spec.toml", "--json"],
            vec!["plan", "spec.toml", "--json"],
        ];
        if seed % 8 == 0 {
            commands.push(vec![
                "simulate",
                "spec.toml",
                "--seconds",
                "3",
                "--controller",
                "fixed",
                "--json",
            ]);
        }
        for args in &commands {
            let cmd = args[0];
            let (code, out, err) = run_limited(args, &dir, Duration::from_secs(60));
            let case = || format!("seed {seed}, `{cmd}`:\n{spec}\n--- stderr ---\n{err}");
            assert!(!err.contains("panicked"), "panic: {}", case());
            match code {
                Some(0) => {
                    accepted += 1;
                    let v: serde_json::Value =
                        serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {}", case()));
                    let text = v.to_string();
                    assert!(
                        !text.contains("null"),
                        "a NaN or infinity became null: {}",
                        case()
                    );
                }
                Some(1) => {
                    refused += 1;
                    assert!(err.starts_with("error: "), "{}", case());
                    assert!(out.is_empty(), "no output on refusal: {}", case());
                }
                other => panic!("exit {other:?}: {}", case()),
            }
        }
        let left: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .flatten()
            .map(|e| e.file_name())
            .collect();
        assert_eq!(
            left.len(),
            1,
            "only the spec remains in the folder: {left:?}"
        );
    }
    eprintln!("{accepted} accepted, {refused} refused");
    assert!(
        accepted > 0 && refused > 0,
        "the mutations reach both outcomes"
    );
}

/// Every numeric or string leaf under `v` with its JSON pointer.
fn leaves(v: &serde_json::Value, at: String, out: &mut Vec<String>) {
    match v {
        serde_json::Value::Object(m) => {
            for (k, x) in m {
                leaves(x, format!("{at}/{k}"), out);
            }
        }
        serde_json::Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                leaves(x, format!("{at}/{i}"), out);
            }
        }
        serde_json::Value::Number(_)
        | serde_json::Value::Bool(_)
        | serde_json::Value::String(_) => out.push(at),
        serde_json::Value::Null => {}
    }
}

/// Values a hand edit of a manifest puts in: boundaries, absurd widths, wrong types.
const MANIFEST_HOSTILE: &[&str] = &[
    "0",
    "-1",
    "1",
    "2",
    "200",
    "65",
    "63",
    "1e308",
    "0.5",
    "4294967296",
    "9223372036854775807",
    "-9223372036854775808",
    "\"x\"",
    "true",
    "null",
    "[]",
];

/// `coefficients --for` a manifest with one leaf of its bank changed: refused with exit 1 and a
/// message naming a `bank.` field (or the bank's plan), never accepted with an id that is not its content's.
#[test]
fn mutated_manifests_are_refused_with_the_field() {
    let t = Instant::now();
    let dir = std::env::temp_dir().join(format!("avc-fuzz-manifest-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let spec: String = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/paper-frequency-steps.toml"
    ))
    .unwrap()
    .lines()
    .filter(|l| !l.starts_with("frequency_schedule"))
    .map(|l| format!("{l}\n"))
    .collect();
    std::fs::write(dir.join("family.toml"), spec).unwrap();
    let (code, _, err) = run_limited(
        &["generate", "family.toml", "--out", "gen"],
        &dir,
        Duration::from_secs(120),
    );
    assert_eq!(code, Some(0), "{err}");
    let text = std::fs::read_to_string(dir.join("gen/paper_frequency_steps_k1.json")).unwrap();
    let base: serde_json::Value = serde_json::from_str(&text).unwrap();
    let mut paths = Vec::new();
    leaves(&base["bank"], "/bank".into(), &mut paths);
    let (code, _, err) = run_limited(
        &[
            "coefficients",
            "family.toml",
            "--for",
            "gen/paper_frequency_steps_k1.json",
        ],
        &dir,
        Duration::from_secs(60),
    );
    assert_eq!(code, Some(0), "the manifest as written is accepted: {err}");
    let (mut cases, mut refused) = (0, 0);
    for seed in 0..300u64 {
        let r = splitmix(seed ^ 0x6d61_6e69);
        let path = &paths[(r as usize) % paths.len()];
        let value: serde_json::Value =
            serde_json::from_str(MANIFEST_HOSTILE[(splitmix(r) as usize) % MANIFEST_HOSTILE.len()])
                .unwrap();
        let mut m = base.clone();
        let slot = m.pointer_mut(path).unwrap();
        if *slot == value {
            continue;
        }
        *slot = value.clone();
        std::fs::write(
            dir.join("m.json"),
            serde_json::to_string_pretty(&m).unwrap(),
        )
        .unwrap();
        cases += 1;
        let (code, out, err) = run_limited(
            &["coefficients", "family.toml", "--for", "m.json", "--json"],
            &dir,
            Duration::from_secs(60),
        );
        let case = || format!("seed {seed}: {path} = {value}\n--- stderr ---\n{err}");
        assert!(!err.contains("panicked"), "panic: {}", case());
        assert_eq!(
            code,
            Some(1),
            "a changed manifest was accepted: {}\n{out}",
            case()
        );
        assert!(out.is_empty(), "{}", case());
        assert!(
            err.starts_with("error: m.json: ") && err.contains("bank."),
            "the refusal names the field: {}",
            case()
        );
        refused += 1;
    }
    eprintln!(
        "{cases} mutated manifests, {refused} refused, in {:.1} s",
        t.elapsed().as_secs_f64()
    );
    assert!(cases > 200);
}
