//! Single collisions run through the engine at a given time step, averaged over where the first contact
//! falls between two steps: the integrator's error on restitution and friction (docs/model.md), the
//! collision-level side of the time-step lever in `tapas levers`.

use nalgebra::Vector3;

use super::cell::Wall;
use super::engine::Engine;
use super::params::{Model, Params};
use crate::error::{Error, Result};

/// Outcome of one collision at one time step, averaged over contact phases.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CollisionOutcome {
    /// The time step.
    pub dt: f64,
    /// Grain–grain normal restitution −Δv_out/Δv_in of a head-on collision.
    pub e_pair: f64,
    /// Smallest and largest grain–grain restitution over the phases.
    pub e_pair_range: (f64, f64),
    /// Grain–base normal restitution.
    pub e_wall: f64,
    /// Oblique impact on the base (v_t = 0.2 v_n, no spin): outgoing over incoming tangential velocity.
    pub tangential: f64,
    /// The same impact: outgoing rim speed ω r over incoming tangential velocity.
    pub rim_speed: f64,
}

/// The tangential over normal speed of the oblique impact: small enough that the contact sticks.
pub const OBLIQUE_RATIO: f64 = 0.2;

/// Steps of approach before the first contact, at least (the gap is this many steps' travel plus a phase).
const APPROACH_STEPS: f64 = 10.0;

/// Runs `engine` until the contact `touching` has opened and closed again.
fn through_contact(engine: &mut Engine, touching: impl Fn(&Engine) -> bool) -> Result<()> {
    // Generous: the approach plus a contact of 1e6 steps.
    let mut touched = false;
    for _ in 0..1_000_000u64 {
        engine.step()?;
        if touching(engine) {
            touched = true;
        } else if touched {
            return Ok(());
        }
    }
    Err(Error::Parameter {
        name: "dt".into(),
        value: engine.params().dt.to_string(),
        allowed: "a step for which a collision ends within 10^6 steps".into(),
    })
}

/// Head-on collision of two grains at relative speed `u`, first touching after `APPROACH_STEPS + phase`
/// steps; returns the restitution.
fn head_on(p: &Params, u: f64, phase: f64) -> Result<f64> {
    let gap = (APPROACH_STEPS + phase) * u * p.dt;
    let y = 0.5 * p.thickness;
    let mut e = Engine::new(
        p.clone(),
        &[Vector3::new(5.0, y, 10.0), Vector3::new(6.0 + gap, y, 10.0)],
        1,
    )?;
    e.set_velocity(0, Vector3::new(0.5 * u, 0.0, 0.0));
    e.set_velocity(1, Vector3::new(-0.5 * u, 0.0, 0.0));
    through_contact(&mut e, |e| e.pairs().iter().any(|s| s.overlap > 0.0))?;
    let k = e.kinematics();
    Ok((k[1].v.x - k[0].v.x) / u)
}

/// Impact on the base at normal speed `vn` and tangential speed `vt` (no spin); returns
/// (normal restitution, v_t'/v_t, ω r / v_t), the last two 0 when `vt` is 0.
fn base_impact(p: &Params, vn: f64, vt: f64, phase: f64) -> Result<(f64, f64, f64)> {
    let gap = (APPROACH_STEPS + phase) * vn * p.dt;
    let mut e = Engine::new(p.clone(), &[Vector3::new(3.0, 0.5 * p.thickness, 0.5 + gap)], 1)?;
    e.set_velocity(0, Vector3::new(vt, 0.0, -vn));
    let base = Wall::Base as usize;
    through_contact(&mut e, |e| e.wall_slots()[0].wall[base].overlap > 0.0)?;
    let k = e.kinematics()[0];
    let per_vt = |x: f64| if vt == 0.0 { 0.0 } else { x / vt };
    Ok((
        k.v.z / vn,
        per_vt(k.v.x),
        per_vt(k.omega.y * super::params::RADIUS),
    ))
}

