//! `tapas bench-lammps`: the side-by-side benchmark against LAMMPS on the same model. Both codes tap the
//! same prepared pack (tapas writes it as a LAMMPS data file) with the same Γ values and the same static
//! criterion, serially; the table gives particle-steps per CPU second, steps per tap and CPU seconds per
//! static configuration of each, and their ratios.
//!
//! The LAMMPS input ([`LAMMPS_MODEL`] then [`LAMMPS_TAPS`]) is this project's own transcription of docs/model.md: `gran/hooke/history`
//! with the paper's numbers for pairs and, through `fix wall/gran/region` on one moving open box, for the
//! five walls; the box moves as A sin ω(t − t0) for one cycle; the settle stops when the mean translational
//! KE per grain is below the threshold at two checks 100 steps apart, then waits (≤ the grace steps) for
//! translational + rotational KE to fall below it too — the criterion tapas uses by default.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

use crate::error::{Error, Result};
use crate::perf::cputime;
use crate::run::config::TapConfig;
use crate::run::simulate::tap as run_tap;
use crate::sim::pack::{StaticCriterion, settled_pack};
use crate::sim::{Engine, Kinematics, Params};

/// The model in LAMMPS, the first part of both benchmark inputs; `-var` sets data, kn, kt, gn, gt, mu, dt
/// and skin ([`model_vars`]).
pub const LAMMPS_MODEL: &str = r#"# The tapas model (quasi-2D tapped column, Gago, Maza & Pugnaloni, PRE 91, 032207 (2015), Sec. II)
# in LAMMPS, for the benchmarks of tapas. Reduced units m = g = d = 1.
units           lj
atom_style      sphere
dimension       3
boundary        f f f
newton          off
comm_modify     vel yes
atom_modify     map array
read_data       ${data}

pair_style      gran/hooke/history ${kn} ${kt} ${gn} ${gt} ${mu} 1
pair_coeff      * *
neighbor        ${skin} bin
neigh_modify    delay 0 every 1 check yes
timestep        ${dt}
"#;

/// The `-var` values of [`LAMMPS_MODEL`] for the pack file `data` and the model `p`.
pub fn model_vars(p: &Params, data: &str) -> Vec<(&'static str, String)> {
    vec![
        ("data", data.into()),
        ("kn", p.kn.to_string()),
        ("kt", p.kt.to_string()),
        ("gn", p.gamma_n.to_string()),
        ("gt", p.gamma_t.to_string()),
        ("mu", p.mu.to_string()),
        ("dt", p.dt.to_string()),
        ("skin", p.skin.to_string()),
    ]
}

/// Serial LAMMPS running `input` in `dir`, logging to `log`, with the `-var` values `vars` (a value with
/// spaces is the list of an index variable).
pub fn lammps_command(lmp: &Path, dir: &Path, input: &str, log: &str, vars: &[(&str, String)]) -> Command {
    let mut cmd = Command::new(lmp);
    cmd.current_dir(dir)
        .env("OMP_NUM_THREADS", "1")
        .args(["-nocite", "-screen", "none", "-log", log, "-in", input]);
    for (k, v) in vars {
        cmd.arg("-var").arg(k).args(v.split(' '));
    }
    cmd
}

/// The tap protocol of `tapas bench-lammps`, after [`LAMMPS_MODEL`]; `-var` sets L, W, omega, ncyc, thr,
/// chk, grace, gamma (the list of Γ values: an index variable the outer loop steps through) and ntap.
pub const LAMMPS_TAPS: &str = r#"
# The cell: one open-topped box (side walls x = 0, L; front/back y = 0, W; base z = 0), moved as a whole.
variable        s0 equal -1000000000
variable        A equal 0.0
variable        zc equal "(step>=v_s0)*(step<(v_s0+v_ncyc))*v_A*sin(v_omega*(step-v_s0)*dt)"
region          cell block 0.0 ${L} 0.0 ${W} 0.0 1.0e4 open 6 move NULL NULL v_zc units box
fix             walls all wall/gran/region hooke/history ${kn} ${kt} ${gn} ${gt} ${mu} 1 region cell
fix             integrate all nve/sphere
fix             gravity all gravity 1.0 vector 0 0 -1

