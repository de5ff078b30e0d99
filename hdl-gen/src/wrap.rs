//! Line breaking for the printers: no emitted VHDL or Verilog line is longer than XST or a reader wants.

/// Lines are at most this long unless one word is longer (no XST line-length risk; readable).
pub const WRAP_AT: usize = 100;

/// A printer's lines as its file's text: each split at embedded newlines and wrapped with
/// `marker` for comments ([`wrap_with`]), blank lines kept, the file ending in a newline.
pub fn text_of(lines: &[String], marker: &str) -> String {
    let mut text = lines
        .iter()
        .flat_map(|l| l.split('\n'))
        .flat_map(|l| wrap_with(l, marker))
        .collect::<Vec<_>>()
        .join("\n");
    text.push('\n');
    text
}

/// Breaks a long line at spaces outside string literals (VHDL and Verilog are free-form there),
/// the continuation indented four more; a trailing comment (starting with `marker`) goes on lines
/// of its own above the code when it no longer fits after it.
pub fn wrap_with(line: &str, marker: &str) -> Vec<String> {
    let m: Vec<char> = marker.chars().collect();
    if line.len() <= WRAP_AT {
        return vec![line.to_string()];
    }
    let indent = line.len() - line.trim_start().len();
    // split the code from a trailing comment, and the code into words outside strings
    let (mut words, mut word, mut in_string) = (Vec::new(), String::new(), false);
    let mut comment = None;
    let chars: Vec<char> = line.trim_start().chars().collect();
    let mut k = 0;
    while k < chars.len() {
        let c = chars[k];
        if !in_string && chars[k..].starts_with(&m) {
            comment = Some(chars[k..].iter().collect::<String>());
            break;
        }
        if c == '"' {
            in_string = !in_string;
        }
        if c == ' ' && !in_string {
            if !word.is_empty() {
                words.push(std::mem::take(&mut word));
            }
        } else {
            word.push(c);
        }
        k += 1;
    }
    if !word.is_empty() {
        words.push(word);
    }
    let lines = |words: &[String], first: usize, rest: usize, limit: usize| -> Vec<String> {
        let mut out: Vec<String> = Vec::new();
        let mut cur = " ".repeat(first);
        let mut empty = true;
        for w in words {
            if !empty && cur.len() + 1 + w.len() > limit {
                out.push(std::mem::replace(&mut cur, " ".repeat(rest)));
                empty = true;
            }
            if !empty {
                cur.push(' ');
            }
            cur.push_str(w);
            empty = false;
        }
        if !empty {
            out.push(cur);
        }
        out
    };
    // Code that fits stays as written (its spacing too); only its comment moves.
    let verbatim: String = chars[..k].iter().collect();
    let verbatim = verbatim.trim_end();
    let mut code = if verbatim.is_empty() {
        Vec::new()
    } else if indent + verbatim.len() <= WRAP_AT {
        vec![format!("{}{verbatim}", " ".repeat(indent))]
    } else {
        lines(&words, indent, indent + 4, WRAP_AT)
    };
    let Some(comment) = comment else {
        return code;
    };
    if let Some(last) = code.last_mut() {
        if last.len() + 1 + comment.len() <= WRAP_AT {
            last.push(' ');
            last.push_str(&comment);
            return code;
        }
    }
    let text: Vec<String> = comment
        .trim_start_matches(marker)
        .split_whitespace()
        .map(str::to_string)
        .collect();
    let room = WRAP_AT.saturating_sub(indent + marker.len() + 1).max(1);
    let mut out: Vec<String> = lines(&text, 0, 0, room)
        .into_iter()
        .map(|l| format!("{}{marker} {l}", " ".repeat(indent)))
        .collect();
    out.append(&mut code);
    out
}
