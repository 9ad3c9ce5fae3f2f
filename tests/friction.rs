//! Friction of a solid sphere (I = 2/5 m r²) on the base against rigid-body mechanics.

mod common;

use common::{params, resting_grain, v3};
use tapas::sim::Model;

#[test]
fn sliding_sphere_ends_rolling_at_five_sevenths() {
    let mut e = resting_grain(params(Model::Quasi2d, 27.3));
    let v0 = 1.0;
    e.set_velocity(0, v3(v0, 0.0, 0.0));
    // Sliding lasts 2 v0 / (7 μ g) = 0.57; run well past it.
    e.run(30_000).unwrap();
    let k = e.kinematics()[0];
    assert!(
        (k.v.x / (5.0 / 7.0 * v0) - 1.0).abs() < 0.01,
        "final v = {}",
        k.v.x
    );
    // Rolling: ω_y r = v_x.
    assert!(
        (k.omega.y * 0.5 - k.v.x).abs() < 0.01 * v0,
        "ω r = {}, v = {}",
        k.omega.y * 0.5,
        k.v.x
    );
}

/// Pushes the resting grain at its centre with force `f` along x; returns (a, α) fitted between
/// t = 0.5 and t = 1.5 after the push starts (the tangential spring's transient has died by then).
fn push(f: f64) -> (f64, f64) {
    let mut e = resting_grain(params(Model::Quasi2d, 27.3));
    e.set_external_force(0, v3(f, 0.0, 0.0));
    e.run(5000).unwrap();
    let k0 = e.kinematics()[0];
    e.run(10_000).unwrap();
    let k1 = e.kinematics()[0];
    let t = 10_000.0 * e.params().dt;
    ((k1.v.x - k0.v.x) / t, (k1.omega.y - k0.omega.y) / t)
}

#[test]
fn pushed_sphere_rolls_below_the_slip_threshold() {
    // Threshold F* = (7/2) μ m g = 1.75; below it a = 5F/(7m) and α = a/r.
    for f in [0.5, 1.2] {
        let (a, alpha) = push(f);
        let expect = 5.0 * f / 7.0;
        assert!(
            (a / expect - 1.0).abs() < 0.01,
            "F = {f}: a = {a}, expected {expect}"
        );
        assert!(
            (alpha * 0.5 / expect - 1.0).abs() < 0.01,
            "F = {f}: α r = {}",
            alpha * 0.5
        );
    }
}

#[test]
fn pushed_sphere_slides_above_the_slip_threshold() {
    // Above F*: a = (F − μ m g)/m, α = μ m g r / I = 0.5 · 0.5 / 0.1 = 2.5.
    for f in [2.5, 4.0] {
        let (a, alpha) = push(f);
        let expect = f - 0.5;
        assert!(
            (a / expect - 1.0).abs() < 0.01,
            "F = {f}: a = {a}, expected {expect}"
        );
        assert!(
            (alpha / 2.5 - 1.0).abs() < 0.01,
            "F = {f}: α = {alpha}, expected 2.5"
        );
    }
}
