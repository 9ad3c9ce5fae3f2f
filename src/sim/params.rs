//! Model parameters of the tapped cell (docs/model.md, the paper's Sec. II) and their validation.
//!
//! Reduced units throughout: grain diameter d = 1, mass m = 1, gravity g = 1, time sqrt(d/g).

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// Which geometric model the engine integrates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Model {
    /// The paper's cell: spheres between front/back walls at y = 0 and y = `thickness`.
    Quasi2d,
    /// Spheres held in the plane y = thickness/2: no front/back walls, y, v_y, ω_x, ω_z held at zero.
    /// A faster option, not the paper's model.
    Planar,
}

impl Model {
    /// The name used in files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Model::Quasi2d => "quasi2d",
            Model::Planar => "planar",
        }
    }
}

/// Physical parameters of grains, contacts and cell. Defaults are the paper's (Sec. II) read as LAMMPS
/// `gran/hooke/history` inputs, as in docs/model.md.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Params {
    /// Geometric model.
    pub model: Model,
    /// Cell width L (side walls at x = 0 and x = L) [d].
    pub width: f64,
    /// Cell thickness (front/back walls at y = 0 and y = thickness) [d]; the paper: 1.1.
    pub thickness: f64,
    /// Normal spring constant k_n [m g / d]; paper: 1e5.
    pub kn: f64,
    /// Tangential spring constant k_t [m g / d]; paper: (2/7) k_n.
    pub kt: f64,
    /// Normal damping γ_n per unit effective mass [1/time]; paper: 150.
    pub gamma_n: f64,
    /// Tangential damping γ_t per unit effective mass [1/time]; paper: 100.
    pub gamma_t: f64,
    /// Coulomb friction coefficient μ; paper: 0.5.
    pub mu: f64,
    /// Time step [sqrt(d/g)]; paper: 1e-4.
    pub dt: f64,
    /// Verlet-list skin [d]: pairs closer than d + skin are listed (LAMMPS `neighbor 0.2 bin`).
    pub skin: f64,
    /// Gravity g [reduced]; 1 in reduced units, settable to 0 for collision tests.
    pub gravity: f64,
    /// Overlap at which the run is stopped as unphysical [d].
    pub max_overlap: f64,
    /// Jump over contact-free flight in one exact parabolic update instead of stepping (module `flight`):
    /// the same trajectory up to rounding, fewer steps after strong taps.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub ballistic: bool,
    /// The same per grain, with the cell at rest: a grain with no listed neighbour moves on its parabola,
    /// computed from its state at the list build and not stepped, until the next build or until it could
    /// reach a wall (module `flight`). The same trajectory up to rounding; cheaper flight after strong taps.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub ballistic_grains: bool,
    /// Evaluate the contact law with the velocities predicted at the end of the step,
    /// v_{n+1/2} + (δt/2) a_n, instead of the half-step velocities of velocity Verlet (LAMMPS
    /// `fix nve/sphere`, the paper's scheme). The dashpots' lag of δt/2 goes, and the normal restitution's
    /// error becomes second order in δt (`tapas levers --collisions`); the history still grows by v_t δt,
    /// now with the predicted v_t. Not the paper's scheme: an opt-in measured in `tapas levers`.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub predicted_velocity: bool,
}

/// Grain diameter (the unit of length).
pub const DIAMETER: f64 = 1.0;
/// Grain radius: the lever arm of contact forces (LAMMPS convention, docs/model.md).
pub const RADIUS: f64 = 0.5 * DIAMETER;
/// Grain mass (the unit of mass).
pub const MASS: f64 = 1.0;
/// Moment of inertia of a solid sphere, (2/5) m r² = 0.1.
pub const INERTIA: f64 = 0.4 * MASS * RADIUS * RADIUS;

impl Default for Params {
    fn default() -> Self {
        let kn = 1.0e5;
        Params {
            model: Model::Quasi2d,
            width: 27.3,
            thickness: 1.1,
            kn,
            kt: 2.0 / 7.0 * kn,
            gamma_n: 150.0,
            gamma_t: 100.0,
            mu: 0.5,
            dt: 1.0e-4,
            skin: 0.2,
            gravity: 1.0,
            max_overlap: 0.1,
            ballistic: false,
            ballistic_grains: false,
            predicted_velocity: false,
        }
    }
}

