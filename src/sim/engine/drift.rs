//! The opening half-kick and drift of every grain, with the list's displacement test and the end of
//! free-flight windows: a step's own pass when grains sleep, fly free or predict velocities, or when it
//! starts a call of `Engine::run` (else the last step's grain pass did it).

use nalgebra::Vector3;

use super::free_flight::FreeSlot;
use super::grain_pass::half_kick;
use super::{Kinematics, Loads, SleepSlot};
use crate::sim::simd::with_avx2;

/// What the drift needs besides the grains.
pub(super) struct DriftConsts {
    pub(super) dt: f64,
    pub(super) planar: bool,
    /// Step counter before this step.
    pub(super) step: u64,
    pub(super) gravity: f64,
    pub(super) any_free: bool,
    pub(super) any_asleep: bool,
    /// `Params::predicted_velocity`: the drift ends at v_{n+1/2} + (δt/2) a_n.
    pub(super) predict: bool,
}

with_avx2! {
    /// Opening half-kick and drift; returns the largest squared displacement since the last list build,
    /// whether the state stayed finite, and the grains still free.
    pub(super) fn drift_kernel, drift_kernel_avx2 => drift_kernel_body<const WITH_OPTIONS: bool>(
        kin: &mut [Kinematics],
        loads: &[Loads],
        reference: &[Vector3<f64>],
        sleepers: &[SleepSlot],
        free: &mut [FreeSlot],
        d: &DriftConsts,
    ) -> (f64, bool, usize)
}

#[inline(always)]
fn drift_kernel_body<const WITH_OPTIONS: bool>(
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
        if WITH_OPTIONS && d.any_asleep && sleepers[k].asleep {
            // Frozen; it still counts for the list's displacement test.
            max_sq = max_sq.max((g.x - r).norm_squared());
            continue;
        }
        if WITH_OPTIONS && d.any_free && free[k].until > 0 {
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
        kick_and_drift(g, l.force, l.torque, half, dt, planar);
        if WITH_OPTIONS && d.predict {
            // The forces see v_{n+1/2} + (δt/2) a_n, an O(δt²) estimate of v_{n+1}.
            half_kick(g, l.force, l.torque, half, planar);
        }
        displacement_test(g, r, &mut max_sq, &mut finite);
    }
    (max_sq, finite, still_free)
}

/// The opening half-kick with the last force `f` and torque `t` (`half` = δt/2), then x += v δt: the drift
/// of one grain, here and in the grain pass that does the next step's drift (the same operations).
#[inline(always)]
pub(super) fn kick_and_drift(
    g: &mut Kinematics,
    f: Vector3<f64>,
    t: Vector3<f64>,
    half: f64,
    dt: f64,
    planar: bool,
) {
    half_kick(g, f, t, half, planar);
    g.x += g.v * dt;
}

/// The list's displacement test of a drifted grain against its place `r` at the last build: the largest
/// squared displacement so far, and whether the state stayed finite.
#[inline(always)]
pub(super) fn displacement_test(g: &Kinematics, r: &Vector3<f64>, max_sq: &mut f64, finite: &mut bool) {
    let d2 = (g.x - r).norm_squared();
    // NaN fails every comparison: `d2 <= f64::MAX` is false for NaN and infinity.
    *finite &= d2 <= f64::MAX && g.omega.norm_squared() <= f64::MAX;
    *max_sq = max_sq.max(d2);
}
