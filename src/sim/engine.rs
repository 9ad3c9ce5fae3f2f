//! The DEM engine: grains in the moving cell, velocity Verlet for translation and rotation, forces from
//! the contact law over the Verlet list and the walls, guards against unphysical states.
//!
//! State (reduced units): positions x [d], velocities v [sqrt(gd)], angular velocities ω [sqrt(g/d)],
//! forces f [mg], torques τ [mgd], one `Kinematics` and one `Loads` per grain (array of small structs:
//! the pair loop gathers x, v, ω of a grain from one cache line pair), tangential histories per pair
//! (in the neighbour list) and per grain–wall contact (`WallSlots`).
//!
//! A step (velocity Verlet, as LAMMPS `fix nve/sphere`): half-kick and drift; rebuild the list if due;
//! forces at the new positions with the half-step velocities; half-kick. Forces are computed per pair (the
//! touching pairs four at a time in SIMD lanes, module `lanes`, with the bits of one at a time) and then
//! summed per grain in a fixed order (CSR rows), so the result is bit-identical whatever the number of
//! threads. The walls, whose normals are axes, use the law without the products of the normals' zero
//! components (`ContactLaw::force_axis`, the same bits).
//!
//! Free grains (opt-in, `Params::ballistic_grains`, once the cell is at rest): at a list build, a grain with
//! no listed neighbour cannot touch another grain before the next build, nor a wall before its own exit
//! time; until the earlier of the two it moves on its exact parabola from its state at the build and is
//! not stepped (module `flight`).
//!
//! Sleeping grains (opt-in, `Engine::set_sleep`, once the cell is at rest): a grain that has been quiet for a
//! while is frozen; a pair of frozen grains keeps its force without evaluating the law, a frozen grain none
//! of whose listed neighbours is awake is not visited at all, and a frozen grain wakes as soon as the force
//! or torque on it exceeds a threshold (a neighbour moving against it, a grain landing on it).
//!
//! Predicted velocities (opt-in, `Params::predicted_velocity`): the drift ends with a second half-kick by
//! the last loads, so the forces see v_{n+1/2} + (δt/2) a_n, and the closing kick adds
//! (δt/2)(a_{n+1} − a_n); the state between steps (x, v, loads) is the same as velocity Verlet's, so
//! snapshots, a change of step and free flight carry over.
//!
//! The step may change between two steps while the cell is at rest (`Engine::set_dt`; opt-in, a coarser
//! step for the quasi-static end of a settle, `StaticCriterion::settle_dt`).

use nalgebra::Vector3;
use rayon::prelude::*;

use super::cell::{Cell, Drive, N_WALLS, WALLS, Wall};
use super::contact::{ContactInput, ContactLaw};
use super::flight;
#[cfg(target_arch = "x86_64")]
use super::lanes::Avx4;
use super::lanes::{LANES, Real, V3};
use super::neighbor::{NeighborList, PairSlot};
use super::params::{DIAMETER, INERTIA, MASS, Model, Params, RADIUS};
use crate::error::{Error, Result};

/// Position, velocity and angular velocity of one grain (`repr(C)`: the AVX2 gather of the pair kernel
/// loads four consecutive components from a field).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[repr(C)]
pub struct Kinematics {
    /// Centre position [d].
    pub x: Vector3<f64>,
    /// Velocity [sqrt(g d)].
    pub v: Vector3<f64>,
    /// Angular velocity [sqrt(g/d)].
    pub w: Vector3<f64>,
}

/// Total force and torque on one grain from the last force evaluation (gravity and external force included).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Loads {
    /// Force [m g].
    pub f: Vector3<f64>,
    /// Torque [m g d].
    pub t: Vector3<f64>,
}

/// Contact state of one grain with each wall (indexed by `Wall as usize`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WallSlots {
    /// Tangential history ξ.
    pub history: [Vector3<f64>; N_WALLS],
    /// Total force of the wall on the grain.
    pub force: [Vector3<f64>; N_WALLS],
    /// Tangential part of `force`.
    pub tangential: [Vector3<f64>; N_WALLS],
    /// Overlap with the wall (0 when not in contact).
    pub overlap: [f64; N_WALLS],
}

/// When grains fall asleep and wake (`Engine::set_sleep`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SleepRule {
    /// A grain is quiet in a step when its speed and its rim speed |ω| d/2 are below this [sqrt(g d)].
    pub speed: f64,
    /// Consecutive quiet steps after which a grain falls asleep (its velocity and spin set to zero).
    pub steps: u32,
    /// A sleeping grain wakes when the force on it (gravity included) exceeds this, or the torque this
    /// times d/2 [m g]; a grain does not fall asleep above it.
    pub wake_force: f64,
}

/// Sleep state of one grain.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SleepSlot {
    /// Frozen: not moved, and its pairs with other sleeping grains keep their forces.
    pub asleep: bool,
    /// Awake, or asleep with an awake listed neighbour: its forces are evaluated this step.
    pub active: bool,
    /// Consecutive quiet steps so far.
    pub quiet: u32,
}

/// A grain on its own parabola (`Params::ballistic_grains`): free while the step counter is below `until`,
/// its state computed from the origin (`s0`, `x0`, `v0`) it had at the list build.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct FreeSlot {
    until: u64,
    s0: u64,
    x0: Vector3<f64>,
    v0: Vector3<f64>,
}

impl FreeSlot {
    /// Position and velocity at `step` under gravity alone: the velocity-Verlet result, exactly.
    #[inline(always)]
    fn at(&self, step: u64, dt: f64, gravity: f64) -> (Vector3<f64>, Vector3<f64>) {
        let t = (step - self.s0) as f64 * dt;
        let a = Vector3::new(0.0, 0.0, -gravity);
        (self.x0 + self.v0 * t + a * (0.5 * t * t), self.v0 + a * t)
    }
}

/// Fewest steps worth a free window (each costs a classification at the build).
const MIN_FREE: u64 = 4;

/// Steps between decisions to put quiet grains to sleep (each decision re-derives the active set).
const SLEEP_EVERY: u64 = 50;

/// Mean kinetic energy per grain.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KineticEnergy {
    /// Translational, (1/2) m v² per grain [m g d].
    pub translational: f64,
    /// Rotational, (1/2) I ω² per grain [m g d].
    pub rotational: f64,
}

impl KineticEnergy {
    /// Translational plus rotational.
    pub fn total(&self) -> f64 {
        self.translational + self.rotational
    }
}

/// One contact of a configuration, as stored in contact tables.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactRecord {
    /// Grain i (the force is the force on i).
    pub i: u32,
    /// Grain j ≥ 0, or a wall code (−1 base … −5 back, see `Wall::code`).
    pub j: i64,
    /// Contact point, at d/2 − δ/2 from the centre of i along −n (midway through the overlap).
    pub point: Vector3<f64>,
    /// Normal force on i.
    pub normal: Vector3<f64>,
    /// Tangential force on i.
    pub tangential: Vector3<f64>,
    /// Overlap δ.
    pub overlap: f64,
}

/// The complete dynamic state of an engine: restoring it continues the run bit for bit.
#[derive(Debug, Clone, PartialEq)]
pub struct Snapshot {
    /// Steps taken.
    pub step: u64,
    /// Cell motion.
    pub drive: Drive,
    /// Grain states.
    pub kin: Vec<Kinematics>,
    /// Forces of the last evaluation (velocity Verlet needs them for the next half-kick).
    pub loads: Vec<Loads>,
    /// Grain–wall contact states.
    pub walls: Vec<WallSlots>,
    /// Listed pairs with histories, in CSR order.
    pub pairs: Vec<PairSlot>,
    /// Positions at the last list build.
    pub reference: Vec<Vector3<f64>>,
    /// List builds so far.
    pub builds: u64,
}

const PAIR_CHUNK: usize = 512;
/// Shortest contact-free stretch worth a jump (the all-pairs search costs about as much as a few steps).
const MIN_JUMP: u64 = 20;
const GRAIN_CHUNK: usize = 256;

