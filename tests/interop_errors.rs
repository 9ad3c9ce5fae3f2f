//! Malformed LAMMPS dumps given to `tapas import lammps`: each is rejected with an error naming the file
//! and the line, and nothing is left behind. Good inputs too: a gzip-compressed dump imports with its
//! checksum in the provenance and its contacts rebuilt as tapas stores them; a 2D dump maps y to vertical.

use std::path::{Path, PathBuf};
use std::process::Command;

use tapas::io::parquet::read_metadata;
use tapas::io::schema::{self, run_col};
use tapas::io::table::Table;

const TAPAS: &str = env!("CARGO_BIN_EXE_tapas");

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/interop")
        .join(name)
}

fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tapas-interop-err-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Imports `configs` (one manifest row per frame: tap k, Γ 1) with optional `contacts` into a fresh
/// directory; returns (success, stderr, output directory).
fn import(name: &str, configs: &[&str], contacts: Option<&str>) -> (bool, String, PathBuf) {
    let dir = tmpdir(name);
    let mut manifest = String::from("file,gamma,tap\n");
    for (k, c) in configs.iter().enumerate() {
        manifest.push_str(&format!("{},1,{k}\n", fixture(c).display()));
    }
    std::fs::write(dir.join("manifest.csv"), manifest).unwrap();
    let out = dir.join("run");
    let mut args: Vec<String> = ["import", "lammps", "--manifest"].map(String::from).to_vec();
    args.push(dir.join("manifest.csv").display().to_string());
    args.extend(["--width", "4", "--out"].map(String::from));
    args.push(out.display().to_string());
    if let Some(c) = contacts {
        args.push("--contacts".into());
        args.push(fixture(c).display().to_string());
    }
    let o = Command::new(TAPAS).args(&args).output().unwrap();
    (
        o.status.success(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
        out,
    )
}

fn rejected(name: &str, configs: &[&str], contacts: Option<&str>, file: &str, what: &[&str]) {
    let (ok, err, out) = import(name, configs, contacts);
    assert!(!ok, "{name}: accepted");
    assert!(err.contains(file), "{name}: the error names {file}: {err}");
    for w in what {
        assert!(err.contains(w), "{name}: `{w}` missing from: {err}");
    }
    assert!(!err.contains("panicked"), "{err}");
    let parent = out.parent().unwrap();
    let left: Vec<_> = std::fs::read_dir(parent)
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name())
        .collect();
    assert_eq!(
        left,
        vec![std::ffi::OsString::from("manifest.csv")],
        "{name}: nothing half-written"
    );
    let _ = std::fs::remove_dir_all(parent);
}

#[test]
fn a_truncated_frame_names_file_and_line() {
    rejected(
        "truncated",
        &["truncated.txt"],
        None,
        "truncated.txt",
        &["line 12", "truncated", "2 of 3 rows"],
    );
}

#[test]
fn a_missing_column_names_file_and_line() {
    rejected(
        "column",
        &["missing_column.txt"],
        None,
        "missing_column.txt",
        &["line 9", "missing column `z`"],
    );
}

#[test]
fn duplicate_ids_name_both_lines() {
    rejected(
        "dup",
        &["duplicate_ids.txt"],
        None,
        "duplicate_ids.txt",
        &["line 12", "duplicate atom id 2", "line 11"],
    );
}

#[test]
fn a_contact_naming_an_absent_atom_names_file_and_line() {
    let what = ["line 11", "atom 7, absent from the configuration"];
    rejected(
        "absent",
        &["good.txt"],
        Some("pairs_absent_atom.txt"),
        "pairs_absent_atom.txt",
        &what,
    );
}

#[test]
fn an_atom_count_that_changes_names_file_and_line() {
    let what = ["line 13", "2 atoms", "has 3", "must not change"];
    rejected(
        "count",
        &["count_changes.txt", "count_changes.txt"],
        None,
        "count_changes.txt",
        &what,
    );
}

