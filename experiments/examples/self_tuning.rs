//! Runs the issue 23 self-tuning set (`self_tuning_paper::measure`) and prints its typed result as JSON (`--quick`: the shortened set); progress on stderr.

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let quick = std::env::args().any(|a| a == "--quick");
    let t = std::time::Instant::now();
    let st = avc_experiments::self_tuning_paper::measure(quick, &mut |m| {
        eprintln!("[{:.0} s] {m}", t.elapsed().as_secs_f64())
    })?;
    println!("{}", serde_json::to_string_pretty(&st)?);
    Ok(())
}
