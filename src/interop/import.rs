//! `tapas import lammps`: LAMMPS or LIGGGHTS dumps (+ manifest or file-name pattern, + log) into a run
//! directory of the data contract (run.toml, taps, configs, contacts, provenance in the metadata), built
//! in a staging directory and renamed into place ([`super::run_writer`]), so a failed import leaves nothing.

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::io::schema::{ContactRow, TapRow};

use super::contacts::{Field, contacts_of};
use super::lammps_dump::{Frame, FrameKind, gunzip, parse_frames};
use super::run_writer::write_run;
use super::tap_sources::{Entry, LogTap};

/// Metadata key of the import's provenance (JSON: sources and checksums, importer, what is unknown).
/// Moment of inertia of a unit sphere of unit mass, (2/5) m r², for the rotational energy.
const SPHERE_INERTIA: f64 = 0.1;

/// Which source axis (0 = x, 1 = y, 2 = z) is tapas's x (width), y (thickness) and z (vertical).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Axes(pub [usize; 3]);

impl Axes {
    /// From the vertical and thickness axes of the source (`x`, `y` or `z`); the width is the third.
    pub fn new(vertical: usize, thickness: usize) -> Result<Axes> {
        if vertical > 2 || thickness > 2 || vertical == thickness {
            return Err(Error::Parameter {
                name: "--vertical / --thickness-axis".into(),
                value: format!("{vertical} / {thickness}"),
                allowed: "two different axes among x, y, z".into(),
            });
        }
        Ok(Axes([3 - vertical - thickness, thickness, vertical]))
    }
    /// A source vector in tapas's axes.
    pub fn map(&self, v: [f64; 3]) -> [f64; 3] {
        self.0.map(|a| v[a])
    }
}

/// Everything an import needs.
#[derive(Debug, Clone)]
pub struct ImportOptions {
    /// `lammps` or `liggghts` (stored in the provenance).
    pub program: String,
    /// The configurations, each with its dump file, frame and tap.
    pub entries: Vec<Entry>,
    /// `dump local` files of the contacts, matched to configurations by timestep (empty: no contacts).
    pub contacts: Vec<PathBuf>,
    /// Meaning of each column of the contact frames.
    pub layout: Vec<Field>,
    /// A LAMMPS log with `SETTLED` / `TAPRESULT` lines.
    pub log: Option<PathBuf>,
    /// Cell width L (side walls at 0 and L).
    pub width: f64,
    /// Cell thickness (front/back walls at 0 and the thickness).
    pub thickness: f64,
    /// Axis mapping.
    pub axes: Axes,
    /// ω of the taps when the manifest does not give it.
    pub omega: f64,
    /// Kinetic-energy threshold of the static criterion (for dumps with velocities).
    pub ke_threshold: f64,
    /// Time step of the source run, for the cycle length 2π/(ω dt) where the log does not give it.
    pub dt: f64,
    /// The run directory to create.
    pub out: PathBuf,
    /// Replace an existing run directory.
    pub force: bool,
}

/// What was imported.
#[derive(Debug, Clone, PartialEq)]
pub struct Imported {
    /// The run directory.
    pub dir: PathBuf,
    /// Grains per configuration.
    pub grains: usize,
    /// Configurations.
    pub configs: usize,
    /// Contacts over all configurations.
    pub contacts: usize,
}

/// One configuration ready to store.
pub(super) struct Config {
    pub(super) entry: Entry,
    frame_line: usize,
    timestep: u64,
    pub(super) ids: Vec<f64>,
    pub(super) xyz: Vec<[f64; 3]>,
    /// Mean translational KE per grain, when the dump has velocities, and rotational, when it has ω too.
    pub(super) ke: Option<(f64, Option<f64>)>,
}

