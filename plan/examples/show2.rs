//! Development aid: closed-loop eigenvalues of a spec's ideal design.
fn main() {
    let path = std::env::args().nth(1).unwrap();
    let spec = avc_design::Spec::from_toml(&std::fs::read_to_string(path).unwrap()).unwrap();
    let d = avc_design::design(&spec).unwrap();
    for (n, e) in d.closed_loop_eigenvalues() {
        println!(
            "{n}: {:?}",
            e.iter().map(|z| (z.re, z.im)).collect::<Vec<_>>()
        );
    }
    println!("A eig {:?}", avc_design::linalg::eigenvalues(&d.plant.A));
}
