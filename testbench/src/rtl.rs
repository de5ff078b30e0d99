//! A generated design under Verilator: its ports by meaning, sample-level drivers, and the controller interface.

use crate::build::{build, BuildOptions, BuiltLib};
use crate::error::{Result, TbError};
use crate::ports::TopInterface;
use crate::protocol::{BankOutputs, ClockInputs, ClockOutputs, TableOutputs};
use crate::sim::{PortId, RtlSim};
use crate::state::StateMap;
use avc_design::controller::{Controller, Status};
use avc_design::spec::IoSpec;
use avc_plan::Plan;
use fixed_model::{CodeOutput, FixedModel};
use std::path::Path;

/// A built design with what is needed to drive and check it.
pub struct RtlDesign {
    verilog: String,
    lib: BuiltLib,
    plan: Plan,
    io: IoSpec,
    /// The state registers read after every sample, when built with them.
    state: Option<StateMap>,
    /// The on-chip coefficient table the clock-level reference models (None: no table).
    table: Option<avc_plan::table::TablePlan>,
}

impl RtlDesign {
    /// Builds (or finds in the cache) the Verilator model of `verilog`.
    pub fn new(verilog: &str, iface: TopInterface, plan: &Plan, io: &IoSpec) -> Result<RtlDesign> {
        Self::with_options(verilog, iface, plan, io, &BuildOptions::default())
    }

    /// As [`RtlDesign::new`], with Verilator options (e.g. `-Wno-fatal` for a tool's netlist).
    pub fn with_options(
        verilog: &str,
        iface: TopInterface,
        plan: &Plan,
        io: &IoSpec,
        options: &BuildOptions,
    ) -> Result<RtlDesign> {
        let lib = build(verilog, &iface, options)?;
        Ok(RtlDesign {
            verilog: verilog.to_string(),
            lib,
            plan: plan.clone(),
            io: io.clone(),
            state: None,
            table: None,
        })
    }

    /// The design's on-chip coefficient table, for the clock-level reference (the generated
    /// design's `ir().table`; None for a design without one).
    pub fn set_table(&mut self, table: Option<avc_plan::table::TablePlan>) {
        self.table = table;
    }

    pub fn table(&self) -> Option<&avc_plan::table::TablePlan> {
        self.table.as_ref()
    }

    /// As [`RtlDesign::with_options`], built so that the registers of `state` can be read
    /// (`--public-flat-rw`, a separate cache entry): [`crate::lockstep::run`] then compares
    /// them with the model after every sample. `verilog` may differ from the Verilog `state`
    /// was taken from (a mutant), as long as it keeps those registers.
    pub fn with_state(
        verilog: &str,
        iface: TopInterface,
        plan: &Plan,
        io: &IoSpec,
        options: &BuildOptions,
        state: StateMap,
    ) -> Result<RtlDesign> {
        let options = BuildOptions {
            internal_signals: state.signals(),
            ..options.clone()
        };
        let mut d = Self::with_options(verilog, iface, plan, io, &options)?;
        d.state = Some(state);
        Ok(d)
    }

    /// The state registers compared after every sample (None: a build without them).
    pub fn state_map(&self) -> Option<&StateMap> {
        self.state.as_ref()
    }

    pub fn top(&self) -> &str {
        &self.lib.interface.top
    }

    pub fn library(&self) -> &BuiltLib {
        &self.lib
    }

    pub fn plan(&self) -> &Plan {
        &self.plan
    }

    /// The same design built with VCD tracing.
    pub fn traced(&self) -> Result<RtlDesign> {
        let opts = BuildOptions {
            trace: true,
            ..self.lib.options.clone()
        };
        let lib = build(&self.verilog, &self.lib.interface, &opts)?;
        Ok(RtlDesign {
            verilog: self.verilog.clone(),
            lib,
            plan: self.plan.clone(),
            io: self.io.clone(),
            state: self.state.clone(),
            table: self.table.clone(),
        })
    }

