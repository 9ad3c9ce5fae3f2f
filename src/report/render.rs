//! The report's two forms: report.md, and a self-contained report.html (figures embedded as data URIs: no
//! network, opens from disk).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use base64::Engine as _;

use crate::error::{Error, Result};
use crate::io::run_dir::atomic_write;

use crate::ensemble::findings::{Detail, Finding, Verdict};

/// A section before the findings: heading, paragraphs (Markdown), tables.
pub type Section = (String, Vec<String>, Vec<Detail>);

/// What the report says about where its numbers come from.
#[derive(Debug, Clone, Default)]
pub struct Context {
    /// Title line.
    pub title: String,
    /// Paragraphs about the campaign (systems, ramp, realizations, settle, layers), Markdown.
    pub campaign: Vec<String>,
    /// Figures: (file stem, caption), PNG and SVG next to each other in `figures_dir`.
    pub figures: Vec<(String, String)>,
    /// Where the figures are.
    pub figures_dir: PathBuf,
    /// Notes from reading the inputs (left-out realizations, missing layers).
    pub notes: Vec<String>,
    /// Sections before the findings (stationarity, relaxation): heading, paragraphs, tables.
    pub sections: Vec<Section>,
}

fn escape_cell(s: &str) -> String {
    s.replace('|', "\\|").replace('\n', " ")
}

fn md_table(d: &Detail) -> String {
    let mut s = format!("*{}*\n\n", d.caption);
    s += &format!(
        "| {} |\n",
        d.header
            .iter()
            .map(|h| escape_cell(h))
            .collect::<Vec<_>>()
            .join(" | ")
    );
    s += &format!("|{}\n", "---|".repeat(d.header.len()));
    for r in &d.rows {
        s += &format!(
            "| {} |\n",
            r.iter().map(|c| escape_cell(c)).collect::<Vec<_>>().join(" | ")
        );
    }
    s
}

/// The report as Markdown; figures are linked relative to `md_dir` (where report.md will be).
pub fn markdown(findings: &[Finding], ctx: &Context, md_dir: &Path) -> String {
    let mut s = format!("# {}\n\n", ctx.title);
    for p in &ctx.campaign {
        s += p;
        s += "\n\n";
    }
    for (heading, paragraphs, tables) in &ctx.sections {
        let _ = writeln!(s, "## {heading}\n");
        for p in paragraphs {
            let _ = writeln!(s, "{p}\n");
        }
        for d in tables {
            s += &md_table(d);
            s += "\n";
        }
    }
    s += "## Findings\n\n";
    s += "| | paper (section) | measured | value ± error | verdict |\n|---|---|---|---|---|\n";
    for f in findings {
        let _ = writeln!(
            s,
            "| {} | {} ({}) | {} | {} | {} |",
            f.id,
            escape_cell(f.claim),
            f.section,
            escape_cell(&f.measured),
            escape_cell(&f.value),
            escape_cell(&f.verdict.label())
        );
    }
    s += "\n";
    let counts = tally(findings);
    let _ = writeln!(s, "{counts}\n");
    for f in findings {
        let _ = writeln!(s, "### {} — {}\n", f.id, f.claim);
        let _ = writeln!(
            s,
            "Measured: {}. Value: {}. Verdict: {}.\n",
            f.measured,
            f.value,
            f.verdict.label()
        );
        for d in &f.details {
            s += &md_table(d);
            s += "\n";
        }
        for n in &f.notes {
            let _ = writeln!(s, "- {n}");
        }
        s += "\n";
    }
    if !ctx.figures.is_empty() {
        s += "## Figures\n\n";
        let rel = relative(&ctx.figures_dir, md_dir);
        for (stem, caption) in &ctx.figures {
            let _ = writeln!(s, "![{caption}]({}/{stem}.svg)\n\n*{caption}*\n", rel.display());
        }
    }
    if !ctx.notes.is_empty() {
        s += "## Notes on the inputs\n\n";
        for n in &ctx.notes {
            let _ = writeln!(s, "- {n}");
        }
    }
    s
}

/// `3 reproduced, 1 not reproduced, 4 not resolved at this size.`
pub fn tally(findings: &[Finding]) -> String {
    let n = |t: &str| findings.iter().filter(|f| f.verdict.tag() == t).count();
    format!(
        "{} reproduced, {} not reproduced, {} not resolved at this size (of {}).",
        n("reproduced"),
        n("not reproduced"),
        n("not resolved"),
        findings.len()
    )
}

/// `target` relative to `base` when `target` is inside it, else `target` as given.
fn relative(target: &Path, base: &Path) -> PathBuf {
    let (Ok(t), Ok(b)) = (target.canonicalize(), base.canonicalize()) else {
        return target.to_path_buf();
    };
    if let Ok(r) = t.strip_prefix(&b) {
        return r.to_path_buf();
    }
    // One level up is common (figures beside the report's folder).
    if let Some(parent) = b.parent()
        && let Ok(r) = t.strip_prefix(parent)
    {
        return Path::new("..").join(r);
    }
    t
}

fn html_escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

/// Inline Markdown of the report's cells: `**bold**` and `` `code` `` become tags; the rest is escaped.
fn inline(s: &str) -> String {
    let e = html_escape(s);
    // Backticks in pairs become code spans; an odd count is left as written.
    let coded = if e.matches('`').count().is_multiple_of(2) {
        e.split('`')
            .enumerate()
            .map(|(k, part)| {
                if k % 2 == 1 {
                    format!("<code>{part}</code>")
                } else {
                    part.to_string()
                }
            })
            .collect::<String>()
    } else {
        e.clone()
    };
    let mut out = String::new();
    let e = coded;
    let mut bold = false;
    let mut rest = e.as_str();
    while let Some(k) = rest.find("**") {
        out += &rest[..k];
        out += if bold { "</strong>" } else { "<strong>" };
        bold = !bold;
        rest = &rest[k + 2..];
    }
    out += rest;
    if bold {
        out += "</strong>";
    }
    out
}

