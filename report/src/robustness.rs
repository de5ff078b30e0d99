//! The report's robustness results beside the experiment table: the frequency-deviation sweep (4.1), the designed LQR and its weights (4.2), the spectra of Fig. 10 (4.3), and the Fig. 9 rows of the scheduled run.

use crate::error::Result;
use crate::render::Block;
use crate::spectra;
use avc_design::spec::num_text;
use avc_experiments::lqr_weights::{weight_study, WeightPoint};
use avc_experiments::spectra::{Spectra, SpectrumCurves};
use avc_experiments::sweep::SweepResult;
use avc_experiments::workpiece_rows::Row;
use serde::{Deserialize, Serialize};

/// Everything of this part, for report.json.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Robustness {
    pub sweep: SweepResult,
    pub lqr_weights: Vec<WeightPoint>,
    pub spectra: Vec<Spectra>,
}

/// Runs the sweep (the RTL at three points when `full`), the weight study and the spectra
/// (their curves beside, for the plots).
pub fn measure(
    quick: bool,
    full: bool,
    tick: &mut dyn FnMut(&str),
) -> Result<(Robustness, Vec<SpectrumCurves>)> {
    let sweep = avc_experiments::sweep_rows::measure(quick, full, &mut |f| {
        tick(&format!("frequency-deviation sweep, {} Hz", num_text(f)))
    })?;
    tick("the designed LQR's weights");
    let lqr_weights = weight_study(quick)?;
    tick("spectra at 10 and 14 Hz");
    let (spectra, curves) = avc_experiments::spectra::measure(quick)?
        .into_iter()
        .unzip();
    Ok((
        Robustness {
            sweep,
            lqr_weights,
            spectra,
        },
        curves,
    ))
}

/// The experiment table's rows of this part: the sweep's, the scheduled Fig. 9 run's.
pub fn rows(r: &Robustness) -> Result<Vec<Row>> {
    let mut rows = avc_experiments::sweep_rows::rows(&r.sweep);
    rows.extend(avc_experiments::steps_rows::rows()?);
    Ok(rows)
}

/// (file, title) of this part's plots, in order.
pub fn plot_list(r: &Robustness) -> Vec<(String, String)> {
    let mut v = vec![(
        "sweep.svg".to_string(),
        "attenuation against disturbance frequency (15 Hz design)".to_string(),
    )];
    for s in &r.spectra {
        v.push((
            format!("spectrum-{}hz.svg", num_text(s.design_hz)),
            format!(
                "Fig. 10: spectrum of y at {} Hz, controller off, AVC, designed LQR",
                num_text(s.design_hz)
            ),
        ));
    }
    v
}

/// (file, SVG) of this part's plots, in [`plot_list`]'s order.
pub fn plots(
    r: &Robustness,
    curves: &[SpectrumCurves],
) -> std::result::Result<Vec<(String, String)>, String> {
    let mut v = vec![("sweep.svg".to_string(), crate::sweep::plot(&r.sweep)?)];
    for (s, c) in r.spectra.iter().zip(curves) {
        v.push((
            format!("spectrum-{}hz.svg", num_text(s.design_hz)),
            spectra::plot(s, c)?,
        ));
    }
    Ok(v)
}

/// Sections 4.1-4.3, the plots inline.
pub fn blocks(r: &Robustness, quick: bool, plots: &[(String, String, String)]) -> Vec<Block> {
    let plot = |file: &str| {
        plots
            .iter()
            .find(|p| p.0 == file)
            .map(|p| Block::Plot(p.0.clone(), p.1.clone(), p.2.clone()))
    };
    let mut b = crate::sweep::blocks(&r.sweep, quick);
    b.extend(plot("sweep.svg"));
    b.push(Block::Heading(
        3,
        "4.2 The designed LQR and its weights".into(),
    ));
    b.push(Block::Para(format!(
        "The paper's LQR is designed on the model (1) with Q = 0: the plant (A, B, C) alone, without the exosystem. Ours is designed the same way in discrete time, on the ZOH sampling of the plant over the 1 ms sample period (the loop the controller runs in, so no continuous gain is discretised): a Riccati state feedback minimising the sum of q y^2 + r u^2, a Kalman predictor with process noise w I and measurement noise v I (sampled as w Ts and v / Ts), u = -K xhat limited to h_limit + f_limit = the most the AVC's law (13) can emit. Weights from the spec's [design.lqr] {{ q, r, w, v }}; the examples give none, so the defaults q = 1, r = 1, w = 1e-4, v = 1e-4 run in every row above. Not tuned toward the paper's figures; the study below changes the output weight q alone, on the 15 Hz spec at 15 Hz, {} s runs:",
        num_text(avc_experiments::sweep_rows::seconds_per_point(quick))
    )));
    let opt =
        |v: Option<f64>, unit: &str| v.map_or("unbounded".to_string(), |x| format!("{x:.1}{unit}"));
    b.push(Block::Table(
        [
            "q (per mm^2)",
            "r (per V^2)",
            "K",
            "attenuation %",
            "max |u| (V)",
            "at the limit (last 2 s)",
            "gain margin",
            "phase margin",
        ]
        .map(String::from)
        .to_vec(),
        r.lqr_weights
            .iter()
            .map(|w| {
                vec![
                    num_text(w.q),
                    num_text(w.r),
                    format!(
                        "[{}]",
                        w.k.iter()
                            .map(|k| format!("{k:.4}"))
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                    format!("{:.1}", w.attenuation_pct),
                    format!("{:.4} of {}", w.max_abs_u_v, num_text(w.u_limit_v)),
                    format!("{:.0} %", w.saturated_pct),
                    opt(w.gain_margin_db, " dB"),
                    opt(w.phase_margin_deg, " deg"),
                ]
            })
            .collect(),
    ));
    let nominal = r
        .sweep
        .points
        .iter()
        .find(|p| (p.frequency_hz - r.sweep.design_hz).abs() < 1e-9);
    if let (Some(p), Some(first), Some(last)) =
        (nominal, r.lqr_weights.first(), r.lqr_weights.last())
    {
        b.push(Block::Para(format!(
            "What it does and why: at {} Hz the plant's gain is {:.3} mm/V and the uncontrolled vibration {:.3} mm. With the default weights the LQR is a gentle regulator (max |u| {:.4} V): it damps the plant but, with no model of the disturbance, it does not drive u against a vibration its weights hardly price, so it attenuates {:.1} %. Raising q makes the feedback high-gain: at q = {} it uses the whole {} V limit {:.0} % of the time and attenuates {:.1} %, by brute feedback through the saturated actuator rather than by cancellation. The AVC's steady-state output stays within h + alpha f, below that limit: its internal model cancels the disturbance at its own frequency instead. The paper's comparison (AVC 65-83 % against LQR 36-66 %) cannot be told apart from this choice of weights, which the paper does not print.",
            num_text(p.frequency_hz),
            p.plant_gain_mm_per_v,
            p.amplitude_off_mm,
            first.max_abs_u_v,
            first.attenuation_pct,
            num_text(last.q),
            num_text(last.u_limit_v),
            last.saturated_pct,
            last.attenuation_pct
        )));
    }
    b.extend(spectra::blocks(&r.spectra));
    for s in &r.spectra {
        b.extend(plot(&format!("spectrum-{}hz.svg", num_text(s.design_hz))));
    }
    b
}