compute         kt all ke
compute         kr all erotate/sphere
variable        ket equal c_kt/atoms
variable        ketot equal (c_kt+c_kr)/atoms
thermo          0
thermo_style    custom step v_ket v_ketot

label           gamma_loop
variable        A equal ${gamma}/(${omega}^2)
variable        k loop ${ntap}
label           tap_loop
variable        s0 equal $(step)
run             ${ncyc} post no
# Phase 1: translational KE below the threshold at two checks chk steps apart.
label           settle
fix             stop all halt ${chk} v_ket < ${thr} error continue
run             100000000 post no
unfix           stop
run             ${chk} post no
if              "$(v_ket) >= ${thr}" then "jump SELF settle"
variable        s1 equal $(step)
# Phase 2: translational + rotational KE below it too, at most grace steps.
fix             stop all halt ${chk} v_ketot < ${thr} error continue
run             ${grace} post no
unfix           stop
print           "TAPBENCH gamma=${gamma} tap=${k} static_steps=$(v_s1-v_s0) steps=$(step-v_s0) ket=$(v_ket) ketot=$(v_ketot)"
next            k
jump            SELF tap_loop
next            gamma
jump            SELF gamma_loop
print           "TAPBENCH done"
"#;

/// One system of the benchmark.
#[derive(Debug, Clone, Copy)]
pub struct BenchSystem {
    /// Grains.
    pub n: usize,
    /// Cell width.
    pub width: f64,
}

/// One line of the table.
#[derive(Debug, Clone)]
pub struct CodeResult {
    /// "LAMMPS", "tapas" or the fast setting's label.
    pub code: String,
    /// Taps (static configurations) timed.
    pub taps: usize,
    /// Steps of all taps (cycle + settle), simulated time / δt.
    pub steps: u64,
    /// Of those, steps jumped over in contact-free flight (not integrated one by one).
    pub jumped: u64,
    /// CPU seconds of all taps.
    pub cpu: f64,
    /// Grains.
    pub n: usize,
}

impl CodeResult {
    /// Particle-steps per CPU second, counting integrated steps only.
    pub fn rate(&self) -> f64 {
        self.n as f64 * (self.steps - self.jumped) as f64 / self.cpu
    }
    /// Mean steps per tap.
    pub fn steps_per_tap(&self) -> f64 {
        self.steps as f64 / self.taps as f64
    }
    /// CPU seconds per static configuration.
    pub fn cpu_per_config(&self) -> f64 {
        self.cpu / self.taps as f64
    }
}

/// The prepared pack of `sys`: poured and settled by tapas with the reference criterion.
pub fn prepared(sys: BenchSystem, seed: u64) -> Result<Engine> {
    let params = Params {
        width: sys.width,
        ..Params::default()
    };
    let c = StaticCriterion::default();
    settled_pack(&params, sys.n, seed, &c, TapConfig::default().max_settle_steps)
}

/// The pack as a LAMMPS data file (atom style sphere: id type diameter density x y z), with a box tall
/// enough for any flight.
pub fn lammps_data(engine: &Engine) -> String {
    lammps_data_of(engine.params(), engine.kinematics())
}

/// [`lammps_data`] of grains `kin` in the cell of `p`.
pub fn lammps_data_of(p: &Params, kin: &[Kinematics]) -> String {
    let top = kin.iter().map(|k| k.x.z).fold(0.0, f64::max);
    let mut s = String::new();
    let _ = writeln!(s, "tapas prepared pack, {} grains\n", kin.len());
    let _ = writeln!(s, "{} atoms\n1 atom types\n", kin.len());
    let _ = writeln!(s, "0.0 {} xlo xhi", p.width);
    let _ = writeln!(s, "0.0 {} ylo yhi", p.thickness);
    let _ = writeln!(s, "-20.0 {} zlo zhi\n", 3.0 * top + 50.0);
    let _ = writeln!(s, "Atoms # sphere\n");
    let density = 6.0 / std::f64::consts::PI; // m = 1 for d = 1
    for (i, k) in kin.iter().enumerate() {
        let _ = writeln!(
            s,
            "{} 1 1.0 {density:.17e} {:.17e} {:.17e} {:.17e}",
            i + 1,
            k.x.x,
            k.x.y,
            k.x.z
        );
    }
    s
}

