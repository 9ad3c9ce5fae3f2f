//! Binary collisions and free flight against closed-form results (DESIGN §1).

mod common;

use common::{params, v3};
use tapas::sim::cell::Wall;
use tapas::sim::collision::collisions;
use tapas::sim::{Engine, Model, Params};

/// Runs a head-on collision of grains 0 and 1 approaching along x at relative speed `u`;
/// returns (restitution, contact duration, kinetic energy before, after).
fn head_on(p: Params, u: f64) -> (f64, f64, f64, f64) {
    let dt = p.dt;
    let mut e = Engine::new(p, &[v3(5.0, 0.55, 10.0), v3(6.0 + 5e-3, 0.55, 10.0)], 1).unwrap();
    e.set_velocity(0, v3(0.5 * u, 0.0, 0.0));
    e.set_velocity(1, v3(-0.5 * u, 0.0, 0.0));
    let ke0 = e.kinetic_energy().total();
    let mut contact_steps = 0u64;
    let mut touched = false;
    for _ in 0..20_000 {
        e.step().unwrap();
        let touching = e.pairs().iter().any(|s| s.overlap > 0.0);
        if touching {
            contact_steps += 1;
            touched = true;
        } else if touched {
            break;
        }
    }
    assert!(touched, "grains never met");
    let k = e.kinematics();
    let rel_after = k[1].v.x - k[0].v.x;
    (
        rel_after / u,
        contact_steps as f64 * dt,
        ke0,
        e.kinetic_energy().total(),
    )
}

/// Drops one grain on the base from height `z0`; returns (restitution, contact duration).
fn drop_on_base(p: Params, z0: f64) -> (f64, f64) {
    let mut e = Engine::new(p.clone(), &[v3(3.0, 0.55, z0)], 1).unwrap();
    let base = Wall::Base as usize;
    let (mut v_in, mut v_out, mut steps) = (None, None, 0u64);
    for _ in 0..100_000_000u64 {
        let v_before = e.kinematics()[0].v.z;
        e.step().unwrap();
        let touching = e.wall_slots()[0].overlap[base] > 0.0;
        if touching {
            steps += 1;
            v_in.get_or_insert(v_before);
        } else if v_in.is_some() {
            v_out = Some(e.kinematics()[0].v.z);
            break;
        }
    }
    (-v_out.unwrap() / v_in.unwrap(), steps as f64 * p.dt)
}

// The closed forms are continuous-time results; velocity Verlet with a dashpot that switches on at first
// touch has an O(dt) error in e_n. At dt = 1e-5 it is < 5e-4 (measured), so the analytic check runs there;
// the paper's dt = 1e-4 is checked against its measured discretization error separately.

#[test]
fn head_on_grain_grain_restitution_and_duration() {
    let p = Params {
        gravity: 0.0,
        dt: 1e-5,
        ..params(Model::Quasi2d, 27.3)
    };
    let (e_n, tc, _, _) = head_on(p.clone(), 1.0);
    // Analytic (DESIGN §1): e_n = exp(−π γ_n/2 / sqrt(2 k_n − γ_n²/4)) = 0.586, t_c = π/sqrt(2k_n − γ_n²/4).
    let analytic_tc = p.collision_time(0.5);
    assert!((p.restitution(0.5) - 0.586).abs() < 5e-4);
    assert!((e_n - 0.586).abs() < 3e-3, "e_n = {e_n}");
    assert!(
        (tc / analytic_tc - 1.0).abs() < 0.03,
        "t_c = {tc}, analytic {analytic_tc}"
    );
    assert!((tc / 7.1e-3 - 1.0).abs() < 0.03, "t_c = {tc}");
}

#[test]
fn head_on_restitution_at_the_paper_time_step() {
    // dt = 1e-4 (71 steps per contact): measured e_n = 0.5936, +1.3 % from the closed form. The gap
    // is a whole number of steps' travel, so the contact begins at zero overlap, a degenerate phase: any
    // other phase gives 0.5847 (`tapas levers --collisions`).
    let p = Params {
        gravity: 0.0,
        ..params(Model::Quasi2d, 27.3)
    };
    let (e_n, tc, _, _) = head_on(p, 1.0);
    assert!((e_n - 0.586).abs() < 0.01, "e_n = {e_n}");
    assert!((tc / 7.125e-3 - 1.0).abs() < 0.03, "t_c = {tc}");
}

#[test]
fn grain_dropped_on_base_restitution() {
    // Falls from z = 20: impact speed 6.2, so gravity during the 0.01-long contact shifts e_n by < 2e-3.
    let p = Params {
        dt: 1e-5,
        ..params(Model::Quasi2d, 27.3)
    };
    let (e_n, tc) = drop_on_base(p.clone(), 20.0);
    assert!((p.restitution(1.0) - 0.464).abs() < 5e-4);
    assert!((e_n - 0.464).abs() < 3e-3, "grain–wall e_n = {e_n}");
    assert!((tc / p.collision_time(1.0) - 1.0).abs() < 0.03, "t_c = {tc}");
    // At the paper's dt the discretization error stays below 0.01 as for pairs.
    let (e_n, _) = drop_on_base(params(Model::Quasi2d, 27.3), 20.0);
    assert!((e_n - 0.464).abs() < 0.01, "grain–wall e_n at dt = 1e-4: {e_n}");
}