/// Reads and checks every input, then writes the run directory `opts.out` (or `TREE/L=…/h=…/realization=…`
/// when the caller composed it so).
pub fn import(opts: &ImportOptions) -> Result<Imported> {
    let mut files: Vec<PathBuf> = opts.entries.iter().map(|e| e.file.clone()).collect();
    files.sort();
    files.dedup();
    let parsed: Vec<Result<(Vec<Frame>, String, u64)>> = files.par_iter().map(|f| load(f)).collect();
    let mut frames_of: HashMap<PathBuf, Vec<Frame>> = HashMap::new();
    let mut sources = Vec::new();
    for (f, r) in files.iter().zip(parsed) {
        let (frames, sha, bytes) = r?;
        sources.push(source_json(f, "configuration", &sha, bytes));
        frames_of.insert(f.clone(), frames);
    }
    let mut configs = Vec::with_capacity(opts.entries.len());
    for e in &opts.entries {
        let frames = &frames_of[&e.file];
        let frame = frames.get(e.frame).ok_or_else(|| Error::Format {
            path: e.file.clone(),
            what: format!(
                "{} frame(s), but {} asks for frame {}",
                frames.len(),
                e.origin,
                e.frame + 1
            ),
        })?;
        configs.push(config(e, frame, opts.axes)?);
    }
    for f in &files {
        let (frames, used) = (
            frames_of[f].len(),
            opts.entries.iter().filter(|e| &e.file == f).count(),
        );
        if frames != used {
            let what = format!(
                "{frames} frames, but {used} configuration(s) listed for this file (list one per frame)"
            );
            return Err(Error::Format {
                path: f.clone(),
                what,
            });
        }
    }
    if configs.iter().any(|c| c.entry.within_gamma) {
        number_by_timestep(&mut configs)?;
    }
    configs.sort_by_key(|c| c.entry.tap);
    check_configs(&configs, opts)?;
    let contacts = read_contacts(opts, &configs, &mut sources)?;
    let log = match &opts.log {
        Some(p) => {
            let bytes = std::fs::read(p).map_err(|e| Error::io(p, e))?;
            sources.push(source_json(p, "log", &sha256_hex(&bytes), bytes.len() as u64));
            super::tap_sources::read_log(p)?
        }
        None => HashMap::new(),
    };
    let rows = tap_rows(&configs, opts, &log);
    let log_cycles = configs
        .iter()
        .filter(|c| c.entry.gamma > 0.0)
        .all(|c| log.get(&c.timestep).is_some_and(|l| l.cycle_steps > 0));
    write_run(
        opts,
        &configs,
        &contacts,
        &rows,
        sources,
        (!log.is_empty(), log_cycles),
    )
}

/// A dump's frames, the SHA-256 of its bytes on disk and their size.
fn load(path: &Path) -> Result<(Vec<Frame>, String, u64)> {
    let raw = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let sha = sha256_hex(&raw);
    let bytes = raw.len() as u64;
    let text = gunzip(path, raw)?;
    Ok((parse_frames(path, &text)?, sha, bytes))
}

/// Hex SHA-256 of `bytes`.
pub fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::Digest;
    sha2::Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

fn source_json(path: &Path, role: &str, sha: &str, bytes: u64) -> serde_json::Value {
    serde_json::json!({"file": path.display().to_string(), "role": role, "sha256": sha, "bytes": bytes})
}

