//! `tapas simulate`: one realization — pour and settle (tap 0, Γ = 0), then the descending Γ ramp with K
//! taps per Γ (paper Sec. III A) — writing every static configuration and contact list.
//!
//! Each tap ends with three Parquet parts in `RUN_DIR/parts/` (taps, configs, contacts, each written to a
//! temporary name and renamed) and then a checkpoint; so after a crash the run resumes from the last
//! checkpoint, rewrites (identically) any part past it, and loses nothing. When the ramp is done the parts are
//! merged into `configs.parquet`, `contacts.parquet` and, last, `taps.parquet`, whose presence marks a
//! complete run.

use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::error::{Error, Result};
use crate::io::lock::{Access, LOCK_FILE, lock_dir};
use crate::io::parquet::{merge_parts, write_table};
use crate::io::run_dir::{RUN_TOML, atomic_write, remove_stale_tmps};
use crate::io::schema::{
    self, CONFIGS_FILE, CONTACTS_FILE, ContactRow, TAPS_FILE, TapRow, configs_batch, contacts_batch,
    metadata, taps_batch, wall,
};
use crate::run::checkpoint::{self, Checkpoint, Position};
use crate::run::config::RunConfig;
use crate::sim::pack::{SettleOutcome, StaticCriterion, random_column, settle};
use crate::sim::{Body, Engine, Wall};

/// Name of the resolved configuration in a run directory.
/// Name of the checkpoint file.
pub const CHECKPOINT_FILE: &str = "checkpoint.bin";
/// Directory of per-tap parts while a run is in progress.
pub const PARTS_DIR: &str = "parts";
/// Rows per row group of the merged configs/contacts files: ~64 configurations of N = 546.
const ROWS_PER_GROUP: usize = 1 << 15;
/// Steps between centre-of-mass samples during the cycle (for the flight's maximum height).
const ZCM_SAMPLE_EVERY: u64 = 10;

/// What the driver reports after each tap.
#[derive(Debug, Clone)]
pub struct Progress {
    /// The tap just stored.
    pub row: TapRow,
    /// Taps stored so far.
    pub done: u32,
    /// Taps of the whole run.
    pub total: u32,
    /// Wall seconds of this tap.
    pub seconds: f64,
}

/// Totals of a `simulate` call.
#[derive(Debug, Clone, Default)]
pub struct Summary {
    /// Taps simulated by this call (not counting those restored from a checkpoint).
    pub taps: u32,
    /// Engine steps of this call.
    pub steps: u64,
    /// Taps that hit the settle cap (flagged in taps.parquet).
    pub capped: u32,
    /// Static taps whose rotational energy was still above the threshold after the grace steps.
    pub spinning: u32,
    /// Wall seconds simulating.
    pub sim_seconds: f64,
    /// Wall seconds writing parts, checkpoints and the merged files.
    pub write_seconds: f64,
    /// Whether the run was already complete.
    pub already_complete: bool,
}

/// How to open the run directory.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// A new run: the directory must be absent or empty.
    New,
    /// A new run replacing whatever tapas output the directory holds.
    Force,
    /// Continue the run in the directory from its checkpoint (its run.toml is authoritative).
    Resume,
}

/// The Parquet key–value metadata every file of a run carries.
fn metadata(cfg: &RunConfig, table: &str) -> Vec<(String, String)> {
    vec![
        (metadata::TABLE.into(), table.into()),
        (metadata::RUN.into(), run_metadata(cfg)),
    ]
}

/// The run's parameters as stored in every file: all of run.toml but `threads`, an execution setting that
/// does not change a bit of the results, so files are byte-identical for any thread count.
fn run_metadata(cfg: &RunConfig) -> String {
    let mut v = serde_json::to_value(cfg).unwrap_or_default();
    if let Some(m) = v.as_object_mut() {
        m.remove("threads");
    }
    v.to_string()
}

fn part(dir: &Path, table: &str, tap: u32) -> PathBuf {
    dir.join(PARTS_DIR).join(format!("{table}-{tap:06}.parquet"))
}

/// Whether `dir` holds a complete run.
pub fn is_complete(dir: &Path) -> bool {
    dir.join(TAPS_FILE).is_file()
}

/// Reads the resolved configuration of a run directory.
pub fn read_run_config(dir: &Path) -> Result<RunConfig> {
    let path = dir.join(RUN_TOML);
    let text = std::fs::read_to_string(&path).map_err(|e| Error::io(&path, e))?;
    RunConfig::from_recorded(&text, &path.display().to_string())
}

