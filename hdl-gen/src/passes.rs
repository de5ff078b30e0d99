//! Passes over the datapath IR that keep its meaning: dead-node pruning, fusing adder trees of products into sums of products, sums and differences onto the multiplier, and their narrowing into the accumulator.

use crate::ir::{Graph, Node, Op, Ty, ValueId};

/// The passes a multiplier that makes products in pieces gets, in order: adder trees of products
/// into sums, the law's sums and differences onto the multiplier, narrowings into the accumulator.
pub fn for_pieces(g: Graph) -> Graph {
    fuse_narrowing(sums_on_multiplier(fuse_products(g)))
}

/// Drops nodes no sink depends on (e.g. an unused constant), keeping the order.
pub fn prune(g: Graph) -> Graph {
    let mut live = vec![false; g.nodes.len()];
    for &(_, v) in &g.sinks {
        live[v] = true;
    }
    for v in (0..g.nodes.len()).rev() {
        if live[v] {
            for a in g.nodes[v].op.operands() {
                live[a] = true;
            }
        }
    }
    let mut new_id = vec![usize::MAX; g.nodes.len()];
    let mut nodes = Vec::new();
    for (v, node) in g.nodes.into_iter().enumerate() {
        if live[v] {
            new_id[v] = nodes.len();
            let op = node.op.map_operands(&|a| new_id[a]);
            nodes.push(Node {
                name: node.name,
                op,
                ty: node.ty,
            });
        }
    }
    let sinks = g.sinks.into_iter().map(|(s, v)| (s, new_id[v])).collect();
    Graph { nodes, sinks }
}

/// Replaces every adder tree whose leaves are products (each inner value read only by its
/// parent) by one sum of products at its root, then prunes the inner nodes. Exact: the sum of
/// the aligned exact products is the tree's value, whatever the order.
pub fn fuse_products(g: Graph) -> Graph {
    let consumers = g.consumers();
    let mut is_sink = vec![false; g.nodes.len()];
    for &(_, v) in &g.sinks {
        is_sink[v] = true;
    }
    let private = |v: ValueId| consumers[v].len() == 1 && !is_sink[v];
    // The product terms of the tree rooted at each Add (None: not a tree of products).
    let mut leaves: Vec<Option<Vec<(ValueId, ValueId)>>> = vec![None; g.nodes.len()];
    for (v, node) in g.nodes.iter().enumerate() {
        if let Op::Add(x, y) = node.op {
            let part = |w: ValueId| -> Option<Vec<(ValueId, ValueId)>> {
                if !private(w) {
                    return None;
                }
                match g.nodes[w].op {
                    Op::Mul(a, b) => Some(vec![(a, b)]),
                    Op::Add(..) => leaves[w].clone(),
                    _ => None,
                }
            };
            if let (Some(mut l), Some(r)) = (part(x), part(y)) {
                l.extend(r);
                leaves[v] = Some(l);
            }
        }
    }
    let mut nodes = g.nodes;
    for v in 0..nodes.len() {
        let Some(terms) = leaves[v].take() else {
            continue;
        };
        // Only the root of a fused tree: its parent is not itself a fusable Add over it.
        let absorbed = consumers[v].iter().any(|&c| {
            private(v)
                && matches!(nodes[c].op, Op::Add(..))
                && leaves.get(c).is_some_and(|l| l.is_some())
        });
        if !absorbed {
            nodes[v].op = Op::MulSum(terms);
        }
    }
    prune(Graph {
        nodes,
        sinks: g.sinks,
    })
}

