//! Report section 5: the one-word-length baseline a careful engineer would write by hand, generated and synthesised the same way as the analysed plan.

use crate::error::Result;
use crate::render::Block;
use crate::tools::{Ecp5Figures, Tools};
use avc_flow::Context;
use avc_flow::Flow;
use avc_plan::{report::storage_bits, Plan, PlanKind};
use avc_synth::XilinxFamily;
use avc_synth::XilinxStats;
use serde::{Deserialize, Serialize};

/// The figures of one implementation, measured the same way for both.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Implementation {
    pub plan: String,
    /// The word of every signal and coefficient (the analysed plan: "per signal").
    pub format: String,
    pub state_bits: u64,
    pub coefficient_bits: u64,
    pub register_bits: u64,
    pub clocks_per_sample: u64,
    pub output_error_bound_lsb: f64,
    pub xc5v: XilinxStats,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ecp5: Option<Ecp5Figures>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Baseline {
    pub one_word: Implementation,
    /// The same one-word plan on the pipelined multiplier as wide as its operands
    /// (`multiplier_split = "space"`): a multiply per product, as written by hand.
    pub one_word_wide: Implementation,
    pub analysed: Implementation,
    /// analysed / one-word
    pub dsp_ratio: f64,
    pub lut_ff_ratio: f64,
    /// analysed / one-word on the wide multiplier
    pub dsp_ratio_wide: f64,
    pub lut_ff_ratio_wide: f64,
    /// What NI's default <+/-32,16> gets wrong, from its own plan.
    pub uniform_note: String,
    pub budget_lsb: f64,
}

fn implementation(
    plan: &Plan,
    g: &hdl_gen::Generated,
    format: String,
    xc5v: XilinxStats,
    ecp5: Option<Ecp5Figures>,
) -> Implementation {
    let (state_bits, coefficient_bits) = storage_bits(plan);
    Implementation {
        plan: format!("{:?}", plan.kind).to_lowercase(),
        format,
        state_bits,
        coefficient_bits,
        register_bits: g.summary.register_bits,
        clocks_per_sample: g.summary.clocks_per_sample,
        output_error_bound_lsb: plan.output_error_bound,
        xc5v,
        ecp5,
    }
}

/// Plans, generates and synthesises the one-word baseline of the flow's spec; `analysed` are the
/// analysed design's own figures (already measured by the report), `pnr` runs nextpnr on it too.
pub fn measure(
    flow: &Flow,
    analysed_xc5v: &XilinxStats,
    analysed_ecp5: Option<&Ecp5Figures>,
    pnr: bool,
) -> Result<Baseline> {
    let spec = &flow.spec;
    let p = avc_plan::plan(spec, &flow.design, PlanKind::OneWord)
        .with_context(|| format!("cannot plan the one-word baseline of {}", spec.name))?;
    let word = p.xhat[0].format.to_string();
    // The one-word plan on the spec's multipliers (in pieces), and on the wide pipelined one.
    let measured = |hw: &avc_design::spec::HardwareSpec, what: &str| -> Result<Implementation> {
        let g = hdl_gen::generate(&p, hw, spec.sample_period_clocks()).with_context(|| {
            format!(
                "cannot generate the one-word baseline of {}{what}",
                spec.name
            )
        })?;
        let mut tl = Tools::new(g.verilog(), &g.summary.module)?;
        let (xc5v, _) = tl.xilinx(XilinxFamily::Xc5v)?;
        let ecp5 = if pnr {
            Some(tl.ecp5(spec.hardware.clock_hz / 1e6, &crate::tools::PNR_SEEDS)?)
        } else {
            None
        };
        Ok(implementation(&p, &g, word.clone(), xc5v, ecp5))
    };
    let one = measured(&spec.hardware, "")?;
    let mut wide_hw = spec.hardware.clone();
    wide_hw.multiplier_split = avc_design::spec::MultiplierSplit::Space;
    let wide = measured(&wide_hw, " on the wide multiplier")?;
    let analysed = implementation(
        &flow.plan,
        &flow.generated,
        "per signal (the plan's proof)".into(),
        analysed_xc5v.clone(),
        analysed_ecp5.cloned(),
    );
    let uniform_note = match avc_plan::plan(spec, &flow.design, PlanKind::Uniform) {
        Ok(u) => {
            let overflow = u
                .notes
                .iter()
                .filter(|n| n.contains("can overflow") || n.contains("no range"))
                .count();
            format!(
                "NI's default <+/-32,16> everywhere: {overflow} signal(s) can overflow, output error bound {}",
                if u.output_error_bound.is_finite() {
                    format!("{:.3} LSB", u.output_error_bound)
                } else {
                    "none (no range can be proven)".into()
                }
            )
        }
        Err(e) => format!("NI's default <+/-32,16> everywhere cannot be planned: {e}"),
    };
    let ratio = |a: u64, b: u64| if b == 0 { 0.0 } else { a as f64 / b as f64 };
    let lut_ff = |i: &Implementation| i.xc5v.lut + i.xc5v.ff;
    Ok(Baseline {
        dsp_ratio: ratio(analysed.xc5v.dsp, one.xc5v.dsp),
        lut_ff_ratio: ratio(lut_ff(&analysed), lut_ff(&one)),
        dsp_ratio_wide: ratio(analysed.xc5v.dsp, wide.xc5v.dsp),
        lut_ff_ratio_wide: ratio(lut_ff(&analysed), lut_ff(&wide)),
        one_word: one,
        one_word_wide: wide,
        analysed,
        uniform_note,
        budget_lsb: spec.hardware.output_error_lsb,
    })
}