/// The engine: state, contact histories and neighbour list of one cell of grains.
pub struct Engine {
    params: Params,
    law: ContactLaw,
    cell: Cell,
    kin: Vec<Kinematics>,
    loads: Vec<Loads>,
    walls: Vec<WallSlots>,
    external: Vec<Vector3<f64>>,
    nlist: NeighborList,
    step: u64,
    drive: Drive,
    pool: Option<rayon::ThreadPool>,
    scratch: Vec<Vector3<f64>>,
    damping: f64,
    /// Step before which the current contact-free flight is known to last (see [`Engine::run`]).
    free_until: u64,
    /// Steps jumped over in free flight so far (a diagnostic; not part of a snapshot).
    jumped: u64,
    /// Sleeping grains (opt-in; not part of a snapshot, like `damping`).
    sleep: Option<SleepRule>,
    sleepers: Vec<SleepSlot>,
    /// Whether every pair must be evaluated this step (after a list build the slots hold no forces).
    all_pairs: bool,
    /// Grain-steps skipped by sleeping so far (a diagnostic).
    slept: u64,
    /// Sleeping grains at the last update of the sleep states.
    n_asleep: usize,
    /// Free grains (`Params::ballistic_grains`; not part of a snapshot).
    free: Vec<FreeSlot>,
    /// Grains free since the last build.
    n_free: usize,
    /// Grain-steps not stepped because the grain was free, so far (a diagnostic).
    free_steps: u64,
    /// Simulated time at step 0 as the current step would count it: `time()` is `step · dt` plus this,
    /// so it stays right across a change of step (`set_dt`). A diagnostic, not part of a snapshot.
    time_offset: f64,
}

/// Constants the kernels need, copied out of the engine so the kernels borrow nothing mutable from it.
#[derive(Clone, Copy)]
struct StepConsts {
    law: ContactLaw,
    cell: Cell,
    dt: f64,
    gravity: f64,
    planar: bool,
    update_history: bool,
    z_cell: f64,
    v_cell: f64,
    damping: f64,
    /// The sleep rule in force this step (only with the cell at rest).
    sleep: Option<SleepRule>,
    /// Some grain is in free flight (skipped by the grain pass).
    any_free: bool,
    /// `Params::predicted_velocity`: the velocities are the predicted ones, and the closing kick adds
    /// (δt/2)(a_{n+1} − a_n).
    predict: bool,
    /// Pairs of two sleeping grains keep their forces, and sleeping grains without an awake neighbour
    /// their loads (false when every force must be evaluated: after a list build, or after grains fell
    /// asleep, whose last forces still hold the damping of their last motion).
    skip_sleeping: bool,
}

/// Largest overlap initial positions may have [d]: a pack restored from a static state overlaps by ~1e-4.
pub const INITIAL_OVERLAP_TOLERANCE: f64 = 0.01;

impl Engine {
    /// An engine for grains at `positions` (velocities zero) with `threads` worker threads (1 = serial).
    /// In the planar model y is set to thickness/2. Errors name the parameter or the grains at fault.
    pub fn new(params: Params, positions: &[Vector3<f64>], threads: usize) -> Result<Engine> {
        params.validate()?;
        if positions.is_empty() {
            return Err(Error::Parameter {
                name: "n_grains".into(),
                value: "0".into(),
                allowed: ">= 1 grain".into(),
            });
        }
        let planar = params.model == Model::Planar;
        let mut kin: Vec<Kinematics> = positions
            .iter()
            .map(|&x| Kinematics {
                x,
                ..Default::default()
            })
            .collect();
        if planar {
            for k in &mut kin {
                k.x.y = 0.5 * params.thickness;
            }
        }
        check_initial(&kin, &cell_of(&params))?;
        let n = kin.len();
        let nlist = NeighborList::new(DIAMETER + params.skin);
        let loads = vec![Loads::default(); n];
        let walls = vec![WallSlots::default(); n];
        let mut engine = Engine::assemble(params, kin, loads, walls, nlist, 0, Drive::Rest, threads)?;
        // Builds the neighbour list once; the first force evaluation uses it.
        engine.check_pair_overlaps()?;
        engine.compute_forces(false);
        Ok(engine)
    }

    /// The complete dynamic state. Sleeping and free flight are not part of it: an engine restored from a
    /// snapshot taken while grains sleep or fly free has them all awake and stepped (snapshots are taken
    /// at static states and after cycles, where `settle` and the cycle have ended both).
    pub fn snapshot(&self) -> Snapshot {
        Snapshot {
            step: self.step,
            drive: self.drive,
            kin: self.kin.clone(),
            loads: self.loads.clone(),
            walls: self.walls.clone(),
            pairs: self.nlist.pairs.clone(),
            reference: self.nlist.reference.clone(),
            builds: self.nlist.builds,
        }
    }

    /// An engine continuing exactly from `snap` (external forces are not part of a snapshot).
    pub fn from_snapshot(params: Params, snap: &Snapshot, threads: usize) -> Result<Engine> {
        params.validate()?;
        let n = snap.kin.len();
        let consistent = n > 0
            && snap.loads.len() == n
            && snap.walls.len() == n
            && snap.reference.len() == n
            && snap.pairs.iter().all(|p| p.i < p.j && (p.j as usize) < n)
            && snap.pairs.windows(2).all(|w| (w[0].i, w[0].j) < (w[1].i, w[1].j));
        if !consistent {
            return Err(Error::InitialState(format!(
                "snapshot is inconsistent: {n} grains, {} loads, {} wall slots, {} reference positions, {} pairs",
                snap.loads.len(),
                snap.walls.len(),
                snap.reference.len(),
                snap.pairs.len()
            )));
        }
        let mut nlist = NeighborList::new(DIAMETER + params.skin);
        nlist.restore(snap.pairs.clone(), snap.reference.clone(), snap.builds);
        let (kin, loads, walls) = (snap.kin.clone(), snap.loads.clone(), snap.walls.clone());
        Engine::assemble(params, kin, loads, walls, nlist, snap.step, snap.drive, threads)
    }

    /// The engine of validated `params` and a consistent state: every setting off, every grain awake and
    /// stepped (the common end of `new` and `from_snapshot`).
    #[allow(clippy::too_many_arguments)]
    fn assemble(
        params: Params,
        kin: Vec<Kinematics>,
        loads: Vec<Loads>,
        walls: Vec<WallSlots>,
        nlist: NeighborList,
        step: u64,
        drive: Drive,
        threads: usize,
    ) -> Result<Engine> {
        let n = kin.len();
        Ok(Engine {
            law: ContactLaw {
                kn: params.kn,
                kt: params.kt,
                gamma_n: params.gamma_n,
                gamma_t: params.gamma_t,
                mu: params.mu,
            },
            cell: cell_of(&params),
            params,
            kin,
            loads,
            walls,
            external: Vec::new(),
            nlist,
            step,
            drive,
            pool: make_pool(threads)?,
            scratch: Vec::with_capacity(n),
            damping: 0.0,
            free_until: 0,
            jumped: 0,
            sleep: None,
            sleepers: vec![SleepSlot::default(); n],
            all_pairs: true,
            slept: 0,
            n_asleep: 0,
            free: vec![FreeSlot::default(); n],
            n_free: 0,
            free_steps: 0,
            time_offset: 0.0,
        })
    }

    fn check_pair_overlaps(&mut self) -> Result<()> {
        self.rebuild();
        for p in &self.nlist.pairs {
            let d = (self.kin[p.i as usize].x - self.kin[p.j as usize].x).norm();
            if DIAMETER - d > INITIAL_OVERLAP_TOLERANCE {
                return Err(Error::InitialState(format!(
                    "grains {} and {} overlap by {:.4e} d (tolerance {INITIAL_OVERLAP_TOLERANCE} d)",
                    p.i,
                    p.j,
                    DIAMETER - d
                )));
            }
        }
        Ok(())
    }

    /// Changes the number of worker threads (results do not depend on it).
    pub fn set_threads(&mut self, threads: usize) -> Result<()> {
        self.pool = make_pool(threads)?;
        Ok(())
    }

    /// Model parameters.
    pub fn params(&self) -> &Params {
        &self.params
    }
    /// Number of grains.
    pub fn len(&self) -> usize {
        self.kin.len()
    }
    /// Whether there are no grains (never true for a constructed engine).
    pub fn is_empty(&self) -> bool {
        self.kin.is_empty()
    }
    /// Steps taken since the start.
    pub fn step_index(&self) -> u64 {
        self.step
    }
    /// Simulated time: step · dt, counting the steps taken at another step size (`set_dt`) at theirs.
    pub fn time(&self) -> f64 {
        self.step as f64 * self.params.dt + self.time_offset
    }
    /// Grain states.
    pub fn kinematics(&self) -> &[Kinematics] {
        &self.kin
    }
    /// Forces and torques of the last evaluation.
    pub fn loads(&self) -> &[Loads] {
        &self.loads
    }
    /// Wall contact states.
    pub fn wall_slots(&self) -> &[WallSlots] {
        &self.walls
    }
    /// Listed pairs with their histories and last forces.
    pub fn pairs(&self) -> &[PairSlot] {
        &self.nlist.pairs
    }
    /// Number of neighbour-list builds so far.
    pub fn rebuilds(&self) -> u64 {
        self.nlist.builds
    }
    /// The cell's motion.
    pub fn drive(&self) -> Drive {
        self.drive
    }
    /// Cell displacement now.
    pub fn cell_z(&self) -> f64 {
        self.drive.z(self.step, self.params.dt)
    }

