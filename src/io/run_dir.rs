//! A run directory on disk, as the stages downstream of the simulator see it: atomic writes, finding the
//! runs of a campaign tree, and the few run parameters the analysis needs, read from `run.toml` without
//! the simulator's types (data flows one way: the run driver writes run.toml, analysis only reads it).

use std::io::Write;
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

use super::schema;

/// The resolved parameters of a run, written by the run driver.
pub const RUN_TOML: &str = "run.toml";

/// Writes `bytes` to `path` atomically: a temporary file in the same directory, fsync, rename.
pub fn atomic_write(path: &Path, bytes: &[u8]) -> Result<()> {
    let tmp = tmp_path(path);
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    result.map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        Error::io(path, e)
    })
}

/// The temporary name a file is written under before it is renamed into place: `<name>.<pid>.tmp`, so
/// that two processes writing the same output (make and Snakemake on one tree) never write into one
/// temporary file; the last rename wins with a complete file.
pub fn tmp_path(path: &Path) -> PathBuf {
    let mut name = path.file_name().map(|n| n.to_os_string()).unwrap_or_default();
    name.push(format!(".{}.tmp", std::process::id()));
    path.with_file_name(name)
}

/// Removes the temporary files `<path>.<pid>.tmp` that writers of `path` left when they were killed before
/// their rename (the caller holds the directory's lock, so no writer of `path` is alive).
pub fn remove_stale_tmps(path: &Path) {
    let (Some(dir), Some(name)) = (path.parent(), path.file_name().and_then(|n| n.to_str())) else {
        return;
    };
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    let prefix = format!("{name}.");
    for e in entries.flatten() {
        let file = e.file_name();
        let pid = file
            .to_str()
            .and_then(|f| f.strip_prefix(&prefix)?.strip_suffix(".tmp"));
        if pid.is_some_and(|p| !p.is_empty() && p.bytes().all(|b| b.is_ascii_digit())) {
            let _ = std::fs::remove_file(e.path());
        }
    }
}

/// Every run directory (one holding taps.parquet) under `root`, sorted; an error when there is none.
pub fn find_runs(root: &Path) -> Result<Vec<PathBuf>> {
    let out = dirs_holding(root, schema::TAPS_FILE)?;
    if out.is_empty() {
        return Err(Error::Format {
            path: root.to_path_buf(),
            what: "no complete run found (no taps.parquet; produce one with `tapas simulate`)".into(),
        });
    }
    Ok(out)
}

/// Every run directory under `root`, complete or not (one holding run.toml), sorted; empty when none.
pub fn find_run_dirs(root: &Path) -> Result<Vec<PathBuf>> {
    dirs_holding(root, RUN_TOML)
}

/// Every directory under `root` holding `marker`, not searched further below, sorted.
fn dirs_holding(root: &Path, marker: &str) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(d) = stack.pop() {
        if d.join(marker).is_file() {
            out.push(d);
            continue;
        }
        let entries = std::fs::read_dir(&d).map_err(|e| Error::io(&d, e))?;
        for e in entries {
            let p = e.map_err(|e| Error::io(&d, e))?.path();
            if p.is_dir() {
                stack.push(p);
            }
        }
    }
    out.sort();
    Ok(out)
}

/// What the analysis needs of a run's parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct RunInfo {
    /// Grains N.
    pub n_grains: usize,
    /// Cell width L (d).
    pub width: f64,
    /// The file's text (for reports that quote the settings).
    pub text: String,
}

/// Reads `dir/run.toml`; a missing file, bad TOML or a missing or out-of-range `n_grains` or
/// `model.width` is an error naming the file and the key.
pub fn read_run_info(dir: &Path) -> Result<RunInfo> {
    let path = dir.join(RUN_TOML);
    let text = std::fs::read_to_string(&path).map_err(|e| Error::io(&path, e))?;
    let bad = |what: String| Error::Format {
        path: path.clone(),
        what,
    };
    let table: toml::Table = text
        .parse()
        .map_err(|e: toml::de::Error| bad(e.to_string().trim_end().into()))?;
    let n_grains = table
        .get("n_grains")
        .and_then(toml::Value::as_integer)
        .filter(|&n| n >= 1)
        .ok_or_else(|| bad("`n_grains` missing or not an integer ≥ 1".into()))?;
    let width = table
        .get("model")
        .and_then(|m| m.get("width"))
        .and_then(|w| w.as_float().or_else(|| w.as_integer().map(|i| i as f64)))
        .filter(|w| w.is_finite() && *w > 0.0)
        .ok_or_else(|| bad("`model.width` missing or not a number > 0".into()))?;
    Ok(RunInfo {
        n_grains: n_grains as usize,
        width,
        text,
    })
}