    pub fn model_for_replay(&self) -> FixedModel {
        FixedModel::new(&self.plan, &self.io)
    }

    pub fn instantiate(&self) -> Result<RtlPorts> {
        RtlPorts::new(RtlSim::new(&self.lib)?, self.plan.m)
    }
}

/// What the RTL shows after a sample: the model's outputs, plus the sticky overrun flag.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RtlSample {
    pub shown: CodeOutput,
    pub overrun: bool,
}

/// An instance with its ports resolved once.
pub struct RtlPorts {
    sim: RtlSim,
    m: usize,
    rst: PortId,
    ce: PortId,
    sample: PortId,
    enable: PortId,
    busy: PortId,
    adc: Vec<PortId>,
    dac: Vec<PortId>,
    phi1: PortId,
    phi2: PortId,
    in_si: PortId,
    h_sat: PortId,
    f_sat: PortId,
    overrun: PortId,
    /// Only the clock-level check reads it; optional so older callers' designs still load.
    dac_valid: Option<PortId>,
    /// The coefficient bank's ports, when the design has one.
    bank: Option<BankPorts>,
    outs: Vec<i64>,
    clocks: u64,
}

/// Port ids of the coefficient bank.
#[derive(Debug, Clone, Copy)]
struct BankPorts {
    we: PortId,
    addr: PortId,
    data: PortId,
    commit: PortId,
    pending: PortId,
    coef_id: PortId,
    design_id: PortId,
    /// The state guard's state_clamped and state_clamps.
    guard: (PortId, PortId),
    table: Option<TablePortIds>,
}

/// Port ids of the coefficient table.
#[derive(Debug, Clone, Copy)]
struct TablePortIds {
    select: PortId,
    load: PortId,
    active: PortId,
    invalid: PortId,
    /// auto_tune and frequency_estimate, with self-tuning.
    tuning: Option<(PortId, PortId)>,
}

impl TablePortIds {
    fn of(sim: &RtlSim) -> Result<Option<TablePortIds>> {
        if sim.port("member_select").is_err() {
            return Ok(None);
        }
        let tuning = match sim.port("auto_tune") {
            Ok(a) => Some((a, sim.port("frequency_estimate")?)),
            Err(_) => None,
        };
        Ok(Some(TablePortIds {
            select: sim.port("member_select")?,
            load: sim.port("member_load")?,
            active: sim.port("member_active")?,
            invalid: sim.port("member_invalid")?,
            tuning,
        }))
    }
}

impl BankPorts {
    fn of(sim: &RtlSim) -> Result<Option<BankPorts>> {
        if sim.port("coef_we").is_err() {
            return Ok(None);
        }
        Ok(Some(BankPorts {
            we: sim.port("coef_we")?,
            addr: sim.port("coef_addr")?,
            data: sim.port("coef_data")?,
            commit: sim.port("coef_commit")?,
            pending: sim.port("coef_pending")?,
            coef_id: sim.port("coef_id")?,
            design_id: sim.port("design_id")?,
            guard: (sim.port("state_clamped")?, sim.port("state_clamps")?),
            table: TablePortIds::of(sim)?,
        }))
    }
}

fn channel_name(base: &str, m: usize, c: usize) -> String {
    if m == 1 {
        base.to_string()
    } else {
        format!("{base}_{c}")
    }
}