    /// Sets a grain's velocity (tests, initial conditions). Takes effect from the next step.
    pub fn set_velocity(&mut self, i: usize, v: Vector3<f64>) {
        self.free_until = 0;
        self.wake(i);
        self.kin[i].v = v;
        self.apply_constraints(i);
    }
    /// Sets a grain's angular velocity.
    pub fn set_angular_velocity(&mut self, i: usize, w: Vector3<f64>) {
        self.free_until = 0;
        self.wake(i);
        self.kin[i].w = w;
        self.apply_constraints(i);
    }
    /// Sets a viscous drag −c m v, −c I ω on every grain (rate `c` [1/time], 0 = none). Used only to
    /// shorten the end of a settle (`StaticCriterion::damping`); not part of a snapshot.
    pub fn set_damping(&mut self, c: f64) {
        self.free_until = 0;
        self.release_free(false);
        self.damping = c;
    }

    /// Changes the time step from the next step on (`StaticCriterion::settle_dt`: a coarser step for the
    /// quasi-static end of a settle). Velocity Verlet's state between two steps (x, v, forces) does not
    /// depend on the step, so the run goes on consistently; free-flight windows, counted in steps, are
    /// ended first. Only with the cell at rest, since the tap is tabulated in steps of the old size; the
    /// new step must pass the same checks as `Params::dt` (at least 20 steps per collision).
    pub fn set_dt(&mut self, dt: f64) -> Result<()> {
        if dt == self.params.dt {
            return Ok(());
        }
        if !self.drive.finished(self.step) {
            return Err(Error::Parameter {
                name: "dt".into(),
                value: dt.to_string(),
                allowed: "a change of step only with the cell at rest".into(),
            });
        }
        Params {
            dt,
            ..self.params.clone()
        }
        .validate()?;
        self.release_free(false);
        self.free_until = 0;
        self.time_offset += self.step as f64 * (self.params.dt - dt);
        self.params.dt = dt;
        Ok(())
    }

    /// Lets quiet grains sleep by `rule` while the cell is at rest (`None`: every grain awake, the
    /// reference dynamics). Waking keeps positions and the forces of the last evaluation; a woken grain
    /// starts from rest. Used only to shorten a settle (`StaticCriterion::sleep_speed`).
    pub fn set_sleep(&mut self, rule: Option<SleepRule>) {
        self.free_until = 0;
        self.sleep = rule;
        self.n_asleep = 0;
        for s in &mut self.sleepers {
            *s = SleepSlot::default();
        }
    }

    /// Wakes grain i if it sleeps and ends its free flight (it is about to be moved from outside).
    fn wake(&mut self, i: usize) {
        if self.free[i].until > 0 {
            // Its state is current (synced after every run); it is stepped from now on.
            self.free[i].until = 0;
            self.n_free = self.n_free.saturating_sub(1);
        }
        if self.sleepers[i].asleep {
            self.sleepers[i] = SleepSlot::default();
            if let Some(rule) = self.sleep {
                self.update_sleep(&rule, false);
            }
        }
    }

    /// Sleep state of every grain.
    pub fn sleep_slots(&self) -> &[SleepSlot] {
        &self.sleepers
    }

    /// Number of sleeping grains now.
    pub fn sleeping(&self) -> usize {
        self.n_asleep
    }

    /// Grain-steps not integrated because the grain slept, since this engine was made (a diagnostic).
    pub fn slept_grain_steps(&self) -> u64 {
        self.slept
    }

    /// Steps jumped over in contact-free flight (`Params::ballistic`) since this engine was made.
    pub fn jumped_steps(&self) -> u64 {
        self.jumped
    }

    /// The current viscous drag rate.
    pub fn damping(&self) -> f64 {
        self.damping
    }

    /// Sets a constant external force on grain i (e.g. a push at its centre), applied every step.
    pub fn set_external_force(&mut self, i: usize, f: Vector3<f64>) {
        self.free_until = 0;
        self.release_free(false);
        self.wake(i);
        if self.external.is_empty() {
            self.external = vec![Vector3::zeros(); self.kin.len()];
        }
        self.external[i] = f;
    }

    fn apply_constraints(&mut self, i: usize) {
        if self.params.model == Model::Planar {
            let k = &mut self.kin[i];
            k.v.y = 0.0;
            k.w.x = 0.0;
            k.w.z = 0.0;
        }
    }

    /// Starts one cycle of the cell at the current step.
    pub fn start_tap(&mut self, amplitude: f64, omega: f64) {
        self.free_until = 0;
        self.release_free(false);
        if self.n_asleep > 0 {
            self.set_sleep(self.sleep);
        }
        self.drive = Drive::tap(self.step, amplitude, omega, self.params.dt);
    }
    /// Puts the cell to rest (it must be at z = 0 for the state to be consistent).
    pub fn stop_drive(&mut self) {
        self.free_until = 0;
        self.drive = Drive::Rest;
    }

    /// Mean kinetic energy per grain.
    pub fn kinetic_energy(&self) -> KineticEnergy {
        let (mut t, mut r) = (0.0, 0.0);
        for k in &self.kin {
            t += k.v.norm_squared();
            r += k.w.norm_squared();
        }
        let n = self.kin.len() as f64;
        KineticEnergy {
            translational: 0.5 * MASS * t / n,
            rotational: 0.5 * INERTIA * r / n,
        }
    }

    /// Centre-of-mass height.
    pub fn center_of_mass_z(&self) -> f64 {
        self.kin.iter().map(|k| k.x.z).sum::<f64>() / self.kin.len() as f64
    }

    /// Total force of each wall on the grains, summed in grain order.
    pub fn wall_loads(&self) -> [Vector3<f64>; N_WALLS] {
        let mut out = [Vector3::zeros(); N_WALLS];
        for s in &self.walls {
            for (o, f) in out.iter_mut().zip(&s.force) {
                *o += f;
            }
        }
        out
    }

    /// Every contact of the current state (grain–grain with i < j, then grain–wall per grain).
    pub fn contacts(&self) -> Vec<ContactRecord> {
        let mut out = Vec::new();
        for p in &self.nlist.pairs {
            if p.overlap > 0.0 {
                let xi = self.kin[p.i as usize].x;
                let n = (xi - self.kin[p.j as usize].x).normalize();
                out.push(ContactRecord {
                    i: p.i,
                    j: i64::from(p.j),
                    point: xi - n * (RADIUS - 0.5 * p.overlap),
                    normal: p.force - p.tangential,
                    tangential: p.tangential,
                    overlap: p.overlap,
                });
            }
        }
        let z_cell = self.cell_z();
        for (i, s) in self.walls.iter().enumerate() {
            for &w in self.cell.walls() {
                let k = w as usize;
                if s.overlap[k] > 0.0 {
                    let (_, n) = self.cell.distance(w, &self.kin[i].x, z_cell);
                    out.push(ContactRecord {
                        i: i as u32,
                        j: w.code(),
                        point: self.kin[i].x - n * (RADIUS - 0.5 * s.overlap[k]),
                        normal: s.force[k] - s.tangential[k],
                        tangential: s.tangential[k],
                        overlap: s.overlap[k],
                    });
                }
            }
        }
        out
    }

    /// Forces the neighbour list to be rebuilt now (e.g. at a static configuration, so that a run restored
    /// from a checkpoint taken there continues identically).
    pub fn rebuild(&mut self) {
        self.release_free(false);
        self.build_list();
    }

    fn build_list(&mut self) {
        self.scratch.clear();
        self.scratch.extend(self.kin.iter().map(|k| k.x));
        self.nlist.build(&self.scratch, self.cell.width);
        // The new slots carry histories but no forces: evaluate every pair once.
        self.all_pairs = true;
    }

    /// Brings every free grain's position and velocity to the current step (from its origin, so the
    /// result does not depend on how often this runs). Called before anything outside reads the state.
    fn sync_free(&mut self) {
        if self.n_free == 0 {
            return;
        }
        let (step, dt, g) = (self.step, self.params.dt, self.params.gravity);
        for (f, k) in self.free.iter().zip(&mut self.kin) {
            // Unreleased windows run to at least this step (the drift releases one at its last step).
            if f.until > 0 {
                (k.x, k.v) = f.at(step, dt, g);
            }
        }
    }