/// Taps `engine` (a copy, with `params`) through `gammas` × `ntap` with `criterion`; CPU seconds of this
/// thread.
pub fn tapas_taps(
    engine: &Engine,
    params: &Params,
    gammas: &[f64],
    ntap: u32,
    criterion: &StaticCriterion,
    label: &str,
) -> Result<CodeResult> {
    let mut e = Engine::from_snapshot(params.clone(), &engine.snapshot(), 1)?;
    let tap = TapConfig::default();
    let start = e.step_index();
    let (res, cpu) = cputime::timed(|| -> Result<()> {
        for &g in gammas {
            for _ in 0..ntap {
                run_tap(
                    &mut e,
                    tap.amplitude(g),
                    tap.omega(),
                    criterion,
                    tap.max_settle_steps,
                )?;
            }
        }
        Ok(())
    });
    res?;
    Ok(CodeResult {
        code: label.into(),
        taps: gammas.len() * ntap as usize,
        steps: e.step_index() - start,
        jumped: e.jumped_steps(),
        cpu,
        n: e.len(),
    })
}

/// Runs LAMMPS (`lmp`) on the pack of `engine` in `dir`; CPU seconds of the child process.
pub fn lammps_taps(lmp: &Path, engine: &Engine, gammas: &[f64], ntap: u32, dir: &Path) -> Result<CodeResult> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let data = dir.join("pack.data");
    let input = dir.join("in.tapas");
    let log = dir.join("log.lammps");
    std::fs::write(&data, lammps_data(engine)).map_err(|e| Error::io(&data, e))?;
    std::fs::write(&input, format!("{LAMMPS_MODEL}{LAMMPS_TAPS}")).map_err(|e| Error::io(&input, e))?;
    let p = engine.params();
    let tap = TapConfig::default();
    let c = StaticCriterion::default();
    let cycle = (2.0 * std::f64::consts::PI / (tap.omega() * p.dt)).round() as u64;
    let gamma_list = gammas.iter().map(|g| g.to_string()).collect::<Vec<_>>().join(" ");
    let mut vars = model_vars(p, "pack.data");
    vars.extend([
        ("L", p.width.to_string()),
        ("W", p.thickness.to_string()),
        ("omega", tap.omega().to_string()),
        ("ncyc", cycle.to_string()),
        ("thr", c.ke_threshold.to_string()),
        ("chk", c.check_every.to_string()),
        ("grace", c.rotation_grace_steps.to_string()),
        ("gamma", gamma_list),
        ("ntap", ntap.to_string()),
    ]);
    let mut cmd = lammps_command(lmp, dir, "in.tapas", "log.lammps", &vars);
    let c0 = cputime::children_seconds();
    let wall = std::time::Instant::now();
    let status = cmd.status().map_err(|e| Error::io(lmp, e))?;
    let cpu = match (c0, cputime::children_seconds()) {
        (Some(a), Some(b)) => b - a,
        _ => wall.elapsed().as_secs_f64(),
    };
    if !status.success() {
        return Err(Error::Format {
            path: log,
            what: format!("LAMMPS exited with {status}; see this log"),
        });
    }
    let text = std::fs::read_to_string(&log).map_err(|e| Error::io(&log, e))?;
    let steps: Vec<u64> = text
        .lines()
        .filter(|l| l.starts_with("TAPBENCH gamma="))
        .filter_map(|l| {
            l.split_whitespace()
                .find_map(|w| w.strip_prefix("steps=")?.parse().ok())
        })
        .collect();
    let taps = gammas.len() * ntap as usize;
    if steps.len() != taps {
        return Err(Error::Format {
            path: log,
            what: format!("{} TAPBENCH lines, {taps} expected", steps.len()),
        });
    }
    Ok(CodeResult {
        code: "LAMMPS".into(),
        taps,
        steps: steps.iter().sum(),
        jumped: 0,
        cpu,
        n: engine.len(),
    })
}