fn prepare_dir(dir: &Path, cfg: &RunConfig, mode: Mode) -> Result<()> {
    // The writer's own lock file does not make the directory anyone's run.
    let nonempty = std::fs::read_dir(dir)
        .map(|d| d.flatten().any(|e| e.file_name() != LOCK_FILE))
        .unwrap_or(false);
    match mode {
        Mode::New if nonempty => {
            return Err(Error::Parameter {
                name: "--out".into(),
                value: dir.display().to_string(),
                allowed:
                    "an absent or empty directory (use --resume to continue a run, --force to replace it)"
                        .into(),
            });
        }
        Mode::Force => {
            for name in [RUN_TOML, CHECKPOINT_FILE, TAPS_FILE, CONFIGS_FILE, CONTACTS_FILE] {
                let p = dir.join(name);
                if p.exists() {
                    std::fs::remove_file(&p).map_err(|e| Error::io(&p, e))?;
                }
            }
            let parts = dir.join(PARTS_DIR);
            if parts.exists() {
                std::fs::remove_dir_all(&parts).map_err(|e| Error::io(&parts, e))?;
            }
        }
        _ => {}
    }
    // run.toml first: a directory holding anything of ours then always holds run.toml, so an
    // interrupted start is resumed, never mistaken for a foreign non-empty directory.
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let text = format!(
        "tapas_version = \"{}\"\n{}",
        env!("CARGO_PKG_VERSION"),
        cfg.to_toml()
    );
    atomic_write(&dir.join(RUN_TOML), text.as_bytes())
}

/// Runs (or resumes) one realization into `dir`. `config` is ignored when resuming.
pub fn simulate(
    config: Option<&RunConfig>,
    dir: &Path,
    mode: Mode,
    report: impl FnMut(&Progress),
) -> Result<Summary> {
    // One writer per run directory: a second `simulate`, `--resume` or campaign worker on it stops here.
    if mode != Mode::Resume {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    }
    let _lock = if dir.is_dir() {
        Some(lock_dir(dir, Access::Exclusive)?)
    } else {
        None
    };
    simulate_locked(config, dir, mode, report)
}

/// [`simulate`] for a caller that holds the directory's lock ([`lock_dir`]) already.
pub fn simulate_locked(
    config: Option<&RunConfig>,
    dir: &Path,
    mode: Mode,
    mut report: impl FnMut(&Progress),
) -> Result<Summary> {
    let cfg = match (mode, config) {
        (Mode::Resume, _) => read_run_config(dir)?,
        (_, Some(c)) => {
            c.validate()?;
            prepare_dir(dir, c, mode)?;
            c.clone()
        }
        (_, None) => {
            return Err(Error::Parameter {
                name: "--config".into(),
                value: "none".into(),
                allowed: "a run.toml".into(),
            });
        }
    };
    let mut summary = Summary::default();
    if mode == Mode::Resume && is_complete(dir) {
        // A crash between the last merge and the removal of the parts leaves them behind.
        let parts = dir.join(PARTS_DIR);
        if parts.exists() {
            std::fs::remove_dir_all(&parts).map_err(|e| Error::io(&parts, e))?;
        }
        summary.already_complete = true;
        return Ok(summary);
    }
    let parts = dir.join(PARTS_DIR);
    std::fs::create_dir_all(&parts).map_err(|e| Error::io(&parts, e))?;
    let ck_path = dir.join(CHECKPOINT_FILE);
    let (mut engine, mut pos) = if mode == Mode::Resume && ck_path.is_file() {
        let ck = checkpoint::load(&ck_path)?;
        let engine = Engine::from_snapshot(cfg.model.clone(), &ck.snapshot, cfg.threads).map_err(|e| {
            Error::Format {
                path: ck_path.clone(),
                what: e.to_string(),
            }
        })?;
        (engine, ck.position)
    } else {
        let t0 = Instant::now();
        let pos = random_column(&cfg.model, cfg.n_grains, cfg.seed, cfg.prepare.area_fraction)?;
        let mut engine = Engine::new(cfg.model.clone(), &pos, cfg.threads)?;
        let out = settle(
            &mut engine,
            &cfg.static_criterion,
            cfg.prepare.max_settle_steps,
            |_| {},
        )?;
        let row = tap_row(&engine, [0, 0, 0], [0.0, 0.0, cfg.tap.omega()], 0, &out, f64::NAN);
        summary.sim_seconds += t0.elapsed().as_secs_f64();
        summary.steps += out.steps;
        let next = Position {
            taps_done: 1,
            gamma_index: 0,
            tap_in_gamma: 0,
        };
        store(dir, &cfg, &engine, &row, next, &mut summary)?;
        summary.taps += 1;
        summary.capped += u32::from(!out.reached);
        report(&Progress {
            row,
            done: 1,
            total: cfg.total_taps(),
            seconds: t0.elapsed().as_secs_f64(),
        });
        (engine, next)
    };
    let k_max = cfg.tap.taps_per_gamma;
    while (pos.gamma_index as usize) < cfg.tap.gammas.len() {
        let t0 = Instant::now();
        let gamma = cfg.tap.gammas[pos.gamma_index as usize];
        let row = run_tap(&mut engine, &cfg, gamma, pos)?;
        summary.sim_seconds += t0.elapsed().as_secs_f64();
        summary.steps += row.cycle_steps + row.settle_steps;
        let mut next = Position {
            taps_done: pos.taps_done + 1,
            ..pos
        };
        next.tap_in_gamma += 1;
        if next.tap_in_gamma == k_max {
            next.tap_in_gamma = 0;
            next.gamma_index += 1;
        }
        store(dir, &cfg, &engine, &row, next, &mut summary)?;
        summary.taps += 1;
        summary.capped += u32::from(!row.reached_static);
        summary.spinning += u32::from(row.reached_static && !row.rotation_settled);
        report(&Progress {
            row,
            done: next.taps_done,
            total: cfg.total_taps(),
            seconds: t0.elapsed().as_secs_f64(),
        });
        pos = next;
    }
    let t0 = Instant::now();
    finish(dir, &cfg)?;
    summary.write_seconds += t0.elapsed().as_secs_f64();
    Ok(summary)
}