    /// Ends every free window now (the grains are stepped again from their current state). `mid_step`:
    /// inside a step whose closing half-kick is still due, so the velocities left are the half-step ones.
    fn release_free(&mut self, mid_step: bool) {
        if self.n_free == 0 {
            return;
        }
        self.sync_free();
        let back = Vector3::new(0.0, 0.0, -MASS * self.params.gravity) * (0.5 * self.params.dt / MASS);
        for (f, k) in self.free.iter_mut().zip(&mut self.kin) {
            if f.until > 0 && mid_step {
                k.v -= back;
            }
            f.until = 0;
        }
        self.n_free = 0;
    }

    /// Right after a list build: frees every grain with no listed neighbour and no wall contact for as long
    /// as it can neither move skin/2 (so the list stays valid without watching it) nor reach a wall.
    /// `mid_step`: the velocities are the half-step ones of a step whose closing half-kick is still due.
    fn free_grains(&mut self, mid_step: bool) {
        if !self.params.ballistic_grains
            || !self.drive.finished(self.step)
            || self.damping > 0.0
            || !self.external.is_empty()
        {
            return;
        }
        let nl = &self.nlist;
        let (dt, g, c) = (self.params.dt, self.params.gravity, &self.cell);
        let half_skin = 0.5 * self.params.skin;
        let gravity = Vector3::new(0.0, 0.0, -MASS * g);
        let kick = if mid_step { 0.5 * dt } else { 0.0 };
        let predict = mid_step && self.params.predicted_velocity;
        let mut n_free = 0;
        for (i, ((f, k), l)) in self
            .free
            .iter_mut()
            .zip(&self.kin)
            .zip(&mut self.loads)
            .enumerate()
        {
            let listed = nl.row_start[i] != nl.row_start[i + 1] || nl.rev_start[i] != nl.rev_start[i + 1];
            if listed || self.sleepers[i].asleep || self.walls[i].overlap.iter().any(|&o| o > 0.0) {
                continue;
            }
            // The velocity at the step: the closing half-kick is gravity's alone (with predicted
            // velocities, gravity's less the last load's, which the drift already added).
            let v = if predict {
                k.v + (gravity - l.f) * (0.5 * dt / MASS)
            } else {
                k.v + gravity * (kick / MASS)
            };
            // |Δx| ≤ |v| t + g t²/2 reaches skin/2 at this t.
            let speed = v.norm();
            let mut t = if g > 0.0 {
                ((speed * speed + 2.0 * g * half_skin).sqrt() - speed) / g
            } else {
                half_skin / speed
            };
            t = t.min(flight::linear_exit_time(k.x.x, v.x, RADIUS, c.width - RADIUS));
            if c.has_front_back {
                t = t.min(flight::linear_exit_time(k.x.y, v.y, RADIUS, c.thickness - RADIUS));
            }
            t = t.min(flight::fall_time(k.x.z, v.z, g, RADIUS));
            // As the whole-cell jump: 0.999 of the time, less one step.
            let steps = (0.999 * t / dt).floor() - 1.0;
            // Also skips a NaN time (a grain at rest with no gravity).
            if steps.is_nan() || steps < MIN_FREE as f64 {
                continue;
            }
            *f = FreeSlot {
                until: self.step + steps.min(1e15) as u64,
                s0: self.step,
                x0: k.x,
                v0: v,
            };
            // Gravity alone acts on it: the load its first stepped half-kick after the window uses.
            l.f = gravity;
            l.t = Vector3::zeros();
            n_free += 1;
        }
        self.n_free = n_free;
    }

    /// Ends every grain's free flight now: from here on each is stepped. Free flight is not part of a
    /// snapshot; `settle` and the tap cycle end with this, so the states they leave are snapshots whole.
    pub fn end_free_flight(&mut self) {
        self.release_free(false);
    }

    /// Grain-steps not integrated because the grain was in free flight (`Params::ballistic_grains`).
    pub fn free_grain_steps(&self) -> u64 {
        self.free_steps
    }

    fn consts(&self, update_history: bool) -> StepConsts {
        StepConsts {
            law: self.law,
            cell: self.cell,
            dt: self.params.dt,
            gravity: self.params.gravity,
            planar: self.params.model == Model::Planar,
            update_history,
            z_cell: self.drive.z(self.step, self.params.dt),
            v_cell: self.drive.velocity(self.step, self.params.dt),
            damping: self.damping,
            sleep: self.sleep.filter(|_| self.drive.finished(self.step)),
            skip_sleeping: !self.all_pairs,
            any_free: self.n_free > 0,
            predict: self.params.predicted_velocity,
        }
    }

    /// Evaluates all forces and torques at the current state (no kick). Returns the largest overlap.
    /// `update_history = false` leaves the tangential histories as they are (set-up of a run).
    pub fn compute_forces(&mut self, update_history: bool) -> f64 {
        let c = StepConsts {
            sleep: None,
            skip_sleeping: false,
            ..self.consts(update_history)
        };
        let a = self.pair_forces(&c);
        let (b, _) = self.grain_pass(&c, false);
        self.all_pairs = false;
        a.max(b)
    }

    fn pair_forces(&mut self, c: &StepConsts) -> f64 {
        let kin = &self.kin;
        let sl = &self.sleepers;
        let pairs = &mut self.nlist.pairs;
        match &self.pool {
            None => pair_kernel(pairs, kin, sl, c),
            Some(pool) => pool.install(|| {
                pairs
                    .par_chunks_mut(PAIR_CHUNK)
                    .map(|ch| pair_kernel(ch, kin, sl, c))
                    .reduce(|| 0.0, f64::max)
            }),
        }
    }

    /// Walls, sum of pair forces, gravity; then the closing half-kick if `kick`. Returns the largest
    /// overlap and whether a sleeping grain woke.
    fn grain_pass(&mut self, c: &StepConsts, kick: bool) -> (f64, bool) {
        let nl = &self.nlist;
        let ext = &self.external;
        let (kin, loads, walls) = (&mut self.kin, &mut self.loads, &mut self.walls);
        let sl = &mut self.sleepers;
        let free = &self.free;
        let max_or = |a: (f64, bool), b: (f64, bool)| (a.0.max(b.0), a.1 || b.1);
        // The plain build of the kernel carries none of the sleeping, free-flight and prediction code.
        let kernel = if c.sleep.is_some() || c.any_free || c.predict {
            grain_kernel::<true>
        } else {
            grain_kernel::<false>
        };
        match &self.pool {
            None => kernel(0, kin, loads, walls, sl, free, nl, ext, c, kick),
            Some(pool) => pool.install(|| {
                kin.par_chunks_mut(GRAIN_CHUNK)
                    .zip(loads.par_chunks_mut(GRAIN_CHUNK))
                    .zip(walls.par_chunks_mut(GRAIN_CHUNK))
                    .zip(sl.par_chunks_mut(GRAIN_CHUNK))
                    .enumerate()
                    .map(|(k, (((a, b), w), s))| kernel(k * GRAIN_CHUNK, a, b, w, s, free, nl, ext, c, kick))
                    .reduce(|| (0.0, false), max_or)
            }),
        }
    }

    /// Returns the largest squared displacement, whether the state is finite, and the grains still free.
    fn drift(&mut self) -> (f64, bool, usize) {
        let dt = self.params.dt;
        let planar = self.params.model == Model::Planar;
        let refs = &self.nlist.reference;
        let (kin, loads, sl) = (&mut self.kin, &self.loads, &self.sleepers);
        let max_pair = |a: (f64, bool, usize), b: (f64, bool, usize)| (a.0.max(b.0), a.1 && b.1, a.2 + b.2);
        let free = &mut self.free;
        let d = DriftConsts {
            dt,
            planar,
            step: self.step,
            gravity: self.params.gravity,
            any_free: self.n_free > 0,
            any_asleep: self.n_asleep > 0,
            predict: self.params.predicted_velocity,
        };
        let kernel = if d.any_free || d.any_asleep || d.predict {
            drift_kernel::<true>
        } else {
            drift_kernel::<false>
        };
        match &self.pool {
            None => kernel(kin, loads, refs, sl, free, &d),
            Some(pool) => pool.install(|| {
                kin.par_chunks_mut(GRAIN_CHUNK)
                    .zip(loads.par_chunks(GRAIN_CHUNK))
                    .zip(refs.par_chunks(GRAIN_CHUNK))
                    .zip(sl.par_chunks(GRAIN_CHUNK))
                    .zip(free.par_chunks_mut(GRAIN_CHUNK))
                    .map(|((((k, l), r), s), f)| kernel(k, l, r, s, f, &d))
                    .reduce(|| (0.0, true, 0), max_pair)
            }),
        }
    }