impl Params {
    /// Duration of a binary collision of the undamped-at-start linear spring–dashpot,
    /// t_c = π / sqrt(k_n/m_eff − γ_n²/4) (docs/model.md), for effective mass `m_eff`.
    /// Returns infinity when the contact is overdamped.
    pub fn collision_time(&self, m_eff: f64) -> f64 {
        let w2 = self.kn / m_eff - 0.25 * self.gamma_n * self.gamma_n;
        if w2 <= 0.0 {
            f64::INFINITY
        } else {
            std::f64::consts::PI / w2.sqrt()
        }
    }

    /// Normal restitution coefficient e_n = exp(−(γ_n/2) t_c) for effective mass `m_eff`.
    pub fn restitution(&self, m_eff: f64) -> f64 {
        (-0.5 * self.gamma_n * self.collision_time(m_eff)).exp()
    }

    /// Checks every parameter; the error names the parameter, its value and the allowed range.
    pub fn validate(&self) -> Result<()> {
        let bad = |name: &str, value: f64, allowed: &str| -> Result<()> {
            Err(Error::Parameter {
                name: name.to_string(),
                value: value.to_string(),
                allowed: allowed.to_string(),
            })
        };
        let finite_pos = [
            ("kn", self.kn),
            ("dt", self.dt),
            ("thickness", self.thickness),
            ("skin", self.skin),
            ("max_overlap", self.max_overlap),
        ];
        for (name, v) in finite_pos {
            if !(v.is_finite() && v > 0.0) {
                return bad(name, v, "a finite number > 0");
            }
        }
        let finite_nonneg = [
            ("kt", self.kt),
            ("gamma_n", self.gamma_n),
            ("gamma_t", self.gamma_t),
            ("mu", self.mu),
        ];
        for (name, v) in finite_nonneg {
            if !(v.is_finite() && v >= 0.0) {
                return bad(name, v, "a finite number >= 0");
            }
        }
        if !self.gravity.is_finite() {
            return bad("gravity", self.gravity, "a finite number");
        }
        if !(self.width.is_finite() && self.width >= 2.0 * DIAMETER) {
            return bad("width", self.width, ">= 2 d (L >= 2)");
        }
        if self.model == Model::Quasi2d && self.thickness < DIAMETER {
            return bad(
                "thickness",
                self.thickness,
                ">= 1 d (a grain must fit between front and back walls)",
            );
        }
        // The stiffest contact is grain–grain (m_eff = 1/2): it sets the step (>= 20 steps per collision).
        let tc = self.collision_time(0.5 * MASS).min(self.collision_time(MASS));
        if tc.is_finite() && self.dt > tc / 20.0 {
            return bad(
                "dt",
                self.dt,
                &format!("<= t_c/20 = {:.4e} (t_c = {:.4e})", tc / 20.0, tc),
            );
        }
        // An overdamped contact has no collision time; the undamped half period π sqrt(m_eff/k_n) still
        // bounds the step, and the explicit dashpot needs γ δt < 2 (γ per unit mass): ask for ≤ 1.
        let t_el = std::f64::consts::PI * (0.5 * MASS / self.kn).sqrt();
        if self.dt > t_el / 20.0 {
            return bad(
                "dt",
                self.dt,
                &format!("<= π sqrt(m_eff/k_n)/20 = {:.4e}", t_el / 20.0),
            );
        }
        let gamma = self.gamma_n.max(self.gamma_t);
        if gamma * self.dt > 1.0 {
            return bad(
                "dt",
                self.dt,
                &format!("<= 1/max(γ_n, γ_t) = {:.4e}", 1.0 / gamma),
            );
        }
        if self.skin > 2.0 * DIAMETER {
            return bad("skin", self.skin, "<= 2 d");
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_restitution_and_contact_time() {
        let p = Params::default();
        // README, "The model": e_n(pair) = 0.586, t_c = 7.1e-3; e_n(wall) = 0.464.
        assert!(
            (p.restitution(0.5) - 0.586).abs() < 5e-4,
            "{}",
            p.restitution(0.5)
        );
        assert!(
            (p.collision_time(0.5) - 7.125e-3).abs() < 1e-5,
            "{}",
            p.collision_time(0.5)
        );
        assert!(
            (p.restitution(1.0) - 0.464).abs() < 5e-4,
            "{}",
            p.restitution(1.0)
        );
        p.validate().unwrap();
    }
}
