//! Force-moment tensor of each grain, Σ_i^{αβ} = Σ_c r_c^α f_c^β over the contacts c of grain i, walls
//! included (Gago, Maza & Pugnaloni, Phys. Rev. E 91, 032207 (2015), Sec. III C).
//!
//! r_c runs from the centre of i to the contact point and f_c is the force ON i. Each grain–grain contact
//! appears once in the input (as a row with i and j ≥ 0) and is credited to both grains: grain j gets
//! r = point − x_j and the reaction −force_on_i. A row with j < 0 is a wall contact and counts for i only.
//!
//! Sign: stored as defined, so a compressed grain has a NEGATIVE trace (r points at the contact, the
//! repulsive force points back towards the centre). The paper's Tr Σ is [`trace_xz`] = Σ^xx + Σ^zz;
//! Σ^yy is kept in the tensor but not in that trace.
//!
//! Identity used by the tests: for grains in mechanical equilibrium under gravity (weight m g along −z),
//! Σ_i Σ_i^{αβ} = Σ_{wall contacts} p_c^α f_c^β − δ^{βz} m g Σ_i x_i^α, because the two halves of an
//! internal contact give p·f − p·f = 0 and the contact forces on i sum to +m g ẑ.

use crate::error::{Error, Result};

/// A 3 × 3 tensor, row α and column β (x, y, z).
pub type Tensor = [[f64; 3]; 3];

/// One contact of one static configuration (a row of contacts.parquet, forces summed).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Contact {
    /// Grain id of the first body.
    pub i: u32,
    /// Grain id of the second body if ≥ 0; a wall code if < 0.
    pub j: i64,
    /// Contact point (d).
    pub point: [f64; 3],
    /// Total (normal + tangential) force on grain i (m g).
    pub force_on_i: [f64; 3],
}

/// Σ of every grain: `positions[k]` is the centre of grain k, the output has one tensor per grain
/// (zero for a grain without contacts), with `out[k][α][β]` = Σ_k^{αβ}.
///
/// Errors: a contact naming a grain id out of range or joining a grain to itself (naming the row and the
/// id), a non-finite point or force (naming the row), a non-finite position (naming the grain).
pub fn force_moments(contacts: &[Contact], positions: &[[f64; 3]]) -> Result<Vec<Tensor>> {
    check_positions(positions)?;
    let mut out = vec![[[0.0; 3]; 3]; positions.len()];
    for (row, c) in contacts.iter().enumerate() {
        let (i, j) = check_contact(row, c, positions.len())?;
        add_moment(&mut out[i], sub(c.point, positions[i]), c.force_on_i);
        if let Some(j) = j {
            add_moment(&mut out[j], sub(c.point, positions[j]), neg(c.force_on_i));
        }
    }
    Ok(out)
}

/// The paper's trace, Tr Σ = Σ^xx + Σ^zz (Σ^yy excluded: the paper's definition with its Fig. 4).
pub fn trace_xz(s: &Tensor) -> f64 {
    s[0][0] + s[2][2]
}

fn invalid(name: impl Into<String>, value: impl ToString, allowed: &str) -> Error {
    Error::Parameter {
        name: name.into(),
        value: value.to_string(),
        allowed: allowed.into(),
    }
}

fn check_positions(positions: &[[f64; 3]]) -> Result<()> {
    match positions.iter().position(|p| !p.iter().all(|v| v.is_finite())) {
        Some(k) => Err(invalid(
            format!("position of grain {k}"),
            format!("{:?}", positions[k]),
            "finite coordinates",
        )),
        None => Ok(()),
    }
}

/// Validates one contact row; returns i and, for a grain–grain contact, j.
fn check_contact(row: usize, c: &Contact, n: usize) -> Result<(usize, Option<usize>)> {
    let allowed = format!("a grain id < {n}");
    let i = c.i as usize;
    if i >= n {
        return Err(invalid(format!("contacts[{row}].i"), c.i, &allowed));
    }
    let j = usize::try_from(c.j).ok();
    if j.is_some_and(|j| j >= n || j == i) {
        let allowed = format!("a grain id < {n} other than i = {i}, or a negative wall code");
        return Err(invalid(format!("contacts[{row}].j"), c.j, &allowed));
    }
    if !c.point.iter().chain(&c.force_on_i).all(|v| v.is_finite()) {
        let value = format!("point {:?}, force {:?}", c.point, c.force_on_i);
        return Err(invalid(
            format!("contacts[{row}]"),
            value,
            "finite point and force",
        ));
    }
    Ok((i, j))
}

