//! List scheduling of the datapath onto shared pipelined multipliers, and left-edge register allocation.
//!
//! Timing model (cycles count enabled clocks after the strobe; the strobe edge latches the
//! sample inputs and the computation runs in steps 0, 1, ...):
//! * an operation started in step `s` reads its operands during step `s` (a product in pieces
//!   during steps `s ..= s + pieces - 1`, one piece per step);
//! * a product is ready (readable) in step `s + L` (L = multiplier latency: operand registers,
//!   product pipeline registers, the last stage writing the datapath register); every other
//!   operation is one registered fabric stage, ready in step `s + 1`;
//! * inputs (state and latched sample inputs) and constants are readable in every step;
//! * each multiplier accepts one product per step (fully pipelined);
//! * the results commit to the controller state at the end of step `length`, the step in which
//!   the last result is ready: all reads of the old state happen before that edge.
//!
//! A value occupies its register during steps `[ready, last_use]`, `last_use` being the latest
//! step a consumer starts in (or `length` for a committed result). Two values share a register
//! when these intervals are disjoint (left-edge allocation).

use crate::error::{HdlError, Result};
use crate::ir::{Graph, Op, Sink, Source, ValueId};
use serde::Serialize;

/// A multiplier and the products bound to it, each term oriented by [`oriented_terms`].
#[derive(Debug, Clone, Serialize)]
pub struct MultiplierUnit {
    pub a_width: u32,
    pub b_width: u32,
    /// (product node, operand on A, operand on B), in start order.
    pub products: Vec<(ValueId, ValueId, ValueId)>,
}

impl MultiplierUnit {
    pub fn product_width(&self) -> u32 {
        self.a_width + self.b_width
    }
}

/// A datapath register and the values it holds, in time order.
#[derive(Debug, Clone, Serialize)]
pub struct Register {
    pub width: u32,
    pub values: Vec<ValueId>,
}

/// How products longer than the hardware multiplier's ports are made.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum MulTiming {
    /// One product per step into a pipelined multiplier as wide as its operands (synthesis
    /// splits a wide one over several DSP slices, in space).
    Pipelined { latency: u32 },
    /// Each product in pieces that fit one `a_bits x b_bits` signed slice, one piece per step,
    /// accumulated exactly (split in time: one DSP slice per multiplier).
    Pieces { a_bits: u32, b_bits: u32 },
}

/// Steps from the start to the readable value of a one-piece product in the
/// [`MulTiming::Pieces`] pipeline: piece registers (DSP A/B, loaded from the operands' own
/// registers), product (DSP M/P), alignment, accumulation, the value's register.
pub const PIECES_LATENCY: u32 = 5;

pub use avc_plan::operand_pieces;

impl MulTiming {
    /// Steps a product of operand widths (wide, narrow) occupies its multiplier.
    pub fn occupancy(&self, wa: u32, wb: u32) -> u32 {
        match *self {
            MulTiming::Pipelined { .. } => 1,
            MulTiming::Pieces { a_bits, b_bits } => {
                operand_pieces(wa, a_bits) * operand_pieces(wb, b_bits)
            }
        }
    }
}

/// The terms of a product or a sum of products as (A operand, B operand, A width, B width):
/// signed widths, each term on the ports that take it in the fewest pieces (so a 28 x 25
/// term puts the 25-bit operand on a 25 x 18 slice's A port: 2 pieces, not 4); when both ways
/// take as many, in pieces a constant on port A (it reads its constants from one ROM column
/// there; of two constants the narrower), else the wider operand.
pub fn oriented_terms(
    g: &Graph,
    v: ValueId,
    timing: &MulTiming,
) -> Vec<(ValueId, ValueId, u32, u32)> {
    g.nodes[v]
        .op
        .terms()
        .into_iter()
        .map(|(a, b)| {
            let (wa, wb) = (g.nodes[a].ty.signed_width(), g.nodes[b].ty.signed_width());
            let (wide_first, narrow_first) = (
                timing.occupancy(wa.max(wb), wa.min(wb)),
                timing.occupancy(wa.min(wb), wa.max(wb)),
            );
            let constant = |v: ValueId| matches!(g.nodes[v].op, Op::Const(_));
            let pieces = matches!(timing, MulTiming::Pieces { .. });
            let a_first = match wide_first.cmp(&narrow_first) {
                std::cmp::Ordering::Equal if pieces && constant(a) != constant(b) => constant(a),
                // Two constants: the narrower on A, so the ROM column stays narrow.
                std::cmp::Ordering::Equal if pieces && constant(a) => wa <= wb,
                order => (wa >= wb) == (order != std::cmp::Ordering::Greater),
            };
            if a_first {
                (a, b, wa, wb)
            } else {
                (b, a, wb, wa)
            }
        })
        .collect()
}

