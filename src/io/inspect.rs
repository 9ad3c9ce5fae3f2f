//! `tapas info`: what a run directory or a campaign tree holds, native or imported — systems,
//! realizations, taps per Γ, complete and incomplete runs, flagged taps, the stages already run with their
//! parameters, sizes on disk — as one screen of text or as JSON.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use serde::Serialize;

use crate::error::{Error, Result};
use crate::io::parquet::read_metadata;
use crate::io::run_dir::{find_run_dirs, read_run_info};
use crate::io::schema::{self, run_col};
use crate::io::table::Table;

/// One stage output of a run.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct StageInfo {
    /// File name.
    pub file: String,
    /// Its `tapas.stage_params` metadata (empty when absent).
    pub params: String,
}

/// What one run directory holds.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct RunSummary {
    /// Path relative to the inspected root ("." for the root itself).
    pub path: String,
    /// Whether taps.parquet is present (a complete run).
    pub complete: bool,
    /// Grains N (0 when run.toml cannot be read).
    pub n_grains: usize,
    /// Cell width L.
    pub width: f64,
    /// Realization index from the hive path, if any.
    pub realization: Option<u32>,
    /// `lammps`/`liggghts` for imported runs.
    pub imported_from: Option<String>,
    /// Configurations per Γ, in ramp order (Γ, count).
    pub taps_per_gamma: Vec<(f64, u32)>,
    /// Taps that did not reach the static criterion.
    pub not_static: Vec<u32>,
    /// Static taps whose rotation had not settled.
    pub rotation_not_settled: Vec<u32>,
    /// Stage outputs present.
    pub stages: Vec<StageInfo>,
    /// Bytes of every file in the directory.
    pub bytes: u64,
}

/// What a tree holds: its runs and the campaign tables at its root.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct TreeInfo {
    /// The inspected path.
    pub root: String,
    /// Runs, sorted by path.
    pub runs: Vec<RunSummary>,
    /// Campaign tables at the root (realizations_, ensemble_, collapse_ files).
    pub campaign_tables: Vec<String>,
    /// Bytes under the root.
    pub bytes: u64,
}

fn dir_bytes(dir: &Path, recursive: bool) -> u64 {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return 0;
    };
    entries
        .filter_map(|e| e.ok())
        .map(|e| match e.metadata() {
            Ok(m) if m.is_file() => m.len(),
            Ok(m) if m.is_dir() && recursive => dir_bytes(&e.path(), true),
            _ => 0,
        })
        .sum()
}

fn summarize(root: &Path, dir: &Path) -> Result<RunSummary> {
    let rel = dir.strip_prefix(root).unwrap_or(dir).display().to_string();
    let info = read_run_info(dir)?;
    let table: toml::Table = info.text.parse().unwrap_or_default();
    let imported_from = table
        .get("import")
        .and_then(|i| i.get("program"))
        .and_then(|p| p.as_str())
        .map(str::to_string);
    let realization = dir
        .file_name()
        .and_then(|n| n.to_str())
        .and_then(|n| n.strip_prefix(&format!("{}=", schema::hive::REALIZATION)))
        .and_then(|v| v.parse().ok());
    let mut s = RunSummary {
        path: if rel.is_empty() { ".".into() } else { rel },
        complete: dir.join(schema::TAPS_FILE).is_file(),
        n_grains: info.n_grains,
        width: info.width,
        realization,
        imported_from,
        taps_per_gamma: Vec::new(),
        not_static: Vec::new(),
        rotation_not_settled: Vec::new(),
        stages: Vec::new(),
        bytes: dir_bytes(dir, true),
    };
    if !s.complete {
        return Ok(s);
    }
    let taps = Table::read(&dir.join(schema::TAPS_FILE), &schema::taps_schema())?;
    let (tap, gamma) = (taps.u32(run_col::TAP)?, taps.f64(run_col::GAMMA)?);
    let (stat, rot) = (
        taps.bools(run_col::REACHED_STATIC)?,
        taps.bools(run_col::ROTATION_SETTLED)?,
    );
    for k in 0..taps.len() {
        match s.taps_per_gamma.iter_mut().find(|(g, _)| *g == gamma[k]) {
            Some((_, n)) => *n += 1,
            None => s.taps_per_gamma.push((gamma[k], 1)),
        }
        if !stat[k] {
            s.not_static.push(tap[k]);
        } else if !rot[k] {
            s.rotation_not_settled.push(tap[k]);
        }
    }
    let mut files: Vec<String> = std::fs::read_dir(dir)
        .map_err(|e| Error::io(dir, e))?
        .filter_map(|e| e.ok().map(|e| e.file_name().to_string_lossy().into_owned()))
        .filter(|n| n.ends_with(".parquet"))
        .filter(|n| ![schema::TAPS_FILE, schema::CONFIGS_FILE, schema::CONTACTS_FILE].contains(&n.as_str()))
        .collect();
    files.sort();
    for file in files {
        let params = read_metadata(&dir.join(&file))
            .ok()
            .and_then(|m| {
                m.into_iter()
                    .find(|(k, _)| k == crate::io::schema::metadata::STAGE_PARAMS)
                    .map(|(_, v)| v)
            })
            .unwrap_or_default();
        s.stages.push(StageInfo { file, params });
    }
    Ok(s)
}

