//! LAMMPS and LIGGGHTS runs imported into run directories and analysed by every stage, checked against a
//! computation of φ_conf and Tr Σ written here from the dump files (half-plane Voronoi cells, contact sums),
//! z_cm against the log; the round trip tapas → LAMMPS data file → LAMMPS `run 0` → import; extended XYZ
//! read by ASE. A test whose program is not installed says so and passes (CI installs them all).
//!
//! - `programs`: running LAMMPS and LIGGGHTS, reading their dumps and logs;
//! - `independent`: φ_conf and Tr Σ computed from the dump files alone;
//! - `runs`: a LAMMPS and a LIGGGHTS tapping run imported and taken through every stage;
//! - `round_trip`: tapas → LAMMPS data file → LAMMPS → tapas, and ASE reading the XYZ export.

mod independent;
mod programs;
mod round_trip;
mod runs;

use independent::*;
use programs::*;
use round_trip::check_xyz_with_ase;

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use tapas::io::schema::{self, run_col};
use tapas::io::table::Table;

const TAPAS: &str = env!("CARGO_BIN_EXE_tapas");

const LAYER: &str = "D3_T4_M2";

const WIDTH: f64 = 8.3;

fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tapas-interop-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn tapas(args: &[&str]) -> String {
    let o = Command::new(TAPAS).args(args).output().unwrap();
    assert!(
        o.status.success(),
        "tapas {args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn table(path: &Path, schema: arrow::datatypes::SchemaRef) -> Table {
    Table::read(path, &schema).unwrap()
}

/// Layer members (grain ids) per tap.
fn members(run: &Path) -> HashMap<u32, Vec<u32>> {
    let t = table(&run.join(schema::layer_file(LAYER)), schema::layer_schema());
    let g = t.u32(run_col::GRAIN).unwrap();
    t.groups(run_col::TAP)
        .unwrap()
        .into_iter()
        .map(|(k, r)| (k, g[r].to_vec()))
        .collect()
}

/// `SETTLED` / `TAPRESULT` lines of a log as key–value maps.
fn log_lines(path: &Path) -> Vec<HashMap<String, String>> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .filter(|l| l.starts_with("TAPRESULT ") || l.starts_with("SETTLED "))
        .map(|l| {
            l.split_whitespace()
                .skip(1)
                .filter_map(|t| t.split_once('='))
                .map(|(k, v)| (k.into(), v.into()))
                .collect()
        })
        .collect()
}

/// Γ of tap `tap` from the dump file names in `dir` (`cfg.G<gamma>.k<tap>.txt`).
fn expected_gamma(dir: &Path, tap: u32) -> f64 {
    std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.file_name().to_string_lossy().into_owned()))
        .find_map(|n| {
            n.strip_suffix(&format!(".k{tap}.txt"))?
                .strip_prefix("cfg.G")?
                .parse()
                .ok()
        })
        .unwrap()
}

fn stages(tree: &Path) {
    tapas(&["surface", s(tree)]);
    tapas(&["layer", s(tree), "--depth", "3", "--thickness", "4"]);
    tapas(&["voronoi", s(tree), "--layer", LAYER]);
    tapas(&["stress", s(tree)]);
    tapas(&["observables", s(tree), "--layer", LAYER]);
}
