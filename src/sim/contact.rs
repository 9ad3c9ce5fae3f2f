//! The contact law: linear spring–dashpot with tangential history and Coulomb cap (LAMMPS `gran/hooke/history`).
//!
//! Gago, Maza & Pugnaloni, Phys. Rev. E 91, 032207 (2015), doi:10.1103/PhysRevE.91.032207, Sec. II, whose
//! parameters are LAMMPS inputs (Silbert et al., Phys. Rev. E 64, 051302 (2001), the model of its Refs. 19–20).
//! docs/model.md spells the law out; this file is that law and nothing else (no loops, no accumulation).
//!
//! | code            | paper / docs/model.md     | units                 |
//! |-----------------|---------------------------|-----------------------|
//! | `normal`        | n, unit vector from j to i | –                    |
//! | `overlap`       | δ = d − \|r_ij\|           | d                    |
//! | `rel_velocity`  | v_i − v_j (centres)        | sqrt(g d)            |
//! | `omega_sum`     | ω_i + ω_j (wall: ω_i)      | sqrt(g/d)            |
//! | `radius`        | r, the lever arm           | d                    |
//! | `m_eff`         | m_i m_j/(m_i+m_j); wall: m_i | m                  |
//! | `kn`, `kt`      | k_n, k_s = (2/7) k_n       | m g / d              |
//! | `gamma_n/t`     | γ_n, γ_s per unit m_eff    | 1/sqrt(d/g)          |
//! | `mu`            | μ                          | –                    |
//! | `history`       | ξ, accumulated tangential displacement | d        |
//!
//! Choices, each as LAMMPS makes them (pair_gran_hooke_history.cpp, fix_wall_gran.cpp):
//! - the normal damping is not clamped: a separating contact may pull (F_n < 0) for a few steps;
//! - ξ += v_t dt, then ξ is projected onto the plane normal to the current n (its length is not preserved);
//! - the Coulomb cap compares |F_t| with μ |F_n|, F_n including its damping part; on slip ξ is reset to the
//!   value that reproduces the capped force, ξ = −(F_t,capped + m_eff γ_t v_t)/k_t;
//! - lever arms are the radius, not reduced by the overlap, chosen here once: the rim velocity is
//!   r (ω_i + ω_j) (equal radii) and the torque −r n × F_t; callers pass the angular velocities.

use nalgebra::Vector3;

use super::params::{Params, RADIUS};
use super::simd::lanes::{Real, V3};

/// Constants of the contact law (identical for grain–grain and grain–wall contacts, paper Sec. II).
#[derive(Debug, Clone, Copy)]
pub struct ContactLaw {
    /// Normal stiffness k_n.
    pub kn: f64,
    /// Tangential stiffness k_t.
    pub kt: f64,
    /// Normal damping per unit effective mass γ_n.
    pub gamma_n: f64,
    /// Tangential damping per unit effective mass γ_t.
    pub gamma_t: f64,
    /// Friction coefficient μ.
    pub mu: f64,
    /// Lever arm of every contact [d]: the grains' radius (monodisperse), not reduced by the overlap.
    pub radius: f64,
}

impl ContactLaw {
    /// The law of `params` (paper Sec. II): its stiffnesses, dampings and friction, lever arm d/2.
    pub fn of(params: &Params) -> ContactLaw {
        ContactLaw {
            kn: params.kn,
            kt: params.kt,
            gamma_n: params.gamma_n,
            gamma_t: params.gamma_t,
            mu: params.mu,
            radius: RADIUS,
        }
    }
}

/// Geometry and kinematics of one contact, seen from grain i.
#[derive(Debug, Clone, Copy)]
pub struct ContactInput {
    /// Unit normal from j (or the wall) to i.
    pub normal: Vector3<f64>,
    /// Overlap δ > 0.
    pub overlap: f64,
    /// Relative velocity of the centres, v_i − v_j (v_j = wall velocity for a wall).
    pub rel_velocity: Vector3<f64>,
    /// ω_i + ω_j (ω_i for a wall, which does not rotate); the law applies the lever arm.
    pub omega_sum: Vector3<f64>,
    /// Effective mass.
    pub m_eff: f64,
}

/// Forces on grain i from one contact.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactForce {
    /// Normal force on i, F_n n (F_n may be negative: unclamped damping).
    pub normal: Vector3<f64>,
    /// Tangential force on i, F_t.
    pub tangential: Vector3<f64>,
    /// Torque on i, −r n × F_t (the same for j, whose lever and force both flip).
    pub torque: Vector3<f64>,
}

