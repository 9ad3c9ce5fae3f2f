//! The run directory of an import: run.toml with its `[import]` table, the taps, configs and contacts tables
//! with the provenance in their metadata, built in a staging directory and renamed into place.

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::io::lock::{Access, lock_beside};
use crate::io::parquet::write_table;
use crate::io::run_dir::{HiveKeys, RUN_TOML, atomic_write};
use crate::io::schema::{self, ContactRow, TapRow, configs_batch, contacts_batch, taps_batch};

use super::import::{Config, ImportOptions, Imported};
use crate::io::schema::metadata;

/// `TREE/L=…/h=…/realization=R` for `n_grains` grains in a cell of width `width`, as campaigns name runs.
pub fn hive_dir(tree: &Path, width: f64, n_grains: usize, realization: u32) -> PathBuf {
    tree.join(HiveKeys::of_grains(width, n_grains, realization).partition())
}

/// What an import cannot know, and what tapas does instead; stored in run.toml and the provenance.
fn unknowns(
    opts: &ImportOptions,
    with_log: bool,
    with_log_cycles: bool,
    with_ke: bool,
    with_rot: bool,
) -> Vec<String> {
    let mut v = vec![
        "zcm_max: the flight's maximum is not in the dumps; stored equal to zcm_rest (eps_measured is then the ratio of consecutive rest heights, not a flight)".to_string(),
    ];
    if !with_log {
        v.push("settle_steps, static_steps: no log given; stored as 0".into());
    }
    if !with_log_cycles {
        v.push("cycle_steps: not in the log; round(2π/(ω dt)) for Γ > 0, 0 for Γ = 0".into());
    }
    if !with_ke && !with_log {
        v.push(
            "ke_trans, ke_rot: no velocities in the dumps and no log; stored as 0, taps assumed static"
                .into(),
        );
    } else if !with_rot && !with_log {
        v.push("ke_rot: no omegax omegay omegaz in the dumps and no log; stored as 0".into());
    }
    if opts.contacts.is_empty() {
        v.push("contacts: none given; contacts.parquet is empty and Σ is zero".into());
    }
    v
}

/// Wall contacts are not in `pair/local`: what that changes, in words.
pub const WALLS_ABSENT: &str = "absent: LAMMPS compute pair/local and LIGGGHTS compute pair/gran/local list grain-grain \
pairs only, so the wall terms of Σ are missing. A front/back wall contact has its lever arm along y, so it changes only \
Σ_yx, Σ_yy, Σ_yz (not Tr Σ = Σ_xx + Σ_zz) of the grains touching those walls; a side-wall contact changes the x row \
(Σ_xx in Tr Σ) of grains within one diameter of x = 0 or L, a base contact the z row (Σ_zz in Tr Σ) of the bottom grains: \
a layer 2 d from the side walls and above the base has its Tr Σ complete. Coordination numbers count grain-grain contacts only.";

