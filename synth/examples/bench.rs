//! Benchmarks Verilog files on real tools (xc5v and xc7 synthesis, ECP5 place and route) as a Markdown table.
//!
//! `cargo run --release -p avc-synth --example bench -- [--freq MHZ] [--no-pnr] [--xc5v-only] [--json OUT] FILE.v...`
//! Work files go to `target/avc-synth-bench/`. Exits non-zero when any run failed.

use avc_synth::{
    nextpnr_version, pnr_ecp5, synth_xilinx, top_module, yosys_version, PnrStats, XilinxFamily,
    XilinxStats,
};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(Serialize)]
struct Row {
    file: PathBuf,
    top: String,
    xc5v: Option<XilinxStats>,
    xc7: Option<XilinxStats>,
    ecp5: Option<PnrStats>,
    xilinx_seconds: f64,
    ecp5_seconds: f64,
    errors: Vec<String>,
}

fn main() {
    let mut freq = 40.0;
    let mut pnr = true;
    let mut families = vec![XilinxFamily::Xc5v, XilinxFamily::Xc7];
    let mut json_out: Option<PathBuf> = None;
    let mut files = Vec::new();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--freq" => {
                freq = args
                    .next()
                    .and_then(|f| f.parse().ok())
                    .expect("--freq MHZ")
            }
            "--no-pnr" => pnr = false,
            "--xc5v-only" => families = vec![XilinxFamily::Xc5v],
            "--json" => json_out = Some(args.next().expect("--json FILE").into()),
            "-h" | "--help" => {
                eprintln!(
                    "usage: bench [--freq MHZ] [--no-pnr] [--xc5v-only] [--json OUT] FILE.v..."
                );
                return;
            }
            _ => files.push(PathBuf::from(a)),
        }
    }
    if files.is_empty() {
        eprintln!("bench: no Verilog files given");
        std::process::exit(2);
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../target/avc-synth-bench");
    match yosys_version() {
        Ok(v) => eprintln!("bench: {v}"),
        Err(e) => fail(&e.to_string()),
    }
    if pnr {
        if std::env::var_os("AVC_YOWASP_CACHE").is_none() {
            std::env::set_var("AVC_YOWASP_CACHE", root.join("yowasp-cache"));
        }
        match nextpnr_version() {
            Ok(v) => eprintln!("bench: {v}"),
            Err(e) => fail(&e.to_string()),
        }
    }

    let rows: Vec<Row> = files
        .iter()
        .map(|f| bench(f, &root, freq, pnr, &families))
        .collect();
    print_table(&rows, freq, pnr, families.contains(&XilinxFamily::Xc7));
    if let Some(out) = json_out {
        let text = serde_json::to_string_pretty(&rows).expect("rows serialise");
        std::fs::write(&out, text).unwrap_or_else(|e| fail(&format!("{}: {e}", out.display())));
    }
    if rows.iter().any(|r| !r.errors.is_empty()) {
        std::process::exit(1);
    }
}

fn fail(msg: &str) -> ! {
    eprintln!("bench: {msg}");
    std::process::exit(1);
}

/// Runs one file: the two Xilinx syntheses on one thread while nextpnr runs on the other.
fn bench(file: &Path, root: &Path, freq: f64, pnr: bool, families: &[XilinxFamily]) -> Row {
    let mut row = Row {
        file: file.to_path_buf(),
        top: String::new(),
        xc5v: None,
        xc7: None,
        ecp5: None,
        xilinx_seconds: 0.0,
        ecp5_seconds: 0.0,
        errors: Vec::new(),
    };
    row.top = match top_module(file) {
        Ok(t) => t,
        Err(e) => {
            row.errors.push(e.to_string());
            return row;
        }
    };
    // e.g. generated/multipliers-1/paper-10hz.v -> multipliers-1-paper-10hz
    let name = format!(
        "{}-{}",
        file.parent()
            .and_then(|p| p.file_name())
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default(),
        file.file_stem().unwrap_or_default().to_string_lossy()
    );
    let top = row.top.clone();
    eprintln!("bench: {} (top {top})", file.display());
    std::thread::scope(|s| {
        let ecp5 = pnr.then(|| {
            s.spawn(|| {
                let t = Instant::now();
                let r = pnr_ecp5(file, &top, &root.join(format!("{name}-ecp5")), freq);
                (r, t.elapsed().as_secs_f64())
            })
        });
        let t = Instant::now();
        for &family in families {
            let dir = root.join(format!("{name}-{}", family.yosys_name()));
            match synth_xilinx(file, &top, family, &dir) {
                Ok(s) if family == XilinxFamily::Xc5v => row.xc5v = Some(s),
                Ok(s) => row.xc7 = Some(s),
                Err(e) => row.errors.push(e.to_string()),
            }
        }
        row.xilinx_seconds = t.elapsed().as_secs_f64();
        if let Some(h) = ecp5 {
            let (r, secs) = h.join().expect("nextpnr thread");
            row.ecp5_seconds = secs;
            match r {
                Ok(s) => row.ecp5 = Some(s),
                Err(e) => row.errors.push(e.to_string()),
            }
        }
    });
    for e in &row.errors {
        eprintln!("bench: {}: {e}", file.display());
    }
    row
}

