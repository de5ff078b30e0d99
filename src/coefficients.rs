//! `avc-hdl coefficients`: the coefficient image of a new design for hardware already built, proven against that hardware's formats.

use crate::commands::load_spec;
use anyhow::{bail, Context, Result};
use avc_design::design as run_design;
use avc_plan::Plan;
use fixed_model::bank;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// One host write of the image.
#[derive(Debug, Clone, Serialize)]
pub struct ImageWord {
    pub address: u32,
    /// The 32-bit word written to coef_data.
    pub data: u32,
    /// The coefficient word it belongs to, and which 32-bit part (0 = low bits).
    pub name: String,
    pub part: u32,
    /// The coefficient's raw word and its value (the same on every part of a word).
    pub raw: i64,
    pub value: f64,
}

/// The whole image and what the hardware will show once it is committed.
#[derive(Debug, Clone, Serialize)]
pub struct Image {
    pub spec: String,
    pub hardware: String,
    pub coef_id: u32,
    pub design_id: u32,
    pub output_error_bound_lsb: f64,
    pub words: Vec<ImageWord>,
}

/// What a manifest records about the built hardware's bank.
struct Hardware {
    plan: Plan,
    design_id: u32,
    /// (word name, first address) as the manifest lists them.
    words: Vec<(String, u32)>,
}

/// The hardware plan and design_id a manifest records (refused when it has no bank).
fn hardware_of(path: &Path) -> Result<Hardware> {
    let text = crate::safe_io::read_manifest_file(path)?;
    let m: serde_json::Value = serde_json::from_str(&text)
        .with_context(|| format!("{}: not a manifest (invalid JSON)", path.display()))?;
    let Some(b) = m.get("bank") else {
        bail!(
            "{}: the hardware has no coefficient bank (built with hardware.coefficient_bank = \"constants\"): its coefficients are constants in the logic, so a new set needs a new bitstream; build it with a [family] or coefficient_bank = \"write_port\"",
            path.display()
        );
    };
    let plan: Plan = serde_json::from_value(b["hardware_plan"].clone()).with_context(|| {
        format!(
            "{}: bank.hardware_plan is not a plan this version reads",
            path.display()
        )
    })?;
    let design_id = b["design_id"]
        .as_u64()
        .and_then(|v| u32::try_from(v).ok())
        .with_context(|| format!("{}: bank.design_id is not a 32-bit number", path.display()))?;
    let words = b["words"]
        .as_array()
        .map(|ws| {
            ws.iter()
                .filter_map(|w| {
                    Some((
                        w["name"].as_str()?.to_string(),
                        w["address"].as_u64()? as u32,
                    ))
                })
                .collect()
        })
        .unwrap_or_default();
    Ok(Hardware {
        plan,
        design_id,
        words,
    })
}

/// Builds the image of `spec` for the hardware of `manifest`, or refuses with the reason.
pub fn image(spec_path: &Path, manifest: &Path) -> Result<Image> {
    let spec = load_spec(&Some(spec_path.to_path_buf()))?;
    let Hardware {
        plan: hw,
        design_id,
        words: recorded,
    } = hardware_of(manifest)?;
    let d = run_design(&spec).with_context(|| format!("cannot design {}", spec.name))?;
    let p = avc_plan::plan_in_formats(&spec, &d, &hw).with_context(|| {
        format!(
            "{} does not fit the hardware built from {} (the proof in its formats fails)",
            spec.name, hw.name
        )
    })?;
    let layout = bank::layout(&hw);
    // The manifest's own address map must be the one the model derives from the formats.
    let derived: Vec<(String, u32)> = layout.iter().map(|w| (w.name.clone(), w.address)).collect();
    if derived != recorded {
        bail!(
            "{}: the bank's address map differs from the one its plan implies; the manifest does not belong to this version",
            manifest.display()
        );
    }
    let raws = bank::raw_words(&p);
    let data = bank::image(&layout, &raws);
    let coefs = p.coefficients();
    let mut words = Vec::with_capacity(data.len());
    for (k, w) in layout.iter().enumerate() {
        for part in 0..w.parts {
            words.push(ImageWord {
                address: w.address + part,
                data: data[(w.address + part) as usize],
                name: w.name.clone(),
                part,
                raw: raws[k],
                value: coefs[k].1.value,
            });
        }
    }
    Ok(Image {
        spec: spec.name.clone(),
        hardware: hw.name.clone(),
        coef_id: bank::coef_id(&layout, &raws),
        design_id,
        output_error_bound_lsb: p.output_error_bound,
        words,
    })
}

/// The image as CSV: a header row, then `address,data,name,part,raw` (a LabVIEW host reads
/// columns 0 and 1 with Read Delimited Spreadsheet, skipping the first row).
pub fn csv(img: &Image) -> String {
    let mut s = String::from("address,data,name,part,raw\n");
    for w in &img.words {
        s.push_str(&format!(
            "{},{},{},{},{}\n",
            w.address, w.data, w.name, w.part, w.raw
        ));
    }
    s
}

pub fn text(img: &Image) -> String {
    let mut s = format!(
        "coefficient image of {} for the hardware {}: {} host words\n  after the commit the hardware shows coef_id = {:#010x} ({}); its design_id is {:#010x}\n  proven in the hardware's formats: output error bound {:.4} DAC LSB\n  address  data        raw           name\n",
        img.spec,
        img.hardware,
        img.words.len(),
        img.coef_id,
        img.coef_id,
        img.design_id,
        img.output_error_bound_lsb
    );
    for w in &img.words {
        s.push_str(&format!(
            "  {:>7}  0x{:08x}  {:>12}  {}{}\n",
            w.address,
            w.data,
            w.raw,
            w.name,
            if w.part > 0 {
                format!(" (part {})", w.part)
            } else {
                String::new()
            }
        ));
    }
    s
}

/// The command: prints the image (text or JSON) and writes it to `out` (`.json` or `.csv`).
pub fn run(spec: PathBuf, manifest: PathBuf, out: Option<PathBuf>, json: bool) -> Result<()> {
    let img = image(&spec, &manifest)?;
    if let Some(o) = &out {
        let (kind, bytes) = match o.extension().and_then(|e| e.to_str()) {
            Some("json") => ("json", serde_json::to_string_pretty(&img)? + "\n"),
            Some("csv") => ("csv", csv(&img)),
            _ => bail!("--out {}: the file must end in .json or .csv", o.display()),
        };
        crate::safe_io::write_file_atomic(o, kind, bytes.as_bytes())?;
    }
    if json {
        outln!("{}", serde_json::to_string_pretty(&img)?);
    } else {
        out!("{}", text(&img));
    }
    Ok(())
}
