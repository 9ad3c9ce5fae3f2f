//! The per-grain pass: wall contacts, the fixed-order sum of the grain's pair forces, gravity and
//! external force, then the closing half-kick and, inside `Engine::run`, the next step's drift; the sleep,
//! free-flight and prediction code is in the `WITH_OPTIONS` build only.

use nalgebra::Vector3;

use super::drift::{displacement_test, kick_and_drift};
use super::free_flight::FreeSlot;
use super::state::{PairsRead, StepInputs};
use super::{Kinematics, Loads, SleepSlot, WallContact, WallSlots};
use crate::sim::cell::Wall;
use crate::sim::contact::ContactInput;
use crate::sim::params::{INERTIA, MASS, RADIUS};
use crate::sim::simd::with_avx2;

with_avx2! {
    /// Per grain: wall contacts, the fixed-order sum of its pair forces, gravity, external force; then the
    /// closing half-kick if `kick`. `offset` is the id of the first grain of the chunk.
    pub(super) fn grain_kernel, grain_kernel_avx2 => grain_kernel_body<const WITH_OPTIONS: bool>(
        offset: usize,
        kin: &mut [Kinematics],
        loads: &mut [Loads],
        walls: &mut [WallSlots],
        touch: &mut [u8],
        sleepers: &mut [SleepSlot],
        free: &[FreeSlot],
        nl: PairsRead,
        external: &[Vector3<f64>],
        c: &StepInputs,
        kick: bool,
        next_drift: Option<&[Vector3<f64>]>,
    ) -> GrainOutcome
}

/// What the per-grain pass of a run of grains found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct GrainOutcome {
    /// Largest wall overlap.
    pub(super) max_overlap: f64,
    /// A sleeping grain woke.
    pub(super) woke: bool,
    /// With the next step's drift: its largest squared displacement since the list build, and whether
    /// the state stayed finite (else 0 and true).
    pub(super) max_disp_sq: f64,
    pub(super) finite: bool,
}

impl GrainOutcome {
    /// Nothing found.
    pub(super) const NONE: GrainOutcome = GrainOutcome {
        max_overlap: 0.0,
        woke: false,
        max_disp_sq: 0.0,
        finite: true,
    };
    /// Both runs' findings.
    pub(super) fn and(self, o: GrainOutcome) -> GrainOutcome {
        GrainOutcome {
            max_overlap: self.max_overlap.max(o.max_overlap),
            woke: self.woke || o.woke,
            max_disp_sq: self.max_disp_sq.max(o.max_disp_sq),
            finite: self.finite && o.finite,
        }
    }
}

/// The grain kernel's signature (either build of `WITH_OPTIONS`).
pub(super) type GrainKernel = fn(
    usize,
    &mut [Kinematics],
    &mut [Loads],
    &mut [WallSlots],
    &mut [u8],
    &mut [SleepSlot],
    &[FreeSlot],
    PairsRead,
    &[Vector3<f64>],
    &StepInputs,
    bool,
    Option<&[Vector3<f64>]>,
) -> GrainOutcome;

