//! The per-run analysis stages as table-to-table functions (surface, layer, voronoi, stress, observables;
//! DESIGN §2, the paper's Sec. III C–D) and the thin wrappers that read a run directory's Parquet files,
//! call them, and write the stage's own file next to the inputs (atomically, with its parameters and inputs
//! in the metadata).

use std::collections::HashMap;
use std::path::Path;

use rayon::prelude::*;

use crate::analysis::layer::{LayerParams, flat_depths, layer_members};
use crate::analysis::stress::{Contact, force_moments, trace_xz};
use crate::analysis::surface::{SurfaceParams, depths, roughness, surface};
use crate::analysis::voronoi::{CellArea, cell_areas, phi_local};
use crate::error::{Error, Result};
use crate::io::parquet::{read_metadata, write_table};
pub use crate::io::run_dir::find_runs;
use crate::io::schema::{self, ColumnData, batch_from, run_col, stage_col};
use crate::io::table::Table;

/// Output columns of a stage, in schema order.
pub type Columns = Vec<ColumnData>;

/// One configuration of a configs table: grain ids and positions.
struct Config<'a> {
    tap: u32,
    grain: &'a [u32],
    x: &'a [f64],
    y: &'a [f64],
    z: &'a [f64],
}

fn configurations(t: &Table) -> Result<Vec<Config<'_>>> {
    let (grain, x, y, z) = (
        t.u32(run_col::GRAIN)?,
        t.f64(run_col::X)?,
        t.f64(run_col::Y)?,
        t.f64(run_col::Z)?,
    );
    let mut out = Vec::new();
    for (tap, r) in t.groups(run_col::TAP)? {
        for (k, &g) in grain[r.clone()].iter().enumerate() {
            if g as usize != k {
                return Err(t.error(&format!(
                    "row {}: tap {tap}: grain {g} where {k} expected (grains 0..N in order)",
                    r.start + k
                )));
            }
        }
        out.push(Config {
            tap,
            grain: &grain[r.clone()],
            x: &x[r.clone()],
            y: &y[r.clone()],
            z: &z[r],
        });
    }
    Ok(out)
}

/// The surface stage: per-grain depths and the free-surface profile of every configuration.
pub fn surface_stage(configs: &Table, width: f64, p: &SurfaceParams) -> Result<(Columns, Columns)> {
    let (mut tap, mut grain, mut depth) = (Vec::new(), Vec::new(), Vec::new());
    let (mut ptap, mut px, mut pz) = (Vec::new(), Vec::new(), Vec::new());
    let confs = configurations(configs)?;
    let per_config: Vec<Result<_>> = confs
        .par_iter()
        .map(|c| {
            let prof =
                surface(c.x, c.z, width, p).map_err(|e| configs.error(&format!("tap {}: {e}", c.tap)))?;
            let d = depths(&prof, c.x, c.z);
            Ok((prof, d))
        })
        .collect();
    for (c, r) in confs.iter().zip(per_config) {
        let (prof, d) = r?;
        for (g, d) in d.into_iter().enumerate() {
            tap.push(c.tap);
            grain.push(g as u32);
            depth.push(d);
        }
        for (k, z) in prof.z.iter().enumerate() {
            ptap.push(c.tap);
            px.push(prof.x0 + k as f64 * prof.dx);
            pz.push(*z);
        }
    }
    Ok((
        vec![
            ColumnData::U32(tap),
            ColumnData::U32(grain),
            ColumnData::F64(depth),
        ],
        vec![ColumnData::U32(ptap), ColumnData::F64(px), ColumnData::F64(pz)],
    ))
}

