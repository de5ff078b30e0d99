//! Output names that must not collide: one spec's files over another's, two variants with one module name.

use crate::error::{Context, Result};
use crate::flow::Flow;
use std::path::Path;

/// Refuses to write over the output of a different spec that legalises to the same module name
/// (`Beam` and `beam` both make `beam_k1`): the manifest in `out` names the spec it came from.
pub fn refuse_overwriting_another_spec(out: &Path, flow: &Flow) -> Result<()> {
    let module = &flow.generated.summary.module;
    let manifest = out.join(format!("{module}.json"));
    let Ok(meta) = std::fs::symlink_metadata(&manifest) else {
        return Ok(());
    };
    if !meta.is_file() {
        crate::bail!(
            "{} exists and is not a regular file: refusing to write over it",
            manifest.display()
        );
    }
    let text = std::fs::read_to_string(&manifest)
        .with_context(|| format!("cannot read {}", manifest.display()))?;
    let earlier = serde_json::from_str::<serde_json::Value>(&text)
        .ok()
        .and_then(|v| v.get("plan").and_then(|p| p.as_str()).map(str::to_string));
    let ours = &flow.plan.name;
    match earlier {
        Some(name) if &name == ours => Ok(()),
        Some(name) => crate::bail!(
            "{} holds the output of spec `{name}`; spec `{ours}` makes the same module name `{module}` and would overwrite it: rename one of the specs (`name`) or use another --out",
            manifest.display()
        ),
        None => crate::bail!(
            "{} exists but is not a manifest this tool wrote: refusing to overwrite it; use another --out",
            manifest.display()
        ),
    }
}

/// Refuses two variants with one module name: their files would overwrite each other in one
/// LabVIEW project (and NI refuses two IP with one entity name).
pub fn refuse_duplicate_modules(modules: &[(String, String)]) -> Result<()> {
    for (k, (folder, module)) in modules.iter().enumerate() {
        if let Some((other, _)) = modules[..k].iter().find(|(_, m)| m == module) {
            crate::bail!(
                "generated/{other} and generated/{folder} both make module `{module}`: their files and LabVIEW entities would collide; rename one spec (`name`)"
            );
        }
    }
    Ok(())
}
