//! The data flows one way — sim → run → io → analysis → ensemble → plot → report, with cli and perf on
//! top — so no module imports one above it; interop (imports, exports) sits on io and never names sim or
//! run; ensemble reads the stage tables through io, never through analysis, and plot reads no stage driver.
//! Read from the sources as text: a `crate::…` path (also inside `crate::{…}` groups, over several lines)
//! into a forbidden module fails here, naming the file and line.

use std::path::Path;

/// Each layer of the flow and the module paths it must not name (a path forbids itself and below).
const RULES: [(&str, &[&str]); 8] = [
    (
        "sim",
        &[
            "run", "io", "analysis", "ensemble", "plot", "report", "cli", "perf",
        ],
    ),
    ("run", &["analysis", "ensemble", "plot", "report", "cli", "perf"]),
    (
        "io",
        &[
            "sim", "run", "analysis", "ensemble", "plot", "report", "cli", "perf",
        ],
    ),
    (
        "analysis",
        &["sim", "run", "ensemble", "plot", "report", "cli", "perf"],
    ),
    (
        "ensemble",
        &["sim", "run", "analysis", "plot", "report", "cli", "perf"],
    ),
    (
        "plot",
        &["sim", "run", "analysis::stages", "report", "cli", "perf"],
    ),
    // The last sink reads what is below it; of the run driver only the configuration's types, to
    // recognise a stored run.toml's settle by its parsed values.
    (
        "report",
        &[
            "sim::engine",
            "run::simulate",
            "run::campaign",
            "run::checkpoint",
            "analysis::stages",
            "cli",
            "perf",
        ],
    ),
    // Imports and exports replicate the data contract through io, never by calling the simulator.
    ("interop", &["sim", "run", "plot", "report", "cli", "perf"]),
];

fn rust_files(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// Whether `path` (after `crate::`) names `rule` or a module below it.
fn names(path: &str, rule: &str) -> bool {
    path == rule || path.starts_with(&format!("{rule}::"))
}

/// The paths a `crate::{…}` group names, nested groups flattened (`{a::{b, c}}` names `a::b`, `a::c`).
fn group_paths(prefix: &str, body: &str, out: &mut Vec<String>) {
    let (mut depth, mut start) = (0usize, 0usize);
    let mut items = Vec::new();
    for (k, ch) in body.char_indices() {
        match ch {
            '{' => depth += 1,
            '}' => depth = depth.saturating_sub(1),
            ',' if depth == 0 => {
                items.push(&body[start..k]);
                start = k + 1;
            }
            _ => {}
        }
    }
    items.push(&body[start..]);
    for item in items.iter().map(|i| i.trim()).filter(|i| !i.is_empty()) {
        match item.find("::{") {
            Some(k) if item.ends_with('}') => group_paths(
                &format!("{prefix}{}::", &item[..k]),
                &item[k + 3..item.len() - 1],
                out,
            ),
            _ => out.push(format!("{prefix}{item}")),
        }
    }
}

/// Lines (1-based) of `text` that name one of `forbidden` through a `crate::` path.
fn violations(text: &str, forbidden: &[&str]) -> Vec<usize> {
    // Comments out, line structure kept (so positions map back to lines).
    let code: String = text
        .lines()
        .map(|l| l.split("//").next().unwrap_or(""))
        .collect::<Vec<_>>()
        .join("\n");
    let line_of = |pos: usize| code[..pos].matches('\n').count() + 1;
    let mut bad = Vec::new();
    for (pos, _) in code.match_indices("crate::") {
        let rest = &code[pos + "crate::".len()..];
        let paths = if let Some(body) = rest.strip_prefix('{') {
            let (mut depth, mut end) = (1usize, body.len());
            for (k, ch) in body.char_indices() {
                match ch {
                    '{' => depth += 1,
                    '}' => {
                        depth -= 1;
                        if depth == 0 {
                            end = k;
                            break;
                        }
                    }
                    _ => {}
                }
            }
            let mut out = Vec::new();
            group_paths("", &body[..end], &mut out);
            out
        } else {
            let end = rest
                .find(|c: char| !(c.is_alphanumeric() || c == '_' || c == ':'))
                .unwrap_or(rest.len());
            vec![rest[..end].trim_end_matches(':').to_string()]
        };
        if paths.iter().any(|p| forbidden.iter().any(|r| names(p, r))) {
            bad.push(line_of(pos));
        }
    }
    bad
}

#[test]
fn imports_point_down_the_flow() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut bad = Vec::new();
    for (module, forbidden) in RULES {
        let mut files = Vec::new();
        rust_files(&src.join(module), &mut files);
        assert!(!files.is_empty(), "src/{module}/ has no sources");
        for f in files {
            let text = std::fs::read_to_string(&f).unwrap();
            for n in violations(&text, forbidden) {
                let line = text.lines().nth(n - 1).unwrap_or("").trim();
                bad.push(format!("{}:{n}: {line}", f.display()));
            }
        }
    }
    assert!(bad.is_empty(), "imports against the flow:\n{}", bad.join("\n"));
}

#[test]
fn the_checker_catches_every_form_of_an_import_against_the_flow() {
    let rules: &[&str] = &["run", "analysis::stages"];
    // Each bad form, on the line where it starts.
    for (text, line) in [
        ("use crate::run::simulate::read_run_config;", 1),
        ("use crate::run;", 1),
        ("let x = crate::run::config::RunConfig::default();", 1),
        ("use crate::{io::schema, run::simulate};", 1),
        (
            "//! doc\nuse crate::{\n    io::schema,\n    run::{config, simulate},\n};",
            2,
        ),
        (
            "use crate::{analysis::{layer::LayerParams, stages::read_input}};",
            1,
        ),
        ("use crate::analysis::stages;", 1),
    ] {
        assert_eq!(violations(text, rules), vec![line], "{text}");
    }
    // What is allowed: modules below, a sibling of a forbidden path, names that only start alike, comments.
    for text in [
        "use crate::io::run_dir::find_runs;",
        "use crate::analysis::layer::LayerParams;",
        "use crate::{io::schema, analysis::layer};",
        "use crate::runner::X;",
        "// use crate::run::simulate;",
    ] {
        assert!(violations(text, rules).is_empty(), "{text}");
    }
}