/// The table: one line per code and system, with ratios to LAMMPS.
pub fn table(rows: &[(BenchSystem, Vec<CodeResult>)]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "| system | code | taps | steps per tap | of them jumped | particle-steps per CPU s | CPU s per static config | speed vs LAMMPS (p-steps/s) | cost vs LAMMPS (s/config) |\n|---|---|---|---|---|---|---|---|---|"
    );
    for (sys, codes) in rows {
        let base = codes.iter().find(|c| c.code == "LAMMPS");
        for c in codes {
            let (r1, r2) = match base {
                Some(b) => (
                    format!("{:.2}×", c.rate() / b.rate()),
                    format!("1/{:.2}", b.cpu_per_config() / c.cpu_per_config()),
                ),
                None => ("–".into(), "–".into()),
            };
            let _ = writeln!(
                s,
                "| N = {}, L = {} | {} | {} | {:.3e} | {:.1} % | {:.3e} | {:.2} | {r1} | {r2} |",
                sys.n,
                sys.width,
                c.code,
                c.taps,
                c.steps_per_tap(),
                100.0 * c.jumped as f64 / c.steps as f64,
                c.rate(),
                c.cpu_per_config()
            );
        }
    }
    s
}

/// Where LAMMPS works for `sys`.
pub fn work_dir(root: &Path, sys: BenchSystem) -> PathBuf {
    root.join(format!("N{}_L{}", sys.n, sys.width))
}

/// What `tapas bench-lammps` compares.
#[derive(Debug, Clone)]
pub struct SideBySide {
    /// The LAMMPS binary.
    pub lmp: PathBuf,
    /// The systems, each from its own prepared pack.
    pub systems: Vec<BenchSystem>,
    /// Γ values, descending.
    pub gammas: Vec<f64>,
    /// Taps per Γ.
    pub taps: u32,
    /// Seed of the prepared packs.
    pub seed: u64,
    /// Add tapas with the quick settle of the campaigns.
    pub quick_settle: bool,
    /// With the quick settle, add predicted velocities at δt 2e-4 and at the coarse settle step.
    pub predicted: bool,
    /// Runs at a time (LAMMPS and tapas side by side; each serial and timed in CPU seconds).
    pub jobs: usize,
    /// Working directory of the LAMMPS runs.
    pub dir: PathBuf,
}

