//! The analysis functions on a configuration the engine settled: the Σ identity, Σ's antisymmetric part
//! against the engine's torques, φ_local of a hexagonal lattice against its closed form, and N_a and φ_conf of
//! the paper's layer on a seeded column against their measured values.

mod common;

use common::{params, settled};
use tapas::analysis::layer::{LayerParams, layer_members};
use tapas::analysis::stress::{Contact, force_moments, trace_xz};
use tapas::analysis::surface::{SurfaceParams, depths, surface};
use tapas::analysis::voronoi::{CellArea, cell_areas, phi_local};
use tapas::sim::{Engine, Model};

/// A settled column of the paper's size L = 27.3, h = 20 (N = 546).
fn column() -> Engine {
    settled(params(Model::Quasi2d, 27.3), 546, 21, 2_000_000)
}

/// The engine's contacts as the stress stage reads them.
fn contacts_of(e: &Engine) -> Vec<Contact> {
    e.contacts()
        .iter()
        .map(tapas::perf::levers::stress_contact)
        .collect()
}

#[test]
fn stress_identities_hold_on_a_settled_column() {
    let e = column();
    let positions: Vec<[f64; 3]> = e.kinematics().iter().map(|k| [k.x.x, k.x.y, k.x.z]).collect();
    let contacts = contacts_of(&e);
    let sigma = force_moments(&contacts, &positions).unwrap();
    // Summed over grains, internal contacts cancel (both grains share the contact point), leaving
    // Σ_i Σ_i^zz = Σ_wall z_c f_c^z − Σ_i z_i F_i^z with F_i the contact force on i = m a_i + m g.
    // The engine's loads are m a_i, so the identity holds to rounding once they are included, and to the
    // static residual Σ_i z_i m a_i^z without them.
    let lhs: f64 = sigma.iter().map(|s| s[2][2]).sum();
    let walls: f64 = contacts
        .iter()
        .filter(|c| c.j < 0)
        .map(|c| c.point[2] * c.force_on_i[2])
        .sum();
    let weight_moment: f64 = positions.iter().map(|p| p[2]).sum();
    let residual: f64 = positions
        .iter()
        .zip(e.loads())
        .map(|(p, l)| p[2] * l.force.z)
        .sum();
    let exact = walls - weight_moment - residual;
    assert!(
        (lhs - exact).abs() < 1e-9 * weight_moment,
        "Σzz sum {lhs} vs {exact}"
    );
    assert!(
        (lhs - (walls - weight_moment)).abs() <= residual.abs() + 1e-9 * weight_moment,
        "static form off by more than the residual {residual}"
    );
    eprintln!(
        "Σ_i Σzz = {lhs:.6}, static identity {:.6}, residual {residual:.3e}",
        walls - weight_moment
    );
    // Antisymmetric part = the y torque of the contact forces about the centre with levers d/2 − δ/2;
    // the engine's torque uses lever d/2 (LAMMPS), so they agree to a relative δ ~ 1e-4.
    for (i, (s, l)) in sigma.iter().zip(e.loads()).enumerate() {
        let scale: f64 = 1e-3 * (s[0][0].abs() + s[2][2].abs()) + 1e-9;
        assert!(
            (s[2][0] - s[0][2] - l.torque.y).abs() < scale,
            "grain {i}: Σzx − Σxz = {}, τ_y = {}",
            s[2][0] - s[0][2],
            l.torque.y
        );
    }
    // The literal definition has negative trace under compression (r points to the contact, f pushes back).
    let compressed = sigma.iter().filter(|s| trace_xz(s) < 0.0).count();
    assert!(
        compressed > 500,
        "only {compressed} of 546 grains have negative trace"
    );
}

#[test]
fn papers_layer_of_a_seeded_column_has_its_measured_n_a_and_phi_conf() {
    let e = column();
    let xs: Vec<f64> = e.kinematics().iter().map(|k| k.x.x).collect();
    let zs: Vec<f64> = e.kinematics().iter().map(|k| k.x.z).collect();
    let profile = surface(&xs, &zs, 27.3, &SurfaceParams::default()).unwrap();
    let d = depths(&profile, &xs, &zs);
    let members = layer_members(&xs, &zs, &d, 27.3, &LayerParams::default()).unwrap();
    let ids: Vec<u32> = (0..xs.len() as u32).collect();
    let points: Vec<[f64; 2]> = xs.iter().zip(&zs).map(|(&x, &z)| [x, z]).collect();
    let areas = cell_areas(&ids, &points).unwrap();
    let phis: Vec<f64> = members
        .iter()
        .zip(&areas)
        .filter(|(m, _)| **m)
        .map(|(_, a)| match a {
            CellArea::Bounded(a) => phi_local(*a),
            CellArea::Unbounded => panic!("a layer grain 10 d below the surface has an unbounded cell"),
        })
        .collect();
    let n_a = phis.len();
    let phi_conf = phis.iter().sum::<f64>() / n_a as f64;
    eprintln!("layer D = 10, T = 3: N_a = {n_a}, φ_conf = {phi_conf:.6}");
    // The settle is seeded and bit-reproducible: its measured values (about 3 rows of ~25 grains between
    // the wall margins; φ_conf between random loose packing, ~0.78 projected, and the hexagonal 0.9069),
    // to 0.1 % for φ_conf.
    assert_eq!(n_a, 74, "N_a");
    assert!(
        (phi_conf - MEASURED_PHI_CONF).abs() < 1e-3 * MEASURED_PHI_CONF,
        "φ_conf = {phi_conf}"
    );
}

/// φ_conf of the layer D = 10, T = 3 of [`run_column`].
const MEASURED_PHI_CONF: f64 = 0.81842;

#[test]
fn packing_fraction_of_a_hexagonal_lattice_is_pi_over_2_sqrt3() {
    // Touching disks on a triangular lattice: every cell a regular hexagon of area √3/2, so
    // φ_local = (π/4) / (√3/2) = π/(2√3) = 0.9069 (the densest packing of disks).
    let (columns, rows) = (16u32, 16u32);
    let h = 0.75f64.sqrt();
    let mut points = Vec::new();
    let mut inner = Vec::new();
    for j in 0..rows {
        for i in 0..columns {
            points.push([f64::from(i) + 0.5 * f64::from(j % 2), f64::from(j) * h]);
            inner.push(i >= 2 && i + 2 < columns && j >= 2 && j + 2 < rows);
        }
    }
    let ids: Vec<u32> = (0..points.len() as u32).collect();
    let areas = cell_areas(&ids, &points).unwrap();
    let exact = std::f64::consts::PI / (2.0 * 3f64.sqrt());
    assert!((exact - 0.9069).abs() < 1e-4);
    let mut checked = 0;
    for ((a, &inside), p) in areas.iter().zip(&inner).zip(&points) {
        if inside {
            let CellArea::Bounded(a) = *a else {
                panic!("inner cell at {p:?} unbounded")
            };
            assert!(
                (phi_local(a) - exact).abs() < 1e-9,
                "φ_local {} at {p:?}",
                phi_local(a)
            );
            checked += 1;
        }
    }
    assert_eq!(checked, 12 * 12);
}
