//! The coefficient image of a new design for hardware already built (its manifest), proven against that hardware's formats.

use crate::error::{Context, Result};
use crate::flow::load_spec;
use avc_design::design as run_design;
use avc_plan::Plan;
use fixed_model::bank;
use serde::Serialize;
use std::path::Path;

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

/// The hardware plan and design_id a manifest records (refused when it has no bank), read as
/// input: the plan checked like a spec ([`crate::manifest::check_plan`]), the design_id, the
/// address map, the reset words and the reset coef_id recomputed from it and compared.
fn hardware_of(path: &Path) -> Result<Hardware> {
    let shown = path.display();
    let text = avc_safe_io::read_manifest_file(path)?;
    let m: serde_json::Value = serde_json::from_str(&text)
        .with_context(|| format!("{shown}: not a manifest (invalid JSON)"))?;
    let Some(b) = m.get("bank") else {
        crate::bail!(
            "{shown}: the hardware has no coefficient bank (built with hardware.coefficient_bank = \"constants\"): its coefficients are constants in the logic, so a new set needs a new bitstream; build it with a [family] or coefficient_bank = \"write_port\""
        );
    };
    const BANK_FIELDS: [&str; 7] = [
        "address_width",
        "addresses",
        "data_width",
        "design_id",
        "hardware_plan",
        "reset_coef_id",
        "words",
    ];
    if let Some(k) = b
        .as_object()
        .and_then(|o| o.keys().find(|k| !BANK_FIELDS.contains(&k.as_str())))
    {
        crate::bail!(
            "{shown}: manifest field `bank.{k}`: unknown field (expected one of {BANK_FIELDS:?})"
        );
    }
    let plan: Plan = serde_json::from_value(b["hardware_plan"].clone())
        .with_context(|| format!("{shown}: bank.hardware_plan is not a plan this version reads"))?;
    crate::manifest::check_plan(&plan).with_context(|| format!("{shown}"))?;
    // Every field as written: a plan that does not write back to the same JSON has fields this
    // version ignores (or reads otherwise), so its id could not be trusted.
    if serde_json::to_value(&plan).ok().as_ref() != Some(&b["hardware_plan"]) {
        crate::bail!("{shown}: bank.hardware_plan holds fields this version does not read as written; the manifest does not belong to this version");
    }
    let design_id = b["design_id"]
        .as_u64()
        .and_then(|v| u32::try_from(v).ok())
        .with_context(|| {
            format!("{shown}: manifest field `bank.design_id` is not a 32-bit number")
        })?;
    let built = hdl_gen::bank::BankLayout::of(&plan);
    if built.design_id != design_id {
        crate::bail!(
            "{shown}: manifest field `bank.design_id` is {design_id:#010x}, but the plan the manifest holds has design_id {:#010x}: the manifest was edited (or comes from another version); regenerate it from the spec",
            built.design_id
        );
    }
    let recorded: Vec<hdl_gen::bank::BankWord> = serde_json::from_value(b["words"].clone())
        .with_context(|| {
            format!("{shown}: manifest field `bank.words` is not a list of bank words")
        })?;
    if let Some(k) =
        (0..built.words.len().max(recorded.len())).find(|&k| built.words.get(k) != recorded.get(k))
    {
        crate::bail!(
            "{shown}: manifest field `bank.words[{k}]` ({}) differs from the word its plan implies ({}): the manifest was edited; regenerate it",
            recorded.get(k).map_or("missing".into(), |w| format!("{} at address {}, {} bits, reset {}", w.name, w.address, w.width, w.reset_raw)),
            built.words.get(k).map_or("none".into(), |w| format!("{} at address {}, {} bits, reset {}", w.name, w.address, w.width, w.reset_raw)),
        );
    }
    for (field, want) in [
        ("addresses", built.addresses),
        ("address_width", built.address_width()),
        ("data_width", 32),
        ("reset_coef_id", built.reset_id),
    ] {
        if b[field].as_u64() != Some(want as u64) {
            crate::bail!(
                "{shown}: manifest field `bank.{field}` is {}, but its plan implies {want}: the manifest was edited; regenerate it",
                b[field]
            );
        }
    }
    let words = built
        .words
        .iter()
        .map(|w| (w.name.clone(), w.address))
        .collect();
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
        crate::bail!(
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

/// The image as the command prints it: what the hardware will show, then every host word.
pub fn text(img: &Image) -> String {
    let mut s = format!(
        "coefficient image of {} for the hardware {}: {} host words\n  after the commit the hardware shows coef_id = {:#010x} ({}); its design_id is {:#010x}\n  proven in the hardware's formats: output error bound {} DAC LSB\n  address  data        raw           name\n",
        img.spec,
        img.hardware,
        img.words.len(),
        img.coef_id,
        img.coef_id,
        img.design_id,
        crate::numbers::fixed(img.output_error_bound_lsb, 4)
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
