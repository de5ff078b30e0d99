//! Line breaking for the VHDL printer: no emitted line is longer than XST or a reader wants.

/// Lines are at most this long unless one word is longer (no XST line-length risk; readable).
pub const WRAP_AT: usize = 100;

/// Breaks a long line at spaces outside string literals (VHDL is free-form there), the
/// continuation indented four more; a trailing `--` comment goes on lines of its own above the
/// code when it no longer fits after it.
pub fn wrap(line: &str) -> Vec<String> {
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
        if !in_string && c == '-' && chars.get(k + 1) == Some(&'-') {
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
    let lines = |words: &[String], first: usize, rest: usize| -> Vec<String> {
        let mut out: Vec<String> = Vec::new();
        let mut cur = " ".repeat(first);
        let mut empty = true;
        for w in words {
            if !empty && cur.len() + 1 + w.len() > WRAP_AT {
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
    let mut code = lines(&words, indent, indent + 4);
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
        .trim_start_matches('-')
        .split_whitespace()
        .map(str::to_string)
        .collect();
    let mut out: Vec<String> = lines(&text, 0, 0)
        .into_iter()
        .map(|l| format!("{}-- {l}", " ".repeat(indent)))
        .collect();
    out.append(&mut code);
    out
}
