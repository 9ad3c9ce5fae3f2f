//! A brute-force O(N²) force evaluation with the same contact law, the reference the neighbour-list
//! engine is tested against. Not used by the engine.

use std::collections::BTreeMap;

use nalgebra::Vector3;

use super::cell::{Cell, Drive};
use super::contact::{ContactInput, ContactLaw, pair_geometry};
use super::engine::{Engine, Kinematics, Loads};
use super::params::{DIAMETER, MASS, Model, RADIUS};

/// Forces and torques on every grain of `engine`'s current state, from every pair (i < j) and every wall,
/// with tangential histories taken from `pair_history` (keyed by (i, j)) and `wall_history` and updated as
/// one engine step would. Summation order differs from the engine's, so agreement is to rounding.
pub fn brute_force_loads(
    engine: &Engine,
    pair_history: &mut BTreeMap<(u32, u32), Vector3<f64>>,
    wall_history: &mut [[Vector3<f64>; super::cell::N_WALLS]],
) -> Vec<Loads> {
    let p = engine.params();
    let law = ContactLaw::of(p);
    let cell = Cell {
        width: p.width,
        thickness: p.thickness,
        has_front_back: p.model == Model::Quasi2d,
    };
    let kin: &[Kinematics] = engine.kinematics();
    let drive: Drive = engine.drive();
    let (z_cell, v_cell) = (
        drive.z(engine.step_index(), p.dt),
        drive.velocity(engine.step_index(), p.dt),
    );
    let n = kin.len();
    let mut out = vec![
        Loads {
            force: Vector3::new(0.0, 0.0, -MASS * p.gravity),
            torque: Vector3::zeros()
        };
        n
    ];
    for i in 0..n {
        for j in i + 1..n {
            let key = (i as u32, j as u32);
            let Some((normal, overlap)) = pair_geometry(&kin[i].x, &kin[j].x, DIAMETER) else {
                pair_history.remove(&key);
                continue;
            };
            let input = ContactInput {
                normal,
                overlap,
                rel_velocity: kin[i].v - kin[j].v,
                omega_sum: kin[i].omega + kin[j].omega,
                m_eff: 0.5 * MASS,
            };
            let h = pair_history.entry(key).or_insert_with(Vector3::zeros);
            let f = law.force(&input, h, p.dt, true);
            let tq = f.torque;
            out[i].force += f.normal + f.tangential;
            out[j].force -= f.normal + f.tangential;
            out[i].torque += tq;
            out[j].torque += tq;
        }
    }
    for i in 0..n {
        for &w in cell.walls() {
            let (dist, normal) = cell.distance(w, &kin[i].x, z_cell);
            let h = &mut wall_history[i][w as usize];
            if dist >= RADIUS {
                *h = Vector3::zeros();
                continue;
            }
            let input = ContactInput {
                normal,
                overlap: RADIUS - dist,
                rel_velocity: kin[i].v - Vector3::new(0.0, 0.0, v_cell),
                omega_sum: kin[i].omega,
                m_eff: MASS,
            };
            let f = law.force(&input, h, p.dt, true);
            out[i].force += f.normal + f.tangential;
            out[i].torque += f.torque;
        }
    }
    out
}
