//! `tapas export xyz`: the configurations of a run as extended XYZ (one frame per tap; OVITO and ASE read
//! it as is), with the per-grain columns of the stages already run: depth, layer membership, φ_local, Tr Σ.

use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::io::run_dir::{atomic_write, read_run_info};
use crate::io::schema::{self, run_col, stage_col};
use crate::io::table::Table;

/// Species written for every grain: ASE's dummy element, since grains are no element.
pub const SPECIES: &str = "X";

/// The positions of one stored configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct Configuration {
    /// Tap index.
    pub tap: u32,
    /// Grain centres (x, y, z), grain k at index k.
    pub xyz: Vec<[f64; 3]>,
}

/// The cell of a run: width, thickness (from run.toml; 1.1 when it has none) and its configurations.
pub struct RunView {
    /// The run directory.
    pub dir: PathBuf,
    /// Cell width L.
    pub width: f64,
    /// Cell thickness.
    pub thickness: f64,
    /// Γ of each tap (from taps.parquet).
    pub gamma: HashMap<u32, f64>,
    /// Configurations, ascending taps.
    pub configs: Vec<Configuration>,
}

impl RunView {
    /// Reads run.toml, taps.parquet and configs.parquet of `dir`.
    pub fn read(dir: &Path) -> Result<RunView> {
        let info = read_run_info(dir)?;
        let table: toml::Table = info.text.parse().unwrap_or_default();
        let thickness = table
            .get("model")
            .and_then(|m| m.get("thickness"))
            .and_then(|v| v.as_float())
            .filter(|t| t.is_finite() && *t > 0.0)
            .unwrap_or(1.1);
        let taps = Table::read(&dir.join(schema::TAPS_FILE), &schema::taps_schema())?;
        let gamma = taps
            .u32(run_col::TAP)?
            .iter()
            .copied()
            .zip(taps.f64(run_col::GAMMA)?.iter().copied())
            .collect();
        let t = Table::read(&dir.join(schema::CONFIGS_FILE), &schema::configs_schema())?;
        let (x, y, z) = (t.f64(run_col::X)?, t.f64(run_col::Y)?, t.f64(run_col::Z)?);
        let configs = t
            .groups(run_col::TAP)?
            .into_iter()
            .map(|(tap, r)| Configuration {
                tap,
                xyz: r.map(|k| [x[k], y[k], z[k]]).collect(),
            })
            .collect();
        Ok(RunView {
            dir: dir.to_path_buf(),
            width: info.width,
            thickness,
            gamma,
            configs,
        })
    }

    /// The configurations of `taps` (all when empty); an absent tap is an error naming the file.
    pub fn select(&self, taps: &[u32]) -> Result<Vec<&Configuration>> {
        if taps.is_empty() {
            return Ok(self.configs.iter().collect());
        }
        taps.iter()
            .map(|t| {
                self.configs
                    .iter()
                    .find(|c| c.tap == *t)
                    .ok_or_else(|| Error::Format {
                        path: self.dir.join(schema::CONFIGS_FILE),
                        what: format!("no configuration for tap {t}"),
                    })
            })
            .collect()
    }
}

/// A per-grain column of the XYZ file: name, ASE type letter, and values by (tap, grain).
struct GrainColumn {
    name: String,
    integer: bool,
    values: HashMap<u32, Vec<f64>>,
}

/// Values of the Float64 column `value` of a (tap, grain) table, one vector per tap over `n` grains
/// (0 for grains the table does not list).
fn per_grain(t: &Table, n: usize, value: &dyn Fn(usize) -> f64) -> Result<HashMap<u32, Vec<f64>>> {
    let grain = t.u32(run_col::GRAIN)?;
    let mut out = HashMap::new();
    for (tap, r) in t.groups(run_col::TAP)? {
        let mut v = vec![0.0; n];
        for k in r {
            let g = grain[k] as usize;
            let slot = v
                .get_mut(g)
                .ok_or_else(|| t.error(&format!("row {k}: grain {g} out of range (N = {n})")))?;
            *slot = value(k);
        }
        out.insert(tap, v);
    }
    Ok(out)
}

