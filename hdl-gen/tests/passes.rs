//! Golden text of the IR per pass (built from the plan, then pruned), as calyx keeps golden files per pass.

mod common;

#[test]
fn ir_before_and_after_pruning() {
    // A plan whose observer ignores the applied input (every Bo_u word zero): the u_applied
    // input feeds nothing, so pruning removes it.
    let mut plan = common::plan_m1();
    for row in plan.bo_u.iter_mut() {
        for c in row.iter_mut() {
            c.raw = 0;
        }
    }
    let (_, before, _) = hdl_gen::lower_plan::build_unpruned(&plan, false).expect("builds");
    let (_, after, _) = hdl_gen::lower_plan::build(&plan, false).expect("builds");
    assert!(before.nodes.iter().any(|n| n.name == "u_applied0"));
    assert!(!after.nodes.iter().any(|n| n.name == "u_applied0"));
    // Also unread: the DAC clamp's "active" flag (no port shows it).
    let removed: Vec<&str> = before
        .nodes
        .iter()
        .filter(|n| !after.nodes.iter().any(|m| m.name == n.name))
        .map(|n| n.name.as_str())
        .collect();
    assert_eq!(removed, ["u_applied0", "dac0_pending_active"]);
    assert_eq!(after.nodes.len() + 2, before.nodes.len());
    // Pruning keeps every sink's value and the order of what it keeps.
    assert_eq!(after.sinks.len(), before.sinks.len());
    insta::assert_snapshot!("small_m1_no_bo_u_ir_built", before.to_text());
    insta::assert_snapshot!("small_m1_no_bo_u_ir_pruned", after.to_text());
}
