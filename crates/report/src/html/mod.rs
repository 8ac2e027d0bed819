//! The HTML report of a command (`--report DIR`): one self-contained file, `DIR/report.html`,
//! with the summary tables, the settings (every option with its value and where the value came
//! from), the inputs and every plot as inline SVG. No network, no script, no external file: it
//! opens from disk in any browser.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use anyhow::Context;

use crate::plot::Frame;

mod markdown;

pub use crate::markup::escape;
pub use markdown::markdown_to_html;

/// Options of the pictures and the report, shared by solve, compare, monitor and calibrate.
#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// Folder for the HTML report (`report.html`: summary tables, settings, inputs and every plot,
    /// self-contained; the plots are also written as SVG files beside it, in `plots/`, unless
    /// --plots names their folder).
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Time system of the clock-time axes of the plots: gpst or utc.
    #[arg(long, default_value = "gpst", value_parser = ["gpst", "utc"])]
    pub time_axis: String,
}

impl Args {
    /// The folder the plots go to: `plots`, else the report's `plots/` when a report is asked.
    pub fn plot_dir(&self, plots: Option<&Path>) -> Option<PathBuf> {
        plots
            .map(Path::to_path_buf)
            .or_else(|| self.report.as_ref().map(|r| r.join("plots")))
    }

    /// The time system of the clock axes.
    pub fn time_system(&self) -> anyhow::Result<obs::TimeSystem> {
        crate::plot::parse_time_axis(&self.time_axis)
    }
}

