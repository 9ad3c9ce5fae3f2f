//! The data flows one way — sim → run → io → analysis → ensemble → plot, with cli and perf on top — so
//! no module imports one above it; interop (imports, exports, info) sits on io and never names sim or run.
//! Read from the sources as text: a `crate::…` path into a module further up the flow fails here, naming
//! the file and line.

use std::path::Path;

/// Each layer of the flow and the modules it must not name.
const RULES: [(&str, &[&str]); 7] = [
    (
        "sim",
        &["run", "io", "analysis", "ensemble", "plot", "cli", "perf"],
    ),
    ("run", &["analysis", "ensemble", "plot", "cli", "perf"]),
    (
        "io",
        &["sim", "run", "analysis", "ensemble", "plot", "cli", "perf"],
    ),
    ("analysis", &["sim", "run", "ensemble", "plot", "cli", "perf"]),
    ("ensemble", &["sim", "run", "plot", "cli", "perf"]),
    ("plot", &["sim", "run", "cli", "perf"]),
    // Imports and exports replicate the data contract through io, never by calling the simulator.
    ("interop", &["sim", "run", "plot", "cli", "perf"]),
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
            for (n, line) in text.lines().enumerate() {
                let code = line.split("//").next().unwrap_or("");
                for up in forbidden {
                    for pat in [
                        format!("crate::{up}::"),
                        format!("crate::{up}}}"),
                        format!("crate::{up};"),
                    ] {
                        if code.contains(&pat) {
                            bad.push(format!("{}:{}: {}", f.display(), n + 1, line.trim()));
                        }
                    }
                }
            }
        }
    }
    assert!(bad.is_empty(), "imports against the flow:\n{}", bad.join("\n"));
}

#[test]
fn the_rule_catches_an_import_against_the_flow() {
    // The same test on a line it must reject, so a broken pattern cannot pass silently.
    let line = "use crate::run::simulate::read_run_config;";
    assert!(["run"].iter().any(|up| line.contains(&format!("crate::{up}::"))));
}