/// Grain ids (sorted), positions in tapas's axes and kinetic energies of one atoms frame.
fn config(e: &Entry, f: &Frame, axes: Axes) -> Result<Config> {
    if f.kind != FrameKind::Atoms {
        return Err(f.error(
            f.header_line,
            "a `dump local` frame where a configuration (`ITEM: ATOMS`) was expected",
        ));
    }
    let find = |names: &[&str]| names.iter().find_map(|n| f.column(n));
    let need = |axis: &str| {
        find(&[axis, &format!("{axis}u"), &format!("{axis}s")]).ok_or_else(|| {
            f.error(
                f.header_line,
                format!("missing column `{axis}` (have: {})", f.columns.join(" ")),
            )
        })
    };
    let id = f.column("id").ok_or_else(|| {
        f.error(
            f.header_line,
            format!("missing column `id` (have: {})", f.columns.join(" ")),
        )
    })?;
    let pos = [need("x")?, need("y")?, need("z")?];
    let scaled: Vec<bool> = pos.iter().map(|&c| f.columns[c].ends_with('s')).collect();
    if scaled.iter().any(|s| *s) && f.bounds.is_none() {
        return Err(f.error(f.header_line, "scaled coordinates without `ITEM: BOX BOUNDS`"));
    }
    let size = find(&["diameter"])
        .map(|c| (c, 1.0))
        .or_else(|| find(&["radius"]).map(|c| (c, 2.0)));
    let vel = [f.column("vx"), f.column("vy"), f.column("vz")];
    let omega = [f.column("omegax"), f.column("omegay"), f.column("omegaz")];
    let mass = f.column("mass");
    let mut order: Vec<usize> = (0..f.rows()).collect();
    for r in 0..f.rows() {
        let v = f.get(r, id);
        if v.fract() != 0.0 || v < 0.0 {
            return Err(f.error(f.row_line(r), format!("atom id `{v}` is not an integer ≥ 0")));
        }
        if let Some((c, scale)) = size {
            let d = f.get(r, c) * scale;
            if (d - 1.0).abs() > 1e-6 {
                return Err(f.error(
                    f.row_line(r),
                    format!("diameter {d}: tapas's stages take grains of diameter 1"),
                ));
            }
        }
    }
    order.sort_by(|&a, &b| f.get(a, id).total_cmp(&f.get(b, id)));
    if let Some(w) = order.windows(2).find(|w| f.get(w[0], id) == f.get(w[1], id)) {
        let (first, second) = (w[0].min(w[1]), w[0].max(w[1]));
        return Err(f.error(
            f.row_line(second),
            format!(
                "duplicate atom id {} (first at line {})",
                f.get(first, id),
                f.row_line(first)
            ),
        ));
    }
    let bounds = f.bounds.unwrap_or([[0.0, 1.0]; 3]);
    let src = |r: usize| -> [f64; 3] {
        [0, 1, 2].map(|a| {
            let v = f.get(r, pos[a]);
            if scaled[a] {
                bounds[a][0] + v * (bounds[a][1] - bounds[a][0])
            } else {
                v
            }
        })
    };
    let ke = match (vel, omega) {
        ([Some(a), Some(b), Some(c)], w) => {
            let n = f.rows().max(1) as f64;
            let m = |r: usize| mass.map_or(1.0, |c| f.get(r, c));
            let tr: f64 = (0..f.rows())
                .map(|r| 0.5 * m(r) * [a, b, c].iter().map(|&k| f.get(r, k).powi(2)).sum::<f64>())
                .sum();
            let rot: Option<f64> = match w {
                [Some(a), Some(b), Some(c)] => Some(
                    (0..f.rows())
                        .map(|r| {
                            0.5 * SPHERE_INERTIA
                                * m(r)
                                * [a, b, c].iter().map(|&k| f.get(r, k).powi(2)).sum::<f64>()
                        })
                        .sum::<f64>()
                        / n,
                ),
                _ => None,
            };
            Some((tr / n, rot))
        }
        _ => None,
    };
    Ok(Config {
        entry: e.clone(),
        frame_line: f.line,
        timestep: f.timestep,
        ids: order.iter().map(|&r| f.get(r, id)).collect(),
        xyz: order.iter().map(|&r| axes.map(src(r))).collect(),
        ke,
    })
}

/// Taps numbered within their Γ (`{k}`): each (Γ, k) once, the run's order from the dumps' timesteps,
/// taps numbered 0, 1, … in that order (tap 0 the earliest, as a tapas run numbers its prepared pack).
fn number_by_timestep(configs: &mut [Config]) -> Result<()> {
    configs.sort_by_key(|c| (c.entry.gamma.to_bits(), c.entry.tap));
    for w in configs.windows(2) {
        if w[0].entry.gamma == w[1].entry.gamma && w[0].entry.tap == w[1].entry.tap {
            return Err(Error::Format {
                path: w[1].entry.file.clone(),
                what: format!(
                    "Γ = {} tap {} given twice ({} and {})",
                    w[1].entry.gamma, w[1].entry.tap, w[0].entry.origin, w[1].entry.origin
                ),
            });
        }
    }
    configs.sort_by_key(|c| c.timestep);
    for w in configs.windows(2) {
        if w[0].timestep == w[1].timestep {
            return Err(Error::Format {
                path: w[1].entry.file.clone(),
                what: format!(
                    "timestep {} in {} and {}: with `{{k}}` the run's order comes from the timesteps, which must differ",
                    w[1].timestep, w[0].entry.origin, w[1].entry.origin
                ),
            });
        }
    }
    for (rank, c) in configs.iter_mut().enumerate() {
        c.entry.tap = rank as u32;
    }
    Ok(())
}

