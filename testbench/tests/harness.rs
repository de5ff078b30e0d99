//! Harness tests: build the hand-written fixture with Verilator and check it bit-exactly from Rust.

use std::sync::{Arc, Barrier};
use std::time::Instant;
use testbench::{build, BuildOptions, BuiltLib, Port, RtlSim, TbError, TopInterface};

const FIXTURE: &str = include_str!("fixtures/tb_fixture.v");
/// Clocks per sample: the `sample` clock plus 7 busy clocks.
const CLOCKS_PER_SAMPLE: u64 = 8;

fn iface() -> TopInterface {
    TopInterface {
        top: "tb_fixture".into(),
        ports: vec![
            Port::input("clk", 1, false),
            Port::input("rst", 1, false),
            Port::input("ce", 1, false),
            Port::input("sample", 1, false),
            Port::input("enable", 1, false),
            Port::input("adc_code", 16, true),
            Port::output("dac_code", 16, true),
            Port::output("dac_valid", 1, false),
            Port::output("busy", 1, false),
            Port::output("wide", 40, true),
        ],
    }
}

fn built() -> BuiltLib {
    let lib = build(FIXTURE, &iface(), &BuildOptions::default()).expect("fixture builds");
    eprintln!(
        "fixture build: {:?} (cache_hit={}) at {}",
        lib.elapsed,
        lib.cache_hit,
        lib.path.display()
    );
    lib
}

/// Rust reference for the fixture: (dac_code, wide).
fn reference(adc: i64, enable: bool) -> (i64, i64) {
    let dac = if enable {
        (adc * 3 + 1).clamp(-32768, 32767)
    } else {
        0
    };
    (dac, adc << 20)
}

fn reset(sim: &mut RtlSim) {
    sim.set("rst", 1).unwrap();
    sim.set("ce", 1).unwrap();
    sim.ticks(2);
    sim.set("rst", 0).unwrap();
    sim.set("enable", 1).unwrap();
}

/// SplitMix64: deterministic test inputs without a dependency.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    fn adc(&mut self) -> i64 {
        self.next() as u16 as i16 as i64
    }
}

#[test]
fn bit_exact_random_samples() {
    let lib = built();
    let mut sim = RtlSim::new(&lib).unwrap();
    reset(&mut sim);
    assert_eq!(
        sim.output_names(),
        ["dac_code", "dac_valid", "busy", "wide"]
    );
    assert_eq!(sim.adc_count(), 1);
    let mut rng = Rng(1);
    let edge = [
        i16::MIN as i64,
        i16::MAX as i64,
        -1,
        0,
        1,
        10922,
        -10923,
        10923,
    ];
    for i in 0..5000 {
        let adc = if i < edge.len() { edge[i] } else { rng.adc() };
        let enable = i % 17 != 5;
        sim.set("enable", enable as i64).unwrap();
        let (outs, clocks) = sim.run_sample(&[adc]).unwrap();
        let (dac, wide) = reference(adc, enable);
        assert_eq!(outs, vec![dac, 1, 0, wide], "sample {i}, adc {adc}");
        assert_eq!(clocks, CLOCKS_PER_SAMPLE, "sample {i}");
        // The per-port path agrees with the bulk path.
        assert_eq!(sim.get("dac_code").unwrap(), dac);
        assert_eq!(sim.get("wide").unwrap(), wide);
    }
    // dac_valid is a one-clock pulse.
    sim.tick();
    assert_eq!(sim.get("dac_valid").unwrap(), 0);
}

#[test]
fn port_path_and_masking() {
    let lib = built();
    let mut sim = RtlSim::new(&lib).unwrap();
    reset(&mut sim);
    // Out-of-range input is masked to 16 bits: 0x1_8000 -> 0x8000 = -32768.
    sim.set("adc_code", 0x1_8000).unwrap();
    assert_eq!(sim.get("adc_code").unwrap(), -32768);
    sim.set("sample", 1).unwrap();
    sim.tick();
    sim.set("sample", 0).unwrap();
    assert_eq!(sim.get("busy").unwrap(), 1);
    sim.ticks(6);
    assert_eq!(sim.get("busy").unwrap(), 1);
    sim.tick();
    assert_eq!(sim.get("busy").unwrap(), 0);
    assert_eq!(sim.get("dac_code").unwrap(), -32768);
    assert_eq!(sim.get("wide").unwrap(), -32768i64 << 20);
    assert!(matches!(
        sim.set("busy", 1),
        Err(TbError::NotAnInput { .. })
    ));
    assert!(matches!(sim.get("nope"), Err(TbError::UnknownPort { .. })));
    assert!(matches!(
        sim.run_sample(&[1, 2]),
        Err(TbError::SampleShape { .. })
    ));
    // Reset clears the outputs.
    sim.set("rst", 1).unwrap();
    sim.tick();
    assert_eq!(sim.get("wide").unwrap(), 0);
}

