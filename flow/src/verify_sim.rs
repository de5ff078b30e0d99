//! The generated design under GHDL (the VHDL, natively) or Icarus (the Verilog, 4-state), clock by clock against the reference (`verify --simulator`, the report's agreement).

use crate::error::{Context, Result};
use crate::flow::Flow;

/// Clocks `verify --simulator ghdl|icarus` compares unless `--clocks` says (GHDL runs about 4,900 clocks/s on the
/// default design, Icarus about 13,000, measured unloaded): the first stimulus segments and a bank load.
pub const SIMULATOR_CLOCKS: u64 = 20_000;

/// Clocks `verify --simulator` compares unless `--clocks` says: [`SIMULATOR_CLOCKS`], or for a
/// design with a coefficient table its scripted table opening (loads at every busy offset,
/// selects beyond the table, `auto_tune` toggles, the estimator settling) and 1,000 clocks more.
pub fn simulator_clocks(flow: &Flow) -> u64 {
    if flow.generated.ir().table.is_none() {
        return SIMULATOR_CLOCKS;
    }
    let timing = testbench::protocol::Timing::of_generated(&flow.generated, &flow.plan);
    SIMULATOR_CLOCKS.max(testbench::lockstep_clock::table_opening_clocks(&timing) + 1_000)
}

/// The clock-level vectors of the reference replayed on `simulator` against the generated design
/// (the run `verify --simulator` and the report's agreement row share).
pub fn run_on(
    flow: &Flow,
    simulator: testbench::simulators::Simulator,
    seed: u64,
    clocks: u64,
) -> Result<testbench::simulators::SimReport> {
    let work = std::env::temp_dir().join(format!(
        "avc-hdl-verify-{}-{}",
        simulator.name(),
        std::process::id()
    ));
    let images = flow
        .member_sets()
        .map(|s| s.into_iter().map(|m| m.image).collect())
        .unwrap_or_default();
    let run = testbench::simulators::SimRun {
        generated: &flow.generated,
        plan: &flow.plan,
        io: &flow.spec.io,
        seed,
        clocks,
        images,
        hdl: None,
    };
    let r = testbench::simulators::run(simulator, &run, &work);
    let _ = std::fs::remove_dir_all(&work);
    r.with_context(|| format!("verify --simulator {}", simulator.name()))
}