    /// Puts every quiet grain to sleep (at rest, force below the wake threshold) if `fall_asleep`, and
    /// re-derives which grains must be evaluated: the awake ones and the sleeping ones with an awake listed
    /// neighbour. Returns whether a grain fell asleep.
    fn update_sleep(&mut self, rule: &SleepRule, fall_asleep: bool) -> bool {
        let fw2 = rule.wake_force * rule.wake_force;
        let mut n_asleep = 0;
        let mut fell = false;
        let grains = self
            .sleepers
            .iter_mut()
            .zip(&mut self.kin)
            .zip(&self.loads)
            .zip(&self.free);
        for (((s, k), l), f) in grains {
            // A grain in free flight is not stepped, so its quiet count is stale; it cannot sleep (being
            // free and asleep at once would leave it out of the drift's count of free grains).
            if fall_asleep
                && !s.asleep
                && f.until == 0
                && s.quiet >= rule.steps
                && l.f.norm_squared() <= fw2
                && (l.t / RADIUS).norm_squared() <= fw2
            {
                s.asleep = true;
                k.v = Vector3::zeros();
                k.w = Vector3::zeros();
                fell = true;
            }
            s.active = !s.asleep;
            n_asleep += usize::from(s.asleep);
        }
        self.n_asleep = n_asleep;
        for p in &self.nlist.pairs {
            let (i, j) = (p.i as usize, p.j as usize);
            if self.sleepers[i].asleep != self.sleepers[j].asleep {
                self.sleepers[i].active = true;
                self.sleepers[j].active = true;
            }
        }
        fell
    }

    /// One velocity-Verlet step. Errors (naming grains, step and time) on a non-finite state or an overlap
    /// above `max_overlap`.
    pub fn step(&mut self) -> Result<()> {
        let r = self.advance();
        self.sync_free();
        r
    }

    /// One step, leaving free grains' states at their last sync (see `sync_free`).
    fn advance(&mut self) -> Result<()> {
        let (max_disp_sq, finite, still_free) = self.drift();
        self.free_steps += still_free as u64;
        self.n_free = still_free;
        self.step += 1;
        if !finite {
            return Err(self.non_finite_error());
        }
        let rebuilt = self.nlist.needs_rebuild(max_disp_sq);
        if rebuilt {
            // With predicted velocities a free grain's velocity is already the step's (its load is
            // gravity), so none is taken back at its release.
            self.release_free(!self.params.predicted_velocity);
            self.build_list();
            self.free_grains(true);
        }
        let c = self.consts(true);
        if let Some(rule) = &c.sleep {
            if rebuilt {
                // Pair indices changed: the active set is re-derived from the new list.
                self.update_sleep(rule, false);
            }
            self.slept += self.n_asleep as u64;
        }
        let a = self.pair_forces(&c);
        let (b, woke) = self.grain_pass(&c, true);
        self.all_pairs = false;
        if a.max(b) > self.params.max_overlap || !(a.is_finite() && b.is_finite()) {
            return Err(self.overlap_error());
        }
        if let Some(rule) = &c.sleep {
            let due = self.step.is_multiple_of(SLEEP_EVERY);
            if (woke || due) && self.update_sleep(rule, due) {
                // Evaluate everything once at rest, so the forces kept from now on are the static ones.
                self.all_pairs = true;
            }
        }
        Ok(())
    }

    /// `n` steps. With `Params::ballistic`, stretches of contact-free flight inside them are jumped over
    /// in one exact parabolic update (module `flight`); the engine still ends `n` steps later.
    pub fn run(&mut self, n: u64) -> Result<()> {
        let end = self.step + n;
        if self.params.ballistic {
            if self.free_until <= self.step {
                self.free_until = self.step + self.flight_steps();
            }
            let k = self.free_until.min(end).saturating_sub(self.step);
            if k >= MIN_JUMP {
                self.jump(k);
            }
        }
        let mut r = Ok(());
        while self.step < end && r.is_ok() {
            r = self.advance();
        }
        self.sync_free();
        r
    }

    /// Whole steps of contact-free flight ahead: 0 unless the cell is at rest, no contact is open and no
    /// drag or external force acts; otherwise the steps until just before the first pair or wall contact
    /// (0.999 of its time, less one step).
    fn flight_steps(&self) -> u64 {
        // Cheap tests first: in a settled pack the scans below stop at the first open contact anyway.
        if self.damping > 0.0
            || !self.external.is_empty()
            || !self.drive.finished(self.step)
            || self.nlist.pairs.iter().any(|p| p.overlap > 0.0)
            || self.walls.iter().any(|w| w.overlap.iter().any(|&o| o > 0.0))
        {
            return 0;
        }
        let dt = self.params.dt;
        let horizon = (MIN_JUMP as f64 + 1.0) * dt;
        let c = &self.cell;
        let g = self.params.gravity;
        let mut t = f64::INFINITY;
        for k in &self.kin {
            t = t.min(flight::linear_exit_time(k.x.x, k.v.x, RADIUS, c.width - RADIUS));
            if c.has_front_back {
                t = t.min(flight::linear_exit_time(
                    k.x.y,
                    k.v.y,
                    RADIUS,
                    c.thickness - RADIUS,
                ));
            }
            t = t.min(flight::fall_time(k.x.z, k.v.z, g, RADIUS));
        }
        // All pairs: in flight the list covers only d + skin, and grains cross that in a few steps.
        for (i, a) in self.kin.iter().enumerate() {
            if t < horizon {
                return 0;
            }
            for b in &self.kin[i + 1..] {
                t = t.min(flight::pair_contact_time(&(b.x - a.x), &(b.v - a.v), DIAMETER));
            }
        }
        let steps = (0.999 * t / dt).floor() - 1.0;
        if steps.is_finite() && steps >= MIN_JUMP as f64 {
            steps.min(1e15) as u64
        } else {
            0
        }
    }

    /// `k` steps of free flight at once: the velocity-Verlet result for a constant force, exactly; then a
    /// fresh neighbour list (no contact is open, so no history is lost).
    fn jump(&mut self, k: u64) {
        self.release_free(false);
        let t = k as f64 * self.params.dt;
        let planar = self.params.model == Model::Planar;
        for (g, l) in self.kin.iter_mut().zip(&self.loads) {
            let a = l.f / MASS;
            g.x += g.v * t + a * (0.5 * t * t);
            g.v += a * t;
            if planar {
                g.v.y = 0.0;
            }
        }
        self.step += k;
        self.jumped += k;
        self.rebuild();
        self.compute_forces(false);
        self.free_grains(false);
    }

    fn non_finite_error(&self) -> Error {
        let bad: Vec<usize> = self
            .kin
            .iter()
            .enumerate()
            .filter(|(_, k)| {
                !(k.x
                    .iter()
                    .chain(k.v.iter())
                    .chain(k.w.iter())
                    .all(|c| c.is_finite()))
            })
            .map(|(i, _)| i)
            .take(10)
            .collect();
        Error::Unstable {
            step: self.step,
            time: self.time(),
            what: format!("non-finite state of grain(s) {bad:?}"),
        }
    }

    fn overlap_error(&self) -> Error {
        let lim = self.params.max_overlap;
        let mut what = Vec::new();
        for p in &self.nlist.pairs {
            if p.overlap > lim || p.overlap.is_nan() {
                what.push(format!(
                    "grains {} and {} overlap by {:.4e} d",
                    p.i, p.j, p.overlap
                ));
            }
        }
        for (i, s) in self.walls.iter().enumerate() {
            for w in WALLS {
                let o = s.overlap[w as usize];
                if o > lim || o.is_nan() {
                    what.push(format!("grain {i} overlaps the {} wall by {o:.4e} d", w.name()));
                }
            }
        }
        what.truncate(10);
        Error::Unstable {
            step: self.step,
            time: self.time(),
            what: format!("{} (limit {lim} d)", what.join("; ")),
        }
    }
}

/// The cell of `params`: the front and back walls exist only in the quasi-2D model.
fn cell_of(params: &Params) -> Cell {
    Cell {
        width: params.width,
        thickness: params.thickness,
        has_front_back: params.model != Model::Planar,
    }
}

/// No pool for one thread: the kernels then run inline, with the same arithmetic per pair and per grain.
fn make_pool(threads: usize) -> Result<Option<rayon::ThreadPool>> {
    if threads == 0 {
        return Err(Error::Parameter {
            name: "threads".into(),
            value: "0".into(),
            allowed: ">= 1".into(),
        });
    }
    if threads == 1 {
        return Ok(None);
    }
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map(Some)
        .map_err(|e| Error::Parameter {
            name: "threads".into(),
            value: threads.to_string(),
            allowed: format!("a count the system can start ({e})"),
        })
}