#[test]
fn a_frame_without_its_manifest_row_is_an_error() {
    rejected(
        "frames",
        &["count_changes.txt"],
        None,
        "count_changes.txt",
        &["2 frames", "1 configuration(s)"],
    );
}

#[test]
fn a_gzip_dump_imports_with_checksum_and_contacts() {
    use std::io::Write;
    let dir = tmpdir("gz");
    let raw = std::fs::read(fixture("good.txt")).unwrap();
    let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
    gz.write_all(&raw).unwrap();
    let bytes = gz.finish().unwrap();
    std::fs::write(dir.join("cfg.G2.5.k3.txt.gz"), &bytes).unwrap();
    let out = dir.join("run");
    let o = Command::new(TAPAS)
        .args(["import", "lammps", "--pattern", "cfg.G{gamma}.k{tap}.txt.gz"])
        .arg(&dir)
        .arg("--contacts")
        .arg(fixture("pairs.txt"))
        .args(["--width", "4", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let meta = read_metadata(&out.join(schema::TAPS_FILE)).unwrap();
    let prov = &meta
        .iter()
        .find(|(k, _)| k == tapas::io::schema::metadata::PROVENANCE)
        .unwrap()
        .1;
    let prov: serde_json::Value = serde_json::from_str(prov).unwrap();
    use sha2::Digest;
    let sha: String = sha2::Sha256::digest(&bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect();
    assert_eq!(prov["sources"][0]["sha256"], sha.as_str());
    assert!(prov["wall_contacts"].as_str().unwrap().starts_with("absent"));
    let taps = Table::read(&out.join(schema::TAPS_FILE), &schema::taps_schema()).unwrap();
    assert_eq!(
        (taps.u32(run_col::TAP).unwrap(), taps.f64(run_col::GAMMA).unwrap()),
        (&[3][..], &[2.5][..])
    );
    let c = Table::read(&out.join(schema::CONTACTS_FILE), &schema::contacts_schema()).unwrap();
    assert_eq!(
        (c.u32(run_col::I).unwrap(), c.i64(run_col::J).unwrap()),
        (&[0, 0][..], &[1, 2][..])
    );
    // Row `3 1` of the dump: force on atom 3 reversed onto grain 0, point half-way between the centres.
    let (fnx, fnz, fty) = (
        c.f64(run_col::FNX).unwrap()[1],
        c.f64(run_col::FNZ).unwrap()[1],
        c.f64(run_col::FTY).unwrap()[1],
    );
    assert!(
        (fnx + 1.0140402531267876).abs() < 1e-12 && (fnz + 1.723868430315539).abs() < 1e-12,
        "{fnx} {fnz}"
    );
    assert!((fty + 0.25).abs() < 1e-12, "{fty}");
    let (px, pz) = (c.f64(run_col::PX).unwrap()[1], c.f64(run_col::PZ).unwrap()[1]);
    assert!(
        (px - 0.75).abs() < 1e-12 && (pz - 0.925).abs() < 1e-12,
        "{px} {pz}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_two_dimensional_dump_takes_y_as_the_vertical() {
    let dir = tmpdir("planar");
    std::fs::write(
        dir.join("m.csv"),
        format!("file,gamma,tap\n{},0,0\n", fixture("planar_2d.txt").display()),
    )
    .unwrap();
    let out = dir.join("run");
    let o = Command::new(TAPAS)
        .args(["import", "lammps", "--manifest"])
        .arg(dir.join("m.csv"))
        .args([
            "--vertical",
            "y",
            "--thickness-axis",
            "z",
            "--width",
            "4",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let c = Table::read(&out.join(schema::CONFIGS_FILE), &schema::configs_schema()).unwrap();
    // Atom 3 is grain 0 (ids in sorted order); LAMMPS's y is tapas's z.
    assert_eq!(c.f64(run_col::X).unwrap(), &[2.0, 1.25]);
    assert_eq!(c.f64(run_col::Z).unwrap(), &[1.4, 0.5]);
    assert_eq!(c.f64(run_col::Y).unwrap(), &[0.0, 0.0]);
    let _ = std::fs::remove_dir_all(&dir);
}