/// Steps node `v` occupies its multiplier (0 for a node that is not a product).
fn occupancy_of(g: &Graph, v: ValueId, timing: &MulTiming) -> u32 {
    oriented_terms(g, v, timing)
        .iter()
        .map(|&(_, _, wa, wb)| timing.occupancy(wa, wb))
        .sum()
}

#[derive(Debug, Clone, Serialize)]
pub struct Schedule {
    pub timing: MulTiming,
    /// The pipelined latency, or [`PIECES_LATENCY`] for products in pieces.
    pub latency: u32,
    /// Steps each product occupies its multiplier (its piece count); 0 for other nodes.
    pub pieces: Vec<u32>,
    /// Step an operation starts in; None for inputs and constants.
    pub start: Vec<Option<u32>>,
    /// First step a value can be read in (0 for inputs and constants).
    pub ready: Vec<u32>,
    /// The multiplier a product runs on.
    pub unit: Vec<Option<usize>>,
    /// Step in which every result is ready; the commit happens at its end.
    pub length: u32,
    /// Longest latency path: no schedule is shorter.
    pub critical_path: u32,
    /// ceil(products / multipliers): steps the multipliers need to issue every product.
    pub multiplier_bound: u32,
    pub multipliers: Vec<MultiplierUnit>,
    pub registers: Vec<Register>,
    pub register_of: Vec<Option<usize>>,
    /// Values written straight into their sink's state register (it is free once the old
    /// state's last read is over): no datapath register, no copy at the commit.
    pub in_state: Vec<Option<Sink>>,
    /// Steps `[ready, last_use]` a computed value lives in its register.
    pub lifetime: Vec<Option<(u32, u32)>>,
}

impl Schedule {
    /// Clocks `busy` is high per sample: steps 0..=length.
    pub fn clocks_per_sample(&self) -> u64 {
        self.length as u64 + 1
    }

    /// Shortest strobe period that is never ignored: the busy clocks plus the strobe's own clock.
    pub fn min_sample_period(&self) -> u64 {
        self.length as u64 + 2
    }

    pub fn register_bits(&self) -> u64 {
        self.registers.iter().map(|r| r.width as u64).sum()
    }
}

/// The last step consumer `c` (started in `start`) reads its operands in: a product in pieces
/// loads its `j`-th piece straight from the operands' registers in step `start + j` (no operand
/// latch), so it reads them until `start + pieces - 1`; any other operation (a pipelined
/// product too: its operand register latches) reads them in its start step.
fn last_read(g: &Graph, c: ValueId, start: u32, pieces: &[u32], timing: &MulTiming) -> u32 {
    match (timing, &g.nodes[c].op) {
        (MulTiming::Pieces { .. }, Op::Mul(..) | Op::MulSum(_)) => start + pieces[c].max(1) - 1,
        _ => start,
    }
}

/// The last step any operation reads the state `source` in (None: it is not read).
fn last_read_of_state(
    g: &Graph,
    consumers: &[Vec<ValueId>],
    source: Source,
    start: &[Option<u32>],
    pieces: &[u32],
    timing: &MulTiming,
) -> Option<u32> {
    (0..g.nodes.len())
        .filter(|&x| g.nodes[x].op == Op::Input(source))
        .flat_map(|x| consumers[x].iter())
        .filter_map(|&c| start[c].map(|st| last_read(g, c, st, pieces, timing)))
        .max()
}

