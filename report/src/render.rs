//! One document model printed twice: Markdown (plots as linked SVG files) and a self-contained HTML page.

/// A piece of the report.
pub enum Block {
    Heading(u8, String),
    Para(String),
    List(Vec<String>),
    /// header, rows
    Table(Vec<String>, Vec<Vec<String>>),
    /// file name, title, SVG text
    Plot(String, String, String),
}

/// Markdown: tables as pipe tables, plots as images beside the file.
pub fn markdown(blocks: &[Block]) -> String {
    let mut s = String::new();
    for b in blocks {
        match b {
            Block::Heading(l, t) => {
                s.push_str(&format!("{} {t}\n\n", "#".repeat(*l as usize)));
            }
            Block::Para(t) => s.push_str(&format!("{t}\n\n")),
            Block::List(items) => {
                for i in items {
                    s.push_str(&format!("- {i}\n"));
                }
                s.push('\n');
            }
            Block::Table(h, rows) => {
                let cell = |c: &String| c.replace('|', "\\|");
                s.push_str(&format!(
                    "| {} |\n",
                    h.iter().map(cell).collect::<Vec<_>>().join(" | ")
                ));
                s.push_str(&format!("|{}\n", " --- |".repeat(h.len())));
                for r in rows {
                    s.push_str(&format!(
                        "| {} |\n",
                        r.iter().map(cell).collect::<Vec<_>>().join(" | ")
                    ));
                }
                s.push('\n');
            }
            Block::Plot(file, title, _) => s.push_str(&format!("![{title}]({file})\n\n")),
        }
    }
    s
}

fn esc(t: &str) -> String {
    t.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// Inline Markdown of our own text: `code` spans only.
fn inline(t: &str) -> String {
    let e = esc(t);
    let mut out = String::new();
    for (i, part) in e.split('`').enumerate() {
        if i % 2 == 1 {
            out.push_str(&format!("<code>{part}</code>"));
        } else {
            out.push_str(part);
        }
    }
    out
}

/// The SVG as an inline element (without an XML declaration), with an id per plot.
fn inline_svg(file: &str, svg: &str) -> String {
    let body = match svg.find("<svg") {
        Some(i) => &svg[i..],
        None => svg,
    };
    let id = file.trim_end_matches(".svg");
    body.replacen("<svg", &format!("<svg id=\"plot-{id}\" role=\"img\""), 1)
}

/// One HTML file: no scripts, no external style sheets, fonts or images.
pub fn html(title: &str, blocks: &[Block]) -> String {
    let mut s = format!(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>{}</title>\n<style>\n\
         body {{ font-family: sans-serif; max-width: 980px; margin: 2em auto; padding: 0 1em; color: #222; }}\n\
         table {{ border-collapse: collapse; margin: 0.5em 0 1.5em; font-size: 0.9em; }}\n\
         th, td {{ border: 1px solid #bbb; padding: 0.25em 0.5em; text-align: left; vertical-align: top; }}\n\
         th {{ background: #eee; }}\n\
         code {{ background: #f4f4f4; padding: 0 0.2em; }}\n\
         figure {{ margin: 1em 0; }} figure svg {{ max-width: 100%; height: auto; }}\n\
         </style>\n</head>\n<body>\n",
        esc(title)
    );
    let mut table_no = 0;
    for b in blocks {
        match b {
            Block::Heading(l, t) => s.push_str(&format!("<h{l}>{}</h{l}>\n", inline(t))),
            Block::Para(t) => s.push_str(&format!("<p>{}</p>\n", inline(t))),
            Block::List(items) => {
                s.push_str("<ul>\n");
                for i in items {
                    s.push_str(&format!("<li>{}</li>\n", inline(i)));
                }
                s.push_str("</ul>\n");
            }
            Block::Table(h, rows) => {
                table_no += 1;
                s.push_str(&format!("<table id=\"table-{table_no}\">\n<thead><tr>"));
                for c in h {
                    s.push_str(&format!("<th>{}</th>", inline(c)));
                }
                s.push_str("</tr></thead>\n<tbody>\n");
                for r in rows {
                    s.push_str("<tr>");
                    for c in r {
                        s.push_str(&format!("<td>{}</td>", inline(c)));
                    }
                    s.push_str("</tr>\n");
                }
                s.push_str("</tbody>\n</table>\n");
            }
            Block::Plot(file, title, svg) => {
                s.push_str(&format!(
                    "<figure>\n{}\n<figcaption>{} (<code>{}</code>)</figcaption>\n</figure>\n",
                    inline_svg(file, svg),
                    inline(title),
                    esc(file)
                ));
            }
        }
    }
    s.push_str("</body>\n</html>\n");
    s
}
