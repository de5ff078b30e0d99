//! Prints the rms of the prefiltered exosystem words under the spec's noise alone and under the disturbance alone (the estimators' SNR).
use avc_estimator::experiment::{self};
use avc_estimator::prefilter::Prefilter;
fn main() {
    let spec = avc_design::Spec::from_toml(&std::fs::read_to_string("examples/paper-frequency-steps.toml").unwrap()).unwrap();
    let family = avc_estimator::Family::of_spec(&spec).unwrap();
    let fp = avc_plan::family::plan_spec(&spec).unwrap();
    let (plans, reset) = experiment::plans_by_frequency(&fp, &family);
    for m in [reset, 0, 24] {
    for (amp, noise) in [(0.05, 0.0), (0.0, 0.01)] {
        let mut s = spec.clone();
        s.workpiece.frequency_schedule = vec![[0.0, 18.0]];
        let mut wp = avc_design::workpiece::Workpiece::new(&s, amp).unwrap();
        let mut model = fixed_model::FixedModel::new(&plans[m], &s.io);
        let shift = avc_estimator::exosystem_shift(&plans[m]);
        let mut nz = experiment::Noise::new(3);
        let mut f = [Prefilter::default(); 2];
        let (mut s0, mut s1, mut c) = (0.0, 0.0, 0.0);
        for k in 0..20000 {
            let y = wp.output()[0] + noise * nz.gaussian();
            let out = model.step_codes(&[s.io.adc_code_of_mm(y)], true).unwrap();
            let xi = avc_estimator::exosystem_pair(&plans[m], model.xhat_raw(), shift);
            let (a, b) = (f[0].step(xi.0), f[1].step(xi.1));
            if k > 5000 { s0 += (a * a) as f64; s1 += (b * b) as f64; c += 1.0; }
            wp.advance(&[s.io.u_of_dac_code(out.dac[0])]);
        }
        println!("member {} amp {amp} noise {noise}: rms xi0 {:.1} xi1 {:.1} (shift {shift})", family.frequencies_hz[m], (s0 / c).sqrt(), (s1 / c).sqrt());
    }}
}