fn fmax(e: &Option<Ecp5Figures>) -> String {
    match e.as_ref().and_then(|e| e.fmax_mhz) {
        Some(f) => format!("{f:.1} MHz"),
        None => "not placed (--quick / --no-pnr)".into(),
    }
}

/// The report's section 5.
pub fn blocks(b: &Baseline) -> Vec<Block> {
    let row = |name: &str, i: &Implementation| {
        vec![
            name.to_string(),
            i.format.clone(),
            i.xc5v.lut.to_string(),
            i.xc5v.ff.to_string(),
            i.xc5v.dsp.to_string(),
            fmax(&i.ecp5),
            i.state_bits.to_string(),
            i.coefficient_bits.to_string(),
            i.clocks_per_sample.to_string(),
            format!("{:.4}", i.output_error_bound_lsb),
        ]
    };
    vec![
        Block::Heading(2, "5. Against the baseline a careful engineer writes by hand".into()),
        Block::Para(format!(
            "One word length for every signal and coefficient: the smallest single format for which the same range proof and the same {} LSB error budget pass (searched by the plan crate, `plan --formats one-word`), generated with the same multipliers and synthesised by the same Yosys run (xc5v), placed by the same nextpnr when the report places. {}.",
            b.budget_lsb,
            b.uniform_note
        )),
        Block::Table(
            vec![
                "implementation".into(),
                "word".into(),
                "LUT".into(),
                "FF".into(),
                "DSP48E".into(),
                "ECP5 Fmax".into(),
                "state bits".into(),
                "coefficient bits".into(),
                "clocks/sample".into(),
                "proven error (LSB)".into(),
            ],
            vec![
                row("one word, wide multiplier", &b.one_word_wide),
                row("one word (baseline)", &b.one_word),
                row("analysed plan", &b.analysed),
            ],
        ),
        Block::Para(format!(
            "The analysed plan uses {:.2} x the baseline's DSP48E and {:.2} x its LUT + FF: what the proven word lengths buy on the same hardware. \"One word, wide multiplier\" is the same one-word plan on a pipelined multiplier as wide as its operands (`multiplier_split = \"space\"`, a multiply per product, as it is written by hand): against it the analysed plan uses {:.2} x the DSP48E and {:.2} x the LUT + FF.",
            b.dsp_ratio, b.lut_ff_ratio, b.dsp_ratio_wide, b.lut_ff_ratio_wide
        )),
    ]
}
