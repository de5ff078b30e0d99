//! Runs the issue 23 self-tuning set (`self_tuning_paper::measure`) and prints its typed result as JSON (`--quick`: the shortened set; `--no-rtl`: without the RTL run); progress on stderr.

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let quick = std::env::args().any(|a| a == "--quick");
    let rtl = !quick && !std::env::args().any(|a| a == "--no-rtl");
    let t = std::time::Instant::now();
    let st = avc_experiments::self_tuning_paper::measure(quick, rtl, &mut |m| {
        eprintln!("[{:.0} s] {m}", t.elapsed().as_secs_f64())
    })?;
    println!("{}", serde_json::to_string_pretty(&st)?);
    Ok(())
}
