//! Free flight: single grains on their exact parabola between list builds (`Params::ballistic_grains`)
//! and the whole-cell jump over contact-free stretches (`Params::ballistic`; the kinematics in
//! `sim::parabola`).

use nalgebra::Vector3;

use super::Engine;
use crate::sim::parabola;
use crate::sim::params::{DIAMETER, MASS, Model, RADIUS};

/// A grain on its own parabola (`Params::ballistic_grains`): free while the step counter is below `until`,
/// its state computed from the origin (`s0`, `x0`, `v0`) it had at the list build.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(super) struct FreeSlot {
    pub(super) until: u64,
    pub(super) s0: u64,
    pub(super) x0: Vector3<f64>,
    pub(super) v0: Vector3<f64>,
}

impl FreeSlot {
    /// Position and velocity at `step` under gravity alone: the velocity-Verlet result, exactly.
    #[inline(always)]
    pub(super) fn at(&self, step: u64, dt: f64, gravity: f64) -> (Vector3<f64>, Vector3<f64>) {
        let t = (step - self.s0) as f64 * dt;
        let a = Vector3::new(0.0, 0.0, -gravity);
        (self.x0 + self.v0 * t + a * (0.5 * t * t), self.v0 + a * t)
    }
}

/// Fewest steps worth a free window (each costs a classification at the build).
const MIN_FREE: u64 = 4;

/// Shortest contact-free stretch worth a jump (the all-pairs search costs about as much as a few steps).
pub(super) const MIN_JUMP: u64 = 20;

impl Engine {
    /// Brings every free grain's position and velocity to the current step (from its origin, so the
    /// result does not depend on how often this runs). Called before anything outside reads the state.
    pub(super) fn sync_free(&mut self) {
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
    pub(super) fn release_free(&mut self, mid_step: bool) {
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
    pub(super) fn free_grains(&mut self, mid_step: bool) {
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
            if listed || self.sleepers[i].asleep || self.wall_touch[i] != 0 {
                continue;
            }
            // The velocity at the step: the closing half-kick is gravity's alone (with predicted
            // velocities, gravity's less the last load's, which the drift already added).
            let v = if predict {
                k.v + (gravity - l.force) * (0.5 * dt / MASS)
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
            t = t.min(parabola::linear_exit_time(k.x.x, v.x, RADIUS, c.width - RADIUS));
            if c.has_front_back {
                t = t.min(parabola::linear_exit_time(
                    k.x.y,
                    v.y,
                    RADIUS,
                    c.thickness - RADIUS,
                ));
            }
            t = t.min(parabola::fall_time(k.x.z, v.z, g, RADIUS));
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
            l.force = gravity;
            l.torque = Vector3::zeros();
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

    /// Whole steps of contact-free flight ahead: 0 unless the cell is at rest, no contact is open and no
    /// drag or external force acts; otherwise the steps until just before the first pair or wall contact
    /// (0.999 of its time, less one step).
    pub(super) fn flight_steps(&self) -> u64 {
        // Cheap tests first: in a settled pack the scans below stop at the first open contact anyway.
        if self.damping > 0.0
            || !self.external.is_empty()
            || !self.drive.finished(self.step)
            || self.nlist.pairs.iter().any(|p| p.overlap > 0.0)
            || self.wall_touch.iter().any(|&t| t != 0)
        {
            return 0;
        }
        let dt = self.params.dt;
        let horizon = (MIN_JUMP as f64 + 1.0) * dt;
        let c = &self.cell;
        let g = self.params.gravity;
        let mut t = f64::INFINITY;
        for k in &self.kin {
            t = t.min(parabola::linear_exit_time(k.x.x, k.v.x, RADIUS, c.width - RADIUS));
            if c.has_front_back {
                t = t.min(parabola::linear_exit_time(
                    k.x.y,
                    k.v.y,
                    RADIUS,
                    c.thickness - RADIUS,
                ));
            }
            t = t.min(parabola::fall_time(k.x.z, k.v.z, g, RADIUS));
        }
        // All pairs: in flight the list covers only d + skin, and grains cross that in a few steps.
        for (i, a) in self.kin.iter().enumerate() {
            if t < horizon {
                return 0;
            }
            for b in &self.kin[i + 1..] {
                t = t.min(parabola::pair_contact_time(&(b.x - a.x), &(b.v - a.v), DIAMETER));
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
    pub(super) fn jump(&mut self, k: u64) {
        self.release_free(false);
        let t = k as f64 * self.params.dt;
        let planar = self.params.model == Model::Planar;
        for (g, l) in self.kin.iter_mut().zip(&self.loads) {
            let a = l.force / MASS;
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
}