/// Turns each sum or difference `x +- y` that is read only by a Narrow, and is not of two
/// constants, into the sum of products `x * 1 +- y * 1` (a zero constant term left out when
/// the other keeps the fraction count), so the following [`fuse_narrowing`] makes the addition
/// and its rounding in the accumulator rather than in fabric adders: the law's
/// `w = narrow(zhat - phi psi_xi)`, `one_minus_phi1`, `-f_lim` and `u = narrow(h_term + fsat)`.
/// Exact: the sum of the aligned exact products is the sum, at the same fraction count and
/// type. The constants `1` and `-1` are two-bit words with no fraction bits, put first.
pub fn sums_on_multiplier(g: Graph) -> Graph {
    let consumers = g.consumers();
    let mut is_sink = vec![false; g.nodes.len()];
    for &(_, v) in &g.sinks {
        is_sink[v] = true;
    }
    let is_const = |v: ValueId| matches!(g.nodes[v].op, Op::Const(_));
    // The (operand, negated) terms a node becomes, or None.
    let terms_of = |v: ValueId| -> Option<Vec<(ValueId, bool)>> {
        let (x, y, negated) = match g.nodes[v].op {
            Op::Add(x, y) => (x, y, false),
            Op::Sub(x, y) => (x, y, true),
            _ => return None,
        };
        let narrowed = consumers[v].len() == 1
            && matches!(g.nodes[consumers[v][0]].op, Op::Narrow(_))
            && !is_sink[v];
        if !narrowed || (is_const(x) && is_const(y)) {
            return None;
        }
        let mut terms = vec![(x, false), (y, negated)];
        let frac = g.nodes[v].ty.frac;
        let zero = terms
            .iter()
            .position(|&(z, _)| g.nodes[z].op == Op::Const(0));
        if let Some(k) = zero {
            if g.nodes[terms[1 - k].0].ty.frac == frac {
                terms.remove(k);
            }
        }
        Some(terms)
    };
    let moved: Vec<Option<Vec<(ValueId, bool)>>> = (0..g.nodes.len()).map(terms_of).collect();
    if moved.iter().all(Option::is_none) {
        return g;
    }
    let unit = Ty::signed(2, 0);
    let (plus, minus) = (0, 1);
    let mut nodes = vec![
        Node {
            name: "c_plus_one".into(),
            op: Op::Const(1),
            ty: unit,
        },
        Node {
            name: "c_minus_one".into(),
            op: Op::Const(-1),
            ty: unit,
        },
    ];
    for (node, terms) in g.nodes.iter().zip(moved) {
        let op = match terms {
            Some(terms) => Op::MulSum(
                terms
                    .into_iter()
                    .map(|(z, negated)| (z + 2, if negated { minus } else { plus }))
                    .collect(),
            ),
            None => node.op.map_operands(&|a| a + 2),
        };
        nodes.push(Node {
            name: node.name.clone(),
            op,
            ty: node.ty,
        });
    }
    let sinks = g.sinks.iter().map(|&(s, v)| (s, v + 2)).collect();
    prune(Graph { nodes, sinks })
}

/// Folds each Narrow of a sum of products or of a product (read only by that Narrow) into the sum: the
/// accumulator starts from the rounding half, so the narrowed word is a slice of it and neither
/// the wide sum's register nor the rounding adder is needed. Exact: the same round half up of
/// the same exact sum.
pub fn fuse_narrowing(g: Graph) -> Graph {
    let consumers = g.consumers();
    let mut is_sink = vec![false; g.nodes.len()];
    for &(_, v) in &g.sinks {
        is_sink[v] = true;
    }
    let mut nodes = g.nodes;
    for v in 0..nodes.len() {
        let Op::Narrow(s) = nodes[v].op else { continue };
        let terms = match nodes[s].op {
            Op::MulSum(ref terms) => terms.clone(),
            // A single exact product is a sum of one term.
            Op::Mul(a, b) if nodes[s].ty.frac == nodes[a].ty.frac + nodes[b].ty.frac => {
                vec![(a, b)]
            }
            _ => continue,
        };
        let private = consumers[s].len() == 1 && !is_sink[s];
        // Only a narrowing (no more fraction bits than the sum's own count). The narrowed word
        // is a slice of the exact sum plus the half (none when no fraction bit is dropped), for
        // a signed or an unsigned word alike (the range proof keeps it inside its type).
        if private && nodes[v].ty.frac <= nodes[s].ty.frac {
            nodes[v].op = Op::MulSum(terms);
        }
    }
    prune(Graph {
        nodes,
        sinks: g.sinks,
    })
}