/// Inspects a run directory or a campaign tree.
pub fn inspect(root: &Path) -> Result<TreeInfo> {
    if !root.is_dir() {
        return Err(Error::Format {
            path: root.to_path_buf(),
            what: "not a directory".into(),
        });
    }
    let dirs = find_run_dirs(root)?;
    if dirs.is_empty() {
        return Err(Error::Format {
            path: root.to_path_buf(),
            what:
                "no run found (no run.toml below it; make one with `tapas simulate` or `tapas import lammps`)"
                    .into(),
        });
    }
    let runs = dirs
        .iter()
        .map(|d| summarize(root, d))
        .collect::<Result<Vec<_>>>()?;
    let mut campaign_tables: Vec<String> = std::fs::read_dir(root)
        .map_err(|e| Error::io(root, e))?
        .filter_map(|e| e.ok().map(|e| e.file_name().to_string_lossy().into_owned()))
        .filter(|n| {
            n.ends_with(".parquet")
                && ["realizations_", "ensemble_", "collapse_"]
                    .iter()
                    .any(|p| n.starts_with(p))
        })
        .collect();
    campaign_tables.sort();
    Ok(TreeInfo {
        root: root.display().to_string(),
        runs,
        campaign_tables,
        bytes: dir_bytes(root, true),
    })
}

fn human(bytes: u64) -> String {
    let b = bytes as f64;
    match bytes {
        0..1_000 => format!("{bytes} B"),
        1_000..1_000_000 => format!("{:.1} kB", b / 1e3),
        1_000_000..1_000_000_000 => format!("{:.1} MB", b / 1e6),
        _ => format!("{:.2} GB", b / 1e9),
    }
}

fn list(v: &[u32]) -> String {
    let shown: Vec<String> = v.iter().take(8).map(u32::to_string).collect();
    let more = if v.len() > 8 {
        format!(" … ({} in all)", v.len())
    } else {
        String::new()
    };
    format!("{}{more}", shown.join(","))
}

/// The one-screen text: one block per system (L, N), its realizations, taps per Γ, flags and stages.
pub fn render(t: &TreeInfo) -> String {
    let mut systems: BTreeMap<(u64, usize), Vec<&RunSummary>> = BTreeMap::new();
    for r in &t.runs {
        systems
            .entry((r.width.to_bits(), r.n_grains))
            .or_default()
            .push(r);
    }
    let complete = t.runs.iter().filter(|r| r.complete).count();
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{}: {} run(s), {complete} complete, {} incomplete; {} system(s); {} on disk",
        t.root,
        t.runs.len(),
        t.runs.len() - complete,
        systems.len(),
        human(t.bytes)
    );
    for ((w, n), runs) in &systems {
        let width = f64::from_bits(*w);
        let h = super::run_dir::nominal_height(*n, width);
        let reals: Vec<u32> = runs.iter().filter_map(|r| r.realization).collect();
        let _ = writeln!(
            s,
            "L = {width}, N = {n} (h = {h}): {} run(s){}",
            runs.len(),
            if reals.is_empty() {
                String::new()
            } else {
                format!(", realizations {}", list(&reals))
            }
        );
        for r in runs {
            let from = r
                .imported_from
                .as_deref()
                .map(|p| format!(" [imported from {p}]"))
                .unwrap_or_default();
            if !r.complete {
                let _ = writeln!(
                    s,
                    "  {}: INCOMPLETE (no taps.parquet), {}{from}",
                    r.path,
                    human(r.bytes)
                );
                continue;
            }
            let gammas: Vec<String> = r.taps_per_gamma.iter().map(|(g, k)| format!("{g}×{k}")).collect();
            let _ = writeln!(
                s,
                "  {}: taps Γ×K {}; {}{from}",
                r.path,
                gammas.join(" "),
                human(r.bytes)
            );
            let flags: Vec<String> = [
                ("not static", &r.not_static),
                ("rotation not settled", &r.rotation_not_settled),
            ]
            .iter()
            .filter(|(_, taps)| !taps.is_empty())
            .map(|(what, taps)| format!("{what}: taps {}", list(taps)))
            .collect();
            if !flags.is_empty() {
                let _ = writeln!(s, "    flagged {}", flags.join("; "));
            }
            if !r.stages.is_empty() {
                let names: Vec<String> = r
                    .stages
                    .iter()
                    .map(|st| st.file.trim_end_matches(".parquet").to_string())
                    .collect();
                let _ = writeln!(s, "    stages: {}", names.join(" "));
            }
        }
    }
    // One native run: the command that makes it again from its own record.
    if let [r] = &t.runs[..]
        && r.imported_from.is_none()
    {
        let root = Path::new(&t.root);
        let dir = if r.path == "." {
            root.to_path_buf()
        } else {
            root.join(&r.path)
        };
        let record = dir.join(crate::io::run_dir::RUN_TOML);
        let _ = writeln!(
            s,
            "re-make: tapas simulate --config {} --out NEW_RUN",
            record.display()
        );
    }
    if let Some(r) = t.runs.iter().find(|r| !r.stages.is_empty()) {
        let _ = writeln!(s, "stage parameters ({}):", r.path);
        for st in r.stages.iter().filter(|st| !st.params.is_empty()) {
            let _ = writeln!(s, "  {}: {}", st.file, st.params);
        }
    }
    if !t.campaign_tables.is_empty() {
        let _ = writeln!(s, "campaign tables: {}", t.campaign_tables.join(" "));
    }
    s
}