#[test]
fn ce_low_freezes() {
    let lib = built();
    let mut sim = RtlSim::new(&lib).unwrap();
    reset(&mut sim);
    let (first, _) = sim.run_sample(&[100]).unwrap();
    assert_eq!(first[0], 301);

    sim.set("adc_code", -7).unwrap();
    sim.set("sample", 1).unwrap();
    sim.tick();
    sim.set("sample", 0).unwrap();
    sim.ticks(2);
    sim.set("ce", 0).unwrap();
    sim.ticks(100);
    assert_eq!(sim.get("busy").unwrap(), 1, "busy frozen high");
    assert_eq!(sim.get("dac_code").unwrap(), 301, "output frozen");
    // With ce low nothing moves, so run_sample hits its clock budget instead of hanging.
    sim.set_max_clocks(1000);
    match sim.run_sample(&[5]) {
        Err(TbError::Timeout { clocks, .. }) => assert_eq!(clocks, 1000),
        other => panic!("expected a timeout, got {other:?}"),
    }
    assert_eq!(sim.get("dac_code").unwrap(), 301, "still frozen");
    sim.set("ce", 1).unwrap();
    sim.ticks(4);
    assert_eq!(sim.get("busy").unwrap(), 1);
    sim.tick();
    assert_eq!(sim.get("busy").unwrap(), 0);
    assert_eq!(sim.get("dac_code").unwrap(), -20);
    assert_eq!(sim.get("dac_valid").unwrap(), 1);
}

#[test]
fn cache_hit_on_second_build() {
    let dir = tempfile::tempdir().unwrap();
    let opts = BuildOptions {
        cache_root: Some(dir.path().to_path_buf()),
        ..Default::default()
    };
    let first = build(FIXTURE, &iface(), &opts).unwrap();
    let second = build(FIXTURE, &iface(), &opts).unwrap();
    eprintln!(
        "fresh build {:?}, cached build {:?}",
        first.elapsed, second.elapsed
    );
    assert!(!first.cache_hit);
    assert!(second.cache_hit);
    assert!(second.elapsed < first.elapsed);
    assert_eq!(first.path, second.path);
    assert!(first.cache_dir.join("done").is_file());
    assert!(first.cache_dir.join("build.log").is_file());
    let mut sim = RtlSim::new(&second).unwrap();
    reset(&mut sim);
    assert_eq!(sim.run_sample(&[2]).unwrap().0[0], 7);
}

#[test]
fn parallel_builds_of_one_design() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().to_path_buf();
    let barrier = Arc::new(Barrier::new(4));
    let handles: Vec<_> = (0..4)
        .map(|_| {
            let root = root.clone();
            let barrier = barrier.clone();
            std::thread::spawn(move || {
                let opts = BuildOptions {
                    cache_root: Some(root),
                    ..Default::default()
                };
                barrier.wait();
                let lib = build(FIXTURE, &iface(), &opts)?;
                let mut sim = RtlSim::new(&lib)?;
                reset(&mut sim);
                let (outs, clocks) = sim.run_sample(&[-5])?;
                Ok::<_, TbError>((lib.cache_hit, lib.path, outs, clocks))
            })
        })
        .collect();
    let results: Vec<_> = handles
        .into_iter()
        .map(|h| h.join().unwrap().unwrap())
        .collect();
    let misses = results.iter().filter(|r| !r.0).count();
    assert_eq!(misses, 1, "exactly one thread runs Verilator");
    for r in &results {
        assert_eq!(r.1, results[0].1);
        assert_eq!(r.2, vec![-14, 1, 0, -5 << 20]);
        assert_eq!(r.3, CLOCKS_PER_SAMPLE);
    }
}

#[test]
fn broken_verilog_reports_verilator_output() {
    let broken = FIXTURE.replace("reg        [2:0]  cnt;", "reg [2:0] cnt oops;");
    assert_ne!(broken, FIXTURE);
    let err = build(&broken, &iface(), &BuildOptions::default()).unwrap_err();
    let msg = err.to_string();
    assert!(matches!(err, TbError::BuildFailed(_)), "{msg}");
    assert!(msg.contains("%Error"), "{msg}");
    assert!(msg.contains("tb_fixture.v"), "{msg}");
}

#[test]
fn interface_not_matching_verilog_reports_compiler_output() {
    // The shim names a port the module does not have, so g++ fails on the shim.
    let mut wrong = iface();
    wrong.ports[4].name = "enabl".into();
    let err = build(FIXTURE, &wrong, &BuildOptions::default()).unwrap_err();
    let msg = err.to_string();
    assert!(matches!(err, TbError::BuildFailed(_)), "{msg}");
    assert!(
        msg.contains("tb_shim.cpp") && msg.contains("enabl"),
        "{msg}"
    );
    assert!(msg.contains("error:"), "{msg}");
}

