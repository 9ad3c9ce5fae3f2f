//! The cell: base, side walls and front/back walls moving as one rigid body (paper Sec. III A, docs/model.md).
//!
//! The cell's vertical displacement is z_cell(t) = A sin(ω (t − t0)) during one period after the tap starts at
//! t0, and 0 otherwise. Walls are planes; a wall's velocity is the cell's, (0, 0, ż_cell), so the side and
//! front/back walls act on grains through friction only.

use nalgebra::Vector3;

/// The walls, used as indices into per-grain wall slots (contact tables code them as `io::schema::wall`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum Wall {
    /// The base, z = z_cell.
    Base = 0,
    /// The left side wall, x = 0.
    Left = 1,
    /// The right side wall, x = L.
    Right = 2,
    /// The front wall, y = 0 (quasi-2D model only).
    Front = 3,
    /// The back wall, y = thickness (quasi-2D model only).
    Back = 4,
}

/// Number of walls.
pub const N_WALLS: usize = 5;
/// All walls in index order.
pub const WALLS: [Wall; N_WALLS] = [Wall::Base, Wall::Left, Wall::Right, Wall::Front, Wall::Back];

impl Wall {
    /// The wall's name.
    pub fn name(self) -> &'static str {
        match self {
            Wall::Base => "base",
            Wall::Left => "left",
            Wall::Right => "right",
            Wall::Front => "front",
            Wall::Back => "back",
        }
    }
}

/// The cell's motion: at rest, or one sine cycle starting at a given step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Drive {
    /// The cell is at rest at z_cell = 0.
    Rest,
    /// One cycle z_cell = A sin(ω (t − t0)), t0 = `start_step` · dt, for `cycle_steps` steps.
    Tap {
        /// Step at which the cycle starts.
        start_step: u64,
        /// Amplitude A [d].
        amplitude: f64,
        /// Angular frequency ω [sqrt(g/d)].
        omega: f64,
        /// Steps in one period: round(2π/(ω dt)) as in the LAMMPS reference input.
        cycle_steps: u64,
    },
}

impl Drive {
    /// A tap starting at `start_step` with amplitude `amplitude` and angular frequency `omega`.
    pub fn tap(start_step: u64, amplitude: f64, omega: f64, dt: f64) -> Drive {
        let cycle_steps = (2.0 * std::f64::consts::PI / (omega * dt)).round() as u64;
        Drive::Tap {
            start_step,
            amplitude,
            omega,
            cycle_steps,
        }
    }

    /// Cell displacement at step `step`.
    #[inline]
    pub fn z(&self, step: u64, dt: f64) -> f64 {
        match *self {
            Drive::Rest => 0.0,
            Drive::Tap {
                start_step,
                amplitude,
                omega,
                cycle_steps,
            } => {
                if step < start_step || step >= start_step + cycle_steps {
                    0.0
                } else {
                    amplitude * (omega * ((step - start_step) as f64 * dt)).sin()
                }
            }
        }
    }

    /// Cell velocity entering the contacts evaluated at step `step`: the backward difference
    /// (z(step) − z(step−1))/dt, as LAMMPS's moving region gives it. It is the exact mean velocity over the
    /// last step, consistent with the half-step grain velocities of velocity Verlet, and it makes the tap
    /// start with the jump 0 → Aω of the paper's literal A sin ωt.
    #[inline]
    pub fn velocity(&self, step: u64, dt: f64) -> f64 {
        match *self {
            Drive::Rest => 0.0,
            Drive::Tap { .. } if step == 0 => 0.0,
            Drive::Tap { .. } => (self.z(step, dt) - self.z(step - 1, dt)) / dt,
        }
    }

    /// Whether the cycle is over (or there is none) at `step`.
    pub fn finished(&self, step: u64) -> bool {
        match *self {
            Drive::Rest => true,
            Drive::Tap {
                start_step,
                cycle_steps,
                ..
            } => step >= start_step + cycle_steps,
        }
    }
}

/// Geometry of the cell.
#[derive(Debug, Clone, Copy)]
pub struct Cell {
    /// Width L.
    pub width: f64,
    /// Thickness (front/back wall distance).
    pub thickness: f64,
    /// Whether the front/back walls exist (quasi-2D model).
    pub has_front_back: bool,
}

impl Cell {
    /// Signed distance from the grain centre `x` to wall `w` and the wall's unit normal pointing into the cell,
    /// for a cell displaced by `z_cell`.
    #[inline(always)]
    pub fn distance(&self, w: Wall, x: &Vector3<f64>, z_cell: f64) -> (f64, Vector3<f64>) {
        match w {
            Wall::Base => (x.z - z_cell, Vector3::z()),
            Wall::Left => (x.x, Vector3::x()),
            Wall::Right => (self.width - x.x, -Vector3::x()),
            Wall::Front => (x.y, Vector3::y()),
            Wall::Back => (self.thickness - x.y, -Vector3::y()),
        }
    }

    /// The walls present in this cell.
    pub fn walls(&self) -> &'static [Wall] {
        if self.has_front_back { &WALLS } else { &WALLS[..3] }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tap_is_one_sine_cycle() {
        let dt = 1e-4;
        let omega = 2.0934;
        let d = Drive::tap(100, 0.5, omega, dt);
        let Drive::Tap { cycle_steps, .. } = d else {
            panic!()
        };
        assert_eq!(cycle_steps, 30014);
        assert_eq!(d.z(99, dt), 0.0);
        assert_eq!(d.z(100, dt), 0.0);
        assert!((d.velocity(101, dt) - 0.5 * omega).abs() < 1e-4);
        let quarter = 100 + cycle_steps / 4;
        assert!((d.z(quarter, dt) - 0.5).abs() < 1e-6);
        assert_eq!(d.z(100 + cycle_steps, dt), 0.0);
        assert!(d.finished(100 + cycle_steps) && !d.finished(99 + cycle_steps));
    }
}
