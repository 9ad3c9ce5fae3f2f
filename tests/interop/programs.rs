//! Running LAMMPS and LIGGGHTS on the inputs of the project, and reading their dumps and logs.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use super::*;

/// The program on PATH, or None with the message saying the test is skipped.
pub(super) fn program(name: &str, package: &str) -> Option<PathBuf> {
    let found = std::env::var_os("PATH").and_then(|p| {
        std::env::split_paths(&p)
            .map(|d| d.join(name))
            .find(|f| f.is_file())
    });
    if found.is_none() {
        // Under CI a missing program is a failure: a suite cannot pass by skipping what it exists to run.
        assert!(
            std::env::var_os("CI").is_none(),
            "`{name}` is not installed and CI is set (Debian: apt-get install {package}; .ci/run installs it)"
        );
        eprintln!(
            "SKIPPED: `{name}` is not installed (Debian: apt-get install {package}; .ci/run installs it)"
        );
    }
    found
}

pub(super) fn run_program(bin: &Path, dir: &Path, input: &str, log: &str) {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests").join(input);
    // A private copy: LAMMPS re-reads its input on every `jump SELF`.
    std::fs::copy(&src, dir.join("in.case")).unwrap();
    let o = Command::new(bin)
        .current_dir(dir)
        .env("OMP_NUM_THREADS", "1")
        .args([
            "-in",
            "in.case",
            "-var",
            "init",
            "init.data",
            "-log",
            log,
            "-screen",
            "none",
        ])
        .output()
        .unwrap();
    let tail = std::fs::read_to_string(dir.join(log)).unwrap_or_default();
    assert!(
        o.status.success() && tail.contains("ALLDONE"),
        "{}: {}",
        bin.display(),
        &tail[tail.len().saturating_sub(3000)..]
    );
}

/// A dilute column of `n` grains on a jittered lattice (deterministic), as a data file with the box `lo`.
pub(super) fn write_init(path: &Path, n: usize, lo: [f64; 3], hi_margin: f64) {
    let mut state = 12345u64;
    let mut jitter = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((state >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.1
    };
    let per_row = 6;
    let mut text = String::new();
    let mut top: f64 = 0.0;
    let mut rows = Vec::new();
    for k in 0..n {
        let (i, j) = (k % per_row, k / per_row);
        let x = 0.7 + i as f64 * (WIDTH - 1.4) / (per_row - 1) as f64 + jitter();
        let y = 0.55 + jitter();
        let z = 0.7 + j as f64 * 1.25;
        top = top.max(z);
        rows.push(format!("{} 1 1.0 1.909859317 {x:.6} {y:.6} {z:.6}\n", k + 1));
    }
    text.push_str(&format!(
        "dilute column\n\n{n} atoms\n1 atom types\n\n{} {} xlo xhi\n{} {} ylo yhi\n{} {} zlo zhi\n\nAtoms # sphere\n\n",
        lo[0],
        WIDTH - lo[0],
        lo[1],
        1.1 - lo[1],
        lo[2],
        top + hi_margin
    ));
    text.extend(rows);
    std::fs::write(path, text).unwrap();
}

/// One frame of a dump written by the programs: column names and rows (an independent reader).
pub(super) fn read_dump(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let mut cols = Vec::new();
    for l in lines.by_ref() {
        if let Some(c) = l
            .strip_prefix("ITEM: ATOMS")
            .or_else(|| l.strip_prefix("ITEM: ENTRIES"))
        {
            cols = c.split_whitespace().map(String::from).collect();
            break;
        }
    }
    let rows = lines
        .map(|l| l.split_whitespace().map(|t| t.parse().unwrap()).collect())
        .collect();
    (cols, rows)
}

/// Positions by atom id.
pub(super) fn positions(path: &Path) -> HashMap<u64, [f64; 3]> {
    let (cols, rows) = read_dump(path);
    let at = |n: &str| cols.iter().position(|c| c == n).unwrap();
    let (id, x, y, z) = (at("id"), at("x"), at("y"), at("z"));
    rows.iter().map(|r| (r[id] as u64, [r[x], r[y], r[z]])).collect()
}