fn check_initial(kin: &[Kinematics], cell: &Cell) -> Result<()> {
    for (i, k) in kin.iter().enumerate() {
        if !k.x.iter().all(|c| c.is_finite()) {
            return Err(Error::InitialState(format!(
                "grain {i} has a non-finite position {:?}",
                k.x.as_slice()
            )));
        }
        for &w in cell.walls() {
            let (d, _) = cell.distance(w, &k.x, 0.0);
            if RADIUS - d > INITIAL_OVERLAP_TOLERANCE {
                return Err(Error::InitialState(format!(
                    "grain {i} at ({:.4}, {:.4}, {:.4}) overlaps the {} wall by {:.4e} d (tolerance {INITIAL_OVERLAP_TOLERANCE} d)",
                    k.x.x,
                    k.x.y,
                    k.x.z,
                    w.name(),
                    RADIUS - d
                )));
            }
        }
    }
    Ok(())
}

/// Builds, around the `#[inline(always)]` kernel `$body`, the function `$name` that runs it compiled with
/// AVX2 (`$avx2`, chosen at run time; the check is cached) or as it is. Rust never fuses a multiply and an
/// add, so both give the same bits; with AVX2 the lanes of module `lanes` are one 256-bit instruction
/// each instead of two SSE2 ones.
macro_rules! with_avx2 {
    ($(#[$m:meta])* fn $name:ident, $avx2:ident => $body:ident<const $g:ident: bool>($($a:ident: $t:ty),* $(,)?) -> $r:ty) => {
        $(#[$m])*
        #[allow(clippy::too_many_arguments)]
        fn $name<const $g: bool>($($a: $t),*) -> $r {
            #[cfg(target_arch = "x86_64")]
            if std::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU supports AVX2, checked just above.
                return unsafe { $avx2::<$g>($($a),*) };
            }
            $body::<$g>($($a),*)
        }

        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2")]
        #[allow(clippy::too_many_arguments)]
        fn $avx2<const $g: bool>($($a: $t),*) -> $r {
            $body::<$g>($($a),*)
        }
    };
}

// The 4-wide loads and stores of the AVX2 pair law rely on these layouts (both `repr(C)`).
const _: () = {
    use std::mem::{offset_of, size_of};
    assert!(offset_of!(Kinematics, v) == 24 && offset_of!(Kinematics, w) == 48);
    assert!(size_of::<Kinematics>() == 72);
    assert!(offset_of!(PairSlot, history) == 8 && offset_of!(PairSlot, force) == 32);
    assert!(offset_of!(PairSlot, tangential) == 56 && offset_of!(PairSlot, torque) == 80);
    assert!(offset_of!(PairSlot, overlap) == 104);
};

/// Whether the CPU has AVX2 (the check is cached by the standard library).
#[inline(always)]
fn avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    return std::is_x86_feature_detected!("avx2");
    #[cfg(not(target_arch = "x86_64"))]
    false
}

/// Contact forces of a run of pairs; returns the largest overlap.
fn pair_kernel(pairs: &mut [PairSlot], kin: &[Kinematics], sl: &[SleepSlot], c: &StepConsts) -> f64 {
    // Pairs of sleeping grains are skipped only by a build of its own, so the plain loop stays as it was.
    if c.sleep.is_some() && c.skip_sleeping {
        pair_kernel_simd::<true>(pairs, kin, sl, c, true)
    } else {
        pair_kernel_simd::<false>(pairs, kin, sl, c, true)
    }
}

with_avx2! {
    fn pair_kernel_simd, pair_kernel_avx2 => pair_kernel_body<const SKIP: bool>(
        pairs: &mut [PairSlot],
        kin: &[Kinematics],
        sl: &[SleepSlot],
        c: &StepConsts,
        wide: bool,
    ) -> f64
}

/// Per block of pairs, two passes: the distance test over every listed pair (a contact that opened drops
/// its history), then the contact law on the touching pairs, `LANES` at a time (module `lanes`: the same
/// bits as one at a time). With sleeping grains, a pair of two sleeping grains keeps its slot: neither
/// moved, so the law would give the same force. `wide`: the law may go through `contact_lanes_avx2`, which
/// it does when the CPU has AVX2; else (and with `wide = false`) through the portable `contact_lanes`.
#[inline(always)]
fn pair_kernel_body<const SKIP: bool>(
    pairs: &mut [PairSlot],
    kin: &[Kinematics],
    sl: &[SleepSlot],
    c: &StepConsts,
    wide: bool,
) -> f64 {
    let mut max_overlap = 0.0f64;
    let mut touching = [0u32; PAIR_CHUNK];
    // The one check: no caller can pick the AVX2 path on a CPU without it.
    let wide = wide && avx2();
    for block in pairs.chunks_mut(PAIR_CHUNK) {
        let mut nt = 0;
        for (k, p) in block.iter_mut().enumerate() {
            if SKIP && sl[p.i as usize].asleep && sl[p.j as usize].asleep {
                continue;
            }
            let d = kin[p.i as usize].x - kin[p.j as usize].x;
            // Written as `pair_geometry` writes it, so a NaN distance counts as touching there and here.
            if d.norm_squared() >= DIAMETER * DIAMETER {
                p.separate();
            } else {
                touching[nt] = k as u32;
                nt += 1;
            }
        }
        for group in touching[..nt].chunks(LANES) {
            #[cfg(target_arch = "x86_64")]
            if wide {
                // SAFETY: `wide` only when the CPU has AVX2 (checked above).
                max_overlap = max_overlap.max(unsafe { contact_lanes_avx2(block, group, kin, c) });
                continue;
            }
            max_overlap = max_overlap.max(contact_lanes(block, group, kin, c));
        }
    }
    max_overlap
}

/// The law of a pair from d = x_i − x_j, v_i − v_j, (ω_i + ω_j) r and the history ξ (updated): the force,
/// its tangential part and the torque on i, and the overlap; as `pair_geometry`, `ContactLaw::force` and
/// `torque` compute them, for one pair or several in lanes.
#[inline(always)]
fn pair_law<R: Real>(
    d: V3<R>,
    rel: V3<R>,
    spin: V3<R>,
    hist: &mut V3<R>,
    c: &StepConsts,
) -> (V3<R>, V3<R>, V3<R>, R) {
    // As `pair_geometry`: n = d (1/r), δ = d − r.
    let r = d.norm_squared().sqrt();
    let n = d * (R::splat(1.0) / r);
    let overlap = R::splat(DIAMETER) - r;
    let m_eff = R::splat(0.5 * MASS);
    let (fn_vec, ft) = c
        .law
        .force_lanes(n, overlap, rel, spin, m_eff, hist, c.dt, c.update_history);
    // As `torque`: −(n × F_t) r.
    let tq = -(n.cross(ft)) * R::splat(RADIUS);
    (fn_vec + ft, ft, tq, overlap)
}

