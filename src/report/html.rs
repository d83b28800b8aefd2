//! The HTML writer: one self-contained document (inline CSS and SVG, no scripts, no
//! network), every text HTML-escaped; the recommended table row is highlighted
//! (`tr.marked`) and each figure is a `<figure id="fig-…">` with its caption.

use std::fmt::Write as _;

use super::document::{Block, Report};

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

const CSS: &str = "body{font-family:system-ui,-apple-system,'Segoe UI',Roboto,sans-serif;max-width:900px;margin:2em auto;padding:0 1em;color:#222;line-height:1.45}
h1{border-bottom:2px solid #1f77b4;padding-bottom:.2em}h2{margin-top:2em;border-bottom:1px solid #ddd}
table{border-collapse:collapse;margin:1em 0}th,td{border:1px solid #ccc;padding:.25em .6em;text-align:left}
th{background:#f0f4f8}tr.marked td{background:#fff4c2;font-weight:600}caption{caption-side:top;font-weight:600;text-align:left;padding:.3em 0}
figure{margin:1.5em 0}figure svg{max-width:100%;height:auto;border:1px solid #eee}figcaption{font-size:.92em;color:#444}
pre{background:#f6f8fa;padding:.8em;overflow-x:auto;font-size:.85em;border:1px solid #e1e4e8}";

/// The report as one self-contained HTML document.
pub fn to_html(r: &Report) -> String {
    let mut o = String::new();
    let _ = write!(
        o,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>{}</title>\n<style>\n{CSS}\n</style>\n</head>\n<body>\n<h1>{}</h1>\n",
        esc(&r.title),
        esc(&r.title)
    );
    for b in &r.blocks {
        match b {
            Block::Heading { text, sub } => {
                let t = if *sub { "h3" } else { "h2" };
                let _ = writeln!(o, "<{t}>{}</{t}>", esc(text));
            }
            Block::Para(t) => {
                let _ = writeln!(o, "<p>{}</p>", esc(t));
            }
            Block::Table {
                head,
                rows,
                marked,
                caption,
            } => {
                let _ = writeln!(
                    o,
                    "<table>\n<caption>{}</caption>\n<tr>{}</tr>",
                    esc(caption),
                    head.iter()
                        .map(|h| format!("<th>{}</th>", esc(h)))
                        .collect::<String>()
                );
                for (i, row) in rows.iter().enumerate() {
                    let cls = if Some(i) == *marked {
                        " class=\"marked\""
                    } else {
                        ""
                    };
                    let _ = writeln!(
                        o,
                        "<tr{cls}>{}</tr>",
                        row.iter()
                            .map(|c| format!("<td>{}</td>", esc(c)))
                            .collect::<String>()
                    );
                }
                o.push_str("</table>\n");
            }
            Block::Figure { file, caption, svg } => {
                let body = svg.find("<svg").map_or(svg.as_str(), |i| &svg[i..]);
                let _ = writeln!(
                    o,
                    "<figure id=\"{}\">\n{body}\n<figcaption>{}</figcaption>\n</figure>",
                    esc(file.trim_end_matches(".svg")),
                    esc(caption)
                );
            }
            Block::Code { lang, text } => {
                let _ = writeln!(
                    o,
                    "<pre><code class=\"language-{}\">{}</code></pre>",
                    esc(lang),
                    esc(text)
                );
            }
        }
    }
    o.push_str("</body>\n</html>\n");
    o
}
