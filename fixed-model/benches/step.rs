//! Samples per second of the fixed-point model's step (run with `cargo bench -p fixed-model`).

use std::time::Instant;

fn main() {
    let spec = avc_design::Spec::default_spec();
    let d = avc_design::design(&spec).expect("design");
    for kind in [avc_plan::PlanKind::Analysed] {
        let p = avc_plan::plan(&spec, &d, kind).expect("plan");
        let mut model = fixed_model::FixedModel::new(&p, &spec.io);
        let n = 1_000_000u64;
        let t = Instant::now();
        let mut acc = 0i64;
        for k in 0..n {
            let code = ((k as i64 * 7919) % 4001) - 2000;
            acc += model.step_codes(&[code], true).expect("step").dac[0];
        }
        let s = t.elapsed().as_secs_f64();
        println!("fixed-model step ({kind:?} plan): {:.0} samples/s ({n} samples in {s:.3} s, checksum {acc})", n as f64 / s);
    }
}
