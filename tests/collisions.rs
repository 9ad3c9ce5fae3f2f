//! Binary collisions and free flight against closed-form results (docs/model.md).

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
        let touching = e.wall_slots()[0].wall[base].overlap > 0.0;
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

/// The closed-form restitution of the linear spring–dashpot (docs/model.md), from the contact parameters of
/// `Params::default()` (k_n = 1e5, γ_n = 150 per unit effective mass): e_n = exp(−(γ_n/2) t_c) with
/// t_c = π / sqrt(k_n/m_eff − γ_n²/4).
fn closed_form(m_eff: f64) -> (f64, f64) {
    let (kn, gamma_n) = (1e5, 150.0);
    let tc = std::f64::consts::PI / (kn / m_eff - 0.25 * gamma_n * gamma_n).sqrt();
    ((-0.5 * gamma_n * tc).exp(), tc)
}

/// The integrator's own answer, independent of the engine: the normal overlap δ of one contact stepped by
/// velocity Verlet with the dashpot on the half-step velocity (docs/model.md, LAMMPS `fix nve/sphere`),
/// δ'' = g − (k_n/m_eff) δ − γ_n δ' while δ > 0 and g (pushing into the contact) otherwise. Starts at
/// overlap `delta` (negative: a gap) and approach speed `u`; returns (restitution −v_out/v_in measured as
/// `head_on` and `drop_on_base` do, steps in contact).
fn verlet_contact(m_eff: f64, dt: f64, g: f64, mut delta: f64, u: f64) -> (f64, u64) {
    let (kn, gamma_n) = (1e5, 150.0);
    // d = dδ/dt, positive while approaching; a = d'' including gravity pushing into the contact.
    let (mut d, mut a) = (u, g);
    let (mut v_in, mut steps) = (None, 0u64);
    loop {
        let d_before = d;
        let half = d + 0.5 * dt * a;
        delta += dt * half;
        a = if delta > 0.0 {
            g - kn / m_eff * delta - gamma_n * half
        } else {
            g
        };
        d = half + 0.5 * dt * a;
        if delta > 0.0 {
            steps += 1;
            v_in.get_or_insert(d_before);
        } else if let Some(v_in) = v_in {
            return (-d / v_in, steps);
        }
    }
}

// The closed forms are continuous-time results; velocity Verlet with a dashpot that switches on at first
// touch has an O(dt) error in e_n. At dt = 1e-5 it is +1.6e-4 (measured, as the recurrence above gives), so the
// closed-form check runs there; at the paper's dt = 1e-4 the engine is checked against the recurrence.

#[test]
fn head_on_grain_grain_restitution_and_duration() {
    let p = Params {
        gravity: 0.0,
        dt: 1e-5,
        ..params(Model::Quasi2d, 27.3)
    };
    let (e_n, tc, _, _) = head_on(p.clone(), 1.0);
    let (exact, exact_tc) = closed_form(0.5);
    eprintln!(
        "grain–grain at dt = 1e-5: e_n = {e_n:.6}, t_c = {tc:.4e}; closed form {exact:.6}, {exact_tc:.4e}"
    );
    assert!((exact - 0.5860).abs() < 1e-4 && (exact_tc - 7.1257e-3).abs() < 1e-7);
    assert!((p.restitution(0.5) - exact).abs() < 1e-12);
    assert!((p.collision_time(0.5) - exact_tc).abs() < 1e-15);
    // Measured +1.6e-4 from the closed form: O(dt) discretization, well inside 1e-3 (0.17 %).
    assert!((e_n - exact).abs() < 1e-3, "e_n = {e_n}, closed form {exact}");
    // Contact steps counted in whole steps: at most one step (0.14 %) from t_c.
    assert!(
        (tc - exact_tc).abs() <= p.dt * (1.0 + 1e-9),
        "t_c = {tc}, closed form {exact_tc}"
    );
}