pub(super) fn write_run(
    opts: &ImportOptions,
    configs: &[Config],
    contacts: &[Vec<ContactRow>],
    rows: &[TapRow],
    sources: Vec<serde_json::Value>,
    (with_log, with_log_cycles): (bool, bool),
) -> Result<Imported> {
    let n = configs[0].ids.len();
    let with_ke = configs.iter().all(|c| c.ke.is_some());
    let with_rot = configs.iter().all(|c| c.ke.is_some_and(|k| k.1.is_some()));
    let unknown = unknowns(opts, with_log, with_log_cycles, with_ke, with_rot);
    let axis = |a: usize| ["x", "y", "z"][a];
    let mut import = toml::Table::new();
    import.insert("program".into(), opts.program.clone().into());
    import.insert(
        "importer".into(),
        format!("tapas import lammps {}", env!("CARGO_PKG_VERSION")).into(),
    );
    import.insert("width_axis".into(), axis(opts.axes.0[0]).into());
    import.insert("thickness_axis".into(), axis(opts.axes.0[1]).into());
    import.insert("vertical_axis".into(), axis(opts.axes.0[2]).into());
    import.insert("ke_threshold".into(), opts.ke_threshold.into());
    import.insert("wall_contacts".into(), WALLS_ABSENT.into());
    import.insert(
        "unknown".into(),
        toml::Value::Array(unknown.iter().map(|s| s.clone().into()).collect()),
    );
    let mut model = toml::Table::new();
    model.insert("width".into(), opts.width.into());
    model.insert("thickness".into(), opts.thickness.into());
    let mut run = toml::Table::new();
    run.insert("n_grains".into(), (n as i64).into());
    run.insert("model".into(), model.into());
    run.insert("import".into(), import.into());
    let run_json = serde_json::to_value(&run).unwrap_or_default();
    let provenance = serde_json::json!({
        "importer": format!("tapas import lammps {}", env!("CARGO_PKG_VERSION")),
        "program": opts.program,
        "sources": sources,
        "wall_contacts": WALLS_ABSENT,
        "unknown": unknown,
    });
    let meta = |table: &str| {
        vec![
            (metadata::TABLE.to_string(), table.to_string()),
            (metadata::RUN.to_string(), run_json.to_string()),
            (metadata::PROVENANCE.to_string(), provenance.to_string()),
        ]
    };
    // One importer per target: a second one stops before touching the first's staging directory.
    if let Some(parent) = opts.out.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).map_err(|e| Error::io(parent, e))?;
    }
    let _lock = lock_beside(&opts.out, Access::Exclusive)?;
    let stage = staging_dir(opts)?;
    let result = (|| {
        let toml_text = format!(
            "tapas_version = \"{}\"\n{}",
            env!("CARGO_PKG_VERSION"),
            toml::to_string(&run).unwrap_or_default()
        );
        atomic_write(&stage.join(RUN_TOML), toml_text.as_bytes())?;
        let cb: Vec<_> = configs
            .iter()
            .map(|c| configs_batch(c.entry.tap, &c.xyz))
            .collect();
        write_table(
            &stage.join(schema::CONFIGS_FILE),
            schema::configs_schema(),
            &meta("configs"),
            &cb,
        )?;
        let kb: Vec<_> = configs
            .iter()
            .zip(contacts)
            .map(|(c, k)| contacts_batch(c.entry.tap, k))
            .collect();
        write_table(
            &stage.join(schema::CONTACTS_FILE),
            schema::contacts_schema(),
            &meta("contacts"),
            &kb,
        )?;
        write_table(
            &stage.join(schema::TAPS_FILE),
            schema::taps_schema(),
            &meta("taps"),
            &[taps_batch(rows)],
        )?;
        if opts.out.exists() {
            std::fs::remove_dir_all(&opts.out).map_err(|e| Error::io(&opts.out, e))?;
        }
        std::fs::rename(&stage, &opts.out).map_err(|e| Error::io(&opts.out, e))
    })();
    if result.is_err() {
        let _ = std::fs::remove_dir_all(&stage);
    }
    result?;
    Ok(Imported {
        dir: opts.out.clone(),
        grains: n,
        configs: configs.len(),
        contacts: contacts.iter().map(Vec::len).sum(),
    })
}

/// A fresh staging directory next to the output; the output itself must be absent, empty, or (with
/// `force`) a run directory.
fn staging_dir(opts: &ImportOptions) -> Result<PathBuf> {
    let out = &opts.out;
    if out.exists() {
        let empty = std::fs::read_dir(out)
            .map_err(|e| Error::io(out, e))?
            .next()
            .is_none();
        let replaceable = empty || (opts.force && out.join(RUN_TOML).is_file());
        if !replaceable {
            return Err(Error::Parameter {
                name: "--out".into(),
                value: out.display().to_string(),
                allowed: "an absent or empty directory (--force replaces a run directory)".into(),
            });
        }
    }
    let parent = out
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(parent).map_err(|e| Error::io(parent, e))?;
    let mut name = out.file_name().map(|n| n.to_os_string()).unwrap_or_default();
    name.push(".import-tmp");
    let stage = out.with_file_name(name);
    if stage.exists() {
        std::fs::remove_dir_all(&stage).map_err(|e| Error::io(&stage, e))?;
    }
    std::fs::create_dir_all(&stage).map_err(|e| Error::io(&stage, e))?;
    Ok(stage)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hive_dir_names_runs_as_campaigns_do() {
        let d = hive_dir(Path::new("tree"), 27.3, 546, 3);
        assert_eq!(d, PathBuf::from("tree/L=27.3/h=20/realization=3"));
    }
}
