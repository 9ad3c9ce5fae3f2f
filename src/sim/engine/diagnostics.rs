//! What the engine reports about its state (kinetic energy, centre of mass, wall loads, the contact list)
//! and the errors naming the grains at fault (non-finite state, overlap, bad initial positions).

use nalgebra::Vector3;

use super::Kinematics;
use super::{Body, ContactRecord, Engine, INITIAL_OVERLAP_TOLERANCE, KineticEnergy};
use crate::error::{Error, Result};
use crate::sim::cell::{Cell, N_WALLS, WALLS};
use crate::sim::params::{INERTIA, MASS, RADIUS};

impl Engine {
    /// Mean kinetic energy per grain.
    pub fn kinetic_energy(&self) -> KineticEnergy {
        let (mut t, mut r) = (0.0, 0.0);
        for k in &self.kin {
            t += k.v.norm_squared();
            r += k.omega.norm_squared();
        }
        let n = self.kin.len() as f64;
        KineticEnergy {
            translational: 0.5 * MASS * t / n,
            rotational: 0.5 * INERTIA * r / n,
        }
    }

    /// Centre-of-mass height.
    pub fn center_of_mass_z(&self) -> f64 {
        self.kin.iter().map(|k| k.x.z).sum::<f64>() / self.kin.len() as f64
    }

    /// Total force of each wall on the grains, summed in grain order.
    pub fn wall_loads(&self) -> [Vector3<f64>; N_WALLS] {
        let mut out = [Vector3::zeros(); N_WALLS];
        for s in &self.walls {
            for (o, f) in out.iter_mut().zip(s.wall.iter().map(|c| &c.force)) {
                *o += f;
            }
        }
        out
    }

    /// Every contact of the current state (grain–grain with i < j, then grain–wall per grain).
    pub fn contacts(&self) -> Vec<ContactRecord> {
        let mut out = Vec::new();
        for p in &self.nlist.pairs {
            if p.overlap > 0.0 {
                let xi = self.kin[p.i as usize].x;
                let n = (xi - self.kin[p.j as usize].x).normalize();
                out.push(ContactRecord {
                    i: p.i,
                    other: Body::Grain(p.j),
                    point: xi - n * (RADIUS - 0.5 * p.overlap),
                    normal: p.force - p.tangential,
                    tangential: p.tangential,
                    overlap: p.overlap,
                });
            }
        }
        let z_cell = self.cell_z();
        for (i, s) in self.walls.iter().enumerate() {
            for &w in self.cell.walls() {
                let k = w as usize;
                let s = &s.wall[k];
                if s.overlap > 0.0 {
                    let (_, n) = self.cell.distance(w, &self.kin[i].x, z_cell);
                    out.push(ContactRecord {
                        i: i as u32,
                        other: Body::Wall(w),
                        point: self.kin[i].x - n * (RADIUS - 0.5 * s.overlap),
                        normal: s.force - s.tangential,
                        tangential: s.tangential,
                        overlap: s.overlap,
                    });
                }
            }
        }
        out
    }

    /// [`Engine::contacts`] with grains by label (`Engine::renumber_in_space`): grain–grain with i < j in
    /// label order, then grain–wall per grain, as `contacts` gives them for an engine never renumbered. A
    /// pair whose labels swap order is seen from its other grain (the forces change sign; the contact
    /// point, midway through the overlap, and the overlap do not).
    pub fn contacts_by_label(&self) -> Vec<ContactRecord> {
        let l = &self.labels;
        let (mut pairs, mut walls) = (Vec::new(), Vec::new());
        for c in self.contacts() {
            let i = l[c.i as usize];
            match c.other {
                Body::Grain(j) if i < l[j as usize] => pairs.push(ContactRecord {
                    i,
                    other: Body::Grain(l[j as usize]),
                    ..c
                }),
                Body::Grain(j) => pairs.push(ContactRecord {
                    i: l[j as usize],
                    other: Body::Grain(i),
                    normal: -c.normal,
                    tangential: -c.tangential,
                    ..c
                }),
                Body::Wall(_) => walls.push(ContactRecord { i, ..c }),
            }
        }
        let partner = |c: &ContactRecord| match c.other {
            Body::Grain(j) => j,
            Body::Wall(_) => 0,
        };
        pairs.sort_by_key(|c| (c.i, partner(c)));
        // Stable: a grain's wall contacts keep the cell's order of walls.
        walls.sort_by_key(|c| c.i);
        pairs.extend(walls);
        pairs
    }

    pub(super) fn non_finite_error(&self) -> Error {
        let bad: Vec<usize> = self
            .kin
            .iter()
            .enumerate()
            .filter(|(_, k)| {
                !(k.x
                    .iter()
                    .chain(k.v.iter())
                    .chain(k.omega.iter())
                    .all(|c| c.is_finite()))
            })
            .map(|(i, _)| i)
            .take(10)
            .collect();
        Error::Unstable {
            step: self.step,
            time: self.time(),
            what: format!("non-finite state of grain(s) {bad:?}"),
        }
    }

    pub(super) fn overlap_error(&self) -> Error {
        let lim = self.params.max_overlap;
        let mut what = Vec::new();
        for p in &self.nlist.pairs {
            if p.overlap > lim || p.overlap.is_nan() {
                what.push(format!(
                    "grains {} and {} overlap by {:.4e} d",
                    p.i, p.j, p.overlap
                ));
            }
        }
        for (i, s) in self.walls.iter().enumerate() {
            for w in WALLS {
                let o = s.wall[w as usize].overlap;
                if o > lim || o.is_nan() {
                    what.push(format!("grain {i} overlaps the {} wall by {o:.4e} d", w.name()));
                }
            }
        }
        what.truncate(10);
        Error::Unstable {
            step: self.step,
            time: self.time(),
            what: format!("{} (limit {lim} d)", what.join("; ")),
        }
    }
}

pub(super) fn check_initial(kin: &[Kinematics], cell: &Cell) -> Result<()> {
    for (i, k) in kin.iter().enumerate() {
        if !k.x.iter().all(|c| c.is_finite()) {
            return Err(Error::InitialState(format!(
                "grain {i} has a non-finite position {:?}",
                k.x.as_slice()
            )));
        }
        for &w in cell.walls() {
            let (d, _) = cell.distance(w, &k.x, 0.0);
            if RADIUS - d > INITIAL_OVERLAP_TOLERANCE {
                return Err(Error::InitialState(format!(
                    "grain {i} at ({:.4}, {:.4}, {:.4}) overlaps the {} wall by {:.4e} d (tolerance {INITIAL_OVERLAP_TOLERANCE} d)",
                    k.x.x,
                    k.x.y,
                    k.x.z,
                    w.name(),
                    RADIUS - d
                )));
            }
        }
    }
    Ok(())
}