#[test]
fn head_on_restitution_at_the_paper_time_step() {
    // dt = 1e-4 (71 steps per contact). The gap is a whole number of steps' travel, so the contact begins
    // exactly one step's travel deep, where the contact ends one step early: e_n = 0.5936 in 70 steps,
    // +1.3 % from the closed form; any other phase gives 0.5847 in 71 (`tapas levers --collisions`).
    let p = Params {
        gravity: 0.0,
        ..params(Model::Quasi2d, 27.3)
    };
    let (e_n, tc, _, _) = head_on(p.clone(), 1.0);
    let (recurrence, steps) = verlet_contact(0.5, p.dt, 0.0, 0.0, 1.0);
    eprintln!(
        "grain–grain at dt = 1e-4: e_n = {e_n:.6} in {tc:.4e}; recurrence {recurrence:.6} in {steps} steps"
    );
    assert!((recurrence - 0.59364).abs() < 1e-5 && steps == 70);
    assert!(
        (e_n - recurrence).abs() < 1e-6,
        "e_n = {e_n}, recurrence {recurrence}"
    );
    assert!((tc - steps as f64 * p.dt).abs() < 1e-9, "t_c = {tc}");
    // Every other phase: the generic value.
    let (generic, steps) = verlet_contact(0.5, p.dt, 0.0, -0.5e-4, 1.0);
    assert!(
        (generic - 0.58473).abs() < 1e-5 && steps == 71,
        "{generic} in {steps}"
    );
}

#[test]
fn grain_dropped_on_base_restitution() {
    // Falls from z = 20: impact speed 6.2, so gravity during the 0.01-long contact shifts e_n by < 1e-3;
    // the Verlet recurrence includes gravity and the fall, so the engine must match it to rounding.
    let p = Params {
        dt: 1e-5,
        ..params(Model::Quasi2d, 27.3)
    };
    let (e_n, tc) = drop_on_base(p.clone(), 20.0);
    let (exact, exact_tc) = closed_form(1.0);
    let (recurrence, steps) = verlet_contact(1.0, p.dt, 1.0, 0.5 - 20.0, 0.0);
    eprintln!(
        "grain–wall at dt = 1e-5: e_n = {e_n:.6}, t_c = {tc:.4e}; closed form {exact:.6}, {exact_tc:.4e}; \
         recurrence {recurrence:.6} in {steps} steps"
    );
    assert!((exact - 0.4644).abs() < 1e-4);
    assert!((p.restitution(1.0) - exact).abs() < 1e-12);
    assert!(
        (e_n - recurrence).abs() < 1e-6,
        "grain–wall e_n = {e_n}, recurrence {recurrence}"
    );
    // Measured −6.5e-4 from the closed form (discretization and gravity), inside 1e-3 (0.2 %).
    assert!(
        (e_n - exact).abs() < 1e-3,
        "grain–wall e_n = {e_n}, closed form {exact}"
    );
    assert!(
        (tc - steps as f64 * p.dt).abs() < 1e-9,
        "t_c = {tc}, {steps} steps"
    );
    assert!(
        (tc - exact_tc).abs() < 0.005 * exact_tc,
        "t_c = {tc}, closed form {exact_tc}"
    );
    // At the paper's dt: the engine against the recurrence, and both 2.1e-3 (0.45 %) below the closed form
    // for this fall's contact phase.
    let p = params(Model::Quasi2d, 27.3);
    let (e_n, _) = drop_on_base(p.clone(), 20.0);
    let (recurrence, _) = verlet_contact(1.0, p.dt, 1.0, 0.5 - 20.0, 0.0);
    eprintln!("grain–wall at dt = 1e-4: e_n = {e_n:.6}, recurrence {recurrence:.6}");
    assert!(
        (e_n - recurrence).abs() < 1e-6,
        "grain–wall e_n at dt = 1e-4: {e_n}, recurrence {recurrence}"
    );
    assert!(
        (e_n - exact + 2.1e-3).abs() < 1e-4,
        "grain–wall e_n at dt = 1e-4: {e_n}, closed form {exact}"
    );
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
