//! `verify --rtl` as a user meets it: hand-made timing faults around the generated module exit 3, bad files exit 1 in one line, nothing is written unasked.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

fn avc() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_avc-hdl"));
    // One Verilator cache for every test of the workspace (builds are cached by content).
    if std::env::var_os("AVC_VERILATOR_CACHE").is_none() {
        c.env(
            "AVC_VERILATOR_CACHE",
            Path::new(env!("CARGO_TARGET_TMPDIR")).join("../verilator-cache"),
        );
    }
    c
}

/// A fresh empty directory for one test.
fn fresh(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("verify-rtl-{name}"));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The generated default module (`generate` of the embedded spec), once per test binary.
fn generated() -> &'static str {
    static TEXT: OnceLock<String> = OnceLock::new();
    TEXT.get_or_init(|| {
        let dir = fresh("generated");
        let out = avc()
            .args(["generate", "--out"])
            .arg(&dir)
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", stderr(&out));
        std::fs::read_to_string(dir.join("paper_10hz_k1.v")).unwrap()
    })
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// The generated module renamed `paper_10hz_core`, and the header of a wrapper with the same
/// ports (every output a wire) that instantiates it with outputs `<name>_c`.
fn wrapper(body: &str) -> String {
    let core = generated();
    let start = core.find("module paper_10hz_k1 (").unwrap();
    let end = start + core[start..].find(");").unwrap() + 2;
    let header = &core[start..end];
    let ports: Vec<(String, bool, String)> = header
        .lines()
        .filter_map(|l| {
            let l = l.trim();
            let dir_out = l.starts_with("output");
            if !(dir_out || l.starts_with("input")) {
                return None;
            }
            let decl = l.split("//").next().unwrap().trim().trim_end_matches(',');
            // an output register's power-up value (`output reg [15:0] dac_code = 16'ha3d`)
            let decl = decl.split(" = ").next().unwrap().trim();
            let name = decl.split_whitespace().last().unwrap().to_string();
            let ty = decl
                .trim_start_matches("output")
                .trim_start_matches("input")
                .trim()
                .trim_start_matches("reg")
                .trim_start_matches("wire")
                .trim()
                .trim_end_matches(name.as_str())
                .trim()
                .to_string();
            Some((name, dir_out, ty))
        })
        .collect();
    let mut w = String::new();
    w.push_str(&core.replacen("module paper_10hz_k1 (", "module paper_10hz_core (", 1));
    w.push_str("\nmodule paper_10hz_k1 (\n");
    let decls: Vec<String> = ports
        .iter()
        .map(|(n, out, ty)| {
            format!(
                "    {} wire {ty} {n}",
                if *out { "output" } else { "input " }
            )
        })
        .collect();
    w.push_str(&decls.join(",\n"));
    w.push_str("\n);\n");
    for (n, out, ty) in &ports {
        if *out {
            w.push_str(&format!("    wire {ty} {n}_c;\n"));
        }
    }
    let conns: Vec<String> = ports
        .iter()
        .map(|(n, out, _)| {
            if *out {
                format!(".{n}({n}_c)")
            } else {
                format!(".{n}({n})")
            }
        })
        .collect();
    w.push_str(&format!(
        "    paper_10hz_core core ({});\n",
        conns.join(", ")
    ));
    // outputs the body does not drive itself pass straight through
    for (n, out, _) in &ports {
        if *out && !body.contains(&format!("assign {n} =")) {
            w.push_str(&format!("    assign {n} = {n}_c;\n"));
        }
    }
    w.push_str(body);
    w.push_str("endmodule\n");
    w
}

const BUSY_LONGER: &str = "    reg busy_d;
    always @(posedge clk) if (rst) busy_d <= 1'b0; else if (ce) busy_d <= busy_c;
    assign busy = busy_c | busy_d;
";
const VALID_MASKED: &str = "    assign dac_valid = dac_valid_c & ce;\n";
const DELAYED: &str = "    reg signed [15:0] dac_d;
    reg valid_d;
    always @(posedge clk) if (rst) begin dac_d <= 16'sd2621; valid_d <= 1'b0; end
        else if (ce) begin dac_d <= dac_code_c; valid_d <= dac_valid_c; end
    assign dac_code = dac_d;
    assign dac_valid = valid_d;
";
const NOT_STICKY: &str = "    reg ov;
    always @(posedge clk) if (rst) ov <= 1'b0; else if (ce && sample) ov <= busy_c;
    assign overrun = ov;
";

fn verify_rtl(dir: &Path, rtl: &Path, extra: &[&str]) -> Output {
    avc()
        .current_dir(dir)
        .args(["verify", "--samples", "2000", "--rtl"])
        .arg(rtl)
        .args(extra)
        .output()
        .unwrap()
}

/// Each of the four timing faults of issue 24, around the intact generated module, exits 3 and
/// names the clock, the port, both values and the mode; nothing is written into the working
/// directory: the mismatch's trace goes to a temporary directory, whose place is said.
fn wrapper_fails(name: &str, body: &str, port: &str) {
    let dir = fresh(name);
    let file = dir.join("wrapper.v");
    std::fs::write(&file, wrapper(body)).unwrap();
    let out = verify_rtl(&dir, &file, &[]);
    let (o, e) = (stdout(&out), stderr(&out));
    assert_eq!(out.status.code(), Some(3), "{name}: {o}\n{e}");
    assert!(e.contains("clock-level"), "{name}: {e}");
    assert!(e.contains(&format!("port `{port}`")), "{name}: {e}");
    assert!(e.contains("mode "), "{name}: {e}");
    assert!(o.contains("constant storage: skipped"), "{name}: {o}");
    let vcd = e
        .lines()
        .find_map(|l| l.trim().strip_prefix("VCD of the clocks before it: "))
        .unwrap_or_else(|| panic!("{name}: the VCD's place: {e}"));
    assert!(Path::new(vcd).is_file(), "{name}: {vcd}");
    let _ = std::fs::remove_file(vcd);
    let mut left: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    left.sort();
    assert_eq!(left, ["wrapper.v"], "{name}: nothing written but asked");
}