#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn grain_kernel_body<const WITH_OPTIONS: bool>(
    offset: usize,
    kin: &mut [Kinematics],
    loads: &mut [Loads],
    walls: &mut [WallSlots],
    touch: &mut [u8],
    sleepers: &mut [SleepSlot],
    free: &[FreeSlot],
    nl: PairsRead,
    external: &[Vector3<f64>],
    c: &StepInputs,
    kick: bool,
    next_drift: Option<&[Vector3<f64>]>,
) -> GrainOutcome {
    let mut max_overlap = 0.0f64;
    let mut woke = false;
    let (mut max_disp_sq, mut finite) = (0.0f64, true);
    let half = 0.5 * c.dt;
    let pairs = nl.slots;
    for (k, (((g, load), ws), touched)) in kin
        .iter_mut()
        .zip(loads.iter_mut())
        .zip(walls.iter_mut())
        .zip(touch.iter_mut())
        .enumerate()
    {
        let i = offset + k;
        if WITH_OPTIONS {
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
            t -= g.omega * (INERTIA * c.damping);
        }
        for p in pairs.range(nl.row_start[i] as usize, nl.row_start[i + 1] as usize) {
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
        let mut at_wall = WallAt { slots: ws, touched };
        wall_contact(Wall::Base, g, &mut at_wall, c, &mut acc);
        wall_contact(Wall::Left, g, &mut at_wall, c, &mut acc);
        wall_contact(Wall::Right, g, &mut at_wall, c, &mut acc);
        if c.cell.has_front_back {
            wall_contact(Wall::Front, g, &mut at_wall, c, &mut acc);
            wall_contact(Wall::Back, g, &mut at_wall, c, &mut acc);
        }
        let (f, t) = (acc.0, acc.1);
        max_overlap = acc.2;
        let (f_old, t_old) = (load.force, load.torque);
        if WITH_OPTIONS || next_drift.is_none() {
            // With the next step's drift fused (the plain kernel only), nothing reads a load before the
            // next grain pass writes it again: the drift is done, and prediction and sleep, the only other
            // readers in a step, are off. The last step of `Engine::run` is not fused, so the loads between
            // runs, in snapshots and diagnostics, are always the last step's.
            load.force = f;
            load.torque = t;
        }
        // A grain asleep at the drift got no predicted half-kick.
        let mut predicted = WITH_OPTIONS && c.predict;
        if let Some(rule) = c.sleep.as_ref().filter(|_| WITH_OPTIONS && sleepers[k].asleep) {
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
        if let Some(rule) = c.sleep.as_ref().filter(|_| WITH_OPTIONS) {
            let vs2 = rule.speed * rule.speed;
            let quiet = g.v.norm_squared() < vs2 && (g.omega * RADIUS).norm_squared() < vs2;
            let s = &mut sleepers[k];
            s.quiet = if quiet { s.quiet.saturating_add(1) } else { 0 };
        }
        if let Some(reference) = next_drift.filter(|_| !WITH_OPTIONS) {
            // The next step's opening half-kick and drift, as `drift` does them (same operations, same
            // bits), while the grain is in the cache.
            kick_and_drift(g, f, t, half, c.dt, c.planar);
            displacement_test(g, &reference[k], &mut max_disp_sq, &mut finite);
        }
    }
    GrainOutcome {
        max_overlap,
        woke,
        max_disp_sq,
        finite,
    }
}

/// v += f (δt/2)/m, ω += τ (δt/2)/I (`half` = δt/2), then the planar model's constraints.
#[inline(always)]
pub(super) fn half_kick(g: &mut Kinematics, f: Vector3<f64>, t: Vector3<f64>, half: f64, planar: bool) {
    g.v += f * (half / MASS);
    g.omega += t * (half / INERTIA);
    if planar {
        g.v.y = 0.0;
        g.omega.x = 0.0;
        g.omega.z = 0.0;
    }
}

/// A grain's wall slots and its byte of touched walls (bit `w` set while `slots.wall[w].overlap > 0`): the slots
/// are read only at a touched wall or one just left, so a grain away from the walls reads one byte.
struct WallAt<'a> {
    slots: &'a mut WallSlots,
    touched: &'a mut u8,
}

/// The contact of grain `g` with wall `w`: adds its force and torque to `acc` = (force, torque, max overlap)
/// and keeps the wall slot's history; an opened contact drops its history.
#[inline(always)]
fn wall_contact(
    w: Wall,
    g: &Kinematics,
    at: &mut WallAt,
    c: &StepInputs,
    acc: &mut (Vector3<f64>, Vector3<f64>, f64),
) {
    let s = w as usize;
    let bit = 1u8 << s;
    let (dist, normal) = c.cell.distance(w, &g.x, c.z_cell);
    let overlap = RADIUS - dist;
    if overlap > 0.0 {
        let input = ContactInput {
            normal,
            overlap,
            rel_velocity: g.v - Vector3::new(0.0, 0.0, c.v_cell),
            omega_sum: g.omega,
            m_eff: MASS, // the wall's mass is infinite (LAMMPS fix wall/gran: meff = m_i)
        };
        let ws = &mut at.slots.wall[s];
        let (h, dt, update) = (&mut ws.history, c.dt, c.update_history);
        let cf = match w {
            Wall::Left | Wall::Right => c.law.force_axis::<0>(&input, h, dt, update),
            Wall::Front | Wall::Back => c.law.force_axis::<1>(&input, h, dt, update),
            Wall::Base => c.law.force_axis::<2>(&input, h, dt, update),
        };
        ws.force = cf.total;
        ws.tangential = cf.tangential;
        ws.overlap = overlap;
        *at.touched |= bit;
        acc.0 += cf.total;
        acc.1 += cf.torque;
        acc.2 = acc.2.max(overlap);
    } else if *at.touched & bit != 0 {
        at.slots.wall[s] = WallContact::default();
        *at.touched &= !bit;
    }
}

/// The byte of touched walls of a grain's slots (see `WallAt`).
pub(super) fn touched_walls(ws: &WallSlots) -> u8 {
    ws.wall
        .iter()
        .enumerate()
        .fold(0, |b, (s, c)| if c.overlap > 0.0 { b | 1 << s } else { b })
}