/// The layer stage: members of the layer of analysis in every configuration. A flat layer (`p.flat`)
/// takes its depths from the mean of each configuration's surface profile (`profile`, required then).
pub fn layer_stage(
    configs: &Table,
    surface_t: &Table,
    profile: Option<&Table>,
    width: f64,
    p: &LayerParams,
) -> Result<Columns> {
    let depth = surface_t.f64(stage_col::DEPTH)?;
    if surface_t.len() != configs.len() {
        return Err(surface_t.error(&format!(
            "{} rows, but {} has {}",
            surface_t.len(),
            configs.path().display(),
            configs.len()
        )));
    }
    let profiles: HashMap<u32, std::ops::Range<usize>> = match (p.flat, profile) {
        (false, _) => HashMap::new(),
        (true, Some(t)) => t.groups(run_col::TAP)?.into_iter().collect(),
        (true, None) => {
            return Err(surface_t.error("a flat layer needs the surface profile (profile.parquet)"));
        }
    };
    let (mut tap, mut grain) = (Vec::new(), Vec::new());
    let mut row = 0;
    for c in configurations(configs)? {
        let local = &depth[row..row + c.x.len()];
        row += c.x.len();
        let flat;
        let d = match profile.filter(|_| p.flat) {
            Some(t) => {
                let r = profiles
                    .get(&c.tap)
                    .ok_or_else(|| t.error(&format!("no profile for tap {}", c.tap)))?;
                flat = flat_depths(&t.f64(stage_col::SURFACE_Z)?[r.clone()], c.z);
                &flat[..]
            }
            None => local,
        };
        let m = layer_members(c.x, c.z, d, width, p)
            .map_err(|e| configs.error(&format!("tap {}: {e}", c.tap)))?;
        for (g, _) in m.iter().enumerate().filter(|(_, m)| **m) {
            tap.push(c.tap);
            grain.push(g as u32);
        }
    }
    Ok(vec![ColumnData::U32(tap), ColumnData::U32(grain)])
}

/// Layer members per tap.
fn members_by_tap(layer: &Table) -> Result<HashMap<u32, Vec<u32>>> {
    let grains = layer.u32(run_col::GRAIN)?;
    Ok(layer
        .groups(run_col::TAP)?
        .into_iter()
        .map(|(t, r)| (t, grains[r].to_vec()))
        .collect())
}

/// The voronoi stage: Voronoi cell area and φ_local of each layer grain (Delaunay of all x–z centres).
/// A layer grain with an unbounded cell is an error naming it.
pub fn voronoi_stage(configs: &Table, layer: &Table) -> Result<Columns> {
    let members = members_by_tap(layer)?;
    let confs = configurations(configs)?;
    // One Delaunay per configuration, in parallel; results concatenated in tap order (deterministic).
    let per_config: Vec<Result<Vec<(u32, f64)>>> = confs
        .par_iter()
        .map(|c| {
            let Some(m) = members.get(&c.tap) else {
                return Ok(Vec::new());
            };
            let points: Vec<[f64; 2]> = c.x.iter().zip(c.z).map(|(&x, &z)| [x, z]).collect();
            let cells =
                cell_areas(c.grain, &points).map_err(|e| configs.error(&format!("tap {}: {e}", c.tap)))?;
            m.iter()
                .map(|&g| match cells.get(g as usize) {
                    Some(CellArea::Bounded(a)) => Ok((g, *a)),
                    _ => Err(layer.error(&format!(
                        "tap {}: layer grain {g} has an unbounded Voronoi cell (on the hull): the layer reaches the surface",
                        c.tap
                    ))),
                })
                .collect()
        })
        .collect();
    let (mut tap, mut grain, mut area, mut phi) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for (c, r) in confs.iter().zip(per_config) {
        for (g, a) in r? {
            tap.push(c.tap);
            grain.push(g);
            area.push(a);
            phi.push(phi_local(a));
        }
    }
    Ok(vec![
        ColumnData::U32(tap),
        ColumnData::U32(grain),
        ColumnData::F64(area),
        ColumnData::F64(phi),
    ])
}