/// `contact_lanes` with AVX2: each 3-vector is one 4-wide load (the next field's first component rides
/// along in the fourth lane and is dropped), the differences and sums are taken 4 components at a time, a
/// 4 × 4 transpose puts the pairs in lanes, and the law runs on `Avx4`; the results go back by transposes
/// into 4-wide stores of each pair's 13 contiguous fields. The same IEEE operations per component as the
/// scalar law, so the same bits.
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn contact_lanes_avx2(
    block: &mut [PairSlot],
    group: &[u32],
    kin: &[Kinematics],
    c: &StepConsts,
) -> f64 {
    use std::arch::x86_64::*;
    /// Rows r0..r3 ↔ columns: lane l of output k is component k of row l.
    #[inline(always)]
    fn transpose(r: [__m256d; 4]) -> [__m256d; 4] {
        // SAFETY: AVX is enabled in the one caller (`target_feature` above).
        unsafe {
            let (t0, t1) = (_mm256_unpacklo_pd(r[0], r[1]), _mm256_unpackhi_pd(r[0], r[1]));
            let (t2, t3) = (_mm256_unpacklo_pd(r[2], r[3]), _mm256_unpackhi_pd(r[2], r[3]));
            [
                _mm256_permute2f128_pd::<0x20>(t0, t2),
                _mm256_permute2f128_pd::<0x20>(t1, t3),
                _mm256_permute2f128_pd::<0x31>(t0, t2),
                _mm256_permute2f128_pd::<0x31>(t1, t3),
            ]
        }
    }
    let v3 = |c: [__m256d; 4], k: usize| V3::new(Avx4(c[k]), Avx4(c[k + 1]), Avx4(c[k + 2]));
    let zero = _mm256_setzero_pd();
    let (mut d, mut rel, mut spin, mut hist) = ([zero; 4], [zero; 4], [zero; 4], [zero; 4]);
    let radius = _mm256_set1_pd(RADIUS);
    for l in 0..LANES {
        let p = &block[group[if l < group.len() { l } else { 0 }] as usize];
        let (a, b) = (&kin[p.i as usize], &kin[p.j as usize]);
        // SAFETY: `Kinematics` and `PairSlot` are `repr(C)` with x followed by v, v by w and `history` by
        // `force`, so every 4-wide load stays inside its struct; the one for ω starts at v.z.
        unsafe {
            let (pa, pb) = (
                (a as *const Kinematics).cast::<f64>(),
                (b as *const Kinematics).cast::<f64>(),
            );
            let load = |q: *const f64| _mm256_loadu_pd(q);
            d[l] = _mm256_sub_pd(load(pa), load(pb));
            rel[l] = _mm256_sub_pd(load(pa.add(3)), load(pb.add(3)));
            spin[l] = _mm256_mul_pd(_mm256_add_pd(load(pa.add(5)), load(pb.add(5))), radius);
            hist[l] = load((p as *const PairSlot).cast::<f64>().add(1));
        }
    }
    let mut h = v3(transpose(hist), 0);
    let (force, ft, tq, overlap) = pair_law(
        v3(transpose(d), 0),
        v3(transpose(rel), 0),
        v3(transpose(spin), 1),
        &mut h,
        c,
    );
    // Each pair's history, force, tangential force, torque and overlap are 13 contiguous f64 (`repr(C)`):
    // three transposes give them as rows of 4, stored whole, and the overlap alone.
    let rows = [
        transpose([h.x.0, h.y.0, h.z.0, force.x.0]),
        transpose([force.y.0, force.z.0, ft.x.0, ft.y.0]),
        transpose([ft.z.0, tq.x.0, tq.y.0, tq.z.0]),
    ];
    let ov = overlap.to_array();
    let mut max_overlap = 0.0f64;
    for (l, &k) in group.iter().enumerate() {
        let p = &mut block[k as usize];
        // SAFETY: as the loads above; the three stores cover history, force, tangential and torque.
        unsafe {
            let base = (p as *mut PairSlot).cast::<f64>().add(1);
            _mm256_storeu_pd(base, rows[0][l]);
            _mm256_storeu_pd(base.add(4), rows[1][l]);
            _mm256_storeu_pd(base.add(8), rows[2][l]);
        }
        p.overlap = ov[l];
        max_overlap = max_overlap.max(ov[l]);
    }
    max_overlap
}

/// The contact law for up to `LANES` touching pairs `group` (indices into `block`) side by side; a short
/// group repeats its first pair in the spare lanes, whose results are dropped. Returns the largest overlap.
#[inline(always)]
fn contact_lanes(block: &mut [PairSlot], group: &[u32], kin: &[Kinematics], c: &StepConsts) -> f64 {
    let (mut d, mut rel, mut spin, mut hist) = (V3::zeros(), V3::zeros(), V3::zeros(), V3::zeros());
    for l in 0..LANES {
        let p = &block[group[if l < group.len() { l } else { 0 }] as usize];
        let (a, b) = (&kin[p.i as usize], &kin[p.j as usize]);
        d.set_lane(l, &(a.x - b.x));
        rel.set_lane(l, &(a.v - b.v));
        spin.set_lane(l, &((a.w + b.w) * RADIUS));
        hist.set_lane(l, &p.history);
    }
    let (force, ft, tq, overlap) = pair_law(d, rel, spin, &mut hist, c);
    let mut max_overlap = 0.0f64;
    for (l, &k) in group.iter().enumerate() {
        let p = &mut block[k as usize];
        p.history = hist.lane(l);
        p.force = force.lane(l);
        p.tangential = ft.lane(l);
        p.torque = tq.lane(l);
        p.overlap = overlap.0[l];
        max_overlap = max_overlap.max(overlap.0[l]);
    }
    max_overlap
}

with_avx2! {
    /// Per grain: wall contacts, the fixed-order sum of its pair forces, gravity, external force; then the
    /// closing half-kick if `kick`. `offset` is the id of the first grain of the chunk.
    fn grain_kernel, grain_kernel_avx2 => grain_kernel_body<const OPT: bool>(
        offset: usize,
        kin: &mut [Kinematics],
        loads: &mut [Loads],
        walls: &mut [WallSlots],
        sleepers: &mut [SleepSlot],
        free: &[FreeSlot],
        nl: &NeighborList,
        external: &[Vector3<f64>],
        c: &StepConsts,
        kick: bool,
    ) -> (f64, bool)
}

#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn grain_kernel_body<const OPT: bool>(
    offset: usize,
    kin: &mut [Kinematics],
    loads: &mut [Loads],
    walls: &mut [WallSlots],
    sleepers: &mut [SleepSlot],
    free: &[FreeSlot],
    nl: &NeighborList,
    external: &[Vector3<f64>],
    c: &StepConsts,
    kick: bool,
) -> (f64, bool) {
    let mut max_overlap = 0.0f64;
    let mut woke = false;
    let half = 0.5 * c.dt;
    let pairs = &nl.pairs;
    for (k, ((g, load), ws)) in kin
        .iter_mut()
        .zip(loads.iter_mut())
        .zip(walls.iter_mut())
        .enumerate()
    {
        let i = offset + k;
        if OPT {
            let s = &sleepers[k];
            if c.sleep.is_some() && c.skip_sleeping && s.asleep && !s.active {
                // Nothing around it moved: its forces are those of the last evaluation.
                continue;
            }
            if c.any_free && free[i].until > 0 {
                // In free flight: gravity alone, applied on its parabola.
                continue;
            }
        }
        let mut f = Vector3::new(0.0, 0.0, -MASS * c.gravity);
        if let Some(e) = external.get(i) {
            f += e;
        }
        let mut t = Vector3::zeros();
        if c.damping > 0.0 {
            // Settle acceleration (opt-in): a drag on the half-step velocities, as LAMMPS `fix viscous`.
            f -= g.v * (MASS * c.damping);
            t -= g.w * (INERTIA * c.damping);
        }
        for p in &pairs[nl.row_start[i] as usize..nl.row_start[i + 1] as usize] {
            f += p.force;
            t += p.torque;
        }
        for &q in &nl.rev_pairs[nl.rev_start[i] as usize..nl.rev_start[i + 1] as usize] {
            let p = &pairs[q as usize];
            f -= p.force;
            t += p.torque;
        }
        // Each wall spelt out with a constant `Wall`, so its normal is a constant after inlining.
        let mut acc = (f, t, max_overlap);
        wall_contact(Wall::Base, g, ws, c, &mut acc);
        wall_contact(Wall::Left, g, ws, c, &mut acc);
        wall_contact(Wall::Right, g, ws, c, &mut acc);
        if c.cell.has_front_back {
            wall_contact(Wall::Front, g, ws, c, &mut acc);
            wall_contact(Wall::Back, g, ws, c, &mut acc);
        }
        let (f, t) = (acc.0, acc.1);
        max_overlap = acc.2;
        let (f_old, t_old) = (load.f, load.t);
        load.f = f;
        load.t = t;
        // A grain asleep at the drift got no predicted half-kick.
        let mut predicted = OPT && c.predict;
        if let Some(rule) = c.sleep.as_ref().filter(|_| OPT && sleepers[k].asleep) {
            let s = &mut sleepers[k];
            let fw2 = rule.wake_force * rule.wake_force;
            if f.norm_squared() <= fw2 && (t / RADIUS).norm_squared() <= fw2 {
                continue;
            }
            // Pushed out of balance: awake from this step's half-kick on, starting from rest.
            s.asleep = false;
            s.quiet = 0;
            woke = true;
            predicted = false;
        }
        if kick && predicted {
            half_kick(g, f - f_old, t - t_old, half, c.planar);
        } else if kick {
            half_kick(g, f, t, half, c.planar);
        }
        if let Some(rule) = c.sleep.as_ref().filter(|_| OPT) {
            let vs2 = rule.speed * rule.speed;
            let quiet = g.v.norm_squared() < vs2 && (g.w * RADIUS).norm_squared() < vs2;
            let s = &mut sleepers[k];
            s.quiet = if quiet { s.quiet.saturating_add(1) } else { 0 };
        }
    }
    (max_overlap, woke)
}

