//! Scheduler properties: dependencies, one product per multiplier and step, exact register lifetimes, bounds.
mod common;

use avc_plan::Plan;
use hdl_gen::ir::{Graph, Op};
use hdl_gen::schedule::{self, Schedule};

fn graph(plan: &Plan) -> Graph {
    hdl_gen::lower_plan::build(plan, false).expect("builds").1
}

/// Checks every property from first principles (independently of `schedule::check`).
fn assert_valid(g: &Graph, s: &Schedule, k: usize) {
    schedule::check(g, s).expect("schedule::check");
    let consumers = g.consumers();
    let lat = |v: usize| match g.nodes[v].op {
        Op::Input(_) | Op::Const(_) => 0,
        Op::Mul(..) => s.latency,
        _ => 1,
    };
    for (v, node) in g.nodes.iter().enumerate() {
        match s.start[v] {
            None => assert!(node.op.is_free(), "{} unscheduled", node.name),
            Some(st) => {
                assert_eq!(s.ready[v], st + lat(v), "{}", node.name);
                for a in node.op.operands() {
                    assert!(
                        s.ready[a] <= st,
                        "{} starts before its operand {} is ready",
                        node.name,
                        g.nodes[a].name
                    );
                }
                assert!(
                    s.ready[v] <= s.length,
                    "{} is ready after the commit step",
                    node.name
                );
            }
        }
    }
    // One product per multiplier and step, at most k multipliers.
    assert!(s.multipliers.len() <= k);
    let mut busy = std::collections::BTreeSet::new();
    for (v, node) in g.nodes.iter().enumerate() {
        if node.op.is_mul() {
            let u = s.unit[v].expect("bound");
            assert!(
                busy.insert((u, s.start[v].unwrap())),
                "multiplier {u} used twice in step {}",
                s.start[v].unwrap()
            );
        }
    }
    // Exact lifetimes, and no two values in one register at once.
    for (v, node) in g.nodes.iter().enumerate() {
        if s.start[v].is_none() {
            continue;
        }
        let last = consumers[v].iter().map(|&c| s.start[c].unwrap()).max();
        let is_sink = g.sinks.iter().any(|&(_, x)| x == v);
        let want = if is_sink {
            s.length
        } else {
            last.expect("every value is used")
        };
        assert_eq!(s.lifetime[v], Some((s.ready[v], want)), "{}", node.name);
    }
    for (r, reg) in s.registers.iter().enumerate() {
        for (i, &a) in reg.values.iter().enumerate() {
            for &b in &reg.values[i + 1..] {
                let (la, lb) = (s.lifetime[a].unwrap(), s.lifetime[b].unwrap());
                assert!(
                    la.1 < lb.0 || lb.1 < la.0,
                    "register {r} holds {} and {} at once",
                    g.nodes[a].name,
                    g.nodes[b].name
                );
            }
            assert!(g.nodes[a].ty.width <= reg.width);
        }
        assert_eq!(
            reg.width,
            reg.values
                .iter()
                .map(|&v| g.nodes[v].ty.width)
                .max()
                .unwrap()
        );
    }
}

#[test]
fn schedules_are_valid_for_1_2_4_and_all_multipliers() {
    for plan in [common::plan_m1(), common::plan_m2()] {
        let g = graph(&plan);
        let p = g.products();
        for latency in [1, 3] {
            for k in [Some(1), Some(2), Some(4), None] {
                let s = schedule::schedule(&g, k, latency).unwrap();
                assert_valid(&g, &s, k.unwrap_or(p));
            }
        }
    }
}

#[test]
fn length_is_close_to_the_bounds() {
    for plan in [common::plan_m1(), common::plan_m2()] {
        let g = graph(&plan);
        let p = g.products() as u32;
        let mut lengths = Vec::new();
        for k in [Some(1u32), Some(2), Some(4), None] {
            let s = schedule::schedule(&g, k.map(|k| k as usize), 3).unwrap();
            let kk = k.unwrap_or(p);
            assert_eq!(s.multiplier_bound, p.div_ceil(kk));
            let bound = s.critical_path.max(s.multiplier_bound);
            assert!(s.length >= bound);
            // The last product still needs its latency and a narrowing, compare and mux after it;
            // each clamp (u's, then the DAC's) is three registered stages more (compares,
            // selects, the word), so the tail behind the last product is up to 14 steps.
            let slack = if k == Some(1) { s.latency + 14 } else { 14 };
            assert!(
                s.length <= bound + slack,
                "{}: {k:?} multipliers: length {} vs bounds {} / {}",
                plan.name,
                s.length,
                s.critical_path,
                s.multiplier_bound
            );
            lengths.push(s.length);
        }
        assert!(
            lengths.windows(2).all(|w| w[0] >= w[1]),
            "more multipliers never lengthen: {lengths:?}"
        );
        let all = schedule::schedule(&g, None, 3).unwrap();
        assert_eq!(
            all.length, all.critical_path,
            "one multiplier per product meets the critical path"
        );
    }
}

#[test]
fn register_sharing_saves_bits() {
    let g = graph(&common::plan_m1());
    let s = schedule::schedule(&g, Some(1), 3).unwrap();
    let unshared: u64 = (0..g.nodes.len())
        .filter(|&v| s.start[v].is_some())
        .map(|v| g.nodes[v].ty.width as u64)
        .sum();
    assert!(
        s.register_bits() * 3 < unshared,
        "shared {} bits vs {unshared} unshared",
        s.register_bits()
    );
}

#[test]
fn observer_state_is_committed_after_every_read() {
    // All reads of old state happen in steps <= length; the commit is at the end of `length`.
    let g = graph(&common::plan_m2());
    let s = schedule::schedule(&g, Some(2), 3).unwrap();
    for (v, node) in g.nodes.iter().enumerate() {
        if node
            .op
            .operands()
            .iter()
            .any(|&a| matches!(g.nodes[a].op, Op::Input(_)))
        {
            assert!(s.start[v].unwrap() <= s.length, "{}", node.name);
        }
    }
}

#[test]
fn too_long_schedule_says_how_many_multipliers_fit() {
    let plan = common::plan_m2();
    let g = graph(&plan);
    // Pipelined multipliers of latency 4 (common::hw gives "space" for a latency other than 3).
    let one = schedule::schedule(&g, Some(1), 4).unwrap();
    let two = schedule::schedule(&g, Some(2), 4).unwrap();
    let period = two.min_sample_period();
    assert!(one.min_sample_period() > period);
    let err = hdl_gen::generate(&plan, &common::hw(Some(1), 4), period).unwrap_err();
    let text = err.to_string();
    assert!(text.contains("2 multiplier(s) would fit"), "{text}");
    let err = hdl_gen::generate(&plan, &common::hw(None, 4), 5)
        .unwrap_err()
        .to_string();
    assert!(err.contains("even one multiplier per product"), "{err}");
    assert!(hdl_gen::generate(&plan, &common::hw(Some(2), 4), period).is_ok());
}