/// Runs LAMMPS and the tapas variants on each system's pack, LAMMPS on one worker and the tapas lines on
/// the others; `progress` gets the table so far after each system. Returns the final table with its
/// conditions.
pub fn side_by_side(o: &SideBySide, progress: &mut dyn FnMut(&str)) -> Result<String> {
    use crate::perf::levers::{predicted_at, predicted_at_2e4};
    use crate::run::preset::SettlePreset;
    // The quick settle of the campaigns (docs/speed-vs-error.md: each part within error).
    let quick = SettlePreset::quick();
    let fast = quick.criterion;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(o.jobs.max(1))
        .build()
        .map_err(|e| Error::Parameter {
            name: "--jobs".into(),
            value: o.jobs.to_string(),
            allowed: format!("a thread count this machine can start ({e})"),
        })?;
    let mut rows = Vec::new();
    for &sys in &o.systems {
        progress(&format!("N = {}, L = {}: preparing the pack\n", sys.n, sys.width));
        let engine = prepared(sys, o.seed)?;
        let dir = work_dir(&o.dir, sys);
        let plain = engine.params().clone();
        let jumps = quick.model(plain.clone());
        let mut variants = vec![(plain, StaticCriterion::default(), "tapas")];
        if o.quick_settle {
            variants.push((
                jumps.clone(),
                fast,
                "tapas, paper.toml settle: translational KE < 1e-5, ballistic flight (cell and grains), step 3.5e-4 below KE 1e-2",
            ));
            if o.predicted {
                variants.push((
                    predicted_at_2e4(jumps.clone()),
                    fast,
                    "tapas, paper.toml settle and predicted velocities at δt 2e-4",
                ));
                variants.push((
                    predicted_at(jumps, fast.settle_dt),
                    fast,
                    "tapas, paper.toml settle and predicted velocities at δt 3.5e-4",
                ));
            }
        }
        let (lmp, ours) = pool.install(|| {
            rayon::join(
                || lammps_taps(&o.lmp, &engine, &o.gammas, o.taps, &dir),
                || {
                    use rayon::prelude::*;
                    variants
                        .par_iter()
                        .map(|(params, c, label)| tapas_taps(&engine, params, &o.gammas, o.taps, c, label))
                        .collect::<Vec<_>>()
                },
            )
        });
        let mut codes = vec![lmp?];
        for r in ours {
            codes.push(r?);
        }
        rows.push((sys, codes));
        progress(&table(&rows));
    }
    Ok(format!(
        "{}\nΓ = {:?}, {} taps per Γ from the same prepared pack, seed {}; each code serial, {} at a time; \
         CPU seconds (LAMMPS: of the child process; tapas: of its thread).\n",
        table(&rows),
        o.gammas,
        o.taps,
        o.seed,
        o.jobs
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    #[test]
    fn data_file_has_every_grain_with_unit_mass_and_the_cell_as_box() {
        let p = Params {
            width: 4.3,
            ..Params::default()
        };
        let pos = [
            Vector3::new(1.0, 0.55, 0.5),
            Vector3::new(2.2, 0.55, 0.5),
            Vector3::new(1.6, 0.55, 1.4),
        ];
        let e = Engine::new(p, &pos, 1).unwrap();
        let text = lammps_data(&e);
        assert!(text.contains("\n3 atoms\n"));
        assert!(text.contains("0.0 4.3 xlo xhi") && text.contains("0.0 1.1 ylo yhi"));
        let atoms: Vec<Vec<f64>> = text
            .split("Atoms # sphere\n\n")
            .nth(1)
            .unwrap()
            .lines()
            .map(|l| l.split_whitespace().map(|w| w.parse().unwrap()).collect())
            .collect();
        assert_eq!(atoms.len(), 3);
        for (k, a) in atoms.iter().enumerate() {
            // id, type, diameter 1, density with (π/6) d³ ρ = 1, then the exact centre.
            assert_eq!(a[0] as usize, k + 1);
            assert_eq!(a[2], 1.0);
            assert!((std::f64::consts::PI / 6.0 * a[3] - 1.0).abs() < 1e-15);
            assert_eq!([a[4], a[5], a[6]], [pos[k].x, pos[k].y, pos[k].z]);
        }
    }

    #[test]
    fn ratios_are_against_the_lammps_line() {
        let sys = BenchSystem { n: 100, width: 10.3 };
        let l = CodeResult {
            code: "LAMMPS".into(),
            taps: 2,
            steps: 1_000_000,
            jumped: 0,
            cpu: 10.0,
            n: 100,
        };
        let t = CodeResult {
            code: "tapas".into(),
            steps: 800_000,
            jumped: 300_000,
            cpu: 2.5,
            ..l.clone()
        };
        // LAMMPS 1e7 p-steps/s; tapas integrates 5e5 steps × 100 grains in 2.5 s = 2e7: 2×; cost 1.25 vs 5 s.
        assert_eq!(t.rate(), 2e7);
        let table = table(&[(sys, vec![l, t])]);
        assert!(table.contains("| 2.00× | 1/4.00 |"), "{table}");
        assert!(table.contains("37.5 %"), "{table}");
    }
}