/// v += f (δt/2)/m, ω += τ (δt/2)/I (`half` = δt/2), then the planar model's constraints.
#[inline(always)]
fn half_kick(g: &mut Kinematics, f: Vector3<f64>, t: Vector3<f64>, half: f64, planar: bool) {
    g.v += f * (half / MASS);
    g.w += t * (half / INERTIA);
    if planar {
        g.v.y = 0.0;
        g.w.x = 0.0;
        g.w.z = 0.0;
    }
}

/// The contact of grain `g` with wall `w`: adds its force and torque to `acc` = (force, torque, max overlap)
/// and keeps the wall slot's history; an opened contact drops its history.
#[inline(always)]
fn wall_contact(
    w: Wall,
    g: &Kinematics,
    ws: &mut WallSlots,
    c: &StepConsts,
    acc: &mut (Vector3<f64>, Vector3<f64>, f64),
) {
    let s = w as usize;
    let (dist, normal) = c.cell.distance(w, &g.x, c.z_cell);
    let overlap = RADIUS - dist;
    if overlap > 0.0 {
        let input = ContactInput {
            normal,
            overlap,
            rel_velocity: g.v - Vector3::new(0.0, 0.0, c.v_cell),
            spin: g.w * RADIUS,
            m_eff: MASS, // the wall's mass is infinite (LAMMPS fix wall/gran: meff = m_i)
        };
        let (h, dt, update) = (&mut ws.history[s], c.dt, c.update_history);
        let cf = match w {
            Wall::Left | Wall::Right => c.law.force_axis::<0>(&input, h, dt, update, RADIUS),
            Wall::Front | Wall::Back => c.law.force_axis::<1>(&input, h, dt, update, RADIUS),
            Wall::Base => c.law.force_axis::<2>(&input, h, dt, update, RADIUS),
        };
        ws.force[s] = cf.total;
        ws.tangential[s] = cf.tangential;
        ws.overlap[s] = overlap;
        acc.0 += cf.total;
        acc.1 += cf.torque;
        acc.2 = acc.2.max(overlap);
    } else if ws.overlap[s] > 0.0 {
        ws.history[s] = Vector3::zeros();
        ws.force[s] = Vector3::zeros();
        ws.tangential[s] = Vector3::zeros();
        ws.overlap[s] = 0.0;
    }
}

/// What the drift needs besides the grains.
struct DriftConsts {
    dt: f64,
    planar: bool,
    /// Step counter before this step.
    step: u64,
    gravity: f64,
    any_free: bool,
    any_asleep: bool,
    /// `Params::predicted_velocity`: the drift ends at v_{n+1/2} + (δt/2) a_n.
    predict: bool,
}

with_avx2! {
    /// Opening half-kick and drift; returns the largest squared displacement since the last list build,
    /// whether the state stayed finite, and the grains still free.
    fn drift_kernel, drift_kernel_avx2 => drift_kernel_body<const OPT: bool>(
        kin: &mut [Kinematics],
        loads: &[Loads],
        reference: &[Vector3<f64>],
        sleepers: &[SleepSlot],
        free: &mut [FreeSlot],
        d: &DriftConsts,
    ) -> (f64, bool, usize)
}

#[inline(always)]
fn drift_kernel_body<const OPT: bool>(
    kin: &mut [Kinematics],
    loads: &[Loads],
    reference: &[Vector3<f64>],
    sleepers: &[SleepSlot],
    free: &mut [FreeSlot],
    d: &DriftConsts,
) -> (f64, bool, usize) {
    let (dt, planar) = (d.dt, d.planar);
    let half = 0.5 * dt;
    let mut max_sq = 0.0f64;
    let mut finite = true;
    let mut still_free = 0;
    for (k, ((g, l), r)) in kin.iter_mut().zip(loads).zip(reference).enumerate() {
        if OPT && d.any_asleep && sleepers[k].asleep {
            // Frozen; it still counts for the list's displacement test.
            max_sq = max_sq.max((g.x - r).norm_squared());
            continue;
        }
        if OPT && d.any_free && free[k].until > 0 {
            let f = &mut free[k];
            if f.until > d.step {
                // On its parabola, within skin/2 of its place at the build by construction.
                still_free += 1;
                continue;
            }
            // The window ends: stepped again from its exact state now (its load is gravity).
            (g.x, g.v) = f.at(d.step, dt, d.gravity);
            f.until = 0;
        }
        half_kick(g, l.f, l.t, half, planar);
        g.x += g.v * dt;
        if OPT && d.predict {
            // The forces see v_{n+1/2} + (δt/2) a_n, an O(δt²) estimate of v_{n+1}.
            half_kick(g, l.f, l.t, half, planar);
        }
        let d2 = (g.x - r).norm_squared();
        // NaN fails every comparison: `d2 <= f64::MAX` is false for NaN and infinity.
        finite &= d2 <= f64::MAX && g.w.norm_squared() <= f64::MAX;
        max_sq = max_sq.max(d2);
    }
    (max_sq, finite, still_free)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::contact::{ContactInput, pair_geometry, torque};
    use crate::sim::pack::{DEFAULT_AREA_FRACTION, random_column};

    /// The one-at-a-time evaluation the lane kernel replaces: `pair_geometry`, `ContactLaw::force`, `torque`.
    fn scalar_pairs(pairs: &mut [PairSlot], kin: &[Kinematics], c: &StepConsts) {
        for p in pairs {
            let (a, b) = (&kin[p.i as usize], &kin[p.j as usize]);
            let Some((normal, overlap)) = pair_geometry(&a.x, &b.x, DIAMETER) else {
                p.separate();
                continue;
            };
            let input = ContactInput {
                normal,
                overlap,
                rel_velocity: a.v - b.v,
                spin: (a.w + b.w) * RADIUS,
                m_eff: 0.5 * MASS,
            };
            let f = c.law.force(&input, &mut p.history, c.dt, c.update_history);
            p.force = f.normal + f.tangential;
            p.tangential = f.tangential;
            p.torque = torque(RADIUS, &normal, &f.tangential);
            p.overlap = overlap;
        }
    }

    fn bits(pairs: &[PairSlot]) -> Vec<u64> {
        let mut out = Vec::new();
        for p in pairs {
            for v in [p.history, p.force, p.tangential, p.torque] {
                out.extend(v.iter().map(|x| x.to_bits()));
            }
            out.push(p.overlap.to_bits());
        }
        out
    }

    #[test]
    fn lane_pair_kernel_has_the_bits_of_the_scalar_law() {
        let params = Params {
            width: 8.3,
            ..Params::default()
        };
        let pos = random_column(&params, 150, 3, DEFAULT_AREA_FRACTION).unwrap();
        let mut e = Engine::new(params, &pos, 1).unwrap();
        // A landed pour, stirred: contacts open, close, stick and slide.
        e.run(120_000).unwrap();
        for i in 0..e.len() {
            let s = (i as f64 * 0.618).fract() - 0.5;
            e.set_velocity(i, Vector3::new(s, 0.3 * s, -0.5 * s));
            e.set_angular_velocity(i, Vector3::new(2.0 * s, -3.0 * s, s));
        }
        e.run(300).unwrap();
        let kin = e.kin.clone();
        for update_history in [true, false] {
            let c = e.consts(update_history);
            let mut expected = e.nlist.pairs.clone();
            scalar_pairs(&mut expected, &kin, &c);
            let touching = expected.iter().filter(|p| p.overlap > 0.0).count();
            let sliding = expected
                .iter()
                .filter(|p| {
                    let fnorm = (p.force - p.tangential).norm();
                    p.overlap > 0.0 && (p.tangential.norm() - c.law.mu * fnorm).abs() < 1e-9 * fnorm
                })
                .count();
            assert!(
                touching > 100 && sliding > 5,
                "{touching} touching, {sliding} sliding"
            );
            // The dispatched kernel (on a CPU with AVX2: `contact_lanes_avx2` on `Avx4` lanes) and the plain
            // build of the same body with the portable `contact_lanes` on `F4` lanes.
            let mut lanes = e.nlist.pairs.clone();
            pair_kernel(&mut lanes, &kin, &e.sleepers, &c);
            let mut plain = e.nlist.pairs.clone();
            pair_kernel_body::<false>(&mut plain, &kin, &e.sleepers, &c, false);
            assert!(
                bits(&lanes) == bits(&expected),
                "lane kernel differs from the scalar law"
            );
            assert!(
                bits(&plain) == bits(&expected),
                "plain build differs from the scalar law"
            );
        }
    }
}
