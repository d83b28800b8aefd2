//! The Markdown writer: CommonMark with pipe tables (cells escaped), the recommended row
//! in bold, figures as links to the SVG files written next to `report.md`, code fenced with
//! its language.

use std::fmt::Write as _;

use super::document::{Block, Report};

fn md_cell(s: &str) -> String {
    s.replace('|', "\\|").replace('\n', " ")
}

/// The report as Markdown (figures linked as the SVG files next to it).
pub fn to_markdown(r: &Report) -> String {
    let mut o = format!("# {}\n\n", r.title);
    for b in &r.blocks {
        match b {
            Block::Heading { text, sub } => {
                let _ = writeln!(o, "{} {text}\n", if *sub { "###" } else { "##" });
            }
            Block::Para(t) => {
                let _ = writeln!(o, "{t}\n");
            }
            Block::Table {
                head,
                rows,
                marked,
                caption,
            } => {
                let _ = writeln!(o, "**{caption}**\n");
                let _ = writeln!(
                    o,
                    "| {} |",
                    head.iter()
                        .map(|h| md_cell(h))
                        .collect::<Vec<_>>()
                        .join(" | ")
                );
                let _ = writeln!(o, "|{}", "---|".repeat(head.len()));
                for (i, row) in rows.iter().enumerate() {
                    let cells: Vec<String> = row
                        .iter()
                        .map(|c| {
                            if Some(i) == *marked {
                                format!("**{}**", md_cell(c))
                            } else {
                                md_cell(c)
                            }
                        })
                        .collect();
                    let _ = writeln!(o, "| {} |", cells.join(" | "));
                }
                if marked.is_some() {
                    o.push_str("\n(bold row: recommended)\n");
                }
                o.push('\n');
            }
            Block::Figure { file, caption, .. } => {
                let _ = writeln!(o, "![{}]({file})\n\n*{caption}*\n", md_cell(caption));
            }
            Block::Code { lang, text } => {
                let _ = writeln!(o, "```{lang}\n{}\n```\n", text.trim_end());
            }
        }
    }
    o
}