fn html_table(header: &[String], rows: &[Vec<String>], class: &str) -> String {
    let mut s = format!("<table class=\"{class}\"><thead><tr>");
    for h in header {
        let _ = write!(s, "<th>{}</th>", inline(h));
    }
    s += "</tr></thead><tbody>";
    for r in rows {
        s += "<tr>";
        for c in r {
            let _ = write!(s, "<td>{}</td>", inline(c));
        }
        s += "</tr>";
    }
    s += "</tbody></table>";
    s
}

fn verdict_class(v: &Verdict) -> &'static str {
    match v {
        Verdict::Reproduced => "yes",
        Verdict::NotReproduced => "no",
        Verdict::NotResolved(_) => "open",
    }
}

const STYLE: &str = "body{font-family:sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222}\
table{border-collapse:collapse;margin:0.5em 0 1.2em;font-size:0.9em}\
td,th{border:1px solid #bbb;padding:0.25em 0.5em;vertical-align:top}th{background:#eee}\
tr.yes td:last-child{background:#d9f2d9}tr.no td:last-child{background:#f7d4d4}tr.open td:last-child{background:#fcf1cf}\
figure{margin:1.5em 0}figure img{max-width:100%;border:1px solid #ddd}figcaption{font-style:italic}";

/// The report as one HTML page with every figure embedded (SVG as a base64 data URI). A missing figure
/// file is an error naming it.
pub fn html(findings: &[Finding], ctx: &Context) -> Result<String> {
    let mut s = format!(
        "<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>{}</title><style>{STYLE}</style></head><body>",
        html_escape(&ctx.title)
    );
    let _ = write!(s, "<h1>{}</h1>", html_escape(&ctx.title));
    for p in &ctx.campaign {
        let _ = write!(s, "<p>{}</p>", inline(p));
    }
    for (heading, paragraphs, tables) in &ctx.sections {
        let _ = write!(s, "<h2>{}</h2>", html_escape(heading));
        for p in paragraphs {
            let _ = write!(s, "<p>{}</p>", inline(p));
        }
        for d in tables {
            let _ = write!(s, "<p><em>{}</em></p>", inline(&d.caption));
            s += &html_table(&d.header, &d.rows, "detail");
        }
    }
    s += "<h2>Findings</h2><table class=\"findings\"><thead><tr><th></th><th>paper (section)</th><th>measured</th>\
          <th>value ± error</th><th>verdict</th></tr></thead><tbody>";
    for f in findings {
        let _ = write!(
            s,
            "<tr class=\"{}\"><td><a href=\"#{}\">{}</a></td><td>{} ({})</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            verdict_class(&f.verdict),
            f.id,
            f.id,
            inline(f.claim),
            f.section,
            inline(&f.measured),
            inline(&f.value),
            inline(&f.verdict.label())
        );
    }
    let _ = write!(s, "</tbody></table><p>{}</p>", inline(&tally(findings)));
    for f in findings {
        let _ = write!(s, "<h3 id=\"{}\">{} — {}</h3>", f.id, f.id, inline(f.claim));
        let _ = write!(s, "<p>Verdict: {}</p>", inline(&f.verdict.label()));
        for d in &f.details {
            let _ = write!(s, "<p><em>{}</em></p>", inline(&d.caption));
            s += &html_table(&d.header, &d.rows, "detail");
        }
        if !f.notes.is_empty() {
            s += "<ul>";
            for n in &f.notes {
                let _ = write!(s, "<li>{}</li>", inline(n));
            }
            s += "</ul>";
        }
    }
    if !ctx.figures.is_empty() {
        s += "<h2>Figures</h2>";
        for (stem, caption) in &ctx.figures {
            // SVG: a fifth of the PNG's bytes, and sharp at any zoom.
            let path = ctx.figures_dir.join(format!("{stem}.svg"));
            let bytes = std::fs::read(&path).map_err(|e| Error::io(&path, e))?;
            let data = base64::engine::general_purpose::STANDARD.encode(bytes);
            let _ = write!(
                s,
                "<figure id=\"{stem}\"><img alt=\"{}\" src=\"data:image/svg+xml;base64,{data}\"><figcaption>{}</figcaption></figure>",
                html_escape(caption),
                inline(caption)
            );
        }
    }
    if !ctx.notes.is_empty() {
        s += "<h2>Notes on the inputs</h2><ul>";
        for n in &ctx.notes {
            let _ = write!(s, "<li>{}</li>", inline(n));
        }
        s += "</ul>";
    }
    s += "</body></html>\n";
    Ok(s)
}

/// Writes report.md and report.html into `out_dir` (created if missing), each atomically.
pub fn write_report(findings: &[Finding], ctx: &Context, out_dir: &Path) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(out_dir).map_err(|e| Error::io(out_dir, e))?;
    let md = markdown(findings, ctx, out_dir);
    let page = html(findings, ctx)?;
    let (pm, ph) = (out_dir.join("report.md"), out_dir.join("report.html"));
    atomic_write(&pm, md.as_bytes())?;
    atomic_write(&ph, page.as_bytes())?;
    Ok(vec![pm, ph])
}