/// The hive keys of a run directory `…/L=…/h=…/realization=…/`: which system and realization it is.
/// [`HiveKeys::partition`] builds the path and [`hive_keys`] parses it back; nothing else spells it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HiveKeys {
    /// Cell width L [d].
    pub width: f64,
    /// Nominal column height h [d].
    pub height: f64,
    /// Realization index.
    pub realization: u32,
}

/// The nominal height h = int(N/L) of `n_grains` grains in a cell of width `width` (paper Sec. III B).
/// Campaigns size columns as N = ceil(h L), and with a decimal L the quotient N / L can land a rounding
/// error below h (309 / 10.3), so it is floored with a relative tolerance that absorbs it.
pub fn nominal_height(n_grains: usize, width: f64) -> f64 {
    (n_grains as f64 / width * (1.0 + 1e-12)).floor()
}

impl HiveKeys {
    /// The keys of the run of `n_grains` grains in a cell of width `width` ([`nominal_height`]).
    pub fn of_grains(width: f64, n_grains: usize, realization: u32) -> HiveKeys {
        HiveKeys {
            width,
            height: nominal_height(n_grains, width),
            realization,
        }
    }

    /// The partition path `L=27.3/h=20/realization=3` (relative; join it to a tree). Numbers print in
    /// Rust's shortest round-trip form, so [`hive_keys`] reads back exactly these keys.
    pub fn partition(&self) -> PathBuf {
        use schema::hive;
        PathBuf::from(format!("{}={}", hive::WIDTH, self.width))
            .join(format!("{}={}", hive::HEIGHT, self.height))
            .join(format!("{}={}", hive::REALIZATION, self.realization))
    }
}

/// The hive keys of run directory `dir`, from its last three path components; the error names the
/// directory and the partition at fault.
pub fn hive_keys(dir: &Path) -> Result<HiveKeys> {
    use schema::hive;
    let bad = |what: String| Error::Format {
        path: dir.to_path_buf(),
        what,
    };
    let parts: Vec<String> = dir
        .components()
        .rev()
        .take(3)
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect();
    let value = |k: usize, key: &str| -> Result<String> {
        parts
            .get(k)
            .and_then(|p| p.strip_prefix(&format!("{key}=")))
            .map(str::to_string)
            .ok_or_else(|| {
                bad(format!(
                    "not in a campaign tree: expected …/{}=…/{}=…/{}=…/ (produce one with `tapas campaign`)",
                    hive::WIDTH,
                    hive::HEIGHT,
                    hive::REALIZATION
                ))
            })
    };
    let num = |k: usize, key: &str| -> Result<f64> {
        let v = value(k, key)?;
        v.parse::<f64>()
            .ok()
            .filter(|x| x.is_finite() && *x > 0.0)
            .ok_or_else(|| bad(format!("partition `{key}={v}` is not a positive number")))
    };
    let realization = value(0, hive::REALIZATION)?;
    let realization = realization.parse::<u32>().map_err(|_| {
        bad(format!(
            "partition `{}={realization}` is not an integer",
            hive::REALIZATION
        ))
    })?;
    Ok(HiveKeys {
        width: num(2, hive::WIDTH)?,
        height: num(1, hive::HEIGHT)?,
        realization,
    })
}

#[cfg(test)]
mod tests {

    #[test]
    fn stale_temporary_files_of_one_file_are_removed_and_nothing_else() {
        let dir = std::env::temp_dir().join(format!("tapas-stale-tmps-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let names = [
            "contacts.parquet.12345.tmp",
            "contacts.parquet.7.tmp",
            "contacts.parquet",
            "contacts.parquet.x1.tmp",
            "configs.parquet.12345.tmp",
        ];
        for n in names {
            std::fs::write(dir.join(n), b"x").unwrap();
        }
        remove_stale_tmps(&dir.join("contacts.parquet"));
        let mut left: Vec<String> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .collect();
        left.sort();
        assert_eq!(
            left,
            [
                "configs.parquet.12345.tmp",
                "contacts.parquet",
                "contacts.parquet.x1.tmp"
            ]
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    use super::*;

    #[test]
    fn partitions_parse_back_to_their_keys() {
        // N = ceil(h L) of the campaigns, and one N that is not (100 grains at L = 8.3: h = 12).
        for (w, n, r, h) in [
            (27.3, 546, 3, 20.0),
            (13.3, 266, 0, 20.0),
            (55.3, 2212, 17, 40.0),
            (8.3, 100, 1, 12.0),
        ] {
            let k = HiveKeys::of_grains(w, n, r);
            assert_eq!(k.height, h, "L = {w}, N = {n}");
            let dir = Path::new("tree").join(k.partition());
            assert_eq!(hive_keys(&dir).unwrap(), k);
        }
        assert_eq!(
            HiveKeys::of_grains(27.3, 546, 3).partition(),
            PathBuf::from("L=27.3/h=20/realization=3")
        );
    }
}
