//! Coefficient images for the bank's host port: the family's members, and random designs that the built formats accept (not only members), so words every member shares (`rho`, `f_limit`) change too.

use avc_design::Spec;
use avc_plan::Plan;
use fixed_model::bank;

/// One coefficient set as the host writes it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CoefficientImage {
    /// What it is (a member's frequency, or the random spec's parameters).
    pub label: String,
    pub raws: Vec<i64>,
    pub image: Vec<u32>,
}

fn splitmix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The image of a plan in the layout of the hardware `hw`.
pub fn image_of(hw: &Plan, p: &Plan, label: String) -> CoefficientImage {
    let layout = bank::layout(hw);
    let raws = bank::raw_words(p);
    CoefficientImage {
        label,
        image: bank::image(&layout, &raws),
        raws,
    }
}

/// Up to `want` images of random variations of `spec` (disturbance frequencies, the decay rate
/// gamma, the f limit) that the hardware `hw` accepts: each is designed and proven in the
/// hardware's formats exactly as `avc-hdl coefficients` does (at most `4 * want` tries).
pub fn random_accepted(spec: &Spec, hw: &Plan, seed: u64, want: usize) -> Vec<CoefficientImage> {
    let mut out = Vec::new();
    let mut rng = splitmix(seed ^ 0x1A6E);
    let mut unit = || {
        rng = splitmix(rng);
        (rng >> 11) as f64 / (1u64 << 53) as f64
    };
    for _ in 0..4 * want {
        if out.len() == want {
            break;
        }
        let mut s = spec.clone();
        s.family = None;
        for f in &mut s.disturbance.frequencies_hz {
            *f *= 0.6 + 0.8 * unit();
        }
        s.law.gamma *= 0.5 + 1.5 * unit();
        for l in &mut s.law.f_limit {
            *l *= 0.5 + 0.5 * unit();
        }
        let Ok(d) = avc_design::design(&s) else {
            continue;
        };
        let Ok(p) = avc_plan::plan_in_formats(&s, &d, hw) else {
            continue;
        };
        let label = format!(
            "random: {:?} Hz, gamma {:.5}, f_limit {:?}",
            s.disturbance
                .frequencies_hz
                .iter()
                .map(|f| format!("{f:.3}"))
                .collect::<Vec<_>>(),
            s.law.gamma,
            s.law.f_limit
        );
        let img = image_of(hw, &p, label);
        if img.raws != bank::raw_words(hw) {
            out.push(img);
        }
    }
    out
}

/// The clock-level run's images: the family's members with a random accepted set before every
/// second one (random sets come early and often: their words differ where every member's are
/// the same).
pub fn interleave(members: Vec<Vec<u32>>, random: &[CoefficientImage]) -> Vec<Vec<u32>> {
    let mut images = Vec::new();
    for (k, m) in members.into_iter().enumerate() {
        if k % 2 == 0 && !random.is_empty() {
            images.push(random[(k / 2) % random.len()].image.clone());
        }
        images.push(m);
    }
    images
}
