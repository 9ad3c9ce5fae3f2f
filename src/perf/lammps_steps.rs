//! LAMMPS for a fixed number of steps on a tapas pack, for `tapas bench-sizes`: `read_data`, the model
//! of `bench_lammps::LAMMPS_MODEL` (pairs and walls `gran/hooke/history`, `nve/sphere`, gravity), the cell
//! at rest or from the start of a Γ = 10 cycle, then `run STEPS`; the time is LAMMPS's own "Loop time"
//! (setup, reading and the first neighbour build excluded). LAMMPS keeps its default spatial sort of the
//! atoms (`atom_modify sort`, every 1000 steps).

use std::path::Path;

use crate::error::{Error, Result};
use crate::perf::bench_lammps::{LAMMPS_MODEL, lammps_command, lammps_data_of, model_vars};
use crate::run::config::TapConfig;
use crate::sim::Params;
use crate::sim::engine::Snapshot;

/// What the cell does during the timed steps.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// At rest, the pack settled.
    Rest,
    /// From the start of one Γ = 10 cycle (`bench_sizes::TAP_GAMMA`).
    Tap,
}

impl Phase {
    /// Label in the tables.
    pub fn label(self) -> &'static str {
        match self {
            Phase::Rest => "rest",
            Phase::Tap => "tap Γ=10",
        }
    }
}

/// The fixed-step protocol, after `bench_lammps::LAMMPS_MODEL`; `-var` sets L, W, omega, ncyc, A and steps.
pub const STEPS: &str = r#"
# The cell, moved as A sin(ω t) for one cycle from step 0 (A = 0: at rest).
variable        zc equal "(step<v_ncyc)*v_A*sin(v_omega*step*dt)"
region          cell block 0.0 ${L} 0.0 ${W} 0.0 1.0e4 open 6 move NULL NULL v_zc units box
fix             walls all wall/gran/region hooke/history ${kn} ${kt} ${gn} ${gt} ${mu} 1 region cell
fix             integrate all nve/sphere
fix             gravity all gravity 1.0 vector 0 0 -1
thermo          0
run             ${steps}
"#;

/// Runs LAMMPS on `snap` in `dir` for `steps` steps in `phase`; the loop's wall seconds.
pub fn run(lmp: &Path, p: &Params, snap: &Snapshot, phase: Phase, steps: u64, dir: &Path) -> Result<f64> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let data = dir.join("pack.data");
    let input = dir.join("in.steps");
    let log = dir.join("log.steps");
    std::fs::write(&data, lammps_data_of(p, &snap.kin)).map_err(|e| Error::io(&data, e))?;
    std::fs::write(&input, format!("{LAMMPS_MODEL}{STEPS}")).map_err(|e| Error::io(&input, e))?;
    let tap = TapConfig::default();
    let cycle = (2.0 * std::f64::consts::PI / (tap.omega() * p.dt)).round() as u64;
    let amplitude = match phase {
        Phase::Rest => 0.0,
        Phase::Tap => tap.amplitude(crate::perf::bench_sizes::TAP_GAMMA),
    };
    let mut vars = model_vars(p, "pack.data");
    vars.extend([
        ("L", p.width.to_string()),
        ("W", p.thickness.to_string()),
        ("omega", tap.omega().to_string()),
        ("ncyc", cycle.to_string()),
        ("A", amplitude.to_string()),
        ("steps", steps.to_string()),
    ]);
    let status = lammps_command(lmp, dir, "in.steps", "log.steps", &vars)
        .status()
        .map_err(|e| Error::io(lmp, e))?;
    if !status.success() {
        return Err(Error::Format {
            path: log,
            what: format!("LAMMPS exited with {status}; see this log"),
        });
    }
    let text = std::fs::read_to_string(&log).map_err(|e| Error::io(&log, e))?;
    loop_time(&text, steps).ok_or_else(|| Error::Format {
        path: log,
        what: format!("no \"Loop time of … for {steps} steps\" line"),
    })
}

/// The seconds of LAMMPS's "Loop time of T on 1 procs for STEPS steps with N atoms" line.
pub fn loop_time(log: &str, steps: u64) -> Option<f64> {
    log.lines().find_map(|l| {
        let rest = l.strip_prefix("Loop time of ")?;
        let mut w = rest.split_whitespace();
        let t: f64 = w.next()?.parse().ok()?;
        let n: u64 = w.nth(4)?.parse().ok()?;
        (n == steps).then_some(t)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_loop_time_of_the_timed_run_is_read() {
        let log = "Setting up Verlet run ...\nLoop time of 0.5 on 1 procs for 10 steps with 5 atoms\n\
                   Loop time of 2.25 on 1 procs for 3000 steps with 546 atoms\n";
        assert_eq!(loop_time(log, 3000), Some(2.25));
        assert_eq!(loop_time(log, 10), Some(0.5));
        assert_eq!(loop_time(log, 20), None);
        assert_eq!(loop_time("Loop time of x on", 3000), None);
    }
}