/// One tap: a cycle of the cell, then settle to the static criterion (or the cap).
fn run_tap(engine: &mut Engine, cfg: &RunConfig, gamma: f64, pos: Position) -> Result<TapRow> {
    let omega = cfg.tap.omega();
    let amplitude = cfg.tap.amplitude(gamma);
    let c = &cfg.static_criterion;
    let (cycle_steps, out, zcm_max) = tap(engine, amplitude, omega, c, cfg.tap.max_settle_steps)?;
    let ids = [pos.taps_done, pos.gamma_index, pos.tap_in_gamma];
    Ok(tap_row(
        engine,
        ids,
        [gamma, amplitude, omega],
        cycle_steps,
        &out,
        zcm_max,
    ))
}

/// One tap (paper Sec. II): the grains renumbered in space order, a cycle of amplitude `amplitude`, then a
/// settle to `criterion` (at most `cap` steps), the cell left at rest. Returns the cycle's steps, how the settle ended and the largest
/// centre-of-mass height seen (the flight, Eq. 1).
pub fn tap(
    engine: &mut Engine,
    amplitude: f64,
    omega: f64,
    criterion: &StaticCriterion,
    cap: u64,
) -> Result<(u64, SettleOutcome, f64)> {
    // The grains in memory in space order again: the last tap scrambled it (Engine::renumber_in_space).
    engine.renumber_in_space()?;
    let start = engine.step_index();
    let mut zcm_max = run_cycle(engine, amplitude, omega)?;
    let cycle_steps = engine.step_index() - start;
    let out = settle(engine, criterion, cap, |e| {
        zcm_max = zcm_max.max(e.center_of_mass_z());
    })?;
    engine.stop_drive();
    Ok((cycle_steps, out, zcm_max))
}

/// One cycle of the cell, A sin ωt (paper Sec. II); returns the largest centre-of-mass height seen (sampled
/// every `ZCM_SAMPLE_EVERY` steps). The drive stays set: the settle's criterion checks that it finished.
pub fn run_cycle(engine: &mut Engine, amplitude: f64, omega: f64) -> Result<f64> {
    let start = engine.step_index();
    engine.start_tap(amplitude, omega);
    let mut zcm_max = engine.center_of_mass_z();
    let cycle_end = match engine.drive() {
        crate::sim::Drive::Tap {
            start_step,
            cycle_steps,
            ..
        } => start_step + cycle_steps,
        crate::sim::Drive::Rest => start,
    };
    while engine.step_index() < cycle_end {
        engine.run(ZCM_SAMPLE_EVERY.min(cycle_end - engine.step_index()))?;
        zcm_max = zcm_max.max(engine.center_of_mass_z());
    }
    // A snapshot after the cycle (paired settles) then holds the whole state.
    engine.end_free_flight();
    Ok(zcm_max)
}