impl RtlPorts {
    fn new(sim: RtlSim, m: usize) -> Result<RtlPorts> {
        let outs = vec![0; sim.interface().outputs().count()];
        let adc = (0..m)
            .map(|c| sim.port(&channel_name("adc_code", m, c)))
            .collect::<Result<Vec<_>>>()?;
        let dac = (0..m)
            .map(|c| sim.port(&channel_name("dac_code", m, c)))
            .collect::<Result<Vec<_>>>()?;
        let mut p = RtlPorts {
            rst: sim.port("rst")?,
            ce: sim.port("ce")?,
            sample: sim.port("sample")?,
            enable: sim.port("enable")?,
            busy: sim.port("busy")?,
            phi1: sim.port("phi1")?,
            phi2: sim.port("phi2")?,
            in_si: sim.port("in_si")?,
            h_sat: sim.port("h_saturated")?,
            f_sat: sim.port("f_saturated")?,
            overrun: sim.port("overrun")?,
            dac_valid: sim.port("dac_valid").ok(),
            bank: BankPorts::of(&sim)?,
            adc,
            dac,
            m,
            sim,
            outs,
            clocks: 0,
        };
        p.set(p.ce, 1)?;
        p.set(p.enable, 1)?;
        Ok(p)
    }

    fn set(&mut self, port: PortId, v: i64) -> Result<()> {
        self.sim.set_port(port, v)
    }

    /// One clock with rst high (synchronous reset).
    pub fn reset(&mut self) {
        let _ = self.sim.set_port(self.rst, 1);
        let _ = self.sim.set_port(self.ce, 1);
        let _ = self.sim.set_port(self.sample, 0);
        self.sim.tick();
        let _ = self.sim.set_port(self.rst, 0);
    }

    fn read(&self) -> RtlSample {
        let bits = |v: i64| {
            (0..self.m)
                .map(|c| (v >> c) & 1 == 1)
                .collect::<Vec<bool>>()
        };
        RtlSample {
            shown: CodeOutput {
                dac: self.dac.iter().map(|p| self.sim.get_port(*p)).collect(),
                phi1: self.sim.get_port(self.phi1),
                phi2: self.sim.get_port(self.phi2),
                in_si: self.sim.get_port(self.in_si) != 0,
                h_saturated: bits(self.sim.get_port(self.h_sat)),
                f_saturated: bits(self.sim.get_port(self.f_sat)),
            },
            overrun: self.sim.get_port(self.overrun) != 0,
        }
    }

    /// A strobe, then clocks until the sample is done (one FFI call for the whole sample).
    pub fn sample(&mut self, adc: &[i64], enable: bool) -> Result<RtlSample> {
        self.set(self.enable, i64::from(enable))?;
        self.clocks = self.sim.run_sample_into(adc, &mut self.outs)?;
        Ok(self.read())
    }

    fn strobe(&mut self, adc: &[i64], enable: bool) -> Result<()> {
        for (port, code) in self.adc.clone().into_iter().zip(adc) {
            self.set(port, *code)?;
        }
        self.set(self.enable, i64::from(enable))?;
        self.set(self.sample, 1)?;
        self.sim.tick();
        self.set(self.sample, 0)
    }

    fn finish(&mut self, mut next_ce: impl FnMut() -> bool) -> Result<RtlSample> {
        let mut guard = 0u64;
        while self.sim.get_port(self.busy) != 0 {
            let ce = next_ce();
            self.set(self.ce, i64::from(ce))?;
            self.sim.tick();
            guard += 1;
            if guard > 10_000_000 {
                return Err(TbError::Behaviour(format!(
                    "busy still high after {guard} clocks"
                )));
            }
        }
        self.set(self.ce, 1)?;
        Ok(self.read())
    }