/// Collisions at step `dt` (the model otherwise `base`'s, without gravity, quasi-2D), each averaged over
/// `phases` contact phases spread evenly over one step. A contact that begins at exactly zero overlap is a
/// degenerate case (its first step has no force) and is left out: the phases are (k + 1/2)/phases.
pub fn collisions(base: &Params, dt: f64, phases: usize) -> Result<CollisionOutcome> {
    let p = Params {
        dt,
        gravity: 0.0,
        model: Model::Quasi2d,
        ballistic: false,
        ballistic_grains: false,
        ..base.clone()
    };
    p.validate()?;
    let mut out = CollisionOutcome {
        dt,
        e_pair: 0.0,
        e_pair_range: (f64::INFINITY, f64::NEG_INFINITY),
        e_wall: 0.0,
        tangential: 0.0,
        rim_speed: 0.0,
    };
    for k in 0..phases {
        let phase = (k as f64 + 0.5) / phases as f64;
        let e = head_on(&p, 1.0, phase)?;
        out.e_pair += e;
        out.e_pair_range = (out.e_pair_range.0.min(e), out.e_pair_range.1.max(e));
        out.e_wall += base_impact(&p, 1.0, 0.0, phase)?.0;
        let (_, t, s) = base_impact(&p, 1.0, OBLIQUE_RATIO, phase)?;
        out.tangential += t;
        out.rim_speed += s;
    }
    let n = phases as f64;
    out.e_pair /= n;
    out.e_wall /= n;
    out.tangential /= n;
    out.rim_speed /= n;
    Ok(out)
}

/// Markdown table of `collisions` over `dts` (descending, each half the one before from the second on),
/// the restitutions against the closed forms and the oblique impact against the first-order
/// extrapolation of its two finest steps, 2 f(δt) − f(2δt), with the observed order of each error between
/// consecutive steps, log(err(δt₁)/err(δt₂)) / log(δt₁/δt₂).
pub fn collision_table(base: &Params, dts: &[f64], phases: usize) -> Result<String> {
    let rows: Vec<CollisionOutcome> = dts
        .iter()
        .map(|&dt| collisions(base, dt, phases))
        .collect::<Result<_>>()?;
    let (e_pair0, e_wall0) = (base.restitution(0.5), base.restitution(1.0));
    if rows.len() < 2 {
        return Err(Error::Parameter {
            name: "dts".into(),
            value: format!("{dts:?}"),
            allowed: "at least two steps".into(),
        });
    }
    let (f1, f2) = (rows[rows.len() - 1], rows[rows.len() - 2]);
    let (t0, s0) = (
        2.0 * f1.tangential - f2.tangential,
        2.0 * f1.rim_speed - f2.rim_speed,
    );
    let errors = |r: &CollisionOutcome| {
        [
            r.e_pair - e_pair0,
            r.e_wall - e_wall0,
            r.tangential - t0,
            r.rim_speed - s0,
        ]
    };
    let mut s = format!(
        "Closed forms (continuous time): grain–grain e_n = {e_pair0:.5}, grain–wall e_n = {e_wall0:.5}, \
         t_c = {:.3e}. Oblique impact on the base at v_t = {OBLIQUE_RATIO} v_n (the contact sticks): against \
         the first-order extrapolation δt → 0 of the two finest steps, v_t'/v_t = {t0:.5}, ω r / v_t = \
         {s0:.5}. Averages over {phases} phases of the first contact within a step; order = the \
         observed order of the error from the step above.\n\n\
         | δt | steps per grain–grain contact | e_n grain–grain (error) [range over phases] | order | \
         e_n grain–wall (error) | order | v_t'/v_t (error) | order | ω r / v_t (error) | order |\n\
         |---|---|---|---|---|---|---|---|---|---|\n",
        base.collision_time(0.5)
    );
    let order = |prev: Option<(f64, f64)>, dt: f64, err: f64| match prev {
        Some((dt0, err0)) if err != 0.0 && err0 != 0.0 && dt != dt0 => {
            format!("{:.2}", (err0 / err).abs().ln() / (dt0 / dt).ln())
        }
        _ => "–".into(),
    };
    let mut prev: Option<(f64, [f64; 4])> = None;
    for (i, r) in rows.iter().enumerate() {
        let err = errors(r);
        // The finest step's oblique order is 1 by the extrapolation's construction: not shown.
        let o = |k: usize| {
            if i + 1 == rows.len() && k >= 2 {
                "–".to_string()
            } else {
                order(prev.map(|(d, e)| (d, e[k])), r.dt, err[k])
            }
        };
        s += &format!(
            "| {:.3e} | {:.1} | {:.5} ({:+.5}) [{:.5}, {:.5}] | {} | {:.5} ({:+.5}) | {} | {:.5} ({:+.5}) | {} | {:.5} ({:+.5}) | {} |\n",
            r.dt,
            base.collision_time(0.5) / r.dt,
            r.e_pair,
            err[0],
            r.e_pair_range.0,
            r.e_pair_range.1,
            o(0),
            r.e_wall,
            err[1],
            o(1),
            r.tangential,
            err[2],
            o(2),
            r.rim_speed,
            err[3],
            o(3),
        );
        prev = Some((r.dt, err));
    }
    Ok(s)
}