impl ContactLaw {
    /// Forces on i and the updated history ξ. With `update_history = false` ξ is left as it is
    /// (LAMMPS does this for the force evaluation that sets up a run).
    #[inline(always)]
    pub fn force(
        &self,
        c: &ContactInput,
        history: &mut Vector3<f64>,
        dt: f64,
        update_history: bool,
    ) -> ContactForce {
        let mut h = V3::from(*history);
        let (normal, tangential, torque) = self.hooke_history::<f64>(
            V3::from(c.normal),
            c.overlap,
            V3::from(c.rel_velocity),
            V3::from(c.omega_sum),
            c.m_eff,
            &mut h,
            dt,
            update_history,
        );
        *history = h.into();
        ContactForce {
            normal: normal.into(),
            tangential: tangential.into(),
            torque: torque.into(),
        }
    }

    /// The law itself, for one contact (`R = f64`) or several side by side (`R = F4`, see `sim::simd::lanes`): the
    /// same IEEE operations in the same order either way, so both give the same bits. Returns the normal
    /// and tangential forces on i and the torque on i; `history` is ξ.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub fn hooke_history<R: Real>(
        &self,
        n: V3<R>,
        overlap: R,
        rel_velocity: V3<R>,
        omega_sum: V3<R>,
        m_eff: R,
        history: &mut V3<R>,
        dt: f64,
        update_history: bool,
    ) -> (V3<R>, V3<R>, V3<R>) {
        let lever = R::splat(self.radius);
        // Normal part: F_n = k_n δ − m_eff γ_n v_n.
        let vn = rel_velocity.dot(n);
        let fn_scalar = R::splat(self.kn) * overlap - m_eff * R::splat(self.gamma_n) * vn;
        // Tangential relative velocity of the contact points: v_t + n × r (ω_i + ω_j).
        let vt = rel_velocity - n * vn + n.cross(omega_sum * lever);
        let mut xi = *history;
        if update_history {
            xi = xi + vt * R::splat(dt);
            xi = xi - n * xi.dot(n);
        }
        let damping = vt * (m_eff * R::splat(self.gamma_t));
        let mut ft = -(xi * R::splat(self.kt) + damping);
        let cap = R::splat(self.mu) * fn_scalar.abs();
        let ft_sq = ft.norm_squared();
        // Squares first: a sticking contact (the common case at rest) needs no square root.
        let sliding = ft_sq.gt(cap * cap);
        if R::any(sliding) {
            // Sliding: scale F_t to the Coulomb cap and make ξ consistent with it.
            let scale = cap / ft_sq.sqrt();
            ft = V3::select(sliding, ft * scale, ft);
            if self.kt > 0.0 {
                xi = V3::select(sliding, -(ft + damping) / R::splat(self.kt), xi);
            }
        }
        if update_history {
            *history = xi;
        }
        // As `torque`: −(n × F_t) r.
        (n * fn_scalar, ft, -(n.cross(ft)) * lever)
    }
}

/// Forces of a contact whose normal is a constant ±e_A (a wall of the cell), with the grain's torque.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisForce {
    /// Normal plus tangential force on the grain.
    pub total: Vector3<f64>,
    /// Tangential force F_t.
    pub tangential: Vector3<f64>,
    /// Torque on the grain, −r n × F_t (its A component is zero).
    pub torque: Vector3<f64>,
}

