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
//! touching pairs four at a time in SIMD lanes, module `sim::simd`, with the bits of one at a time) and then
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

mod diagnostics;
mod drift;
mod free_flight;
mod grain_pass;
mod interleaved;
mod pair_lanes;
mod pairs;
mod state;
mod step;

pub use state::{
    Body, ContactRecord, Kinematics, KineticEnergy, Loads, SleepRule, SleepSlot, Snapshot, WallContact,
    WallSlots,
};

use nalgebra::Vector3;

use super::cell::{Cell, Drive};
use super::contact::ContactLaw;
use super::neighbor::{NeighborList, PairSlot};
use super::params::{DIAMETER, Model, Params};
use crate::error::{Error, Result};
use diagnostics::check_initial;
use free_flight::FreeSlot;

/// The engine: state, contact histories and neighbour list of one cell of grains.
pub struct Engine {
    params: Params,
    law: ContactLaw,
    cell: Cell,
    kin: Vec<Kinematics>,
    loads: Vec<Loads>,
    walls: Vec<WallSlots>,
    /// The grains of each thread in the interleaved passes, for the list build and thread count they were
    /// made for.
    ranges: ((u64, usize), Vec<interleaved::ThreadRange>),
    /// The next step's drift, done with the last step's grain pass: its largest squared displacement and
    /// whether the state stayed finite. Only inside `run`, so no state is ever seen between the two; after
    /// an error it may hold the drift of the step that was not taken.
    drifted: Option<(f64, bool)>,
    /// Per grain, bit `w` set while it touches wall `w` (`walls[i].wall[w].overlap > 0`), kept by the grain pass:
    /// the one byte it reads of a grain away from the walls.
    wall_touch: Vec<u8>,
    external: Vec<Vector3<f64>>,
    nlist: NeighborList,
    step: u64,
    drive: Drive,
    pool: Option<rayon::ThreadPool>,
    /// Grains per thread from which a step uses the pool (`MIN_GRAINS_PER_THREAD`; tests lower it).
    parallel_from: usize,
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
    /// The label of the grain held at each index: the index it had when the engine was made, until
    /// [`Engine::renumber_in_space`] reorders the grains in memory.
    labels: Vec<u32>,
}

/// Grains per thread below which a step runs on one thread even when the engine has several: a step of a
/// few hundred grains takes tens of microseconds, about what the threads' joins cost, so two threads ran
/// N = 546 2–5× slower than one and N = 2132 0.4–1.1× as fast; from N ≈ 8000 on they pay
/// (docs/performance.md, "Speed against size"). The bits are the same either way.
pub const MIN_GRAINS_PER_THREAD: usize = 2048;

/// The thread pool a step over `n` grains uses: the engine's `pool`, when `n` is at least `from` grains per
/// thread (a free function, so callers can hold other fields of the engine meanwhile).
fn workers(pool: &Option<rayon::ThreadPool>, n: usize, from: usize) -> Option<&rayon::ThreadPool> {
    pool.as_ref().filter(|p| n >= from * p.current_num_threads())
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
            law: ContactLaw::of(&params),
            cell: cell_of(&params),
            params,
            kin,
            loads,
            wall_touch: walls.iter().map(grain_pass::touched_walls).collect(),
            ranges: ((u64::MAX, 0), Vec::new()),
            drifted: None,
            walls,
            external: Vec::new(),
            nlist,
            step,
            drive,
            pool: make_pool(threads)?,
            parallel_from: MIN_GRAINS_PER_THREAD,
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
            labels: (0..n as u32).collect(),
        })
    }

    /// Reorders the grains in memory in space order (`sim::order::spatial_order`, cells of the listing
    /// distance, ties by label), so that the neighbours a step reads are near each other in memory however
    /// wide the cell: tapping scrambles any order within tens of taps (docs/speed-vs-error.md). The physical
    /// state is unchanged; every per-grain accessor is by index, [`Engine::labels`] gives the label of each
    /// index and the `*_by_label` accessors the state in label order. The engine continues as one restored
    /// from its snapshot would (`from_snapshot`: every setting off, every grain awake), so a run that
    /// renumbers before every tap continues bit for bit after a resume. The order of floating-point sums
    /// changes with the order in memory, so trajectories are not those of the old order (the same physics,
    /// not the same bits).
    pub fn renumber_in_space(&mut self) -> Result<()> {
        let x: Vec<Vector3<f64>> = self.kin.iter().map(|k| k.x).collect();
        let new = super::order::spatial_order(&x, self.nlist.cutoff, self.params.width, &self.labels);
        let snap = super::order::relabelled(&self.snapshot(), &new);
        let labels = super::order::permuted(&self.labels, &new);
        let (kin, loads, walls) = (snap.kin, snap.loads, snap.walls);
        let mut nlist = NeighborList::new(self.nlist.cutoff);
        nlist.restore(snap.pairs, snap.reference, snap.builds);
        let mut e = Engine::assemble(
            self.params.clone(),
            kin,
            loads,
            walls,
            nlist,
            snap.step,
            snap.drive,
            1,
        )?;
        e.pool = self.pool.take();
        e.jumped = self.jumped;
        e.slept = self.slept;
        e.free_steps = self.free_steps;
        e.time_offset = self.time_offset;
        e.labels = labels;
        *self = e;
        Ok(())
    }

    /// The label of the grain held at each index (see [`Engine::renumber_in_space`]).
    pub fn labels(&self) -> &[u32] {
        &self.labels
    }

    /// The complete dynamic state with the grains in label order: what a checkpoint stores, so that a run
    /// restored from it holds them as it held them when it was made.
    pub fn snapshot_by_label(&self) -> Snapshot {
        super::order::relabelled(&self.snapshot(), &self.labels)
    }

    /// Grain positions in label order.
    pub fn positions_by_label(&self) -> Vec<Vector3<f64>> {
        let x: Vec<Vector3<f64>> = self.kin.iter().map(|k| k.x).collect();
        super::order::permuted(&x, &self.labels)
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
        self.kin[i].omega = w;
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
            k.omega.x = 0.0;
            k.omega.z = 0.0;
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