fn add_moment(s: &mut Tensor, r: [f64; 3], f: [f64; 3]) {
    for (row, ra) in s.iter_mut().zip(r) {
        for (sab, fb) in row.iter_mut().zip(f) {
            *sab += ra * fb;
        }
    }
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn neg(a: [f64; 3]) -> [f64; 3] {
    [-a[0], -a[1], -a[2]]
}

#[cfg(test)]
mod tests {
    use super::*;

    const BASE: i64 = -1;
    const LEFT: i64 = -2;
    const RIGHT: i64 = -3;

    fn contact(i: u32, j: i64, point: [f64; 3], force_on_i: [f64; 3]) -> Contact {
        Contact {
            i,
            j,
            point,
            force_on_i,
        }
    }

    fn off_diagonal_max(s: &Tensor) -> f64 {
        let mut m: f64 = 0.0;
        for (a, row) in s.iter().enumerate() {
            for (b, v) in row.iter().enumerate() {
                if a != b {
                    m = m.max(v.abs());
                }
            }
        }
        m
    }

    #[test]
    fn two_grains_pressed_along_x() {
        let (f, delta) = (7.3, 0.01);
        let positions = [[0.0, 0.55, 0.5], [1.0 - delta, 0.55, 0.5]];
        let point = [0.5 * (1.0 - delta), 0.55, 0.5];
        // Grain 0 is pushed away from grain 1, towards −x.
        let s = force_moments(&[contact(0, 1, point, [-f, 0.0, 0.0])], &positions).unwrap();
        for (k, sk) in s.iter().enumerate() {
            assert!(
                (sk[0][0] + f * (0.5 - 0.5 * delta)).abs() < 1e-12,
                "grain {k}: {sk:?}"
            );
            assert_eq!(off_diagonal_max(sk), 0.0, "grain {k}");
            assert_eq!((sk[1][1], sk[2][2]), (0.0, 0.0));
            assert!(trace_xz(sk) < 0.0, "compressed grain has a negative trace");
        }
    }

    #[test]
    fn grain_resting_on_the_base() {
        let delta = 1e-5; // m g / k_n
        let z = 0.5 - delta;
        let point = [3.0, 0.55, z - (0.5 - 0.5 * delta)];
        let s = force_moments(&[contact(0, BASE, point, [0.0, 0.0, 1.0])], &[[3.0, 0.55, z]]).unwrap();
        assert!((s[0][2][2] + (0.5 - 0.5 * delta)).abs() < 1e-15);
        assert_eq!(off_diagonal_max(&s[0]), 0.0);
        assert_eq!(trace_xz(&s[0]), s[0][2][2]);
    }

    /// The wall term minus the weight term of the equilibrium identity, component (a, b).
    fn identity_rhs(contacts: &[Contact], positions: &[[f64; 3]], a: usize, b: usize) -> f64 {
        let walls: f64 = contacts
            .iter()
            .filter(|c| c.j < 0)
            .map(|c| c.point[a] * c.force_on_i[b])
            .sum();
        let weight: f64 = positions.iter().map(|x| x[a]).sum();
        walls - if b == 2 { weight } else { 0.0 }
    }

    fn total(s: &[Tensor], a: usize, b: usize) -> f64 {
        s.iter().map(|t| t[a][b]).sum()
    }

    #[test]
    fn vertical_stack_satisfies_equilibrium_identity() {
        // Three grains on the base; overlaps from a stiffness k = 1e5: each contact carries the weight above.
        let k = 1e5;
        let d_base = 3.0 / k;
        let (d01, d12) = (2.0 / k, 1.0 / k);
        let z0 = 0.5 - d_base;
        let z1 = z0 + 1.0 - d01;
        let z2 = z1 + 1.0 - d12;
        let at = |z| [4.2, 0.55, z];
        let positions = [at(z0), at(z1), at(z2)];
        let contacts = [
            contact(0, BASE, at(z0 - (0.5 - 0.5 * d_base)), [0.0, 0.0, 3.0]),
            contact(0, 1, at(0.5 * (z0 + z1)), [0.0, 0.0, -2.0]),
            contact(1, 2, at(0.5 * (z1 + z2)), [0.0, 0.0, -1.0]),
        ];
        let s = force_moments(&contacts, &positions).unwrap();
        let lhs = total(&s, 2, 2);
        let rhs = identity_rhs(&contacts, &positions, 2, 2);
        assert!((lhs - rhs).abs() < 1e-12, "{lhs} vs {rhs}");
        // Per grain: the top grain carries its own weight on a lever of (1 − δ)/2.
        assert!((s[2][2][2] + 0.5 * (1.0 - d12)).abs() < 1e-12);
        assert!((s[0][2][2] + 0.5 * (1.0 - d01) * 2.0 + (0.5 - 0.5 * d_base) * 3.0).abs() < 1e-12);
    }

    /// Two grains on the base against the side walls of a cell of width 2.6, a third resting on both.
    fn triangle() -> (Vec<Contact>, Vec<[f64; 3]>) {
        let y = 0.55;
        let positions = vec![[0.5, y, 0.5], [2.1, y, 0.5], [1.3, y, 1.1]];
        // Unit normals from the bottom grains to the top one: (±0.8, 0, 0.6); weight 1 → |N| = 5/6.
        let n = 5.0 / 6.0;
        let contacts = vec![
            contact(0, BASE, [0.5, y, 0.0], [0.0, 0.0, 1.5]),
            contact(1, BASE, [2.1, y, 0.0], [0.0, 0.0, 1.5]),
            contact(0, LEFT, [0.0, y, 0.5], [2.0 / 3.0, 0.0, 0.0]),
            contact(1, RIGHT, [2.6, y, 0.5], [-2.0 / 3.0, 0.0, 0.0]),
            contact(0, 2, [0.9, y, 0.8], [-0.8 * n, 0.0, -0.6 * n]),
            contact(2, 1, [1.7, y, 0.8], [-0.8 * n, 0.0, 0.6 * n]),
        ];
        (contacts, positions)
    }

    #[test]
    fn triangle_satisfies_equilibrium_identity() {
        let (contacts, positions) = triangle();
        let s = force_moments(&contacts, &positions).unwrap();
        for (a, b) in [(0, 0), (2, 2), (0, 2), (2, 0)] {
            let (lhs, rhs) = (total(&s, a, b), identity_rhs(&contacts, &positions, a, b));
            assert!((lhs - rhs).abs() < 1e-12, "({a},{b}): {lhs} vs {rhs}");
        }
        assert!((total(&s, 0, 0) + 2.6 * 2.0 / 3.0).abs() < 1e-12);
    }

    #[test]
    fn tensor_is_symmetric_without_tangential_forces() {
        let (contacts, positions) = triangle();
        let s = force_moments(&contacts, &positions).unwrap();
        for (k, t) in s.iter().enumerate() {
            assert!((t[0][2] - t[2][0]).abs() < 1e-12, "grain {k}: {t:?}");
            assert!(
                t[0][2].abs() > 0.01 || k == 2,
                "grain {k} should have shear moments"
            );
            assert!(trace_xz(t) < 0.0, "grain {k}");
        }
    }

    #[test]
    fn grain_without_contacts_has_zero_tensor() {
        let s = force_moments(&[], &[[1.0, 0.5, 0.5]]).unwrap();
        assert_eq!(s, vec![[[0.0; 3]; 3]]);
    }

    fn err_text(contacts: &[Contact], positions: &[[f64; 3]]) -> String {
        force_moments(contacts, positions).unwrap_err().to_string()
    }

    #[test]
    fn bad_input_is_named() {
        let pos = [[0.5, 0.5, 0.5], [1.5, 0.5, 0.5]];
        let ok = contact(0, 1, [1.0, 0.5, 0.5], [-1.0, 0.0, 0.0]);
        let e = err_text(&[ok, contact(5, BASE, [0.5; 3], [0.0; 3])], &pos);
        assert!(e.contains("contacts[1].i") && e.contains('5'), "{e}");
        let e = err_text(&[ok, ok, contact(0, 7, [0.5; 3], [0.0; 3])], &pos);
        assert!(e.contains("contacts[2].j") && e.contains('7'), "{e}");
        let e = err_text(&[contact(1, 1, [0.5; 3], [0.0; 3])], &pos);
        assert!(e.contains("contacts[0].j"), "{e}");
        let e = err_text(&[contact(0, 1, [0.5; 3], [f64::NAN, 0.0, 0.0])], &pos);
        assert!(e.contains("contacts[0]"), "{e}");
        let e = err_text(&[contact(0, BASE, [0.5, f64::INFINITY, 0.0], [0.0; 3])], &pos);
        assert!(e.contains("contacts[0]"), "{e}");
        let e = err_text(&[ok], &[[0.5, 0.5, 0.5], [f64::NAN, 0.5, 0.5]]);
        assert!(e.contains("grain 1"), "{e}");
    }
}
