//! `avc-hdl coefficients`: the coefficient image of a new design for hardware already built (`avc_flow::coefficients`), printed and written.

use anyhow::Result;
use avc_flow::coefficients::{csv, image, text};
use std::path::PathBuf;

/// The command: prints the image (text or JSON) and writes it to `out` (`.json` or `.csv`).
pub fn run(spec: PathBuf, manifest: PathBuf, out: Option<PathBuf>, json: bool) -> Result<()> {
    let kind = match &out {
        None => None,
        Some(o) => match o.extension().and_then(|e| e.to_str()) {
            Some("json") => Some("json"),
            Some("csv") => Some("csv"),
            _ => crate::usage!("--out {}: the file must end in .json or .csv", o.display()),
        },
    };
    let img = image(&spec, &manifest)?;
    if let (Some(o), Some(kind)) = (&out, kind) {
        let bytes = match kind {
            "json" => serde_json::to_string_pretty(&img)? + "\n",
            _ => csv(&img),
        };
        avc_safe_io::write_file_atomic(o, kind, bytes.as_bytes())?;
    }
    if json {
        outln!("{}", serde_json::to_string_pretty(&img)?);
    } else {
        out!("{}", text(&img));
    }
    Ok(())
}
