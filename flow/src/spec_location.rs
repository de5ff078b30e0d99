//! Points a spec error at the spec: the file, line and column of the named field and the offending text.

use std::path::Path;

/// The 1-based (line, column) of field `path` (e.g. `io.adc_full_scale_v`,
/// `workpiece.clicks[1].at_s`, `plant.A`) in the TOML `text`, found by its table header and key.
pub fn locate(text: &str, path: &str) -> Option<(usize, usize)> {
    // Split `a.b[2].c` into table parts (with an optional array index) and the final key.
    let mut parts: Vec<(String, Option<usize>)> = Vec::new();
    for seg in path.split('.') {
        let (name, index) = match seg.split_once('[') {
            Some((n, rest)) => (n, rest.trim_end_matches(']').parse().ok()),
            None => (seg, None),
        };
        parts.push((name.to_string(), index));
    }
    let (key, _) = parts.pop()?;
    let table: Vec<&str> = parts.iter().map(|(n, _)| n.as_str()).collect();
    let table = table.join(".");
    let index = parts.last().and_then(|(_, i)| *i);
    let mut in_table = table.is_empty();
    let mut seen = 0usize;
    for (ln, line) in text.lines().enumerate() {
        let t = line.trim();
        if t.starts_with('[') {
            let header = t
                .trim_start_matches('[')
                .split(']')
                .next()
                .unwrap_or("")
                .trim();
            let is_array = t.starts_with("[[");
            in_table = header == table && (!is_array || index.is_none_or(|i| i == seen));
            if header == table && is_array {
                seen += 1;
            }
            continue;
        }
        if !in_table {
            continue;
        }
        let lhs = t.split('=').next().unwrap_or("").trim().trim_matches('"');
        if t.contains('=') && lhs == key {
            let col = line.len() - line.trim_start().len() + 1;
            return Some((ln + 1, col));
        }
    }
    // The table itself, when the key is missing (a required field) or unknown.
    if !table.is_empty() {
        for (ln, line) in text.lines().enumerate() {
            let t = line.trim();
            if t.trim_start_matches('[').starts_with(table.as_str()) && t.starts_with('[') {
                return Some((ln + 1, 1));
            }
        }
    }
    None
}

/// `file:line:col` and the offending line, for the field an error names (None when not found).
pub fn describe(file: &Path, text: &str, field: &str) -> Option<String> {
    let (line, col) = locate(text, field)?;
    let src = text.lines().nth(line - 1)?.trim_end();
    Some(format!(
        "  --> {}:{line}:{col}\n   |\n{line:>3}| {src}\n   |",
        file.display()
    ))
}

#[cfg(test)]
mod tests {
    use super::locate;

    const TEXT: &str = "name = \"x\"\n[plant]\nA = [[1.0]]\n[io]\n  adc_full_scale_v = 1e308\n[[workpiece.clicks]]\nat_s = 1.0\n[[workpiece.clicks]]\nat_s = nan\n";

    #[test]
    fn finds_keys_in_tables_and_arrays_of_tables() {
        assert_eq!(locate(TEXT, "io.adc_full_scale_v"), Some((5, 3)));
        assert_eq!(locate(TEXT, "plant.A"), Some((3, 1)));
        assert_eq!(locate(TEXT, "workpiece.clicks[1].at_s"), Some((9, 1)));
        assert_eq!(locate(TEXT, "workpiece.clicks[0].at_s"), Some((7, 1)));
        assert_eq!(locate(TEXT, "name"), Some((1, 1)));
        assert_eq!(locate(TEXT, "law.sample_period"), None);
    }
}
