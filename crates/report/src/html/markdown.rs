//! The Markdown subset the commands write (compare's report.md, monitor's and calibrate's
//! tables) as HTML: `#` headings, `|` tables, `-` lists, fenced or indented code, paragraphs,
//! `code` spans shown as code.

use std::fmt::Write as _;

use super::escape;

/// HTML of `text` and the number of tables in it.
pub fn markdown_to_html(text: &str) -> (String, usize) {
    let mut out = String::new();
    let mut tables = 0;
    let lines: Vec<&str> = text.lines().collect();
    let mut i = 0;
    let mut para: Vec<&str> = Vec::new();
    let flush = |para: &mut Vec<&str>, out: &mut String| {
        if !para.is_empty() {
            let _ = writeln!(out, "<p>{}</p>", inline(&para.join(" ")));
            para.clear();
        }
    };
    while i < lines.len() {
        let l = lines[i];
        let t = l.trim();
        if t.is_empty() {
            flush(&mut para, &mut out);
            i += 1;
        } else if t.starts_with("```") {
            flush(&mut para, &mut out);
            let mut code = Vec::new();
            i += 1;
            while i < lines.len() && !lines[i].trim().starts_with("```") {
                code.push(lines[i]);
                i += 1;
            }
            i += 1;
            let _ = writeln!(out, "<pre>{}</pre>", escape(&code.join("\n")));
        } else if l.starts_with("    ") && para.is_empty() {
            let mut code = Vec::new();
            while i < lines.len() && (lines[i].starts_with("    ") || lines[i].trim().is_empty()) {
                code.push(lines[i].get(4..).unwrap_or(""));
                i += 1;
            }
            let _ = writeln!(out, "<pre>{}</pre>", escape(code.join("\n").trim_end()));
        } else if let Some(h) = heading(t) {
            flush(&mut para, &mut out);
            let _ = writeln!(out, "<h{0}>{1}</h{0}>", h.0, inline(h.1));
            i += 1;
        } else if t.starts_with('|') {
            flush(&mut para, &mut out);
            let mut rows: Vec<Vec<String>> = Vec::new();
            while i < lines.len() && lines[i].trim().starts_with('|') {
                let r = lines[i]
                    .trim()
                    .trim_start_matches('|')
                    .trim_end_matches('|');
                let cells: Vec<String> = r.split('|').map(|c| c.trim().to_string()).collect();
                let rule = cells
                    .iter()
                    .all(|c| !c.is_empty() && c.chars().all(|ch| matches!(ch, '-' | ':' | ' ')));
                if !rule {
                    rows.push(cells);
                }
                i += 1;
            }
            tables += 1;
            out.push_str("<table class=\"summary\">");
            for (k, r) in rows.iter().enumerate() {
                out.push_str("<tr>");
                for c in r {
                    if k == 0 {
                        let _ = write!(out, "<th>{}</th>", inline(c));
                    } else {
                        let _ = write!(out, "<td>{}</td>", inline(c));
                    }
                }
                out.push_str("</tr>\n");
            }
            out.push_str("</table>\n");
        } else if t.starts_with("- ") || t.starts_with("* ") {
            flush(&mut para, &mut out);
            out.push_str("<ul>");
            while i < lines.len() {
                let t = lines[i].trim();
                if t.starts_with("- ") || t.starts_with("* ") {
                    let _ = write!(out, "<li>{}", inline(&t[2..]));
                } else if !t.is_empty() && lines[i].starts_with(' ') {
                    let _ = write!(out, " {}", inline(t));
                } else {
                    break;
                }
                i += 1;
            }
            out.push_str("</ul>\n");
        } else {
            para.push(t);
            i += 1;
        }
    }
    flush(&mut para, &mut out);
    (out, tables)
}

fn heading(t: &str) -> Option<(usize, &str)> {
    let n = t.chars().take_while(|c| *c == '#').count();
    if (1..=6).contains(&n) && t[n..].starts_with(' ') {
        // A report's own headings sit below the page's h1/h2.
        Some(((n + 2).min(6), t[n..].trim()))
    } else {
        None
    }
}

/// Escapes, then shows `code` spans and **bold** as such; an image `![alt](file.svg)` becomes a
/// link to that figure of the report (`#fig-file.svg`: the figures are inline below).
fn inline(text: &str) -> String {
    let e = images_as_links(&escape(text));
    let mut out = String::new();
    let mut code = false;
    for (k, part) in e.split('`').enumerate() {
        if k > 0 {
            out.push_str(if code { "</code>" } else { "<code>" });
            code = !code;
        }
        out.push_str(part);
    }
    if code {
        out.push_str("</code>");
    }
    let mut bold = String::new();
    for (k, part) in out.split("**").enumerate() {
        if k > 0 {
            bold.push_str(if k % 2 == 1 { "<b>" } else { "</b>" });
        }
        bold.push_str(part);
    }
    if out.matches("**").count() % 2 == 1 {
        bold.push_str("</b>");
    }
    bold
}

fn images_as_links(text: &str) -> String {
    let mut out = String::new();
    let mut rest = text;
    while let Some(i) = rest.find("![") {
        let Some(close) = rest[i..].find("](").map(|c| c + i) else {
            break;
        };
        let Some(end) = rest[close..].find(')').map(|c| c + close) else {
            break;
        };
        let alt = &rest[i + 2..close];
        let src = &rest[close + 2..end];
        out.push_str(&rest[..i]);
        out.push_str(&format!(
            "<a href=\"#fig-{}\">{alt}</a>",
            super::anchor(src)
        ));
        rest = &rest[end + 1..];
    }
    out.push_str(rest);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tables_headings_and_code() {
        let (html, n) = markdown_to_html(
            "# Title\n\ntext `a<b`\nmore\n\n| a | b |\n|---|---|\n| 1 | 2 |\n\n    code\n",
        );
        assert_eq!(n, 1);
        assert!(html.contains("<h3>Title</h3>"));
        assert!(html.contains("<p>text <code>a&lt;b</code> more</p>"));
        assert!(html.contains("<th>a</th><th>b</th>"));
        assert!(html.contains("<td>1</td>"));
        assert!(html.contains("<pre>code</pre>"));
        let (html, _) = markdown_to_html("![PL](pl_time.svg) ![b](x.svg)\n");
        assert!(
            html.contains("<a href=\"#fig-pl_time.svg\">PL</a> <a href=\"#fig-x.svg\">b</a>"),
            "{html}"
        );
    }
}
