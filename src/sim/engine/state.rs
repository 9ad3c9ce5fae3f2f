//! The engine's state types: per-grain kinematics, loads, wall and sleep slots, the contact records it
//! reports and the snapshot that restores it bit for bit.

use nalgebra::Vector3;

use crate::sim::cell::{Cell, Drive, N_WALLS, Wall};
use crate::sim::contact::ContactLaw;
use crate::sim::neighbor::PairSlot;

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
    pub omega: Vector3<f64>,
}

/// Total force and torque on one grain from the last force evaluation (gravity and external force included).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Loads {
    /// Force [m g].
    pub force: Vector3<f64>,
    /// Torque [m g d].
    pub torque: Vector3<f64>,
}

/// Contact state of one grain with one wall.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WallContact {
    /// Tangential history ξ.
    pub history: Vector3<f64>,
    /// Total force of the wall on the grain.
    pub force: Vector3<f64>,
    /// Tangential part of `force`.
    pub tangential: Vector3<f64>,
    /// Overlap with the wall (0 when not in contact).
    pub overlap: f64,
}

/// Contact state of one grain with each wall (indexed by `Wall as usize`), one wall's fields together: a
/// grain leaning on a plate, as most do, touches that wall's 80 bytes each step, not four scattered arrays.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WallSlots {
    /// Per wall.
    pub wall: [WallContact; N_WALLS],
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

/// The second body of a contact.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Body {
    /// Grain j.
    Grain(u32),
    /// A wall of the cell.
    Wall(Wall),
}

/// One contact of a configuration, as stored in contact tables.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactRecord {
    /// Grain i (the force is the force on i).
    pub i: u32,
    /// The second body: grain j > i, or a wall (the contact tables code it, `io::schema::wall`).
    pub other: Body,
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

/// What the force kernels read during one step — the law, the cell and where it is now, the step, the
/// rules in force — copied out of the engine so the kernels borrow nothing mutable from it.
#[derive(Clone, Copy)]
pub(in crate::sim) struct StepInputs {
    pub(in crate::sim) law: ContactLaw,
    pub(in crate::sim) cell: Cell,
    pub(in crate::sim) dt: f64,
    pub(in crate::sim) gravity: f64,
    pub(in crate::sim) planar: bool,
    pub(in crate::sim) update_history: bool,
    pub(in crate::sim) z_cell: f64,
    pub(in crate::sim) v_cell: f64,
    pub(in crate::sim) damping: f64,
    /// The sleep rule in force this step (only with the cell at rest).
    pub(in crate::sim) sleep: Option<SleepRule>,
    /// Some grain is in free flight (skipped by the grain pass).
    pub(in crate::sim) any_free: bool,
    /// `Params::predicted_velocity`: the velocities are the predicted ones, and the closing kick adds
    /// (δt/2)(a_{n+1} − a_n).
    pub(in crate::sim) predict: bool,
    /// Pairs of two sleeping grains keep their forces, and sleeping grains without an awake neighbour
    /// their loads (false when every force must be evaluated: after a list build, or after grains fell
    /// asleep, whose last forces still hold the damping of their last motion).
    pub(in crate::sim) skip_sleeping: bool,
}

impl StepInputs {
    /// The plain kernels do this step: no sleeping, no free flight, no predicted velocities.
    pub(in crate::sim) fn plain(&self) -> bool {
        self.sleep.is_none() && !self.any_free && !self.predict
    }
}

/// A run of per-grain or per-pair items read by their index in the whole array: `items[k]` is item
/// `base + k`. A thread of the interleaved passes sees only the runs it may read (`interleaved`).
#[derive(Clone, Copy)]
pub(in crate::sim) struct Span<'a, T> {
    pub(in crate::sim) items: &'a [T],
    pub(in crate::sim) base: usize,
}

impl<'a, T> Span<'a, T> {
    /// The whole array.
    pub(in crate::sim) fn all(items: &'a [T]) -> Self {
        Span { items, base: 0 }
    }
    /// Items `start..end` (indices in the whole array).
    #[inline(always)]
    pub(in crate::sim) fn range(&self, start: usize, end: usize) -> &'a [T] {
        &self.items[start - self.base..end - self.base]
    }
}

impl<T> std::ops::Index<usize> for Span<'_, T> {
    type Output = T;
    #[inline(always)]
    fn index(&self, i: usize) -> &T {
        &self.items[i - self.base]
    }
}

/// What the per-grain pass reads of the neighbour list: the pair slots it may read, the rows and the
/// reverse index.
#[derive(Clone, Copy)]
pub(in crate::sim) struct PairsRead<'a> {
    pub(in crate::sim) slots: Span<'a, PairSlot>,
    pub(in crate::sim) row_start: &'a [u32],
    pub(in crate::sim) rev_start: &'a [u32],
    pub(in crate::sim) rev_pairs: &'a [u32],
}

impl<'a> PairsRead<'a> {
    /// Every pair of `nl`.
    pub(in crate::sim) fn all(nl: &'a crate::sim::neighbor::NeighborList) -> Self {
        PairsRead {
            slots: Span::all(&nl.pairs),
            row_start: &nl.row_start,
            rev_start: &nl.rev_start,
            rev_pairs: &nl.rev_pairs,
        }
    }
}