fn latency_of(g: &Graph, v: ValueId, timing: &MulTiming) -> u32 {
    match g.nodes[v].op {
        Op::Input(_) | Op::Const(_) => 0,
        Op::Mul(..) | Op::MulSum(_) => match *timing {
            MulTiming::Pipelined { latency } => latency,
            MulTiming::Pieces { .. } => PIECES_LATENCY + occupancy_of(g, v, timing) - 1,
        },
        _ => 1,
    }
}

/// Longest latency path of the graph (the critical-path bound) with pipelined multipliers.
pub fn critical_path(g: &Graph, mul_latency: u32) -> u32 {
    critical_path_with(
        g,
        &MulTiming::Pipelined {
            latency: mul_latency,
        },
    )
}

/// Longest latency path of the graph for multipliers of `timing`.
pub fn critical_path_with(g: &Graph, timing: &MulTiming) -> u32 {
    let mut asap = vec![0u32; g.nodes.len()];
    for (v, node) in g.nodes.iter().enumerate() {
        let at = node
            .op
            .operands()
            .iter()
            .map(|&a| asap[a])
            .max()
            .unwrap_or(0);
        asap[v] = at + latency_of(g, v, timing);
    }
    g.sinks.iter().map(|&(_, v)| asap[v]).max().unwrap_or(0)
}

/// Schedules `g` on `multipliers` shared multipliers (None: one per product) of latency `mul_latency`.
pub fn schedule(g: &Graph, multipliers: Option<usize>, mul_latency: u32) -> Result<Schedule> {
    schedule_with(
        g,
        multipliers,
        MulTiming::Pipelined {
            latency: mul_latency,
        },
    )
}

/// Schedules `g` on `multipliers` shared multipliers (None: one per product) of `timing`:
/// list scheduling by priority, the values' lifetimes, the new states written in place, and
/// left-edge register allocation.
pub fn schedule_with(g: &Graph, multipliers: Option<usize>, timing: MulTiming) -> Result<Schedule> {
    check_timing(timing)?;
    let mul_latency = match timing {
        MulTiming::Pipelined { latency } => latency,
        MulTiming::Pieces { .. } => PIECES_LATENCY,
    };
    let count = g.nodes.len();
    let products = g.products();
    // More multipliers than products would sit idle: bounded before anything is sized by it
    // (`multipliers = 1000000000` is "all", not a 32 GB table).
    let k = multipliers.unwrap_or(products).min(products).max(1);
    let lat: Vec<u32> = (0..count).map(|v| latency_of(g, v, &timing)).collect();
    if matches!(timing, MulTiming::Pipelined { .. })
        && g.nodes.iter().any(|n| matches!(n.op, Op::MulSum(_)))
    {
        return Err(HdlError::Ir(
            "sums of products need multipliers that work in pieces".into(),
        ));
    }
    let pieces: Vec<u32> = (0..count).map(|v| occupancy_of(g, v, &timing)).collect();
    let consumers = g.consumers();
    let listed = list_schedule(g, k, &lat, &pieces, &consumers, &timing)?;
    let (start, ready) = (listed.start, listed.ready);
    let mut units = listed.units;
    units.retain(|u| !u.products.is_empty());
    let length = g.sinks.iter().map(|&(_, v)| ready[v]).max().unwrap_or(0);
    let reads = Reads {
        g,
        consumers: &consumers,
        pieces: &pieces,
        timing: &timing,
    };
    let lifetime = lifetimes(&reads, &start, &ready, length);
    let in_state = states_in_place(&reads, &start, &ready);
    let (registers, register_of) = allocate_registers(g, &lifetime, &in_state);
    let multiplier_bound = (pieces.iter().map(|&p| p as usize).sum::<usize>()).div_ceil(k) as u32;
    Ok(Schedule {
        timing,
        latency: mul_latency,
        pieces,
        start,
        ready,
        unit: listed.unit,
        length,
        critical_path: critical_path_with(g, &timing),
        multiplier_bound,
        multipliers: units,
        registers,
        register_of,
        in_state,
        lifetime,
    })
}