/// Stage files present in `dir` named `prefix<NAME>.parquet`, as sorted NAMEs.
pub fn stage_names(dir: &Path, prefix: &str) -> Result<Vec<String>> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .map_err(|e| Error::io(dir, e))?
        .filter_map(|e| e.ok())
        .filter_map(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            name.strip_prefix(prefix)?
                .strip_suffix(".parquet")
                .map(str::to_string)
        })
        .collect();
    v.sort();
    Ok(v)
}

fn grain_columns(dir: &Path, n: usize) -> Result<Vec<GrainColumn>> {
    let mut out = Vec::new();
    let surface = dir.join(schema::SURFACE_FILE);
    if surface.is_file() {
        let t = Table::read(&surface, &schema::surface_schema())?;
        let d = t.f64(stage_col::DEPTH)?;
        out.push(GrainColumn {
            name: stage_col::DEPTH.into(),
            integer: false,
            values: per_grain(&t, n, &|k| d[k])?,
        });
    }
    for layer in stage_names(dir, "layer_")? {
        let t = Table::read(&dir.join(schema::layer_file(&layer)), &schema::layer_schema())?;
        out.push(GrainColumn {
            name: format!("in_{layer}"),
            integer: true,
            values: per_grain(&t, n, &|_| 1.0)?,
        });
        let vor = dir.join(schema::voronoi_file(&layer));
        if vor.is_file() {
            let t = Table::read(&vor, &schema::voronoi_schema())?;
            let phi = t.f64(stage_col::PHI_LOCAL)?;
            let name = format!("{}_{layer}", stage_col::PHI_LOCAL);
            out.push(GrainColumn {
                name,
                integer: false,
                values: per_grain(&t, n, &|k| phi[k])?,
            });
        }
    }
    let stress = dir.join(schema::STRESS_FILE);
    if stress.is_file() {
        let t = Table::read(&stress, &schema::stress_schema())?;
        let (sxx, szz) = (t.f64(stage_col::SIGMA[0][0])?, t.f64(stage_col::SIGMA[2][2])?);
        let values = per_grain(&t, n, &|k| sxx[k] + szz[k])?;
        out.push(GrainColumn {
            name: stage_col::TR_SIGMA.into(),
            integer: false,
            values,
        });
    }
    Ok(out)
}

/// The extended XYZ text of the configurations `taps` (all when empty) of the run in `dir`.
pub fn xyz_text(dir: &Path, taps: &[u32]) -> Result<String> {
    let run = RunView::read(dir)?;
    let chosen = run.select(taps)?;
    let n = chosen.first().map_or(0, |c| c.xyz.len());
    let columns = grain_columns(dir, n)?;
    let mut properties = "species:S:1:pos:R:3:radius:R:1".to_string();
    for c in &columns {
        let _ = write!(properties, ":{}:{}:1", c.name, if c.integer { "I" } else { "R" });
    }
    let mut s = String::new();
    for c in chosen {
        let top = c.xyz.iter().map(|p| p[2]).fold(0.0_f64, f64::max) + 1.0;
        let gamma = run.gamma.get(&c.tap).copied().unwrap_or(0.0);
        let _ = writeln!(s, "{}", c.xyz.len());
        let _ = writeln!(
            s,
            "Lattice=\"{} 0 0 0 {} 0 0 0 {}\" Properties={properties} pbc=\"F F F\" tap={} gamma={gamma}",
            run.width, run.thickness, top, c.tap
        );
        for (g, p) in c.xyz.iter().enumerate() {
            let _ = write!(s, "{SPECIES} {} {} {} 0.5", p[0], p[1], p[2]);
            for col in &columns {
                let v = col.values.get(&c.tap).map_or(0.0, |v| v[g]);
                if col.integer {
                    let _ = write!(s, " {}", v as i64);
                } else {
                    let _ = write!(s, " {v}");
                }
            }
            s.push('\n');
        }
    }
    Ok(s)
}

/// Writes [`xyz_text`] to `out` atomically; returns the number of frames.
pub fn export_xyz(dir: &Path, taps: &[u32], out: &Path) -> Result<usize> {
    let text = xyz_text(dir, taps)?;
    let frames = text.lines().filter(|l| l.starts_with("Lattice=")).count();
    atomic_write(out, text.as_bytes())?;
    Ok(frames)
}