impl ContactLaw {
    /// The law for a contact whose normal `c.normal` is ±e_A (the walls of the cell, `A` = 0, 1, 2 for x,
    /// y, z), with the torque on the grain: the bits of `force` and `torque` in every
    /// value the engine keeps (history, total and tangential force), and the same torque up to the signs
    /// of its zero components, which only ever add to a sum.
    ///
    /// Why it is exact: every product of a zero component of n is a signed zero added to, or subtracted
    /// from, a non-zero term of the same sum, which leaves that term's bits. So when the inputs that meet
    /// those zeros are non-zero (the relative velocity, the spin and the history components across the
    /// normal) the law reduces to its two tangential components: v_t,b = r_b − s ω_c, v_t,c = r_c + s ω_b
    /// (s = n_A, b and c the next axes in cyclic order), v_t,A = +0, ξ_A = +0 after the projection, and
    /// F_t,A = −0. Otherwise (a contact's first step, a grain exactly at rest, the planar model) and when
    /// the history is not updated, it is `force` itself.
    #[inline(always)]
    pub fn force_axis<const A: usize>(
        &self,
        c: &ContactInput,
        history: &mut Vector3<f64>,
        dt: f64,
        update_history: bool,
    ) -> AxisForce {
        let radius = self.radius;
        let (b, cc) = ((A + 1) % 3, (A + 2) % 3);
        let (n, r, w) = (c.normal, c.rel_velocity, c.omega_sum * radius);
        let xi = *history;
        let exact = update_history
            && r[A] != 0.0
            && r[b] != 0.0
            && r[cc] != 0.0
            && w[b] != 0.0
            && w[cc] != 0.0
            && xi[b] != 0.0
            && xi[cc] != 0.0;
        if !exact {
            let f = self.force(c, history, dt, update_history);
            return AxisForce {
                total: f.normal + f.tangential,
                tangential: f.tangential,
                torque: f.torque,
            };
        }
        let s = n[A];
        // The steps of `hooke_history` with the zero products left out (see above).
        let vn = r[A] * s;
        let fn_scalar = self.kn * c.overlap - c.m_eff * self.gamma_n * vn;
        let vt_b = r[b] - w[cc] * s;
        let vt_c = r[cc] + w[b] * s;
        let mut xb = xi[b] + vt_b * dt;
        let mut xc = xi[cc] + vt_c * dt;
        let mut xa = 0.0;
        let ct = c.m_eff * self.gamma_t;
        let (db, dc) = (vt_b * ct, vt_c * ct);
        let mut fb = -(xb * self.kt + db);
        let mut fc = -(xc * self.kt + dc);
        // −(ξ_A k_t + v_t,A γ_t m) = −(+0 + +0); scaling it to the cap below (scale ≥ 0) keeps −0.
        let fa = -0.0;
        let cap = self.mu * fn_scalar.abs();
        // The A term of |F_t|² is +0; a sum of two terms does not depend on their order.
        let ft_sq = fb * fb + fc * fc;
        if ft_sq > cap * cap {
            let scale = cap / ft_sq.sqrt();
            fb *= scale;
            fc *= scale;
            if self.kt > 0.0 {
                xb = -(fb + db) / self.kt;
                xc = -(fc + dc) / self.kt;
                // −(F_t,A + 0)/k_t with F_t,A = −0.
                xa = -0.0;
            }
        }
        let mut h = Vector3::zeros();
        let mut ft = Vector3::zeros();
        let mut tq = Vector3::zeros();
        (h[A], h[b], h[cc]) = (xa, xb, xc);
        (ft[A], ft[b], ft[cc]) = (fa, fb, fc);
        // −(n × F_t) r: (n × F_t)_b = −s F_t,c and (n × F_t)_c = s F_t,b, negated, then times r.
        (tq[b], tq[cc]) = ((fc * s) * radius, (-(fb * s)) * radius);
        *history = h;
        AxisForce {
            total: n * fn_scalar + ft,
            tangential: ft,
            torque: tq,
        }
    }
}

/// Unit normal (from j to i) and overlap of two grains of diameter `diameter` with centres `xi`, `xj`, or
/// `None` when they do not touch. The one place this geometry is computed (engine and reference).
#[inline(always)]
pub fn pair_geometry(xi: &Vector3<f64>, xj: &Vector3<f64>, diameter: f64) -> Option<(Vector3<f64>, f64)> {
    let d = xi - xj;
    let r2 = d.norm_squared();
    if r2 >= diameter * diameter {
        return None;
    }
    let r = r2.sqrt();
    Some((d * (1.0 / r), diameter - r))
}

/// Torque on a grain of radius `radius` from tangential force `ft` at the contact in direction −`normal`
/// from its centre: τ = (−r n) × F_t (lever = radius, docs/model.md). The same expression holds for j with its
/// own radius, since both the lever and the force flip.
#[inline(always)]
pub fn torque(radius: f64, normal: &Vector3<f64>, ft: &Vector3<f64>) -> Vector3<f64> {
    -(normal.cross(ft)) * radius
}

#[cfg(test)]
mod tests {
    use super::*;

    fn law() -> ContactLaw {
        ContactLaw {
            kn: 1e5,
            kt: 2e5 / 7.0,
            gamma_n: 150.0,
            gamma_t: 100.0,
            mu: 0.5,
            radius: 0.5,
        }
    }