fn check_configs(configs: &[Config], opts: &ImportOptions) -> Result<()> {
    let first = configs.first().ok_or_else(|| Error::Parameter {
        name: "configurations".into(),
        value: "none".into(),
        allowed: "at least one dump file".into(),
    })?;
    for w in configs.windows(2) {
        if w[0].entry.tap == w[1].entry.tap {
            return Err(Error::Format {
                path: w[1].entry.file.clone(),
                what: format!(
                    "tap {} given twice ({} and {}){}",
                    w[1].entry.tap,
                    w[0].entry.origin,
                    w[1].entry.origin,
                    if w[0].entry.gamma != w[1].entry.gamma {
                        "; if the taps are numbered within each Γ, write `{k}` for `{tap}` in --pattern: the \
                         run's order then comes from the dumps' timesteps"
                    } else {
                        ""
                    }
                ),
            });
        }
    }
    for c in configs {
        let here = |what: String| super::lammps_dump::at_line(&c.entry.file, c.frame_line, what);
        if c.ids.len() != first.ids.len() {
            return Err(here(format!(
                "{} atoms, but the first configuration ({}) has {}: the atom count must not change",
                c.ids.len(),
                first.entry.origin,
                first.ids.len()
            )));
        }
        if let Some(k) = (0..c.ids.len()).find(|&k| c.ids[k] != first.ids[k]) {
            return Err(here(format!(
                "atom id {} is not among those of the first configuration",
                c.ids[k]
            )));
        }
        let l = opts.width;
        if let Some((g, p)) = c.xyz.iter().enumerate().find(|(_, p)| p[0] < 0.0 || p[0] > l) {
            return Err(here(format!(
                "atom id {}: centre {p:?} (tapas axes) outside the cell of width {l} (check --width, --vertical, --thickness-axis)",
                c.ids[g]
            )));
        }
    }
    Ok(())
}

fn read_contacts(
    opts: &ImportOptions,
    configs: &[Config],
    sources: &mut Vec<serde_json::Value>,
) -> Result<Vec<Vec<ContactRow>>> {
    let mut out = vec![Vec::new(); configs.len()];
    if opts.contacts.is_empty() {
        return Ok(out);
    }
    let by_step: BTreeMap<u64, usize> = configs.iter().enumerate().map(|(k, c)| (c.timestep, k)).collect();
    if by_step.len() != configs.len() {
        return Err(Error::Parameter {
            name: "--contacts".into(),
            value: "contact dumps".into(),
            allowed: "configurations at distinct timesteps (contacts are matched to them by timestep)".into(),
        });
    }
    let ids = &configs[0].ids;
    let grain_of = |id: f64| ids.binary_search_by(|v| v.total_cmp(&id)).ok().map(|k| k as u32);
    let axes = opts.axes;
    let map = move |v: [f64; 3]| axes.map(v);
    let mut done = vec![false; configs.len()];
    for p in &opts.contacts {
        let (frames, sha, bytes) = load(p)?;
        sources.push(source_json(p, "contacts", &sha, bytes));
        for f in &frames {
            if f.kind != FrameKind::Local {
                return Err(f.error(
                    f.header_line,
                    "an `ITEM: ATOMS` frame where contacts (`dump local`) were expected",
                ));
            }
            let &k = by_step.get(&f.timestep).ok_or_else(|| {
                f.error(
                    f.line,
                    format!(
                        "contacts at timestep {}, where no configuration was stored",
                        f.timestep
                    ),
                )
            })?;
            if done[k] {
                return Err(f.error(
                    f.line,
                    format!("a second contact frame for timestep {}", f.timestep),
                ));
            }
            out[k] = contacts_of(f, &opts.layout, &grain_of, &configs[k].xyz, &map)?;
            done[k] = true;
        }
    }
    if let Some(k) = done.iter().position(|d| !d) {
        return Err(super::lammps_dump::at_line(
            &configs[k].entry.file,
            configs[k].frame_line,
            format!(
                "no contact frame at timestep {} among the --contacts files",
                configs[k].timestep
            ),
        ));
    }
    Ok(out)
}

