//! Hostile command lines: random flag combinations exit 0, 1, 2 or 3, never panic, abort or hang, and write only under --out.

use std::collections::BTreeMap;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn splitmix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Every file under `dir` (relative path -> contents), folders marked by a trailing '/'.
fn tree(dir: &Path, at: &Path, out: &mut BTreeMap<PathBuf, Vec<u8>>) {
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        let rel = at.join(e.file_name());
        let ft = e.file_type().unwrap();
        if ft.is_dir() {
            out.insert(rel.join(""), Vec::new());
            tree(&p, &rel, out);
        } else if ft.is_file() {
            out.insert(rel, std::fs::read(&p).unwrap());
        } else {
            out.insert(rel, b"<special>".to_vec());
        }
    }
}

/// One command and its flags: each flag with a value drawn from good, edge and bad ones.
type Flag = (&'static str, &'static [&'static str]);

const SPECS: &[&str] = &[
    "spec.toml",
    "bad.toml",
    "family.toml",
    "missing.toml",
    "/dev/null",
    "",
    "out",
];
const FORMATS: &[&str] = &["analysed", "uniform", "one-word", "nope", ""];
const COMMON: &[Flag] = &[
    ("--json", &[]),
    ("--force", &[]),
    ("--bogus", &[]),
    ("--help", &[]),
];
const COMMANDS: &[(&str, &[Flag])] = &[
    ("design", &[]),
    ("plan", &[("--formats", FORMATS)]),
    (
        "simulate",
        &[
            ("--controller", &["float", "fixed", "spice"]),
            (
                "--seconds",
                &["3", "2.5", "2.4", "0", "-1", "nan", "1e9", "x"],
            ),
            ("--amplitude", &["0.1", "0", "-0.5", "inf", "1e4", "0.05"]),
            ("--formats", FORMATS),
            (
                "--csv",
                &["out/t.csv", "spec.toml", "out", "/dev/null", "out/x/y.csv"],
            ),
            ("--plot", &["out/p.svg", "family.toml", "m.json"]),
            ("--retune-delay-ms", &["10", "-1", "nan", "1e12"]),
        ],
    ),
    (
        "generate",
        &[
            ("--out", &["out/g", "out", "spec.toml", "/dev/null"]),
            (
                "--multipliers",
                &["1", "2", "all", "0", "1000000000", "x", "-3", "ALL"],
            ),
        ],
    ),
    (
        "coefficients",
        &[
            ("--for", &["m.json", "spec.toml", "missing.json", "m.json"]),
            (
                "--out",
                &[
                    "out/i.csv",
                    "out/i.json",
                    "out/i.txt",
                    "m.json",
                    "family.toml",
                ],
            ),
        ],
    ),
    // Refused before any tool runs (a full verify, run or report is not a cheap case).
    (
        "verify",
        &[
            ("--samples", &["0", "-1", "x", "2000000000"]),
            ("--hdl", &["spice"]),
        ],
    ),
    ("run", &[("--samples", &["0", "x", "2000000000"])]),
    ("report", &[("--multipliers", &["0", "x"])]),
];

/// The arguments of case `seed`: a command, maybe a spec, and a few flags in random order,
/// a value sometimes left out; verify/run/report always carry one of their refused flags.
fn case(seed: u64) -> Vec<String> {
    let mut r = splitmix(seed);
    let mut next = |n: usize| {
        r = splitmix(r);
        (r as usize) % n.max(1)
    };
    let (cmd, flags) = COMMANDS[next(COMMANDS.len())];
    let mut args = vec![cmd.to_string()];
    if next(5) != 0 {
        args.push(SPECS[next(SPECS.len())].to_string());
    }
    let count = next(4);
    let expensive = matches!(cmd, "verify" | "run" | "report");
    for k in 0..count + usize::from(expensive) {
        let (flag, values) = if expensive && k == 0 {
            flags[0]
        } else if next(4) == 0 || flags.is_empty() {
            COMMON[next(COMMON.len())]
        } else {
            flags[next(flags.len())]
        };
        args.push(flag.to_string());
        if !values.is_empty() && (expensive && k == 0 || next(8) != 0) {
            args.push(values[next(values.len())].to_string());
        }
    }
    args
}

/// The binary under test: this build's, or `$AVC_HDL_BIN` (to fuzz another build of it).
fn binary() -> PathBuf {
    std::env::var_os("AVC_HDL_BIN")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_BIN_EXE_avc-hdl")))
}

#[test]
fn random_command_lines_exit_by_class_and_write_only_under_out() {
    let started = Instant::now();
    let dir = std::env::temp_dir().join(format!("avc-fuzz-cli-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let examples = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples");
    std::fs::copy(examples.join("paper-10hz.toml"), dir.join("spec.toml")).unwrap();
    let bad = std::fs::read_to_string(examples.join("paper-10hz.toml"))
        .unwrap()
        .replace("sigma = 0.15", "sigma = -1.0");
    std::fs::write(dir.join("bad.toml"), bad).unwrap();
    let family: String = std::fs::read_to_string(examples.join("paper-frequency-steps.toml"))
        .unwrap()
        .lines()
        .filter(|l| !l.starts_with("frequency_schedule"))
        .map(|l| format!("{l}\n"))
        .collect();
    std::fs::write(dir.join("family.toml"), family).unwrap();
    let gen = Command::new(binary())
        .args(["generate", "family.toml", "--out", "gen"])
        .current_dir(&dir)
        .output()
        .unwrap();
    assert!(gen.status.success());
    std::fs::copy(
        dir.join("gen/paper_frequency_steps_k1.json"),
        dir.join("m.json"),
    )
    .unwrap();
    std::fs::remove_dir_all(dir.join("gen")).unwrap();
    let mut inputs = BTreeMap::new();
    tree(&dir, Path::new(""), &mut inputs);

    let limit = Duration::from_secs(60);
    let mut by_code: BTreeMap<i32, usize> = BTreeMap::new();
    let cases = 300;
    for seed in 0..cases {
        let args = case(seed);
        let mut child = Command::new(binary())
            .args(&args)
            .current_dir(&dir)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        // Drain both pipes while waiting (a large --help or JSON must not block the child).
        let mut out_pipe = child.stdout.take().unwrap();
        let mut err_pipe = child.stderr.take().unwrap();
        let out_reader = std::thread::spawn(move || {
            let mut s = Vec::new();
            let _ = out_pipe.read_to_end(&mut s);
            s
        });
        let err_reader = std::thread::spawn(move || {
            let mut s = String::new();
            let _ = err_pipe.read_to_string(&mut s);
            s
        });
        let t = Instant::now();
        let status = loop {
            if let Some(s) = child.try_wait().unwrap() {
                break s;
            }
            if t.elapsed() > limit {
                let _ = child.kill();
                panic!("case {seed} {args:?} ran longer than {limit:?}");
            }
            std::thread::sleep(Duration::from_millis(5));
        };
        let _ = out_reader.join();
        let err = err_reader.join().unwrap();
        let code = status.code();
        assert!(
            matches!(code, Some(0..=3)),
            "case {seed} {args:?}: exit {code:?} (a signal or abort)\n{err}"
        );
        assert!(
            !err.contains("panicked"),
            "case {seed} {args:?}: panic\n{err}"
        );
        if code != Some(0) {
            assert!(err.starts_with("error: "), "case {seed} {args:?}: {err}");
        }
        *by_code.entry(code.unwrap()).or_default() += 1;
        let mut now = BTreeMap::new();
        tree(&dir, Path::new(""), &mut now);
        for (path, bytes) in &now {
            if path.starts_with("out") {
                continue;
            }
            assert_eq!(
                inputs.get(path),
                Some(bytes),
                "case {seed} {args:?}: {} written or changed outside --out",
                path.display()
            );
        }
        assert_eq!(
            now.keys().filter(|p| !p.starts_with("out")).count(),
            inputs.len(),
            "case {seed} {args:?}: an input disappeared"
        );
        let _ = std::fs::remove_dir_all(dir.join("out"));
    }
    eprintln!(
        "{cases} command lines in {:.1} s, by exit code: {by_code:?}",
        started.elapsed().as_secs_f64()
    );
    assert!(
        by_code.len() >= 3,
        "the cases reach success, refusals and usage errors: {by_code:?}"
    );
}