/// Contacts of each tap as stress-function input (force on i = normal + tangential).
fn contacts_by_tap(t: &Table) -> Result<HashMap<u32, Vec<Contact>>> {
    let (i, j) = (t.u32(run_col::I)?, t.i64(run_col::J)?);
    let p = [t.f64(run_col::PX)?, t.f64(run_col::PY)?, t.f64(run_col::PZ)?];
    let fnv = [t.f64(run_col::FNX)?, t.f64(run_col::FNY)?, t.f64(run_col::FNZ)?];
    let ftv = [t.f64(run_col::FTX)?, t.f64(run_col::FTY)?, t.f64(run_col::FTZ)?];
    let mut out = HashMap::new();
    for (tap, r) in t.groups(run_col::TAP)? {
        let v: Vec<Contact> = r
            .map(|k| Contact {
                i: i[k],
                j: j[k],
                point: [p[0][k], p[1][k], p[2][k]],
                force_on_i: [
                    fnv[0][k] + ftv[0][k],
                    fnv[1][k] + ftv[1][k],
                    fnv[2][k] + ftv[2][k],
                ],
            })
            .collect();
        out.insert(tap, v);
    }
    Ok(out)
}

/// The stress stage: Σ_i^{αβ} of every grain of every configuration (all 9 components, literal sign).
pub fn stress_stage(configs: &Table, contacts: &Table) -> Result<Columns> {
    let by_tap = contacts_by_tap(contacts)?;
    let (mut tap, mut grain) = (Vec::new(), Vec::new());
    let mut comps: Vec<Vec<f64>> = vec![Vec::new(); 9];
    let confs = configurations(configs)?;
    if let Some(extra) = by_tap.keys().find(|t| !confs.iter().any(|c| c.tap == **t)) {
        return Err(contacts.error(&format!(
            "tap {extra} has contacts but no configuration in {}",
            configs.path().display()
        )));
    }
    let empty = Vec::new();
    let per_config: Vec<Result<Vec<[[f64; 3]; 3]>>> = confs
        .par_iter()
        .map(|c| {
            let pos: Vec<[f64; 3]> = (0..c.x.len()).map(|k| [c.x[k], c.y[k], c.z[k]]).collect();
            force_moments(by_tap.get(&c.tap).unwrap_or(&empty), &pos)
                .map_err(|e| contacts.error(&format!("tap {}: {e}", c.tap)))
        })
        .collect();
    for (c, s) in confs.iter().zip(per_config) {
        for (g, t) in s?.iter().enumerate() {
            tap.push(c.tap);
            grain.push(g as u32);
            for (k, v) in t.iter().flatten().enumerate() {
                comps[k].push(*v);
            }
        }
    }
    let mut cols = vec![ColumnData::U32(tap), ColumnData::U32(grain)];
    cols.extend(comps.into_iter().map(ColumnData::F64));
    Ok(cols)
}

/// Inputs of the observables stage.
pub struct ObservablesInput<'a> {
    /// configs.parquet.
    pub configs: &'a Table,
    /// contacts.parquet (for coordination numbers).
    pub contacts: &'a Table,
    /// profile.parquet.
    pub profile: &'a Table,
    /// The layer file.
    pub layer: &'a Table,
    /// The voronoi file of that layer.
    pub voronoi: &'a Table,
    /// stress.parquet.
    pub stress: &'a Table,
}