    /// A strobe with `ce` low on random clocks while busy.
    pub fn sample_with_stalls(
        &mut self,
        adc: &[i64],
        enable: bool,
        seed: u64,
    ) -> Result<RtlSample> {
        self.strobe(adc, enable)?;
        let mut s = seed | 1;
        self.finish(move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            !s.is_multiple_of(3)
        })
    }

    /// A strobe, then another strobe a few clocks later while busy: ignored, sets overrun.
    pub fn sample_with_busy_strobe(
        &mut self,
        adc: &[i64],
        enable: bool,
        seed: u64,
    ) -> Result<RtlSample> {
        self.strobe(adc, enable)?;
        for _ in 0..(seed % 3) {
            if self.sim.get_port(self.busy) == 0 {
                break;
            }
            self.sim.tick();
        }
        if self.sim.get_port(self.busy) == 0 {
            return Err(TbError::Behaviour(format!(
                "the schedule finished within {} clocks, too soon to strobe while busy",
                seed % 3 + 1
            )));
        }
        // a different ADC value: if the strobe were not ignored, the outputs would differ
        for (port, code) in self.adc.clone().into_iter().zip(adc) {
            self.set(port, code ^ 0x55)?;
        }
        self.set(self.sample, 1)?;
        self.sim.tick();
        self.set(self.sample, 0)?;
        self.finish(|| true)
    }

    /// `sample` high for one clock with `ce` low: must change nothing.
    pub fn strobe_with_ce_low(&mut self) {
        let _ = self.sim.set_port(self.ce, 0);
        let _ = self.sim.set_port(self.sample, 1);
        self.sim.tick();
        let _ = self.sim.set_port(self.sample, 0);
        let _ = self.sim.set_port(self.ce, 1);
    }

    /// One clock at the port level: drives every input, then one rising edge.
    pub fn clock(&mut self, inp: &ClockInputs) -> Result<()> {
        self.set(self.rst, i64::from(inp.rst))?;
        self.set(self.ce, i64::from(inp.ce))?;
        self.set(self.sample, i64::from(inp.sample))?;
        self.set(self.enable, i64::from(inp.enable))?;
        for c in 0..self.m {
            self.set(self.adc[c], inp.adc[c])?;
        }
        if let Some(b) = self.bank {
            let c = inp.coef;
            self.set(b.we, i64::from(c.we))?;
            self.set(b.addr, c.addr as i64)?;
            self.set(b.data, c.data as i64)?;
            self.set(b.commit, i64::from(c.commit))?;
            if let Some(t) = b.table {
                self.set(t.select, c.member_select as i64)?;
                self.set(t.load, i64::from(c.member_load))?;
                if let Some((auto, _)) = t.tuning {
                    self.set(auto, i64::from(c.auto_tune))?;
                }
            }
        }
        self.sim.tick();
        Ok(())
    }

    /// Whether the design has a coefficient bank.
    pub fn has_bank(&self) -> bool {
        self.bank.is_some()
    }

    /// Writes a set of host words into the shadow and commits it, one word per clock (ce high,
    /// no strobe): it becomes active at the next accepted strobe.
    pub fn load_coefficients(&mut self, image: &[u32]) -> Result<()> {
        let Some(b) = self.bank else {
            return Err(TbError::UnknownPort {
                top: self.sim.interface().top.clone(),
                name: "coef_we".into(),
            });
        };
        self.set(self.ce, 1)?;
        self.set(self.sample, 0)?;
        self.set(self.rst, 0)?;
        self.set(b.we, 1)?;
        for (a, w) in image.iter().enumerate() {
            self.set(b.addr, a as i64)?;
            self.set(b.data, *w as i64)?;
            self.sim.tick();
        }
        self.set(b.we, 0)?;
        self.set(b.commit, 1)?;
        self.sim.tick();
        self.set(b.commit, 0)?;
        Ok(())
    }

    /// The bank's read-only ports now (None without a bank).
    pub fn bank_outputs(&self) -> Option<BankOutputs> {
        self.bank.map(|b| BankOutputs {
            pending: self.sim.get_port(b.pending) != 0,
            coef_id: self.sim.get_port(b.coef_id) as u32,
            design_id: self.sim.get_port(b.design_id) as u32,
            state_clamped: self.sim.get_port(b.guard.0) != 0,
            state_clamps: self.sim.get_port(b.guard.1) as u32,
            table: b.table.map(|t| TableOutputs {
                member_active: self.sim.get_port(t.active) as u32,
                member_invalid: self.sim.get_port(t.invalid) != 0,
                frequency_estimate: t.tuning.map(|(_, e)| self.sim.get_port(e) as u16),
            }),
        })
    }

    /// Reads every output port into `out` (no allocation once its vectors have length m).
    pub fn clock_outputs_into(&self, out: &mut ClockOutputs) -> Result<()> {
        let dv = self.dac_valid.ok_or_else(|| TbError::UnknownPort {
            top: self.sim.interface().top.clone(),
            name: "dac_valid".into(),
        })?;
        let get = |p: PortId| self.sim.get_port(p);
        out.busy = get(self.busy) != 0;
        out.dac_valid = get(dv) != 0;
        out.dac.resize(self.m, 0);
        for (d, p) in out.dac.iter_mut().zip(&self.dac) {
            *d = get(*p);
        }
        out.phi1 = get(self.phi1);
        out.phi2 = get(self.phi2);
        out.in_si = get(self.in_si) != 0;
        let (h, f) = (get(self.h_sat), get(self.f_sat));
        out.h_saturated.resize(self.m, false);
        out.f_saturated.resize(self.m, false);
        for c in 0..self.m {
            out.h_saturated[c] = (h >> c) & 1 == 1;
            out.f_saturated[c] = (f >> c) & 1 == 1;
        }
        out.overrun = get(self.overrun) != 0;
        out.bank = self.bank_outputs();
        Ok(())
    }

    /// Every output port now, as [`RtlPorts::clock_outputs_into`].
    pub fn clock_outputs(&self) -> Result<ClockOutputs> {
        let mut out = ClockOutputs {
            busy: false,
            dac_valid: false,
            dac: vec![0; self.m],
            phi1: 0,
            phi2: 0,
            in_si: false,
            h_saturated: vec![false; self.m],
            f_saturated: vec![false; self.m],
            overrun: false,
            bank: None,
        };
        self.clock_outputs_into(&mut out)?;
        Ok(out)
    }

    /// Clocks the last fast-path sample took, strobe clock included.
    pub fn clocks_per_sample(&self) -> u64 {
        self.clocks
    }

    pub fn trace_open(&mut self, path: &Path) -> Result<()> {
        self.sim.trace_open(path)
    }

    /// Every internal signal of the build now, in its order (see [`RtlSim::internals_into`]).
    pub fn internals_into(&self, out: &mut [i64]) -> Result<()> {
        self.sim.internals_into(out)
    }

    /// The instance underneath, for reads the sample-level drivers do not cover.
    pub fn sim(&self) -> &RtlSim {
        &self.sim
    }

    pub fn trace_close(&mut self) {
        self.sim.trace_close()
    }
}

