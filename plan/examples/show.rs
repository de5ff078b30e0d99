//! Prints the default plan (development aid).
fn main() {
    let spec = avc_design::Spec::default_spec();
    let d = avc_design::design(&spec).unwrap();
    for kind in [avc_plan::PlanKind::Analysed, avc_plan::PlanKind::Uniform] {
        let p = avc_plan::plan(&spec, &d, kind).unwrap();
        for (name, s) in p.signals() {
            println!(
                "{name:14} {} bound {:.4e} err {:.3e}",
                s.format, s.bound, s.error
            );
        }
        println!(
            "bound {} notes {:?}\n{:?}",
            p.output_error_bound, p.notes, p.coefficient_report
        );
        for row in &p.ao {
            for c in row {
                print!("{} {} | ", c.format, c.raw);
            }
            println!();
        }
    }
}