    /// `force_axis` against `force` and `torque` over random contacts with each wall normal: the same bits
    /// in history, total and tangential force, the same torque values; the inputs include exact zeros
    /// (the general path), sticking and sliding contacts, tiny and large velocities.
    #[test]
    fn axis_law_has_the_bits_of_the_general_law() {
        use rand::{RngExt, SeedableRng};
        let l = law();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let normals = [
            Vector3::x(),
            -Vector3::x(),
            Vector3::y(),
            -Vector3::y(),
            Vector3::z(),
            -Vector3::z(),
        ];
        let value = |rng: &mut rand_chacha::ChaCha8Rng| -> f64 {
            match rng.random_range(0..20) {
                0 => 0.0,
                1 => -0.0,
                k => {
                    let sign = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
                    sign * 10f64.powf(rng.random_range(-9.0..1.0)) * if k == 2 { 1e-6 } else { 1.0 }
                }
            }
        };
        let (mut general, mut sliding) = (0, 0);
        for case in 0..200_000 {
            let n = normals[case % 6];
            let v3 = |rng: &mut rand_chacha::ChaCha8Rng| Vector3::new(value(rng), value(rng), value(rng));
            let c = ContactInput {
                normal: n,
                overlap: 10f64.powf(rng.random_range(-8.0..-2.0)),
                rel_velocity: v3(&mut rng),
                omega_sum: v3(&mut rng),
                m_eff: 1.0,
            };
            // A wall history is tangential: its normal component is a zero of either sign.
            let mut h0 = v3(&mut rng) * 1e-3;
            let a = (0..3).find(|&k| n[k] != 0.0).unwrap();
            h0[a] = if rng.random_bool(0.5) { 0.0 } else { -0.0 };
            let update = case % 7 != 0;
            let (mut h_ref, mut h_axis) = (h0, h0);
            let f = l.force(&c, &mut h_ref, 1e-4, update);
            let f_axis = match a {
                0 => l.force_axis::<0>(&c, &mut h_axis, 1e-4, update),
                1 => l.force_axis::<1>(&c, &mut h_axis, 1e-4, update),
                _ => l.force_axis::<2>(&c, &mut h_axis, 1e-4, update),
            };
            let bits = |v: &Vector3<f64>| v.map(f64::to_bits);
            let ctx = format!("case {case}: n {n:?}, input {c:?}, history {h0:?}");
            assert_eq!(bits(&h_axis), bits(&h_ref), "history, {ctx}");
            assert_eq!(
                bits(&f_axis.total),
                bits(&(f.normal + f.tangential)),
                "total, {ctx}"
            );
            assert_eq!(bits(&f_axis.tangential), bits(&f.tangential), "tangential, {ctx}");
            assert_eq!(f_axis.torque, torque(0.5, &n, &f.tangential), "torque, {ctx}");
            let all_nonzero = c.rel_velocity.iter().chain(c.omega_sum.iter()).all(|&x| x != 0.0);
            general += usize::from(!all_nonzero || !update);
            sliding += usize::from(f.tangential.norm() >= 0.999 * l.mu * f.normal.norm());
        }
        // Both paths and both regimes were exercised.
        assert!(general > 20_000 && general < 180_000, "general path {general}");
        assert!(sliding > 10_000 && sliding < 190_000, "sliding {sliding}");
    }

    #[test]
    fn static_overlap_gives_spring_force_only() {
        let c = ContactInput {
            normal: Vector3::z(),
            overlap: 1e-5,
            rel_velocity: Vector3::zeros(),
            omega_sum: Vector3::zeros(),
            m_eff: 1.0,
        };
        let mut h = Vector3::zeros();
        let f = law().force(&c, &mut h, 1e-4, true);
        assert_eq!(f.normal, Vector3::new(0.0, 0.0, 1.0)); // k_n δ = 1e5 · 1e-5 = 1 = m g
        assert_eq!(f.tangential, Vector3::zeros());
    }

    #[test]
    fn coulomb_cap_holds_and_history_matches_capped_force() {
        let l = law();
        let c = ContactInput {
            normal: Vector3::z(),
            overlap: 1e-4,
            rel_velocity: Vector3::new(2.0, 0.5, 0.0),
            omega_sum: Vector3::zeros(),
            m_eff: 0.5,
        };
        let mut h = Vector3::new(0.01, 0.0, 0.0);
        let f = l.force(&c, &mut h, 1e-4, true);
        let fnm = f.normal.norm();
        assert!((f.tangential.norm() - l.mu * fnm).abs() < 1e-12 * fnm);
        // ξ reproduces the capped force without the cap.
        let vt = Vector3::new(2.0, 0.5, 0.0);
        let rebuilt = -(h * l.kt + vt * (0.5 * l.gamma_t));
        assert!((rebuilt - f.tangential).norm() < 1e-9);
        assert!(h.dot(&c.normal).abs() < 1e-15, "history stays tangential");
    }

    #[test]
    fn swapping_i_and_j_flips_the_force() {
        let l = law();
        let n = Vector3::new(0.6, 0.0, 0.8);
        let v = Vector3::new(0.3, -0.1, 0.2);
        let s = Vector3::new(0.1, 0.4, -0.2);
        let mut hi = Vector3::new(1e-4, 0.0, -0.75e-4);
        let mut hj = -hi;
        let fi = l.force(
            &ContactInput {
                normal: n,
                overlap: 2e-4,
                rel_velocity: v,
                omega_sum: s,
                m_eff: 0.5,
            },
            &mut hi,
            1e-4,
            true,
        );
        let fj = l.force(
            &ContactInput {
                normal: -n,
                overlap: 2e-4,
                rel_velocity: -v,
                omega_sum: s,
                m_eff: 0.5,
            },
            &mut hj,
            1e-4,
            true,
        );
        assert!((fi.normal + fj.normal).norm() < 1e-12);
        assert!((fi.tangential + fj.tangential).norm() < 1e-12);
        assert!((hi + hj).norm() < 1e-18);
    }
}