/// The RTL behind the controller interface (y in mm in, u in V out), one strobe per step.
pub struct RtlController {
    ports: RtlPorts,
    io: IoSpec,
    phi_one: f64,
    enabled: bool,
    last: Option<RtlSample>,
    fault: Option<String>,
}

impl RtlController {
    pub fn new(design: &RtlDesign) -> Result<RtlController> {
        let mut ports = design.instantiate()?;
        ports.reset();
        Ok(RtlController {
            ports,
            io: design.io.clone(),
            phi_one: design.plan.phi_one() as f64,
            enabled: true,
            last: None,
            fault: None,
        })
    }

    /// Writes a coefficient image through the bank's host port and commits it: it is active
    /// from the next sample on (the write-and-commit protocol a LabVIEW host uses).
    pub fn load_coefficients(&mut self, image: &[u32]) -> Result<()> {
        self.ports.load_coefficients(image)
    }

    /// The bank's coef_id now (None without a bank).
    pub fn coef_id(&self) -> Option<u32> {
        self.ports.bank_outputs().map(|b| b.coef_id)
    }

    /// The state guard's `state_clamps` now (None without a bank, which has no guard).
    pub fn state_clamps(&self) -> Option<u32> {
        self.ports.bank_outputs().map(|b| b.state_clamps)
    }
}

