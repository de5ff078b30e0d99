//! The JSON manifest back end: ports, signal formats, schedule, coefficients and resources as data.

use crate::design::{Backend, Design};
use crate::error::Result;
use crate::interface::Dir;
use crate::ir::Op;
use serde_json::{json, Value};

/// Emits the manifest as pretty-printed JSON (see [`manifest`] for the value).
pub struct ManifestBackend;

impl Backend for ManifestBackend {
    fn name(&self) -> &'static str {
        "manifest"
    }

    fn file_name(&self, d: &Design) -> String {
        format!("{}.json", d.module().name)
    }

    fn emit(&self, d: &Design) -> Result<String> {
        let mut text = serde_json::to_string_pretty(&manifest(d))
            .map_err(|e| crate::HdlError::Ir(format!("manifest: {e}")))?;
        text.push('\n');
        Ok(text)
    }
}

/// The manifest: everything a testbench, a LabVIEW CLIP declaration or a reviewer needs.
pub fn manifest(d: &Design) -> Value {
    let ir = &d.ir;
    let s = &ir.schedule;
    let g = &ir.graph;
    let res = &d.resources;
    let ports: Vec<Value> = ir
        .interface
        .ports()
        .iter()
        .map(|p| {
            json!({
                "name": p.name,
                "direction": match p.dir { Dir::Input => "input", Dir::Output => "output" },
                "width": p.width,
                "signed": p.signed,
                "description": p.description,
            })
        })
        .collect();
    let signals: Vec<Value> = g
        .nodes
        .iter()
        .enumerate()
        .map(|(v, n)| {
            let mut o = json!({
                "name": n.name,
                "op": n.op.kind(),
                "signed": n.ty.signed,
                "width": n.ty.width,
                "frac": n.ty.frac,
                "format": n.ty.format().to_string(),
            });
            if let Some(st) = s.start[v] {
                o["start"] = json!(st);
                o["ready"] = json!(s.ready[v]);
                o["register"] = json!(s.register_of[v].map(|r| format!("dp_r{r}")));
            }
            if let Some(u) = s.unit[v] {
                o["multiplier"] = json!(u);
            }
            if let Op::Const(raw) = n.op {
                o["raw"] = json!(raw as i64);
            }
            o
        })
        .collect();
    let sinks: Vec<Value> = g
        .sinks
        .iter()
        .map(|(sink, v)| json!({ "state": format!("{sink:?}"), "value": g.nodes[*v].name }))
        .collect();
    let coefficients: Vec<Value> = ir
        .coefficients
        .iter()
        .map(|c| {
            json!({
                "name": c.name,
                "raw": c.raw,
                "value": c.value,
                "quantised": c.quantised,
                "signed": c.format.signed,
                "word_length": c.format.word_length,
                "integer_length": c.format.integer_length,
                "used": c.used,
            })
        })
        .collect();
    let multipliers: Vec<Value> = s
        .multipliers
        .iter()
        .enumerate()
        .map(|(u, m)| {
            json!({
                "index": u,
                "a_width": m.a_width,
                "b_width": m.b_width,
                "product_width": m.product_width(),
                "dsp_slices_estimate": crate::resources::unit_dsp_slices(ir, u),
                "pieces": m.products.iter().map(|&(v, _, _)| s.pieces[v]).sum::<u32>(),
                "products": m.products.iter().map(|&(v, _, _)| g.nodes[v].name.clone()).collect::<Vec<_>>(),
            })
        })
        .collect();
    let i = &ir.interface;
    let bank = ir.bank.as_ref().map(|b| {
        json!({
            "addresses": b.addresses,
            "address_width": b.address_width(),
            "data_width": 32,
            "reset_coef_id": b.reset_id,
            "design_id": b.design_id,
            "words": b.words,
            "hardware_plan": b.hardware_plan,
        })
    });
    let mut m = json!({
        "module": i.module,
        "plan": ir.plan_name,
        "ports": ports,
        "interface": {
            "channels": i.m,
            "adc_width": i.adc_width,
            "dac_width": i.dac_width,
            "dac_offset_code": i.dac_offset_code,
            "phi_format": i.phi.format().to_string(),
            "phi_one_raw": i.phi_one as i64,
            "t0_samples": i.t0_samples,
            "reset": "xhat = 0, phi1 = phi2 = ONE, counter = 0, DAC pending = offset, in_si pending = 1, flags 0",
        },
        "timing": {
            "schedule_length": s.length,
            "critical_path": s.critical_path,
            "multiplier_bound": s.multiplier_bound,
            "clocks_per_sample": s.clocks_per_sample(),
            "min_sample_period_clocks": s.min_sample_period(),
            "output_latency_clocks": 1,
            "multiplier_latency": s.latency,
            "products": g.products(),
        },
        "multipliers": multipliers,
        "dsp_slices_estimate": res.dsp_slices,
        "dsp_operand_bits": [ir.dsp_operand_bits.0, ir.dsp_operand_bits.1],
        "registers": {
            "datapath_bits": res.datapath_register_bits,
            "state_bits": res.state_register_bits,
            "input_latch_bits": res.input_latch_bits,
            "multiplier_pipeline_bits": res.multiplier_pipeline_bits,
            "control_bits": res.control_bits,
            "total_bits": res.total_register_bits(),
            "datapath": s.registers.iter().enumerate().map(|(r, reg)| json!({
                "name": format!("dp_r{r}"),
                "width": reg.width,
                "values": reg.values.iter().map(|&v| g.nodes[v].name.clone()).collect::<Vec<_>>(),
            })).collect::<Vec<_>>(),
        },
        "fabric_operations": res.fabric_ops,
        "signals": signals,
        "sinks": sinks,
        "coefficients": coefficients,
    });
    if res.microcode_bits > 0 {
        m["registers"]["microcode_bits"] = json!(res.microcode_bits);
    }
    add_table(&mut m, ir, res.tuning_bits);
    if let Some(b) = bank {
        m["bank"] = b;
        m["registers"]["coefficient_bank_bits"] = json!(res.coefficient_bank_bits);
    }
    m
}

