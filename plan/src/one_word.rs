//! The baseline a careful engineer writes by hand: one word length for every signal and coefficient, the smallest that still passes the range proof and the error budget.

use crate::analysis::{fracs_of, plan_in, plan_with};
use crate::format::Format;
use crate::fracs::Fracs;
use crate::realization::Coordinates;
use crate::{Plan, PlanError, PlanKind};
use avc_design::{Design, Spec};

/// The widest single word tried (raw words are i64; the model's products are i128).
const MAX_WORD: u32 = 62;

/// Integer bits (sign included) a signed word needs to hold |v| <= `max`.
fn integer_bits(max: f64) -> i32 {
    if max < 1.0 {
        1
    } else {
        max.log2().floor() as i32 + 2
    }
}

/// The smallest single signed format `<W, I>` such that, with every coefficient in it and every
/// signal at its fraction bits `W - I`, the plan's own proof passes (coefficients fit, observer
/// tolerance and stability, every proven bound inside the word, the output error budget). phi and
/// 1 - phi1, which live in [0, 1], keep the same fraction bits in an unsigned word of at most W
/// bits. Returns the plan (kind [`PlanKind::OneWord`]) with every signal word set to `<W, I>`.
pub fn one_word(spec: &Spec, design: &Design) -> Result<Plan, PlanError> {
    // The hand-written baseline keeps the design's coordinates, as the matrices come.
    let analysed = plan_in(spec, design, PlanKind::Analysed, Coordinates::Design)?;
    let largest_signal = analysed
        .signals()
        .iter()
        .map(|(_, s)| s.bound)
        .fold(0.0, f64::max);
    let largest_coef = analysed
        .coefficients()
        .iter()
        .map(|(_, c)| c.value.abs())
        .fold(0.0, f64::max);
    let i_min = integer_bits(largest_signal.max(largest_coef));
    let budget = spec.hardware.output_error_lsb;
    let mut last = None;
    for w in (i_min as u32 + 1)..=MAX_WORD {
        // More integer bits than the analysed bounds need only if the errors push a bound over.
        for i in i_min..(i_min + 3).min(w as i32) {
            let format = Format::signed(w, i);
            let mut template = analysed.clone();
            for c in template.coefficients_mut() {
                c.format = format;
            }
            template.coefficient_report.coefficient_bits = w;
            let f = w as i32 - i;
            let fracs = Fracs::uniform(
                analysed.xhat.len(),
                false,
                analysed.n,
                analysed.m,
                f,
                f.min(w as i32 - 1),
            );
            let mut p = match plan_with(spec, design, &template, fracs) {
                Ok(p) => p,
                Err(e) => {
                    last = Some(e);
                    continue;
                }
            };
            let fits = p.signals().iter().all(|(name, s)| {
                s.format.word_length <= w
                    && (name.starts_with("phi")
                        || name == "one_minus_phi1"
                        || s.bound <= format.max_value())
            });
            if !fits || p.output_error_bound > budget {
                continue;
            }
            for s in p.signals_mut() {
                if s.format.signed {
                    s.format = format;
                }
            }
            debug_assert!(fracs_of(&p).x.iter().all(|x| *x == f));
            p.kind = PlanKind::OneWord;
            p.notes.push(format!(
                "one word for every signal and coefficient: {format} (phi and 1 - phi1, in [0, 1], keep its {f} fraction bits unsigned); the smallest single format that passes the range proof and the {budget} LSB budget"
            ));
            return Ok(p);
        }
    }
    Err(last.unwrap_or_else(|| {
        PlanError::Unplannable(format!(
            "no single word of up to {MAX_WORD} bits passes the range proof and the error budget"
        ))
    }))
}