/// Refuses a multiplier timing no hardware has.
fn check_timing(timing: MulTiming) -> Result<()> {
    match timing {
        MulTiming::Pipelined { latency: 0 } => {
            return Err(HdlError::Hardware {
                field: "multiplier_latency".into(),
                reason: "must be at least 1 (a product needs its operand register)".into(),
            });
        }
        MulTiming::Pieces { a_bits, b_bits } if a_bits < 2 || b_bits < 2 => {
            return Err(HdlError::Hardware {
                field: "multiplier_a_bits".into(),
                reason: "the multiplier ports must be at least 2 bits wide".into(),
            });
        }
        _ => {}
    }
    Ok(())
}

/// What list scheduling decides: per value its start step, ready step and multiplier; the
/// multipliers' products.
struct Listed {
    start: Vec<Option<u32>>,
    ready: Vec<u32>,
    unit: Vec<Option<usize>>,
    units: Vec<MultiplierUnit>,
}

/// List scheduling: each step starts every operation whose operands are ready, in priority
/// order, as long as a multiplier is free for the products.
fn list_schedule(
    g: &Graph,
    k: usize,
    lat: &[u32],
    pieces: &[u32],
    consumers: &[Vec<ValueId>],
    timing: &MulTiming,
) -> Result<Listed> {
    let count = g.nodes.len();
    // First step each multiplier can start a product in.
    let mut free_at = vec![0u32; k];
    // Priority: longest latency path from the start of the operation to a sink.
    let mut priority = vec![0u32; count];
    for v in (0..count).rev() {
        let tail = consumers[v].iter().map(|&c| priority[c]).max().unwrap_or(0);
        priority[v] = lat[v] + tail;
    }

    let mut start: Vec<Option<u32>> = vec![None; count];
    let mut ready = vec![0u32; count];
    let mut unit: Vec<Option<usize>> = vec![None; count];
    let mut done = vec![false; count];
    let mut remaining = 0usize;
    for (v, node) in g.nodes.iter().enumerate() {
        if node.op.is_free() {
            done[v] = true;
        } else {
            remaining += 1;
        }
    }
    let mut units: Vec<MultiplierUnit> = (0..k)
        .map(|_| MultiplierUnit {
            a_width: 0,
            b_width: 0,
            products: Vec::new(),
        })
        .collect();
    let mut step = 0u32;
    while remaining > 0 {
        let mut candidates: Vec<ValueId> = (0..count)
            .filter(|&v| {
                !done[v]
                    && g.nodes[v]
                        .op
                        .operands()
                        .iter()
                        .all(|&a| done[a] && ready[a] <= step)
            })
            .collect();
        // With one multiplier it is busy whatever the order, so the order decides storage more
        // than length: first the operations that are the last reader of the most operand bits
        // (a datapath value's register is free after it, an old state's register can take the
        // new state in place), the critical path breaking ties. With more multipliers the
        // critical path leads, as the length then depends on it.
        let frees = |v: ValueId| -> u32 {
            if k > 1 {
                return 0;
            }
            g.nodes[v]
                .op
                .operands()
                .iter()
                .filter(|&&a| !matches!(g.nodes[a].op, Op::Const(_)))
                .filter(|&&a| consumers[a].iter().all(|&c| c == v || done[c]))
                .map(|&a| g.nodes[a].ty.width)
                .sum()
        };
        candidates.sort_by_key(|&v| {
            (
                std::cmp::Reverse(frees(v)),
                std::cmp::Reverse(priority[v]),
                v,
            )
        });
        for v in candidates {
            if g.nodes[v].op.is_mul() {
                let Some(used) = (0..k).find(|&u| free_at[u] <= step) else {
                    continue;
                };
                free_at[used] = step + pieces[v];
                let u = &mut units[used];
                for (a, b, wa, wb) in oriented_terms(g, v, timing) {
                    u.a_width = u.a_width.max(wa);
                    u.b_width = u.b_width.max(wb);
                    u.products.push((v, a, b));
                }
                unit[v] = Some(used);
            }
            start[v] = Some(step);
            ready[v] = step + lat[v];
            done[v] = true;
            remaining -= 1;
        }
        step += 1;
        if step > 1_000_000 {
            return Err(HdlError::Ir("the scheduler made no progress".into()));
        }
    }
    Ok(Listed {
        start,
        ready,
        unit,
        units,
    })
}

