//! The Markdown writer: CommonMark with pipe tables (cells escaped), the recommended row
//! in bold, figures as links to the SVG files written next to `report.md`, code fenced with
//! its language.

use std::fmt::Write as _;

use super::document::{Report, Table, Writer};

fn md_cell(s: &str) -> String {
    s.replace('|', "\\|").replace('\n', " ")
}

/// The report as Markdown (figures linked as the SVG files next to it).
pub fn to_markdown(r: &Report) -> String {
    let mut m = Markdown(String::new());
    r.write_to(&mut m);
    m.0
}

/// The Markdown text being written.
struct Markdown(String);

impl Writer for Markdown {
    fn begin(&mut self, title: &str) {
        let _ = write!(self.0, "# {title}\n\n");
    }

    fn heading(&mut self, text: &str, sub: bool) {
        let _ = writeln!(self.0, "{} {text}\n", if sub { "###" } else { "##" });
    }

    fn para(&mut self, text: &str) {
        let _ = writeln!(self.0, "{text}\n");
    }

    fn table(&mut self, t: &Table) {
        let o = &mut self.0;
        let _ = writeln!(o, "**{}**\n", t.caption);
        let _ = writeln!(
            o,
            "| {} |",
            t.head
                .iter()
                .map(|h| md_cell(h))
                .collect::<Vec<_>>()
                .join(" | ")
        );
        let _ = writeln!(o, "|{}", "---|".repeat(t.head.len()));
        for (i, row) in t.rows.iter().enumerate() {
            let cells: Vec<String> = row
                .iter()
                .map(|c| {
                    if Some(i) == t.marked {
                        format!("**{}**", md_cell(c))
                    } else {
                        md_cell(c)
                    }
                })
                .collect();
            let _ = writeln!(o, "| {} |", cells.join(" | "));
        }
        if t.marked.is_some() {
            o.push_str("\n(bold row: recommended)\n");
        }
        o.push('\n');
    }

    fn figure(&mut self, file: &str, caption: &str, _svg: &str) {
        let _ = writeln!(self.0, "![{}]({file})\n\n*{caption}*\n", md_cell(caption));
    }

    fn code(&mut self, lang: &str, text: &str) {
        let _ = writeln!(self.0, "```{lang}\n{}\n```\n", text.trim_end());
    }

    fn end(&mut self) {}
}