#[test]
fn busy_held_one_clock_longer_exits_3() {
    wrapper_fails("busy-longer", BUSY_LONGER, "busy");
}

#[test]
fn dac_valid_masked_while_ce_low_exits_3() {
    wrapper_fails("valid-masked", VALID_MASKED, "dac_valid");
}

#[test]
fn dac_code_and_valid_delayed_one_clock_exits_3() {
    wrapper_fails("delayed", DELAYED, "dac_valid");
}

#[test]
fn overrun_not_sticky_exits_3() {
    wrapper_fails("not-sticky", NOT_STICKY, "overrun");
}

/// The wrapper without a fault passes, with both counts printed and the constant check skipped
/// (the core's ROMs sit one level down, not under the generated names).
#[test]
fn a_faithful_wrapper_passes_with_both_counts() {
    let dir = fresh("faithful");
    let file = dir.join("wrapper.v");
    std::fs::write(&file, wrapper("")).unwrap();
    let out = verify_rtl(&dir, &file, &["--clocks", "30000"]);
    let o = stdout(&out);
    assert_eq!(out.status.code(), Some(0), "{o}\n{}", stderr(&out));
    assert!(o.contains("30000 clocks compared"), "{o}");
    assert!(o.contains("2000 samples compared"), "{o}");
    assert!(o.contains("constant storage: skipped"), "{o}");
}

/// Bad --rtl input: exit 1, one line naming the file and the reason, nothing written.
fn refused(name: &str, make: impl FnOnce(&Path) -> PathBuf, reason: &str) {
    let dir = fresh(name);
    let file = make(&dir);
    let before: Vec<_> = std::fs::read_dir(&dir).unwrap().collect();
    let out = verify_rtl(&dir, &file, &[]);
    let e = stderr(&out);
    assert_eq!(out.status.code(), Some(1), "{name}: {e}");
    assert_eq!(e.trim_end().lines().count(), 1, "{name}: one line: {e}");
    assert!(e.contains(&file.display().to_string()), "{name}: {e}");
    assert!(e.contains(reason), "{name}: `{reason}` in {e}");
    assert!(!e.contains("%Error"), "{name}: no Verilator output: {e}");
    let after: Vec<_> = std::fs::read_dir(&dir).unwrap().collect();
    assert_eq!(before.len(), after.len(), "{name}: nothing written");
}

#[test]
fn missing_file_is_refused() {
    refused("missing", |d| d.join("nope.v"), "cannot read");
}

#[test]
fn directory_is_refused() {
    refused(
        "directory",
        |d| {
            let p = d.join("adir.v");
            std::fs::create_dir(&p).unwrap();
            p
        },
        "not a regular file",
    );
}

#[test]
fn file_without_the_module_is_refused() {
    refused(
        "no-module",
        |d| {
            let p = d.join("other.v");
            std::fs::write(&p, "module other (input wire clk);\nendmodule\n").unwrap();
            p
        },
        "no module `paper_10hz_k1`",
    );
}

#[test]
fn module_with_other_ports_is_refused() {
    refused(
        "other-ports",
        |d| {
            let p = d.join("ports.v");
            let text = generated().replacen("output reg  overrun", "output reg  overrun_flag", 1);
            std::fs::write(&p, text.replace("overrun <=", "overrun_flag <=")).unwrap();
            p
        },
        "port `overrun`",
    );
    refused(
        "narrow-port",
        |d| {
            let p = d.join("narrow.v");
            let text = generated().replacen(
                "input  wire signed [15:0] adc_code",
                "input  wire signed [13:0] adc_code",
                1,
            );
            std::fs::write(&p, text).unwrap();
            p
        },
        "port `adc_code`",
    );
}

#[test]
fn file_that_does_not_parse_is_refused() {
    refused(
        "parse",
        |d| {
            let p = d.join("broken.v");
            std::fs::write(&p, generated().replacen("endmodule", "endmodul", 1)).unwrap();
            p
        },
        "does not parse",
    );
}

/// `verify --hdl vhdl` runs both lock-steps on GHDL's netlist of the VHDL and leaves nothing in
/// the working directory (GHDL works in a temporary directory, removed after).
#[test]
fn vhdl_verify_prints_both_counts_and_writes_nothing() {
    let dir = fresh("vhdl");
    let out = avc()
        .current_dir(&dir)
        .args([
            "verify",
            "--hdl",
            "vhdl",
            "--samples",
            "2000",
            "--clocks",
            "20000",
        ])
        .output()
        .unwrap();
    let o = stdout(&out);
    assert_eq!(out.status.code(), Some(0), "{o}\n{}", stderr(&out));
    assert!(o.contains("clock-level: 20000 clocks compared"), "{o}");
    assert!(o.contains("sample-level: 2000 samples compared"), "{o}");
    assert_eq!(
        std::fs::read_dir(&dir).unwrap().count(),
        0,
        "nothing written"
    );
}

/// A bad --clocks is refused before anything is built.
#[test]
fn clocks_out_of_range_is_refused() {
    let out = avc()
        .args(["verify", "--clocks", "0", "--samples", "10"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(stderr(&out).contains("--clocks"), "{}", stderr(&out));
}