/// What tells when a value is read last: the graph, its readers, the multipliers' occupancy.
#[derive(Clone, Copy)]
struct Reads<'a> {
    g: &'a Graph,
    consumers: &'a [Vec<ValueId>],
    pieces: &'a [u32],
    timing: &'a MulTiming,
}

/// Each computed value's lifetime: from its ready step to its last read (a sink's: the end).
fn lifetimes(
    reads: &Reads,
    start: &[Option<u32>],
    ready: &[u32],
    length: u32,
) -> Vec<Option<(u32, u32)>> {
    let (g, consumers) = (reads.g, reads.consumers);
    let count = g.nodes.len();
    let is_sink: Vec<bool> = {
        let mut s = vec![false; count];
        for &(_, v) in &g.sinks {
            s[v] = true;
        }
        s
    };
    let mut lifetime: Vec<Option<(u32, u32)>> = vec![None; count];
    for v in 0..count {
        if start[v].is_some() {
            let mut last = consumers[v]
                .iter()
                .filter_map(|&c| start[c].map(|st| last_read(g, c, st, reads.pieces, reads.timing)))
                .max()
                .unwrap_or(ready[v]);
            if is_sink[v] {
                last = length;
            }
            lifetime[v] = Some((ready[v], last.max(ready[v])));
        }
    }
    lifetime
}

/// A new state value goes into its state register when the old state's reads are over by
/// the step it is written in (it is visible from the step it is ready in).
fn states_in_place(reads: &Reads, start: &[Option<u32>], ready: &[u32]) -> Vec<Option<Sink>> {
    let g = reads.g;
    let count = g.nodes.len();
    let mut in_state: Vec<Option<Sink>> = vec![None; count];
    for &(sink, v) in &g.sinks {
        let Some(source) = sink.replaces() else {
            continue;
        };
        if start[v].is_none() || in_state[v].is_some() {
            continue;
        }
        let old_reads = last_read_of_state(
            g,
            reads.consumers,
            source,
            start,
            reads.pieces,
            reads.timing,
        );
        if old_reads.is_none_or(|r| r < ready[v]) {
            in_state[v] = Some(sink);
        }
    }
    in_state
}

/// Left-edge register allocation: values by birth; reuse the free register of the closest
/// width not smaller, else widen the widest free one, else open a register. Returns the
/// registers and each value's register.
fn allocate_registers(
    g: &Graph,
    lifetime: &[Option<(u32, u32)>],
    in_state: &[Option<Sink>],
) -> (Vec<Register>, Vec<Option<usize>>) {
    let count = g.nodes.len();
    let mut order: Vec<ValueId> = (0..count)
        .filter(|&v| lifetime[v].is_some() && in_state[v].is_none())
        .collect();
    order.sort_by_key(|&v| (lifetime[v].map(|l| l.0), v));
    let mut registers: Vec<Register> = Vec::new();
    let mut free_from: Vec<u32> = Vec::new();
    let mut register_of: Vec<Option<usize>> = vec![None; count];
    for v in order {
        let (born, dies) = lifetime[v].expect("computed value");
        let w = g.nodes[v].ty.width;
        let free: Vec<usize> = (0..registers.len())
            .filter(|&r| free_from[r] <= born)
            .collect();
        let fitting = free
            .iter()
            .copied()
            .filter(|&r| registers[r].width >= w)
            .min_by_key(|&r| (registers[r].width, r));
        let widest = free
            .iter()
            .copied()
            .max_by_key(|&r| (registers[r].width, std::cmp::Reverse(r)));
        let r = match (fitting, widest) {
            (Some(r), _) | (None, Some(r)) => r,
            (None, None) => {
                registers.push(Register {
                    width: 0,
                    values: Vec::new(),
                });
                free_from.push(0);
                registers.len() - 1
            }
        };
        registers[r].width = registers[r].width.max(w);
        registers[r].values.push(v);
        free_from[r] = dies + 1;
        register_of[v] = Some(r);
    }
    (registers, register_of)
}