/// The table's section and register bits, for a design with a table.
fn add_table(m: &mut Value, ir: &crate::Ir, tuning_bits: u64) {
    if let Some(t) = &ir.table {
        m["registers"]["tuning_bits"] = json!(tuning_bits);
        m["table"] = table_json(t);
    }
}

/// The manifest's `table` section: members, ROM bases, the estimate's format, the selector.
fn table_json(t: &crate::table::TableLayout) -> serde_json::Value {
    json!({
        "members": t.members.iter().enumerate().map(|(k, e)| json!({
            "index": k,
            "label": e.label,
            "frequencies_hz": t.plan.members[k].frequencies_hz,
            "rom_base": e.base,
            "coef_id": e.coef_id,
        })).collect::<Vec<_>>(),
        "reset_member": t.reset,
        "host_member_code": t.host_code(),
        "rom_words": t.words.len(),
        "block_rams": t.block_rams,
        "tuning": t.tuning.as_ref().map(|u| json!({
            "estimator": "zero crossings of xhat[n] (shifted, saturated to 18 bits, two prefilter sections)",
            "frequency_estimate_format": format!("unsigned {} bits: samples per {} half periods; f = {} fs / (2 frequency_estimate), 0 = no estimate", crate::interface::ESTIMATE_WIDTH, u.half_periods, u.half_periods),
            "tap_shift": u.shift,
            "schmitt": u.schmitt,
            "half_periods": u.half_periods,
            "settle_samples": u.settle_samples,
            "hysteresis_hz": u.hysteresis_hz,
            "sample_rate_hz": u.sample_rate_hz,
            "estimate_clocks_after_strobe": crate::lower_rtl::TUNING_ESTIMATE_EDGES,
            "selector_load_clocks_after_strobe": crate::lower_rtl::TUNING_SELECT_EDGES + 1,
            "boundary_keys": u.boundary,
            "up_keys": u.up,
            "down_keys": u.down,
        })),
    })
}
