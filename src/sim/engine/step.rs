//! The velocity-Verlet step: half-kick and drift (`drift`, or done by the last step's grain pass), a list
//! build when due, pair forces (`pairs`) and the per-grain pass with the closing half-kick (`grain_pass`)
//! interleaved by chunks of grains (`interleaved`), and the sleep bookkeeping around them.

use nalgebra::Vector3;
use rayon::prelude::*;

use super::drift::{DriftConsts, drift_kernel};
use super::free_flight::MIN_JUMP;
use super::grain_pass::{GrainKernel, grain_kernel};
use super::state::StepInputs;
use super::{Engine, SleepRule};
use crate::error::Result;
use crate::sim::params::{Model, RADIUS};

/// Steps between decisions to put quiet grains to sleep (each decision re-derives the active set).
pub(super) const SLEEP_EVERY: u64 = 50;
pub(super) const GRAIN_CHUNK: usize = 256;

impl Engine {
    /// Forces the neighbour list to be rebuilt now (e.g. at a static configuration, so that a run restored
    /// from a checkpoint taken there continues identically).
    pub fn rebuild(&mut self) {
        self.release_free(false);
        self.build_list();
    }

    pub(super) fn build_list(&mut self) {
        self.scratch.clear();
        self.scratch.extend(self.kin.iter().map(|k| k.x));
        self.nlist.build(&self.scratch, self.cell.width);
        // The new slots carry histories but no forces: evaluate every pair once.
        self.all_pairs = true;
    }

    pub(super) fn step_inputs(&self, update_history: bool) -> StepInputs {
        StepInputs {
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
        let c = StepInputs {
            sleep: None,
            skip_sleeping: false,
            ..self.step_inputs(update_history)
        };
        let (a, b, _) = self.forces(&c, false);
        self.all_pairs = false;
        a.max(b)
    }

    /// Pair forces, then the per-grain pass (with the closing half-kick if `kick`): the largest pair and
    /// wall overlaps and whether a sleeping grain woke. The two passes go chunk by chunk of grains
    /// (`interleaved`), on the engine's threads.
    fn forces(&mut self, c: &StepInputs, kick: bool) -> (f64, f64, bool) {
        let (a, g) = self.interleaved(c, kick, false);
        (a, g.max_overlap, g.woke)
    }

    /// Returns the largest squared displacement, whether the state is finite, and the grains still free.
    fn drift(&mut self) -> (f64, bool, usize) {
        let dt = self.params.dt;
        let planar = self.params.model == Model::Planar;
        let refs = &self.nlist.reference;
        let pool = super::workers(&self.pool, self.kin.len(), self.parallel_from);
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
        match pool {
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
    pub(super) fn update_sleep(&mut self, rule: &SleepRule, fall_asleep: bool) -> bool {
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
                && l.force.norm_squared() <= fw2
                && (l.torque / RADIUS).norm_squared() <= fw2
            {
                s.asleep = true;
                k.v = Vector3::zeros();
                k.omega = Vector3::zeros();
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
        let r = self.advance(false);
        self.sync_free();
        r
    }

    /// One step, leaving free grains' states at their last sync (see `sync_free`).
    /// `more`: another step follows at once, so this one may do its drift (see `drifted`).
    fn advance(&mut self, more: bool) -> Result<()> {
        let (max_disp_sq, finite, still_free) = match self.drifted.take() {
            Some((max_disp_sq, finite)) => (max_disp_sq, finite, 0),
            None => self.drift(),
        };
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
        let c = self.step_inputs(true);
        if let Some(rule) = &c.sleep {
            if rebuilt {
                // Pair indices changed: the active set is re-derived from the new list.
                self.update_sleep(rule, false);
            }
            self.slept += self.n_asleep as u64;
        }
        // The next step's drift goes with this step's grain pass when both take the plain kernels and
        // nothing happens between them.
        let fuse = more && c.plain() && self.n_asleep == 0;
        // With `fuse`, the pass also does the next step's drift; the outcome's `max_disp_sq` and `finite` are
        // that drift's.
        let (a, g) = self.interleaved(&c, true, fuse);
        if fuse {
            self.drifted = Some((g.max_disp_sq, g.finite));
        }
        let (b, woke) = (g.max_overlap, g.woke);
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
            r = self.advance(self.step + 1 < end);
        }
        self.sync_free();
        r
    }
}

/// The build of the grain kernel a step needs: the plain one carries none of the sleeping, free-flight and
/// prediction code.
pub(super) fn grain_kernel_for(c: &StepInputs) -> GrainKernel {
    if c.plain() {
        grain_kernel::<false>
    } else {
        grain_kernel::<true>
    }
}