/// The observables stage: one row per configuration with N_a, φ_conf (both definitions), layer means of
/// Tr Σ and Σ components, z_cm, surface roughness and the layer's coordination number.
pub fn observables_stage(inp: &ObservablesInput) -> Result<Columns> {
    let members = members_by_tap(inp.layer)?;
    let vor_phi = inp.voronoi.f64(stage_col::PHI_LOCAL)?;
    let vor_area = inp.voronoi.f64(stage_col::AREA)?;
    let vor_groups: HashMap<u32, std::ops::Range<usize>> =
        inp.voronoi.groups(run_col::TAP)?.into_iter().collect();
    let prof_z = inp.profile.f64(stage_col::SURFACE_Z)?;
    let prof_groups: HashMap<u32, std::ops::Range<usize>> =
        inp.profile.groups(run_col::TAP)?.into_iter().collect();
    let sig: Vec<&[f64]> = stage_col::SIGMA
        .iter()
        .flatten()
        .map(|n| inp.stress.f64(n))
        .collect::<Result<_>>()?;
    let stress_groups: HashMap<u32, std::ops::Range<usize>> =
        inp.stress.groups(run_col::TAP)?.into_iter().collect();
    let (ci, cj) = (inp.contacts.u32(run_col::I)?, inp.contacts.i64(run_col::J)?);
    let contact_groups: HashMap<u32, std::ops::Range<usize>> =
        inp.contacts.groups(run_col::TAP)?.into_iter().collect();
    let mut rows: Vec<ObservablesRow> = Vec::new();
    let (mut taps, mut n_a) = (Vec::new(), Vec::new());
    let confs = configurations(inp.configs)?;
    if let Some(extra) = contact_groups
        .keys()
        .find(|t| !confs.iter().any(|c| c.tap == **t))
    {
        return Err(inp.contacts.error(&format!(
            "tap {extra} has contacts but no configuration in {}",
            inp.configs.path().display()
        )));
    }
    for c in confs {
        let m = members.get(&c.tap).map(Vec::as_slice).unwrap_or(&[]);
        let n = m.len();
        let vr = vor_groups.get(&c.tap).cloned().unwrap_or(0..0);
        if vr.len() != n {
            return Err(inp
                .voronoi
                .error(&format!("tap {}: {} rows for {n} layer grains", c.tap, vr.len())));
        }
        let sr = stress_groups
            .get(&c.tap)
            .cloned()
            .ok_or_else(|| inp.stress.error(&format!("tap {} missing", c.tap)))?;
        let pr = prof_groups
            .get(&c.tap)
            .cloned()
            .ok_or_else(|| inp.profile.error(&format!("tap {} missing", c.tap)))?;
        let n_grains = c.x.len();
        if sr.len() != n_grains {
            return Err(inp
                .stress
                .error(&format!("tap {}: {} rows for {n_grains} grains", c.tap, sr.len())));
        }
        if let Some(&g) = m.iter().find(|&&g| g as usize >= n_grains) {
            return Err(inp
                .layer
                .error(&format!("tap {}: grain {g} out of range (N = {n_grains})", c.tap)));
        }
        let mut coordination = vec![0u32; n_grains];
        for k in contact_groups.get(&c.tap).cloned().unwrap_or(0..0) {
            let ids = [i64::from(ci[k]), cj[k]];
            for id in ids.into_iter().filter(|&id| id >= 0) {
                let slot = coordination.get_mut(id as usize).ok_or_else(|| {
                    inp.contacts
                        .error(&format!("row {k}: grain {id} out of range (N = {n_grains})"))
                })?;
                *slot += 1;
            }
        }
        let mean = |f: &dyn Fn(u32) -> f64| {
            if n == 0 {
                0.0
            } else {
                m.iter().map(|&g| f(g)).sum::<f64>() / n as f64
            }
        };
        let sig = &sig;
        let start = sr.start;
        let comp = |k: usize| move |g: u32| sig[k][start + g as usize];
        let phi_conf = if n == 0 {
            0.0
        } else {
            vor_phi[vr.clone()].iter().sum::<f64>() / n as f64
        };
        let area_sum: f64 = vor_area[vr].iter().sum();
        let tensor = |g: u32| {
            let b = sr.start + g as usize;
            let t = [
                [sig[0][b], sig[1][b], sig[2][b]],
                [sig[3][b], sig[4][b], sig[5][b]],
                [sig[6][b], sig[7][b], sig[8][b]],
            ];
            trace_xz(&t)
        };
        let prof = crate::analysis::surface::Profile {
            x0: 0.0,
            dx: 1.0,
            z: prof_z[pr].to_vec(),
        };
        taps.push(c.tap);
        n_a.push(n as u32);
        rows.push(ObservablesRow {
            phi_conf,
            phi_conf_area: if area_sum > 0.0 {
                n as f64 * std::f64::consts::FRAC_PI_4 / area_sum
            } else {
                0.0
            },
            tr_sigma: mean(&tensor),
            sigma_xx: mean(&comp(0)),
            sigma_yy: mean(&comp(4)),
            sigma_zz: mean(&comp(8)),
            sigma_xz: mean(&comp(2)),
            sigma_zx: mean(&comp(6)),
            z_cm: c.z.iter().sum::<f64>() / c.z.len() as f64,
            roughness: roughness(&prof),
            coordination: mean(&|g| f64::from(coordination[g as usize])),
        });
    }
    let column = |f: fn(&ObservablesRow) -> f64| ColumnData::F64(rows.iter().map(f).collect());
    // In the order of `schema::observables_schema`.
    Ok(vec![
        ColumnData::U32(taps),
        ColumnData::U32(n_a),
        column(|r| r.phi_conf),
        column(|r| r.phi_conf_area),
        column(|r| r.tr_sigma),
        column(|r| r.sigma_xx),
        column(|r| r.sigma_yy),
        column(|r| r.sigma_zz),
        column(|r| r.sigma_xz),
        column(|r| r.sigma_zx),
        column(|r| r.z_cm),
        column(|r| r.roughness),
        column(|r| r.coordination),
    ])
}