/// Checks a schedule against its graph: dependencies, multiplier use, register lifetimes.
pub fn check(g: &Graph, s: &Schedule) -> Result<()> {
    let err = |m: String| Err(HdlError::Ir(m));
    let consumers = g.consumers();
    for (v, node) in g.nodes.iter().enumerate() {
        let Some(st) = s.start[v] else {
            if !node.op.is_free() {
                return err(format!("`{}` is not scheduled", node.name));
            }
            continue;
        };
        for a in node.op.operands() {
            if s.ready[a] > st {
                return err(format!(
                    "`{}` starts in step {st} before `{}` is ready",
                    node.name, g.nodes[a].name
                ));
            }
        }
        let (born, dies) = s.lifetime[v]
            .ok_or_else(|| HdlError::Ir(format!("`{}` has no lifetime", node.name)))?;
        let last_use = consumers[v]
            .iter()
            .filter_map(|&c| s.start[c].map(|st| last_read(g, c, st, &s.pieces, &s.timing)))
            .max()
            .unwrap_or(born);
        let want = if g.sinks.iter().any(|&(_, x)| x == v) {
            s.length
        } else {
            last_use.max(born)
        };
        if born != s.ready[v] || dies != want {
            return err(format!(
                "`{}` lives [{born}, {dies}], expected [{}, {want}]",
                node.name, s.ready[v]
            ));
        }
        match (s.register_of[v], s.in_state[v]) {
            (None, None) => return err(format!("`{}` has no register", node.name)),
            (Some(_), Some(_)) => {
                return err(format!("`{}` has a register and a state home", node.name))
            }
            (None, Some(sink)) => {
                // Its state register must be free: every read of the old state is over.
                let source = sink.replaces().expect("an in-place sink replaces a source");
                let old_reads =
                    last_read_of_state(g, &consumers, source, &s.start, &s.pieces, &s.timing);
                if old_reads.is_some_and(|r| r >= s.ready[v]) {
                    return err(format!(
                        "`{}` overwrites its state while the old state is still read",
                        node.name
                    ));
                }
            }
            (Some(_), None) => {}
        }
    }
    for (r, reg) in s.registers.iter().enumerate() {
        let mut spans: Vec<(u32, u32)> = reg
            .values
            .iter()
            .map(|&v| s.lifetime[v].expect("allocated"))
            .collect();
        spans.sort();
        if spans.windows(2).any(|w| w[1].0 <= w[0].1) {
            return err(format!("register {r} holds two values at once"));
        }
        if reg
            .values
            .iter()
            .any(|&v| g.nodes[v].ty.width > reg.width || s.register_of[v] != Some(r))
        {
            return err(format!("register {r} is inconsistent"));
        }
    }
    for (u, unit) in s.multipliers.iter().enumerate() {
        let mut nodes: Vec<ValueId> = unit.products.iter().map(|&(v, _, _)| v).collect();
        nodes.dedup();
        let mut spans: Vec<(u32, u32)> = nodes
            .iter()
            .map(|&v| {
                let st = s.start[v].expect("scheduled");
                (st, st + s.pieces[v].max(1) - 1)
            })
            .collect();
        spans.sort();
        if spans.windows(2).any(|w| w[1].0 <= w[0].1) {
            return err(format!("multiplier {u} runs two products in one step"));
        }
        for &(v, a, b) in &unit.products {
            let terms = g.nodes[v].op.terms();
            if !terms.contains(&(a, b)) && !terms.contains(&(b, a)) {
                return err(format!(
                    "multiplier {u} binds `{}` to the wrong operands",
                    g.nodes[v].name
                ));
            }
            if g.nodes[a].ty.signed_width() > unit.a_width
                || g.nodes[b].ty.signed_width() > unit.b_width
            {
                return err(format!(
                    "multiplier {u} is too narrow for `{}`",
                    g.nodes[v].name
                ));
            }
        }
    }
    Ok(())
}