#[test]
fn undamped_collision_conserves_energy() {
    // Verlet's energy error over a contact is O((ω dt)²); at dt = 1e-6 (ω dt = 4.5e-4) it is far below 1e-6.
    let p = Params {
        gravity: 0.0,
        gamma_n: 0.0,
        gamma_t: 0.0,
        dt: 1e-6,
        ..params(Model::Quasi2d, 27.3)
    };
    let (e_n, _, ke0, ke1) = head_on(p, 1.0);
    assert!(
        ((ke1 - ke0) / ke0).abs() < 1e-6,
        "relative KE change {}",
        (ke1 - ke0) / ke0
    );
    assert!((e_n - 1.0).abs() < 1e-6, "e_n = {e_n}");
}

#[test]
fn undamped_collision_at_default_step_conserves_energy_to_verlet_accuracy() {
    // At the paper's dt = 1e-4 the symplectic error is bounded by ~(ω dt)²/8 = 2.5e-3 and does not grow.
    let p = Params {
        gravity: 0.0,
        gamma_n: 0.0,
        gamma_t: 0.0,
        ..params(Model::Quasi2d, 27.3)
    };
    let (_, _, ke0, ke1) = head_on(p, 1.0);
    assert!(
        ((ke1 - ke0) / ke0).abs() < 2.5e-3,
        "relative KE change {}",
        (ke1 - ke0) / ke0
    );
}

#[test]
fn free_flight_matches_parabola() {
    let p = params(Model::Quasi2d, 27.3);
    let (x0, z0, vx, vz) = (3.0, 20.0, 0.7, 1.3);
    let mut e = Engine::new(p.clone(), &[v3(x0, 0.55, z0)], 1).unwrap();
    e.set_velocity(0, v3(vx, 0.0, vz));
    let steps = 30_000u64;
    let mut worst = 0.0f64;
    for s in 1..=steps {
        e.step().unwrap();
        if s % 1000 == 0 {
            let t = s as f64 * p.dt;
            let k = e.kinematics()[0];
            let dz = k.x.z - (z0 + vz * t - 0.5 * t * t);
            let dx = k.x.x - (x0 + vx * t);
            worst = worst.max(dz.abs()).max(dx.abs()).max((k.v.z - (vz - t)).abs());
        }
    }
    // Velocity Verlet is exact for a constant force: only rounding remains.
    assert!(worst < 1e-10, "largest deviation from the parabola {worst}");
}

#[test]
fn dissipative_collisions_converge_at_first_order_in_the_time_step() {
    // Velocity Verlet evaluates the dashpots with half-step velocities, so restitution and friction carry
    // an O(δt) error (LAMMPS's `fix nve/sphere` does the same). Halving δt must halve the error: a ratio
    // near 2, not 1 (no convergence) nor 4 (second order). Averaged over 32 contact phases.
    let base = params(Model::Quasi2d, 27.3);
    let dts = [2e-4, 1e-4, 5e-5, 2.5e-5];
    let runs: Vec<_> = dts.iter().map(|&dt| collisions(&base, dt, 32).unwrap()).collect();
    let (e_pair, e_wall) = (base.restitution(0.5), base.restitution(1.0));
    let pair: Vec<f64> = runs.iter().map(|r| r.e_pair - e_pair).collect();
    let wall: Vec<f64> = runs.iter().map(|r| r.e_wall - e_wall).collect();
    // The oblique impact has no closed form: successive differences f(2δt) − f(δt) halve at first order.
    let diffs = |f: &dyn Fn(&tapas::sim::collision::CollisionOutcome) -> f64| -> Vec<f64> {
        runs.windows(2).map(|w| f(&w[0]) - f(&w[1])).collect()
    };
    let tangential = diffs(&|r| r.tangential);
    let rim_speed = diffs(&|r| r.rim_speed);
    for (name, err) in [
        ("e_n grain–grain", &pair),
        ("e_n grain–wall", &wall),
        ("v_t'/v_t", &tangential),
        ("ω r / v_t", &rim_speed),
    ] {
        for w in err.windows(2) {
            let ratio = w[0] / w[1];
            assert!(
                (1.3..3.0).contains(&ratio),
                "{name}: errors {err:?}, ratio {ratio} on halving δt"
            );
        }
    }
    // At the paper's step: the restitutions 0.2–0.3 % below the closed forms (measured −0.0013, −0.0015).
    assert!(
        pair[1] < 0.0 && pair[1] > -2e-3,
        "e_n grain–grain error {}",
        pair[1]
    );
    assert!(
        wall[1] < 0.0 && wall[1] > -2e-3,
        "e_n grain–wall error {}",
        wall[1]
    );
}
