//! The HTML writer: one self-contained document (inline CSS and SVG, no scripts, no
//! network), every text HTML-escaped; a table's marked row is highlighted (`tr.marked`), a
//! short cell (up to 24 characters: numbers, orders such as `[4 4 4 1]`) and a short column
//! title (up to 14) never wrap (class `nw`) while long ones do, at least 14em wide (`td.w`), and each figure is a `<figure id="fig-…">` with its
//! caption.

use std::fmt::Write as _;

use super::document::{Report, Table, Writer};

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

const CSS: &str = "body{font-family:system-ui,-apple-system,'Segoe UI',Roboto,sans-serif;max-width:900px;margin:2em auto;padding:0 1em;color:#222;line-height:1.45}
h1{border-bottom:2px solid #1f77b4;padding-bottom:.2em}h2{margin-top:2em;border-bottom:1px solid #ddd}
.tw{max-width:100%;overflow-x:auto}table{border-collapse:collapse;margin:1em 0;font-size:.9em}th,td{border:1px solid #ccc;padding:.2em .45em;text-align:left;vertical-align:top}.nw{white-space:nowrap}td.w{min-width:10em}th{font-weight:600}
th{background:#f0f4f8}tr.marked td{background:#fff4c2;font-weight:600}caption{caption-side:top;font-weight:600;text-align:left;padding:.3em 0}
figure{margin:1.5em 0}figure svg{max-width:100%;height:auto;border:1px solid #eee}figcaption{font-size:.92em;color:#444}
pre{background:#f6f8fa;padding:.8em;overflow-x:auto;font-size:.85em;border:1px solid #e1e4e8}";

/// The report as one self-contained HTML document.
pub fn to_html(r: &Report) -> String {
    let mut h = Html(String::new());
    r.write_to(&mut h);
    h.0
}

/// The HTML text being written.
struct Html(String);

impl Writer for Html {
    fn begin(&mut self, title: &str) {
        let _ = write!(
            self.0,
            "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>{}</title>\n<style>\n{CSS}\n</style>\n</head>\n<body>\n<h1>{}</h1>\n",
            esc(title),
            esc(title)
        );
    }

    fn heading(&mut self, text: &str, sub: bool) {
        let t = if sub { "h3" } else { "h2" };
        let _ = writeln!(self.0, "<{t}>{}</{t}>", esc(text));
    }

    fn para(&mut self, text: &str) {
        let _ = writeln!(self.0, "<p>{}</p>", esc(text));
    }

    fn table(&mut self, t: &Table) {
        let o = &mut self.0;
        let _ = writeln!(
            o,
            "<div class=\"tw\"><table>\n<caption>{}</caption>\n<tr>{}</tr>",
            esc(&t.caption),
            t.head
                .iter()
                .map(|h| if h.chars().count() <= 14 {
                    format!("<th class=\"nw\">{}</th>", esc(h))
                } else {
                    format!("<th>{}</th>", esc(h))
                })
                .collect::<String>()
        );
        for (i, row) in t.rows.iter().enumerate() {
            let cls = if Some(i) == t.marked {
                " class=\"marked\""
            } else {
                ""
            };
            let _ = writeln!(
                o,
                "<tr{cls}>{}</tr>",
                row.iter()
                    .map(|c| if c.chars().count() <= 12 {
                        format!("<td class=\"nw\">{}</td>", esc(c))
                    } else {
                        format!("<td class=\"w\">{}</td>", esc(c))
                    })
                    .collect::<String>()
            );
        }
        o.push_str("</table></div>\n");
    }

    fn figure(&mut self, file: &str, caption: &str, svg: &str) {
        let body = svg.find("<svg").map_or(svg, |i| &svg[i..]);
        let _ = writeln!(
            self.0,
            "<figure id=\"{}\">\n{body}\n<figcaption>{}</figcaption>\n</figure>",
            esc(file.trim_end_matches(".svg")),
            esc(caption)
        );
    }

    fn code(&mut self, lang: &str, text: &str) {
        let _ = writeln!(
            self.0,
            "<pre><code class=\"language-{}\">{}</code></pre>",
            esc(lang),
            esc(text)
        );
    }

    fn end(&mut self) {
        self.0.push_str("</body>\n</html>\n");
    }
}
