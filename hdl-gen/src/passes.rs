//! Passes over the datapath IR that keep its meaning: dead-node pruning, fusing adder trees of products into sums of products, and their narrowing into the accumulator.

use crate::ir::{Graph, Node, Op, ValueId};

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
        // Only a narrowing (fewer fraction bits), from the sum's own fraction count. The
        // narrowed word is a slice of the exact sum plus the half, for a signed or an unsigned
        // word alike (the range proof keeps it inside its type).
        if private && nodes[v].ty.frac < nodes[s].ty.frac {
            nodes[v].op = Op::MulSum(terms);
        }
    }
    prune(Graph {
        nodes,
        sinks: g.sinks,
    })
}
