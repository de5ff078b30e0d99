//! The fast-observer plants: refused with the continuous observer (naming the loop radius, the discrete observer's stable radius and the weights), planned with the discrete one.

use avc_design::spec::ObserverKind;
use avc_design::{design, Spec};
use avc_plan::{plan, PlanKind};

fn example(name: &str) -> Spec {
    let path = format!("{}/../examples/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    Spec::from_toml(&std::fs::read_to_string(path).expect("example")).expect("spec")
}

#[test]
fn fast_observer_plants_plan_with_the_discrete_observer_only() {
    for (name, continuous_radius, discrete_radius) in [
        ("fast-observer-4state", "1.126224", "0.992734"),
        ("fast-observer-6state", "1.200475", "0.997426"),
    ] {
        let spec = example(name);
        assert_eq!(spec.design.observer, ObserverKind::Discrete, "{name}");
        let d = design(&spec).expect("design");
        let p = plan(&spec, &d, PlanKind::Analysed).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(!p.coefficients().is_empty());
        let [a, b] = d.sampled_closed_loop_radii();
        assert_eq!(format!("{:.6}", a.max(b)), discrete_radius, "{name}");

        let mut continuous = spec.clone();
        continuous.design.observer = ObserverKind::Continuous;
        let d = design(&continuous).expect("the continuous design itself succeeds");
        let e = plan(&continuous, &d, PlanKind::Analysed)
            .err()
            .unwrap_or_else(|| panic!("{name}: continuous observer planned"))
            .to_string();
        for part in [
            format!("spectral radius {continuous_radius} >= 1"),
            format!("design.observer = \"discrete\" (the observer designed on the sampled plant, the same weights) gives a stable sampled loop: spectral radius {discrete_radius}"),
            "lower design.observer_process_noise (its last 4 entries, the disturbance states': now [1e-2, 1e-2, 1e-2, 1e-2]) or raise design.observer_measurement_noise (now [1e-4])".to_string(),
        ] {
            assert!(e.contains(&part), "{name}: {part:?} not in {e}");
        }
    }
}
