//! Helpers shared by the integration tests.
#![allow(dead_code)]

pub mod corrupt;

use nalgebra::Vector3;
use tapas::sim::pack::{DEFAULT_AREA_FRACTION, StaticCriterion, random_column, settle};
use tapas::sim::{Engine, Model, Params};

/// ω of the paper's 33 Hz tap with d = 1 mm, in reduced units.
pub fn omega() -> f64 {
    2.0 * std::f64::consts::PI * 33.0 * (1e-3f64 / 9.81).sqrt()
}

/// Default parameters with width `width` and model `model`.
pub fn params(model: Model, width: f64) -> Params {
    Params {
        model,
        width,
        ..Params::default()
    }
}

/// A poured and settled pack; panics if the settle does not reach the criterion within `cap` steps.
pub fn settled(params: Params, n: usize, seed: u64, cap: u64) -> Engine {
    let pos = random_column(&params, n, seed, DEFAULT_AREA_FRACTION).unwrap();
    let mut e = Engine::new(params, &pos, 1).unwrap();
    let out = settle(&mut e, &StaticCriterion::default(), cap, |_| {}).unwrap();
    assert!(out.reached, "pack did not settle in {cap} steps");
    e
}

/// A grain resting on the base at its static overlap m g / k_n, settled for 2000 steps.
pub fn resting_grain(params: Params) -> Engine {
    let z = 0.5 - 1.0 / params.kn;
    let mut e = Engine::new(params, &[v3(5.0, 0.55, z)], 1).unwrap();
    e.run(2000).unwrap();
    e
}

/// A poured pack after `steps` steps (not settled).
pub fn poured(params: Params, n: usize, seed: u64, steps: u64, threads: usize) -> Engine {
    let pos = random_column(&params, n, seed, DEFAULT_AREA_FRACTION).unwrap();
    let mut e = Engine::new(params, &pos, threads).unwrap();
    e.run(steps).unwrap();
    e
}

/// Bit patterns of every float of the state, for exact comparisons.
pub fn state_bits(e: &Engine) -> Vec<u64> {
    let mut out = Vec::new();
    for k in e.kinematics() {
        for v in [k.x, k.v, k.omega] {
            out.extend(v.iter().map(|c| c.to_bits()));
        }
    }
    for p in e.pairs() {
        out.extend(p.history.iter().map(|c| c.to_bits()));
    }
    for w in e.wall_slots() {
        for c in &w.wall {
            out.extend(c.history.iter().map(|x| x.to_bits()));
        }
    }
    out
}

/// A vector from components.
pub fn v3(x: f64, y: f64, z: f64) -> Vector3<f64> {
    Vector3::new(x, y, z)
}

/// Copies the directory tree `src` to `dst` (created), files and folders.
pub fn copy_tree(src: &std::path::Path, dst: &std::path::Path) {
    std::fs::create_dir_all(dst).unwrap();
    for e in std::fs::read_dir(src).unwrap() {
        let p = e.unwrap().path();
        let to = dst.join(p.file_name().unwrap());
        if p.is_dir() {
            copy_tree(&p, &to);
        } else {
            std::fs::copy(&p, &to).unwrap();
        }
    }
}

/// Whether the tests run as root (needed to mount a small tmpfs for the full-disk tests; CI runs as root).
pub fn is_root() -> bool {
    std::process::Command::new("id")
        .arg("-u")
        .output()
        .map(|o| o.stdout.starts_with(b"0\n"))
        .unwrap_or(false)
}
