//! Kinematics of free grains on their parabolas: the times the engine's free flight jumps by. When no grain
//! touches another grain or a wall and the cell is at rest, every grain moves on a parabola under gravity
//! alone, which velocity Verlet integrates exactly (a constant force gives x_k = x_0 + k δt v_0 + a (k δt)²/2,
//! v_k = v_0 + k a δt for any k). The engine can then jump to just before the first contact instead of
//! stepping there: the same trajectory up to rounding. After a strong tap (Γ ≳ 10) a bed spends a fifth of
//! its settle in such contact-free flight.

use nalgebra::Vector3;

/// Earliest t ≥ 0 at which two free grains at relative position `r` with relative velocity `u` (constant:
/// both fall alike) reach centre distance `d`; 0 if they already touch, infinity if they never will.
pub fn pair_contact_time(r: &Vector3<f64>, u: &Vector3<f64>, d: f64) -> f64 {
    let c = r.norm_squared() - d * d;
    if c <= 0.0 {
        return 0.0;
    }
    let b = r.dot(u);
    let a = u.norm_squared();
    if b >= 0.0 || a == 0.0 {
        return f64::INFINITY; // separating or at relative rest
    }
    let disc = b * b - a * c;
    if disc < 0.0 {
        return f64::INFINITY; // they pass each other
    }
    // Smaller root of a t² + 2 b t + c = 0, in the form without cancellation (b < 0).
    c / (-b + disc.sqrt())
}

/// Earliest t ≥ 0 at which a coordinate `x` moving at constant `v` leaves the interval [lo, hi]
/// (the range of centres that touch no wall); infinity if `v` = 0.
pub fn linear_exit_time(x: f64, v: f64, lo: f64, hi: f64) -> f64 {
    if v > 0.0 {
        ((hi - x) / v).max(0.0)
    } else if v < 0.0 {
        ((lo - x) / v).max(0.0)
    } else {
        f64::INFINITY
    }
}

/// Earliest t ≥ 0 at which a height z(t) = z + v t − g t²/2 falls to `zmin`; for g = 0 the linear case.
pub fn fall_time(z: f64, v: f64, g: f64, zmin: f64) -> f64 {
    let h = z - zmin;
    if h <= 0.0 {
        return 0.0;
    }
    if g <= 0.0 {
        return if v < 0.0 { h / -v } else { f64::INFINITY };
    }
    // Positive root of g/2 t² − v t − h = 0.
    (v + (v * v + 2.0 * g * h).sqrt()) / g
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn head_on_pair_meets_when_the_gap_closes() {
        // Centres 3 apart closing at 2: the gap of 2 (for d = 1) closes at t = 1.
        let t = pair_contact_time(&Vector3::new(3.0, 0.0, 0.0), &Vector3::new(-2.0, 0.0, 0.0), 1.0);
        assert!((t - 1.0).abs() < 1e-15, "{t}");
        // Receding, passing at a miss distance of 2, touching: never, never, now.
        assert!(
            pair_contact_time(&Vector3::new(3.0, 0.0, 0.0), &Vector3::new(1.0, 0.0, 0.0), 1.0).is_infinite()
        );
        let miss = pair_contact_time(&Vector3::new(3.0, 2.0, 0.0), &Vector3::new(-1.0, 0.0, 0.0), 1.0);
        assert!(miss.is_infinite());
        assert_eq!(
            pair_contact_time(&Vector3::new(0.5, 0.0, 0.0), &Vector3::zeros(), 1.0),
            0.0
        );
    }

    #[test]
    fn oblique_pair_meets_at_the_tangent_distance() {
        // r = (4, 0.6), u = (−1, 0): contact when (4 − t)² + 0.36 = 1 → t = 4 − 0.8 = 3.2.
        let t = pair_contact_time(&Vector3::new(4.0, 0.6, 0.0), &Vector3::new(-1.0, 0.0, 0.0), 1.0);
        assert!((t - 3.2).abs() < 1e-14, "{t}");
    }

    #[test]
    fn walls_and_base() {
        assert_eq!(linear_exit_time(2.0, 0.5, 0.5, 3.0), 2.0);
        assert_eq!(linear_exit_time(2.0, -3.0, 0.5, 3.0), 0.5);
        assert!(linear_exit_time(2.0, 0.0, 0.5, 3.0).is_infinite());
        // Thrown up at 3 from 2.5 above the floor level: z = 2.5 + 3t − t²/2 = 0 → t = 3 + sqrt(14).
        let t = fall_time(3.0, 3.0, 1.0, 0.5);
        assert!((t - (3.0 + 14f64.sqrt())).abs() < 1e-14, "{t}");
        assert_eq!(fall_time(2.0, -1.0, 0.0, 0.5), 1.5);
        assert!(fall_time(2.0, 1.0, 0.0, 0.5).is_infinite());
    }
}