#[test]
fn invalid_interface_is_rejected() {
    let mut bad = iface();
    bad.ports[0].name = "clock".into();
    let err = build(FIXTURE, &bad, &BuildOptions::default()).unwrap_err();
    assert!(matches!(err, TbError::Interface { .. }), "{err}");
    let mut wide = iface();
    wide.ports[9].width = 65;
    assert!(build(FIXTURE, &wide, &BuildOptions::default()).is_err());
}

#[test]
fn vcd_trace_variant() {
    let opts = BuildOptions {
        trace: true,
        ..Default::default()
    };
    let lib = build(FIXTURE, &iface(), &opts).unwrap();
    assert_ne!(lib.key, built().key);
    let dir = tempfile::tempdir().unwrap();
    let vcd = dir.path().join("run.vcd");
    let mut sim = RtlSim::new(&lib).unwrap();
    sim.trace_open(&vcd).unwrap();
    reset(&mut sim);
    for adc in [1, -2, 3] {
        assert_eq!(sim.run_sample(&[adc]).unwrap().0[0], adc * 3 + 1);
    }
    sim.trace_close();
    let text = std::fs::read_to_string(&vcd).unwrap();
    assert!(text.contains("$enddefinitions"));
    assert!(text.contains(" busy "), "busy is traced");
    // 2 reset clocks + 3 samples * 8 clocks, 2 edges per clock, 10 time units per clock.
    let last = text.lines().rev().find(|l| l.starts_with('#')).unwrap();
    assert_eq!(last, "#255", "one dump per edge, 10 time units per clock");
    // A second trace on the same instance works too.
    let vcd2 = dir.path().join("again.vcd");
    sim.trace_open(&vcd2).unwrap();
    sim.run_sample(&[4]).unwrap();
    sim.trace_close();
    let text2 = std::fs::read_to_string(&vcd2).unwrap();
    assert!(
        text2.contains("$enddefinitions") && text2.contains("#335"),
        "{text2}"
    );
    // The untraced library has no trace functions.
    let mut plain = RtlSim::new(&built()).unwrap();
    assert!(matches!(
        plain.trace_open(&vcd),
        Err(TbError::NoTrace { .. })
    ));
}

#[test]
fn throughput() {
    let lib = built();
    let mut sim = RtlSim::new(&lib).unwrap();
    reset(&mut sim);
    let mut outs = [0i64; 4];
    let n = 300_000u64;
    let t = Instant::now();
    let mut clocks = 0;
    for i in 0..n {
        clocks += sim
            .run_sample_into(&[(i as i64 & 0x7fff) - 0x4000], &mut outs)
            .unwrap();
    }
    let dt = t.elapsed().as_secs_f64();
    assert_eq!(clocks, n * CLOCKS_PER_SAMPLE);
    eprintln!(
        "run_sample: {:.0} samples/s ({:.0} ns/sample, {:.0} clocks/s inside)",
        n as f64 / dt,
        dt * 1e9 / n as f64,
        clocks as f64 / dt
    );

    let n = 2_000_000u64;
    let t = Instant::now();
    for _ in 0..n {
        sim.tick();
    }
    let dt = t.elapsed().as_secs_f64();
    eprintln!(
        "tick: {:.0} clocks/s ({:.0} ns/clock)",
        n as f64 / dt,
        dt * 1e9 / n as f64
    );

    let t = Instant::now();
    sim.ticks(n);
    let dt = t.elapsed().as_secs_f64();
    eprintln!("ticks(n): {:.0} clocks/s", n as f64 / dt);

    let busy = sim.port("busy").unwrap();
    let adc = sim.port("adc_code").unwrap();
    let t = Instant::now();
    let mut acc = 0i64;
    for i in 0..n as i64 {
        sim.set_port(adc, i).unwrap();
        acc = acc.wrapping_add(sim.get_port(busy));
    }
    let dt = t.elapsed().as_secs_f64();
    assert_eq!(acc, 0);
    eprintln!("set_port+get_port: {:.0} ns per pair", dt * 1e9 / n as f64);
}

#[test]
fn parallel_builds_across_processes() {
    // Two copies of this test binary build the same design into one fresh cache at once.
    let dir = tempfile::tempdir().unwrap();
    let exe = std::env::current_exe().unwrap();
    let children: Vec<_> = (0..2)
        .map(|_| {
            std::process::Command::new(&exe)
                .args(["--exact", "bit_exact_random_samples", "--nocapture"])
                .env(testbench::CACHE_ENV, dir.path())
                .stdout(std::process::Stdio::piped())
                .stderr(std::process::Stdio::piped())
                .spawn()
                .unwrap()
        })
        .collect();
    let mut misses = 0;
    for child in children {
        let out = child.wait_with_output().unwrap();
        let text = String::from_utf8_lossy(&out.stdout).into_owned()
            + &String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "{text}");
        assert!(text.contains("1 passed"), "{text}");
        misses += text.matches("cache_hit=false").count();
    }
    assert_eq!(misses, 1, "exactly one process runs Verilator");
}
