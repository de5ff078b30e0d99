//! What to do when the sampled closed loop is unstable before quantisation: the discrete observer's radius with the same weights, or the weight to change.

use avc_design::linalg::spectral_radius;
use avc_design::spec::ObserverKind;
use avc_design::{Design, Spec};

fn list(v: &[f64]) -> String {
    let items: Vec<String> = v.iter().map(|x| format!("{x:e}")).collect();
    format!("[{}]", items.join(", "))
}

/// The worse of the two sampled-loop radii (phi1 = 1 and phi1 = 0).
fn loop_radius(d: &Design) -> f64 {
    let [a, b] = d.sampled_closed_loop_radii();
    a.max(b)
}

/// The refusal of a design whose sampled closed loop has spectral radius `radius` >= 1: names
/// the radius, and says what gives a stable loop (checked, with its radius) or which weight to
/// change.
pub(crate) fn unstable_sampled_loop(spec: &Spec, design: &Design, radius: f64) -> String {
    let (n, r, m) = (design.n(), design.r(), design.m());
    let noise = &spec.design;
    let w = noise
        .observer_process_noise
        .clone()
        .unwrap_or_else(|| [vec![1e-4; n], vec![1e-2; r]].concat());
    let v = noise
        .observer_measurement_noise
        .clone()
        .unwrap_or_else(|| vec![1e-4; m]);
    let weights = format!(
        "lower design.observer_process_noise (its last {r} entries, the disturbance states': now {}) or raise design.observer_measurement_noise (now {}), which slows the observer at the cost of attenuation, or sample faster (a smaller law.sample_period, now {} time units)",
        list(&w[n..]),
        list(&v),
        avc_design::spec::num_text(spec.law.sample_period)
    );
    match design.observer_kind() {
        ObserverKind::Continuous => {
            let head = format!(
                "the sampled closed loop (plant, continuous-time observer discretised with y and u held over a sample, linear law) is unstable even before quantisation: spectral radius {radius:.6} >= 1. The observer is too fast for the sample period"
            );
            let mut discrete = spec.clone();
            discrete.design.observer = ObserverKind::Discrete;
            discrete.design.given.L = None;
            if spec.design.given.L.is_some() {
                return format!("{head}: the given design.given.L is too fast; {weights}");
            }
            match avc_design::design(&discrete) {
                Ok(d) if loop_radius(&d) < 1.0 => format!(
                    "{head}. design.observer = \"discrete\" (the observer designed on the sampled plant, the same weights) gives a stable sampled loop: spectral radius {:.6} (observer {:.6}); otherwise {weights}",
                    loop_radius(&d),
                    d.observer_radius()
                ),
                Ok(d) => format!(
                    "{head}; design.observer = \"discrete\" does not make it stable either (sampled loop radius {:.6}); {weights}",
                    loop_radius(&d)
                ),
                Err(e) => format!(
                    "{head}; design.observer = \"discrete\" is not available for this plant ({e}); {weights}"
                ),
            }
        }
        ObserverKind::Discrete => {
            let feedback = spectral_radius(&(&design.Ad + &design.Bd * &design.F));
            format!(
                "the sampled closed loop (plant, discrete observer, linear law with y and u held over a sample) is unstable even before quantisation: spectral radius {radius:.6} >= 1, with the observer's own radius {:.6} and the sampled state feedback Ad + Bd F's {feedback:.6}: the state feedback is too fast for the sample period; lower design.sigma (now {}) or design.epsilon (now {}), or sample faster",
                design.observer_radius(),
                spec.design.sigma,
                spec.design.epsilon
            )
        }
    }
}