/// The layer averages of one configuration (the observables table's columns after `tap` and `n_a`).
struct ObservablesRow {
    /// φ_conf: mean φ_local of the layer grains (paper Sec. III C).
    phi_conf: f64,
    /// N_a (π d²/4) / Σ A_cell: the area-weighted definition.
    phi_conf_area: f64,
    /// Mean Tr Σ (xz trace) of the layer grains.
    tr_sigma: f64,
    sigma_xx: f64,
    sigma_yy: f64,
    sigma_zz: f64,
    sigma_xz: f64,
    sigma_zx: f64,
    /// Centre-of-mass height of all grains.
    z_cm: f64,
    /// Roughness of the free-surface profile.
    roughness: f64,
    /// Mean contacts (walls included) per layer grain.
    coordination: f64,
}

/// Reads the run table `file` of `dir` with its schema; when missing, the error names the command that
/// produces it.
pub fn read_input(dir: &Path, file: &str) -> Result<Table> {
    let (schema, producer) = match file {
        schema::CONFIGS_FILE => (schema::configs_schema(), "tapas simulate"),
        schema::CONTACTS_FILE => (schema::contacts_schema(), "tapas simulate"),
        schema::TAPS_FILE => (schema::taps_schema(), "tapas simulate"),
        schema::SURFACE_FILE => (schema::surface_schema(), "tapas surface"),
        schema::PROFILE_FILE => (schema::profile_schema(), "tapas surface"),
        schema::STRESS_FILE => (schema::stress_schema(), "tapas stress"),
        f if f.starts_with("layer_") => (schema::layer_schema(), "tapas layer"),
        f if f.starts_with("voronoi_") => (schema::voronoi_schema(), "tapas voronoi"),
        f if f.starts_with("observables_") => (schema::observables_schema(), "tapas observables"),
        other => {
            return Err(Error::Format {
                path: dir.join(other),
                what: "not a table of the data contract".into(),
            });
        }
    };
    let path = dir.join(file);
    if !path.is_file() {
        return Err(Error::Format {
            path,
            what: format!("input missing: produce it with `{producer}`"),
        });
    }
    Table::read(&path, &schema)
}

/// Writes a stage's output next to its inputs with metadata: the stage, its parameters and inputs, and the
/// run's own parameters carried over from configs.parquet.
pub fn write_output(
    dir: &Path,
    file: &str,
    schema: arrow::datatypes::SchemaRef,
    columns: Columns,
    stage: &str,
    params: &str,
    inputs: &[&str],
) -> Result<()> {
    let mut meta: Vec<(String, String)> = read_metadata(&dir.join(schema::CONFIGS_FILE))?
        .into_iter()
        .filter(|(k, _)| k == "tapas.run")
        .collect();
    meta.push(("tapas.table".into(), stage.into()));
    meta.push(("tapas.stage_params".into(), params.into()));
    meta.push(("tapas.stage_inputs".into(), inputs.join(",")));
    let batch = batch_from(schema.clone(), columns)?;
    write_table(&dir.join(file), schema, &meta, &[batch])
}

/// Cell width of the run in `dir` (from its run.toml).
pub fn width_of(dir: &Path) -> Result<f64> {
    Ok(crate::io::run_dir::read_run_info(dir)?.width)
}