impl Controller for RtlController {
    fn step(&mut self, y_mm: &[f64]) -> Vec<f64> {
        let adc = self.io.adc_codes_of_mm(y_mm);
        match self.ports.sample(&adc, self.enabled) {
            Ok(s) => {
                let u = s
                    .shown
                    .dac
                    .iter()
                    .map(|d| self.io.u_of_dac_code(*d))
                    .collect();
                self.last = Some(s);
                u
            }
            Err(e) => {
                self.fault.get_or_insert(e.to_string());
                vec![0.0; y_mm.len()]
            }
        }
    }

    fn status(&self) -> Status {
        match &self.last {
            Some(RtlSample { shown: s, .. }) => Status {
                phi1: s.phi1 as f64 / self.phi_one,
                phi2: s.phi2 as f64 / self.phi_one,
                in_si: s.in_si,
                h_saturated: s.h_saturated.clone(),
                f_saturated: s.f_saturated.clone(),
            },
            None => Status {
                phi1: 1.0,
                phi2: 1.0,
                in_si: true,
                h_saturated: Vec::new(),
                f_saturated: Vec::new(),
            },
        }
    }

    fn set_enabled(&mut self, on: bool) {
        self.enabled = on;
    }

    fn label(&self) -> String {
        "rtl".into()
    }

    fn fault(&self) -> Option<String> {
        self.fault.clone()
    }
}

/// The harness's view of a generated design's ports.
pub fn interface_of(generated: &hdl_gen::Generated) -> TopInterface {
    let ports = generated
        .ir()
        .interface
        .ports()
        .into_iter()
        .map(|p| match p.dir {
            hdl_gen::interface::Dir::Input => crate::ports::Port::input(p.name, p.width, p.signed),
            hdl_gen::interface::Dir::Output => {
                crate::ports::Port::output(p.name, p.width, p.signed)
            }
        })
        .collect();
    TopInterface {
        top: generated.ir().interface.module.clone(),
        ports,
    }
}

impl RtlDesign {
    /// Builds the VHDL a generation printed, through GHDL's Verilog netlist of it (GHDL works
    /// in `work`).
    pub fn from_generated_vhdl(
        generated: &hdl_gen::Generated,
        plan: &Plan,
        io: &IoSpec,
        work: &Path,
    ) -> Result<RtlDesign> {
        let iface = interface_of(generated);
        let netlist = crate::vhdl::vhdl_to_verilog(generated.vhdl(), &iface.top, work)?;
        let mut d =
            RtlDesign::with_options(&netlist, iface, plan, io, &BuildOptions::tool_netlist())?;
        d.set_table(table_of(generated));
        Ok(d)
    }

    /// Builds the Verilog a generation already printed (no second generation).
    pub fn from_generated(
        generated: &hdl_gen::Generated,
        plan: &Plan,
        io: &IoSpec,
    ) -> Result<RtlDesign> {
        let mut d = RtlDesign::new(generated.verilog(), interface_of(generated), plan, io)?;
        d.set_table(table_of(generated));
        Ok(d)
    }

    /// As [`RtlDesign::from_generated`], built to read the design's state registers
    /// ([`StateMap::of_generated`]) so the lock-step compares them every sample.
    pub fn from_generated_with_state(
        generated: &hdl_gen::Generated,
        plan: &Plan,
        io: &IoSpec,
    ) -> Result<RtlDesign> {
        let mut d = RtlDesign::with_state(
            generated.verilog(),
            interface_of(generated),
            plan,
            io,
            &BuildOptions::default(),
            StateMap::of_generated(generated, plan)?,
        )?;
        d.set_table(table_of(generated));
        Ok(d)
    }
}

/// The table plan a generation was built from (None: no table).
pub fn table_of(generated: &hdl_gen::Generated) -> Option<avc_plan::table::TablePlan> {
    generated.ir().table.as_ref().map(|t| t.plan.clone())
}