fn print_table(rows: &[Row], freq: f64, pnr: bool, xc7: bool) {
    let opt = |v: Option<u64>| v.map_or("error".to_owned(), |n| n.to_string());
    // A family not run (--xc5v-only) is "-", not an error.
    let opt7 = |v: Option<u64>| if xc7 { opt(v) } else { "-".to_owned() };
    println!(
        "| file | top | xc5v LUT | xc5v FF | xc5v DSP48E | xc5v carry | xc5v BRAM | xc7 LUT | xc7 FF | xc7 DSP48E1 | ECP5 device | ECP5 LUT4 | ECP5 FF | MULT18 | DP16KD | Fmax MHz (target {freq}) | synth s | P&R s |"
    );
    println!("|---|---|--:|--:|--:|--:|--:|--:|--:|--:|---|--:|--:|--:|--:|--:|--:|--:|");
    for r in rows {
        let x5 = r.xc5v.as_ref();
        let x7 = r.xc7.as_ref();
        let e = r.ecp5.as_ref();
        let pnr_cell = |f: &dyn Fn(&PnrStats) -> String| {
            if !pnr {
                "-".to_owned()
            } else {
                e.map_or("error".to_owned(), f)
            }
        };
        println!(
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {:.0} | {} |",
            r.file.display(),
            r.top,
            opt(x5.map(|s| s.lut)),
            opt(x5.map(|s| s.ff)),
            opt(x5.map(|s| s.dsp)),
            opt(x5.map(|s| s.carry)),
            opt(x5.map(|s| s.bram)),
            opt7(x7.map(|s| s.lut)),
            opt7(x7.map(|s| s.ff)),
            opt7(x7.map(|s| s.dsp)),
            pnr_cell(&|s| format!("{:?}", s.device)),
            pnr_cell(&|s| s.lut4.to_string()),
            pnr_cell(&|s| s.ff.to_string()),
            pnr_cell(&|s| s.mult18.to_string()),
            pnr_cell(&|s| s.dp16kd.to_string()),
            pnr_cell(&|s| match s.worst_fmax_mhz {
                Some(f) => format!("{f:.1} ({})", if s.timing_met { "met" } else { "FAIL" }),
                None => "no clock".into(),
            }),
            r.xilinx_seconds,
            if pnr {
                format!("{:.0}", r.ecp5_seconds)
            } else {
                "-".into()
            },
        );
    }
    if pnr {
        println!();
        for r in rows {
            if let Some(cp) = r.ecp5.as_ref().and_then(|e| e.critical_path.as_ref()) {
                println!(
                    "- {}: ECP5 critical path {} -> {}: {:.2} ns ({:.2} logic, {:.2} routing, {} steps)",
                    r.file.display(),
                    cp.source,
                    cp.sink,
                    cp.delay_ns,
                    cp.logic_ns,
                    cp.routing_ns,
                    cp.steps.len()
                );
            }
        }
    }
    println!();
    println!(
        "Virtex-5 LX50 (PXI-7852R) capacity: 28,800 LUT6, 28,800 FF, 48 DSP48E. Counts are Yosys \
         `synth_xilinx` cells (no -abc9); ECP5 LUT4 excludes CCU2C carry cells."
    );
}