fn tap_rows(configs: &[Config], opts: &ImportOptions, log: &HashMap<u64, LogTap>) -> Vec<TapRow> {
    let mut gammas: Vec<f64> = Vec::new();
    let mut in_gamma: HashMap<u64, u32> = HashMap::new();
    configs
        .iter()
        .map(|c| {
            let g = c.entry.gamma;
            // As tapas numbers its own runs: the ramp's Γ values from 0 in order of appearance, and the
            // prepared pack (Γ = 0) with index 0 too.
            let gi = match gammas.iter().position(|x| *x == g) {
                _ if g == 0.0 => 0,
                Some(i) => i,
                None => {
                    gammas.push(g);
                    gammas.len() - 1
                }
            };
            let k = in_gamma.entry(g.to_bits()).or_insert(0);
            let omega = c.entry.omega.unwrap_or(opts.omega);
            let amplitude = c
                .entry
                .amplitude
                .unwrap_or(if omega > 0.0 { g / (omega * omega) } else { 0.0 });
            let zcm = c.xyz.iter().map(|p| p[2]).sum::<f64>() / c.xyz.len().max(1) as f64;
            let l = log.get(&c.timestep).copied().unwrap_or_default();
            let ke_trans = c.ke.map(|k| k.0).or(l.ke_trans).unwrap_or(0.0);
            let dump_rot = c.ke.and_then(|k| k.1);
            let ke_rot = dump_rot.or(l.ke_rot).unwrap_or(0.0);
            let known = c.ke.is_some() || l.ke_trans.is_some();
            let row = TapRow {
                tap: c.entry.tap,
                gamma_index: gi as u32,
                tap_in_gamma: *k,
                gamma: g,
                amplitude,
                omega,
                cycle_steps: cycle_steps(g, omega, opts.dt, l.cycle_steps),
                settle_steps: l.settle_steps,
                static_steps: l.static_steps,
                reached_static: !known || ke_trans < opts.ke_threshold,
                rotation_settled: match (dump_rot, l.rotation_settled) {
                    (Some(r), _) => ke_trans + r < opts.ke_threshold,
                    (None, Some(s)) => s,
                    (None, None) => !known || ke_trans + ke_rot < opts.ke_threshold,
                },
                ke_trans,
                ke_rot,
                zcm_rest: zcm,
                zcm_max: zcm,
                z_base_max: amplitude,
            };
            *k += 1;
            row
        })
        .collect()
}

/// Steps of the driven cycle: the log's when it gives them, else round(2π/(ω dt)) for a tap and 0 for the
/// prepared pack (Γ = 0), which the ensemble tells from the ramp's taps by exactly that.
fn cycle_steps(gamma: f64, omega: f64, dt: f64, from_log: u64) -> u64 {
    if from_log > 0 || gamma == 0.0 || !(omega > 0.0 && dt > 0.0) {
        return from_log;
    }
    (2.0 * std::f64::consts::PI / (omega * dt)).round() as u64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axes_map_source_vectors_to_tapas() {
        // LAMMPS 2D: width x, vertical y, thickness z.
        let planar = Axes::new(1, 2).unwrap();
        assert_eq!(planar.map([1.0, 2.0, 3.0]), [1.0, 3.0, 2.0]);
        assert_eq!(Axes::new(2, 1).unwrap().map([1.0, 2.0, 3.0]), [1.0, 2.0, 3.0]);
        assert!(Axes::new(2, 2).is_err());
    }
}
