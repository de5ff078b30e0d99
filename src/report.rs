//! `avc-hdl report`: the flags, the report measured and written by `avc_report`, and its headline printed.

use anyhow::Result;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// The report's progress bar on stderr (hidden with --quiet, --json or without a terminal).
struct Bar(ProgressBar);

impl Bar {
    fn new(steps: u64, hidden: bool) -> Bar {
        let bar = ProgressBar::with_draw_target(
            Some(steps),
            if hidden {
                ProgressDrawTarget::hidden()
            } else {
                ProgressDrawTarget::stderr()
            },
        );
        bar.set_style(
            ProgressStyle::with_template(
                "{spinner} [{elapsed_precise}] {bar:30} {pos}/{len} {msg}",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        bar.enable_steady_tick(Duration::from_millis(200));
        Bar(bar)
    }
}

impl avc_report::Progress for Bar {
    fn step(&self, what: &str) {
        self.0.inc(1);
        self.0.set_message(what.to_string());
    }

    fn note(&self, what: &str) {
        self.0.set_message(what.to_string());
    }
}

/// The command's options.
#[derive(clap::Args)]
pub struct ReportArgs {
    pub spec: Option<PathBuf>,
    #[arg(long, default_value = "out")]
    pub out: PathBuf,
    /// Override hardware.multipliers ("all" or a count).
    #[arg(long)]
    pub multipliers: Option<String>,
    /// xc5v synthesis and one ECP5 place and route, shortened experiments (no xc7, no sta, no RTL run).
    #[arg(long)]
    pub quick: bool,
    /// Skip the ECP5 place and route (the timing section then has no Fmax).
    #[arg(long)]
    pub no_pnr: bool,
    /// No progress bars.
    #[arg(long)]
    pub quiet: bool,
    /// Print only the report's JSON.
    #[arg(long)]
    pub json: bool,
}

/// Measures and writes the report, then prints its headline (or its JSON).
pub fn report(a: ReportArgs) -> Result<()> {
    let t0 = Instant::now();
    let mut spec = avc_flow::load_spec(&a.spec)?;
    crate::flags::parse_multipliers(&a.multipliers, &mut spec)?;
    let o = avc_report::ReportOptions {
        spec: a.spec,
        out: a.out,
        multipliers: a.multipliers,
        quick: a.quick,
        no_pnr: a.no_pnr,
        quiet: a.quiet,
        json: a.json,
    };
    let hidden = o.quiet || o.json || !std::io::stdout().is_terminal();
    let bar = Bar::new(avc_report::measure::steps(&o), hidden);
    let w = avc_report::report(&o, spec, &bar)?;
    bar.0.finish_and_clear();
    if o.json {
        outln!("{}", serde_json::to_string_pretty(&w.report)?);
        return Ok(());
    }
    outln!("report {} ({} mode)", w.report.spec, w.report.mode);
    for l in avc_report::make::headline(&w.report) {
        outln!("  {l}");
    }
    if !w.from_cache.is_empty() {
        outln!(
            "  tool results from the cache {}: {}",
            avc_report::tools::cache_root().display(),
            w.from_cache.join(", ")
        );
    }
    outln!(
        "  {} in {:.1} s: {}",
        w.dir.join("report.html").display(),
        t0.elapsed().as_secs_f64(),
        w.dir.display()
    );
    Ok(())
}

/// `run`'s closing lines: the measured figures if a report of this Verilog exists, else where to get them.
pub fn print_run_headline(dir: &Path, g: &hdl_gen::Generated) -> Result<()> {
    let s = &g.summary;
    outln!(
        "  generator's estimate: {} register bits, about {} DSP slices, {} clocks per sample",
        s.register_bits,
        s.dsp_slices_estimate,
        s.clocks_per_sample
    );
    match avc_report::make::existing_headline(dir, g.verilog()) {
        Some(lines) => {
            for l in lines {
                outln!("  measured: {l}");
            }
            outln!(
                "  report: {}",
                dir.join("report").join("report.html").display()
            );
        }
        None => outln!(
            "  report (Yosys, nextpnr, the paper's experiments): `avc-hdl report` writes {}",
            dir.join("report").display()
        ),
    }
    Ok(())
}