/// `tapas surface` on one run: surface.parquet and profile.parquet from configs.parquet.
pub fn surface_run(dir: &Path, p: &SurfaceParams) -> Result<()> {
    let configs = read_input(dir, schema::CONFIGS_FILE)?;
    let (depths, profile) = surface_stage(&configs, width_of(dir)?, p)?;
    let params = format!("{p:?}");
    let inputs = [schema::CONFIGS_FILE];
    write_output(
        dir,
        schema::SURFACE_FILE,
        schema::surface_schema(),
        depths,
        "surface",
        &params,
        &inputs,
    )?;
    write_output(
        dir,
        schema::PROFILE_FILE,
        schema::profile_schema(),
        profile,
        "profile",
        &params,
        &inputs,
    )
}

/// `tapas layer` on one run: the layer file `name` from configs.parquet and surface.parquet.
pub fn layer_run(dir: &Path, p: &LayerParams, name: &str) -> Result<()> {
    let configs = read_input(dir, schema::CONFIGS_FILE)?;
    let surf = read_input(dir, schema::SURFACE_FILE)?;
    let profile = if p.flat {
        Some(read_input(dir, schema::PROFILE_FILE)?)
    } else {
        None
    };
    let cols = layer_stage(&configs, &surf, profile.as_ref(), width_of(dir)?, p)?;
    let inputs: &[&str] = if p.flat {
        &[schema::CONFIGS_FILE, schema::SURFACE_FILE, schema::PROFILE_FILE]
    } else {
        &[schema::CONFIGS_FILE, schema::SURFACE_FILE]
    };
    write_output(
        dir,
        &schema::layer_file(name),
        schema::layer_schema(),
        cols,
        "layer",
        &p.to_metadata(),
        inputs,
    )
}

/// `tapas voronoi` on one run, for layer `layer`.
pub fn voronoi_run(dir: &Path, layer: &str) -> Result<()> {
    let layer_file = schema::layer_file(layer);
    let configs = read_input(dir, schema::CONFIGS_FILE)?;
    let members = read_input(dir, &layer_file)?;
    let cols = voronoi_stage(&configs, &members)?;
    let inputs = [schema::CONFIGS_FILE, layer_file.as_str()];
    write_output(
        dir,
        &schema::voronoi_file(layer),
        schema::voronoi_schema(),
        cols,
        "voronoi",
        layer,
        &inputs,
    )
}

/// `tapas stress` on one run.
pub fn stress_run(dir: &Path) -> Result<()> {
    let configs = read_input(dir, schema::CONFIGS_FILE)?;
    let contacts = read_input(dir, schema::CONTACTS_FILE)?;
    let cols = stress_stage(&configs, &contacts)?;
    let inputs = [schema::CONFIGS_FILE, schema::CONTACTS_FILE];
    write_output(
        dir,
        schema::STRESS_FILE,
        schema::stress_schema(),
        cols,
        "stress",
        "literal sign",
        &inputs,
    )
}

/// `tapas observables` on one run, for layer `layer`.
pub fn observables_run(dir: &Path, layer: &str) -> Result<()> {
    let (layer_file, voronoi_file) = (schema::layer_file(layer), schema::voronoi_file(layer));
    let configs = read_input(dir, schema::CONFIGS_FILE)?;
    let contacts = read_input(dir, schema::CONTACTS_FILE)?;
    let profile = read_input(dir, schema::PROFILE_FILE)?;
    let members = read_input(dir, &layer_file)?;
    let voronoi = read_input(dir, &voronoi_file)?;
    let stress = read_input(dir, schema::STRESS_FILE)?;
    let inp = ObservablesInput {
        configs: &configs,
        contacts: &contacts,
        profile: &profile,
        layer: &members,
        voronoi: &voronoi,
        stress: &stress,
    };
    let cols = observables_stage(&inp)?;
    let inputs = [
        schema::CONFIGS_FILE,
        schema::CONTACTS_FILE,
        schema::PROFILE_FILE,
        layer_file.as_str(),
        voronoi_file.as_str(),
        schema::STRESS_FILE,
    ];
    write_output(
        dir,
        &schema::observables_file(layer),
        schema::observables_schema(),
        cols,
        "observables",
        layer,
        &inputs,
    )
}