/// One option of the command as run: (name, value, "command line" / "config file" / "default").
pub type Setting = (String, String, &'static str);

static SETTINGS: Mutex<Vec<Setting>> = Mutex::new(Vec::new());

/// Records the options of the command being run (from `main`), for its report.
pub fn record_settings(settings: Vec<Setting>) {
    if let Ok(mut s) = SETTINGS.lock() {
        *s = settings;
    }
}

/// The options recorded by [`record_settings`].
pub fn settings() -> Vec<Setting> {
    SETTINGS.lock().map(|s| s.clone()).unwrap_or_default()
}

/// A report being assembled.
pub struct Report {
    title: String,
    subtitle: String,
    body: String,
    tables: usize,
    figures: usize,
}

impl Report {
    /// A report titled `title` (the command and what it ran on) with the frame's subtitle.
    pub fn new(title: &str, frame: &Frame) -> Report {
        Report {
            title: title.to_string(),
            subtitle: frame.subtitle.clone(),
            body: String::new(),
            tables: 0,
            figures: 0,
        }
    }

    /// A section heading.
    pub fn heading(&mut self, text: &str) {
        let _ = writeln!(self.body, "<h2>{}</h2>", escape(text));
    }

    /// Preformatted text (a command's screen output).
    pub fn preformatted(&mut self, text: &str) {
        let _ = writeln!(self.body, "<pre>{}</pre>", escape(text));
    }

    /// Markdown (the subset the commands write: headings, tables, paragraphs, lists, code).
    pub fn markdown(&mut self, text: &str) {
        let (html, tables) = markdown_to_html(text);
        self.body.push_str(&html);
        self.tables += tables;
    }

    /// A table with a caption.
    pub fn table(&mut self, caption: &str, header: &[&str], rows: &[Vec<String>]) {
        self.tables += 1;
        let _ = write!(
            self.body,
            "<table class=\"summary\"><caption>{}</caption><thead><tr>",
            escape(caption)
        );
        for h in header {
            let _ = write!(self.body, "<th>{}</th>", escape(h));
        }
        self.body.push_str("</tr></thead><tbody>\n");
        for r in rows {
            self.body.push_str("<tr>");
            for c in r {
                let _ = write!(self.body, "<td>{}</td>", escape(c));
            }
            self.body.push_str("</tr>\n");
        }
        self.body.push_str("</tbody></table>\n");
    }

    /// The settings table: every option of the command with its value and its source.
    pub fn settings(&mut self) {
        let rows: Vec<Vec<String>> = settings()
            .into_iter()
            .map(|(k, v, src)| vec![k, v, src.to_string()])
            .collect();
        self.heading("Settings");
        self.table("Options of the run", &["option", "value", "from"], &rows);
    }

    /// The inputs table of a positioning run: the observation header and the files given.
    pub fn inputs(&mut self, meta: &pipeline::run::RunMeta, files: &[(String, String)]) {
        let h = &meta.header;
        let mut rows: Vec<Vec<String>> = files
            .iter()
            .map(|(k, v)| vec![k.clone(), v.clone()])
            .collect();
        let first = h.time_of_first_obs.map(|t| t.iso8601()).unwrap_or_default();
        let interval = meta
            .interval_s
            .map(|i| format!("{i} s"))
            .unwrap_or_default();
        rows.extend([
            vec!["marker".into(), h.marker_name.trim().to_string()],
            vec!["time of first observation".into(), first],
            vec!["interval".into(), interval],
            vec![
                "records skipped by the reader".into(),
                meta.skipped.to_string(),
            ],
        ]);
        for (sys, label) in &meta.signals {
            rows.push(vec![format!("signals {sys}"), label.clone()]);
        }
        self.heading("Inputs");
        self.table(
            "Input files and observation header",
            &["input", "value"],
            &rows,
        );
    }

    /// Every SVG file under `dir` (sorted by path, subfolders too), inline, each with its file
    /// name as caption.
    pub fn figures_from(&mut self, dir: &Path) -> anyhow::Result<()> {
        let mut files = Vec::new();
        collect_svgs(dir, &mut files)?;
        files.sort();
        if files.is_empty() {
            return Ok(());
        }
        self.heading("Plots");
        for f in files {
            let text =
                std::fs::read_to_string(&f).with_context(|| format!("reading {}", f.display()))?;
            let name = f.strip_prefix(dir).unwrap_or(&f).display().to_string();
            self.figures += 1;
            // The SVG without an XML declaration, inline.
            let svg = text.find("<svg").map_or(text.as_str(), |i| &text[i..]);
            let _ = writeln!(
                self.body,
                "<figure id=\"fig-{}\">{svg}<figcaption>{}</figcaption></figure>",
                anchor(&name),
                escape(&name)
            );
        }
        Ok(())
    }

    /// Writes `dir/report.html` (atomically, never over an input); returns its path.
    pub fn write(&self, dir: &Path) -> anyhow::Result<PathBuf> {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        let path = dir.join("report.html");
        let mut s = String::with_capacity(self.body.len() + 2000);
        let _ = write!(
            s,
            "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
             <meta name=\"generator\" content=\"pvt-app {}\">\n<title>{}</title>\n<style>{STYLE}</style>\n\
             </head>\n<body data-tables=\"{}\" data-figures=\"{}\">\n<h1>{}</h1>\n<p class=\"subtitle\">{}</p>\n",
            env!("CARGO_PKG_VERSION"),
            escape(&self.title),
            self.tables,
            self.figures,
            escape(&self.title),
            escape(&self.subtitle),
        );
        s.push_str(&self.body);
        s.push_str("</body>\n</html>\n");
        pipeline::output::write_atomically(&path, s.as_bytes())?;
        Ok(path)
    }
}

fn collect_svgs(dir: &Path, out: &mut Vec<PathBuf>) -> anyhow::Result<()> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Ok(());
    };
    for e in entries {
        let e = e.with_context(|| format!("reading {}", dir.display()))?;
        let p = e.path();
        if p.is_dir() {
            collect_svgs(&p, out)?;
        } else if p.extension().is_some_and(|x| x == "svg") {
            out.push(p);
        }
    }
    Ok(())
}

/// An element id from a file name: letters, digits, `.`, `_`, `-` kept, the rest `_`.
pub fn anchor(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-') {
                c
            } else {
                '_'
            }
        })
        .collect()
}

const STYLE: &str = "body{font-family:'DejaVu Sans',Arial,Helvetica,sans-serif;margin:24px auto;\
max-width:1000px;color:#000;background:#fff;line-height:1.4}h1{font-size:24px;margin-bottom:0}\
p.subtitle{color:#444;margin-top:4px}h2{font-size:19px;border-bottom:1px solid #999;margin-top:32px}\
h3{font-size:16px}table{border-collapse:collapse;margin:12px 0;font-size:13px}caption{text-align:left;\
font-weight:bold;padding:4px 0}th,td{border:1px solid #bbb;padding:3px 8px;text-align:left;\
vertical-align:top}th{background:#eee}td{font-variant-numeric:tabular-nums}pre{background:#f6f6f6;\
padding:8px;overflow-x:auto;font-size:12px}figure{margin:18px 0;page-break-inside:avoid}\
figure svg{max-width:100%;height:auto;border:1px solid #ddd}figcaption{font-size:12px;color:#444}";