/// The taps-table row of the state just settled: `ids` = (tap, Γ index, tap within Γ), `drive` = (Γ, A, ω).
fn tap_row(
    engine: &Engine,
    ids: [u32; 3],
    drive: [f64; 3],
    cycle_steps: u64,
    out: &SettleOutcome,
    zcm_max: f64,
) -> TapRow {
    let [tap, gamma_index, tap_in_gamma] = ids;
    let [gamma, amplitude, omega] = drive;
    let ke = engine.kinetic_energy();
    let zcm_rest = engine.center_of_mass_z();
    TapRow {
        tap,
        gamma_index,
        tap_in_gamma,
        gamma,
        amplitude,
        omega,
        cycle_steps,
        settle_steps: out.steps,
        static_steps: out.steps_static,
        reached_static: out.reached,
        rotation_settled: out.rotation_settled,
        ke_trans: ke.translational,
        ke_rot: ke.rotational,
        zcm_rest,
        // The prepared pack had no flight: its maximum is its rest height.
        zcm_max: if zcm_max.is_nan() {
            zcm_rest
        } else {
            zcm_max.max(zcm_rest)
        },
        z_base_max: amplitude,
    }
}

/// The grain positions and contact rows of the engine's current state, as the configs and contacts tables
/// store them.
pub fn static_rows(engine: &Engine) -> (Vec<[f64; 3]>, Vec<ContactRow>) {
    let xyz = engine
        .positions_by_label()
        .iter()
        .map(|x| [x.x, x.y, x.z])
        .collect();
    let contacts = engine
        .contacts_by_label()
        .iter()
        .map(|c| ContactRow {
            i: c.i,
            j: body_code(c.other),
            point: [c.point.x, c.point.y, c.point.z],
            normal: [c.normal.x, c.normal.y, c.normal.z],
            tangential: [c.tangential.x, c.tangential.y, c.tangential.z],
            overlap: c.overlap,
        })
        .collect();
    (xyz, contacts)
}

/// The contact tables' code of a contact's second body: the grain id, or the wall's code.
pub fn body_code(other: Body) -> i64 {
    match other {
        Body::Grain(j) => i64::from(j),
        Body::Wall(Wall::Base) => wall::BASE,
        Body::Wall(Wall::Left) => wall::LEFT,
        Body::Wall(Wall::Right) => wall::RIGHT,
        Body::Wall(Wall::Front) => wall::FRONT,
        Body::Wall(Wall::Back) => wall::BACK,
    }
}

/// Writes the parts of one stored tap, then the checkpoint that points past it.
fn store(
    dir: &Path,
    cfg: &RunConfig,
    engine: &Engine,
    row: &TapRow,
    next: Position,
    s: &mut Summary,
) -> Result<()> {
    let t0 = Instant::now();
    let tap = row.tap;
    let (xyz, contacts) = static_rows(engine);
    write_table(
        &part(dir, "configs", tap),
        schema::configs_schema(),
        &metadata(cfg, "configs"),
        &[configs_batch(tap, &xyz)],
    )?;
    write_table(
        &part(dir, "contacts", tap),
        schema::contacts_schema(),
        &metadata(cfg, "contacts"),
        &[contacts_batch(tap, &contacts)],
    )?;
    write_table(
        &part(dir, "taps", tap),
        schema::taps_schema(),
        &metadata(cfg, "taps"),
        &[taps_batch(std::slice::from_ref(row))],
    )?;
    checkpoint::save(
        &dir.join(CHECKPOINT_FILE),
        &Checkpoint {
            position: next,
            snapshot: engine.snapshot_by_label(),
        },
    )?;
    s.write_seconds += t0.elapsed().as_secs_f64();
    Ok(())
}

/// Merges the parts into the three run files (taps last: it marks completion) and removes the parts.
fn finish(dir: &Path, cfg: &RunConfig) -> Result<()> {
    let total = cfg.total_taps();
    for (table, file, schema_ref) in [
        ("configs", CONFIGS_FILE, schema::configs_schema()),
        ("contacts", CONTACTS_FILE, schema::contacts_schema()),
        ("taps", TAPS_FILE, schema::taps_schema()),
    ] {
        let parts: Vec<PathBuf> = (0..total).map(|t| part(dir, table, t)).collect();
        if let Some(missing) = parts.iter().find(|p| !p.is_file()) {
            return Err(Error::Format {
                path: missing.clone(),
                what: "part missing: the run is incomplete (resume it with `tapas simulate --resume`)".into(),
            });
        }
        // A writer killed during an earlier merge left its own `<file>.<pid>.tmp`.
        remove_stale_tmps(&dir.join(file));
        merge_parts(
            &parts,
            &dir.join(file),
            schema_ref,
            &metadata(cfg, table),
            ROWS_PER_GROUP,
        )?;
    }
    // And of the checkpoint, which every tap rewrites.
    remove_stale_tmps(&dir.join(CHECKPOINT_FILE));
    let parts = dir.join(PARTS_DIR);
    std::fs::remove_dir_all(&parts).map_err(|e| Error::io(&parts, e))?;
    Ok(())
}
