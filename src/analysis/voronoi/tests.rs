//! Tests of the Voronoi areas: lattices with known φ, partitions of the hull, offsets, degenerate input.

use super::geometry::polygon_area;
use super::hull_clip::clipped_areas;
use super::points::unit;
use super::*;

fn ids(n: usize) -> Vec<u32> {
    (0..n as u32).collect()
}

fn geometry_msg(r: Result<impl std::fmt::Debug>) -> String {
    match r {
        Err(Error::Geometry(m)) => m,
        other => panic!("expected a geometry error, got {other:?}"),
    }
}

/// Hexagonal patch: `nx` × `ny` sites, odd rows shifted by a/2; returns points and (i, j).
fn hex_lattice(nx: usize, ny: usize, a: f64, off: [f64; 2]) -> (Vec<[f64; 2]>, Vec<(usize, usize)>) {
    let mut p = Vec::new();
    let mut ij = Vec::new();
    for j in 0..ny {
        for i in 0..nx {
            let x = i as f64 * a + if j % 2 == 1 { 0.5 * a } else { 0.0 };
            let y = j as f64 * a * 3f64.sqrt() / 2.0;
            p.push([x + off[0], y + off[1]]);
            ij.push((i, j));
        }
    }
    (p, ij)
}

fn square_lattice(nx: usize, ny: usize, a: f64) -> (Vec<[f64; 2]>, Vec<(usize, usize)>) {
    let mut p = Vec::new();
    let mut ij = Vec::new();
    for j in 0..ny {
        for i in 0..nx {
            p.push([i as f64 * a, j as f64 * a]);
            ij.push((i, j));
        }
    }
    (p, ij)
}

fn is_interior(ij: (usize, usize), nx: usize, ny: usize) -> bool {
    ij.0 > 0 && ij.0 + 1 < nx && ij.1 > 0 && ij.1 + 1 < ny
}

/// Random points on a 2^-20 grid in [0, w)², plus the four corners of [0, w]²: translating them by a
/// multiple of 2^-20 below 2^20 is exact, and the hull is the square.
fn grid_pack(n: usize, w: f64, seed: u64, off: [f64; 2]) -> Vec<[f64; 2]> {
    let q = (1u64 << 20) as f64;
    let mut st = seed;
    let mut p: Vec<[f64; 2]> = (0..n)
        .map(|_| {
            [
                (unit(&mut st) * w * q).floor() / q,
                (unit(&mut st) * w * q).floor() / q,
            ]
        })
        .collect();
    p.extend([[0.0, 0.0], [w, 0.0], [w, w], [0.0, w]]);
    p.iter().map(|v| [v[0] + off[0], v[1] + off[1]]).collect()
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
fn phi_local_of_unit_area_is_pi_over_4() {
    assert_eq!(phi_local(1.0), PI / 4.0);
    assert!((phi_local(3f64.sqrt() / 2.0) - PI / (2.0 * 3f64.sqrt())).abs() < 1e-15);
}

#[test]
fn hexagonal_lattice_interior_phi() {
    for a in [1.0, 1.05] {
        let (nx, ny) = (12, 13);
        let (p, ij) = hex_lattice(nx, ny, a, [0.0, 0.0]);
        let cells = cell_areas(&ids(p.len()), &p).unwrap();
        let want = PI / (2.0 * 3f64.sqrt()) / (a * a);
        let mut n_interior = 0;
        for (c, &k) in cells.iter().zip(&ij) {
            if is_interior(k, nx, ny) {
                let area = c.area().expect("interior cell bounded");
                assert!((phi_local(area) - want).abs() < 1e-12, "a = {a}, {k:?}: {area}");
                n_interior += 1;
            } else if k.1 == 0 || k.1 + 1 == ny || (k.0 == 0 && k.1 % 2 == 0) {
                // Bottom and top rows and the unshifted left column lie on the hull.
                assert_eq!(*c, CellArea::Unbounded, "a = {a}, {k:?}");
            }
            if !c.is_bounded() {
                assert!(!is_interior(k, nx, ny));
            }
        }
        assert_eq!(n_interior, (nx - 2) * (ny - 2));
    }
}

#[test]
fn square_lattice_interior_phi_and_border_unbounded() {
    // Co-circular quadruples everywhere: the Delaunay triangulation is degenerate.
    for a in [1.0, 1.05] {
        let (nx, ny) = (15, 11);
        let (p, ij) = square_lattice(nx, ny, a);
        let cells = cell_areas(&ids(p.len()), &p).unwrap();
        for (c, &k) in cells.iter().zip(&ij) {
            if is_interior(k, nx, ny) {
                let area = c.area().expect("interior cell bounded");
                assert!(
                    (phi_local(area) - PI / 4.0 / (a * a)).abs() < 1e-12,
                    "{k:?}: {area}"
                );
            } else {
                assert_eq!(*c, CellArea::Unbounded, "border site {k:?} is on the hull");
            }
        }
        let clipped = hull_clipped_areas(&ids(p.len()), &p).unwrap();
        let sum: f64 = clipped.iter().sum();
        let hull = (nx - 1) as f64 * a * (ny - 1) as f64 * a;
        assert!(rel(sum, hull) < 1e-12, "{sum} vs {hull}");
        // Corner cell clipped to the hull: a quarter of a², edge cell: half.
        assert!(rel(clipped[0], 0.25 * a * a) < 1e-12);
        assert!(rel(clipped[1], 0.5 * a * a) < 1e-12);
    }
}

#[test]
fn offset_1e6_keeps_areas_to_1e9_relative() {
    let a = 1.05;
    let (nx, ny) = (10, 9);
    let (p, ij) = hex_lattice(nx, ny, a, [1e6, -1e6]);
    let cells = cell_areas(&ids(p.len()), &p).unwrap();
    let want = 3f64.sqrt() / 2.0 * a * a;
    for (c, &k) in cells.iter().zip(&ij) {
        if is_interior(k, nx, ny) {
            let area = c.area().unwrap();
            assert!(rel(area, want) < 1e-9, "{k:?}: {area} vs {want}");
        }
    }
    // Random pack exactly translated by (1e6, 1e6): same areas, bounded or clipped.
    let base = grid_pack(2000, 45.0, 7, [0.0, 0.0]);
    let moved = grid_pack(2000, 45.0, 7, [1e6, 1e6]);
    let id = ids(base.len());
    let (c0, c1) = (cell_areas(&id, &base).unwrap(), cell_areas(&id, &moved).unwrap());
    let mut worst: f64 = 0.0;
    for (x, y) in c0.iter().zip(&c1) {
        assert_eq!(x.is_bounded(), y.is_bounded());
        if let (Some(x), Some(y)) = (x.area(), y.area()) {
            worst = worst.max(rel(y, x));
        }
    }
    assert!(worst < 1e-9, "worst relative change {worst:e}");
    let h1 = hull_clipped_areas(&id, &moved).unwrap();
    let sum: f64 = h1.iter().sum();
    assert!(rel(sum, 45.0 * 45.0) < 1e-9, "{sum}");
}

#[test]
fn random_pack_cells_partition_the_hull() {
    let w = 45.0;
    let p = grid_pack(2000, w, 1, [0.0, 0.0]);
    let id = ids(p.len());
    let cells = cell_areas(&id, &p).unwrap();
    let clipped = hull_clipped_areas(&id, &p).unwrap();
    let hull_area = w * w;
    let total: f64 = clipped.iter().sum();
    assert!(
        rel(total, hull_area) < 1e-9,
        "clipped cells sum {total} vs hull {hull_area}"
    );
    // Bounded cells inside the hull keep their area when clipped; the rest are clipped.
    let (mut inside, mut protruding, mut sum) = (0, 0, 0.0);
    for (c, &h) in cells.iter().zip(&clipped) {
        assert!(h.is_finite() && h > 0.0);
        match c {
            CellArea::Bounded(a) => {
                assert!(a.is_finite() && *a > 0.0);
                assert!(h <= a * (1.0 + 1e-12), "clip {h} larger than cell {a}");
                if rel(h, *a) < 1e-12 {
                    inside += 1;
                    sum += a;
                } else {
                    protruding += 1;
                    sum += h;
                }
            }
            CellArea::Unbounded => sum += h,
        }
    }
    assert!(rel(sum, hull_area) < 1e-9, "{sum}");
    assert!(inside > 1800, "inside {inside}, protruding {protruding}");
    // The four corners and the pack's hull sites are all unbounded, and nothing else is.
    let tri = triangulate(&id, &p).unwrap();
    let mut on_hull = vec![false; p.len()];
    for e in tri.convex_hull() {
        on_hull[e.from().data().idx] = true;
    }
    for (c, h) in cells.iter().zip(&on_hull) {
        assert_eq!(c.is_bounded(), !h);
    }
    assert!(on_hull[2000..].iter().all(|&h| h));
}

#[test]
fn bounded_cells_match_half_plane_clip_of_a_large_box() {
    // Independent construction: a box containing every circumcentre, cut by the bisectors.
    let p = bench_points(2000, 3);
    let id = ids(p.len());
    let cells = cell_areas(&id, &p).unwrap();
    let tri = triangulate(&id, &p).unwrap();
    let far = tri
        .inner_faces()
        .map(|f| {
            let c = f.circumcenter();
            c.x.abs().max(c.y.abs())
        })
        .fold(0.0, f64::max);
    let h = 2.0 * far;
    let boxed = clipped_areas(&tri, p.len(), &[[-h, -h], [h, -h], [h, h], [-h, h]]);
    let mut n_bounded = 0;
    for (c, b) in cells.iter().zip(&boxed) {
        if let Some(a) = c.area() {
            assert!(rel(*b, a) < 1e-9, "{a} vs box clip {b}");
            n_bounded += 1;
        }
    }
    assert!(n_bounded > 1800, "{n_bounded}");
}

#[test]
fn site_near_hull_edge_has_its_true_large_cell() {
    // s = (0, δ) just above the hull edge A–B: circumcentre of (A, B, s) at z ≈ −1/(2δ).
    let d = 1e-3;
    let p = [[-1.0, 0.0], [1.0, 0.0], [0.0, 10.0], [0.0, d]];
    let cells = cell_areas(&[1, 2, 3, 4], &p).unwrap();
    assert_eq!(&cells[..3], &[CellArea::Unbounded; 3]);
    let cc = |a: [f64; 2], b: [f64; 2], c: [f64; 2]| {
        let u = circumcentre_at_origin([b[0] - a[0], b[1] - a[1]], [c[0] - a[0], c[1] - a[1]]);
        [u[0] + a[0], u[1] + a[1]]
    };
    let tri = [cc(p[0], p[1], p[3]), cc(p[1], p[2], p[3]), cc(p[2], p[0], p[3])];
    assert!((tri[0][1] - (d * d - 1.0) / (2.0 * d)).abs() < 1e-9);
    let want = polygon_area(&tri);
    let got = cells[3].area().unwrap();
    assert!(rel(got, want) < 1e-12, "{got} vs {want}");
    assert!(got > 100.0);
    let clipped = hull_clipped_areas(&[1, 2, 3, 4], &p).unwrap();
    assert!(clipped[3] < 10.0);
    assert!(rel(clipped.iter().sum::<f64>(), 10.0) < 1e-12);
}

#[test]
fn cocircular_ring_centre_cell() {
    // 8 sites on a unit circle around a centre: the centre's cell is the regular octagon of apothem 1/2.
    let mut p: Vec<[f64; 2]> = (0..8)
        .map(|k| {
            let t = 2.0 * PI * k as f64 / 8.0;
            [t.cos(), t.sin()]
        })
        .collect();
    p.push([0.0, 0.0]);
    let cells = cell_areas(&ids(9), &p).unwrap();
    let want = 8.0 * 0.25 * (PI / 8.0).tan();
    assert!(rel(cells[8].area().unwrap(), want) < 1e-12);
    assert!(cells[..8].iter().all(|c| !c.is_bounded()));
}

#[test]
fn duplicate_centres_name_both_grains() {
    let p = [[0.0, 0.0], [1.5, 2.0], [3.0, 0.0], [1.5, 2.0], [1.0, 1.0]];
    let m = geometry_msg(cell_areas(&[10, 20, 30, 40, 50], &p));
    assert!(m.contains("20") && m.contains("40"), "{m}");
    let m = geometry_msg(hull_clipped_areas(&[10, 20, 30, 40, 50], &p));
    assert!(m.contains("grains 20 and 40"), "{m}");
    // Duplicates among collinear points, and a pair of two.
    let m = geometry_msg(cell_areas(&[1, 2, 3], &[[0.0, 0.0], [1.0, 0.0], [0.0, 0.0]]));
    assert!(m.contains("grains 1 and 3"), "{m}");
    let m = geometry_msg(cell_areas(&[4, 5], &[[1.0, 1.0], [1.0, 1.0]]));
    assert!(m.contains("grains 4 and 5"), "{m}");
    // -0.0 and 0.0 are the same point.
    let m = geometry_msg(cell_areas(&[7, 8, 9], &[[0.0, 1.0], [-0.0, 1.0], [2.0, 3.0]]));
    assert!(m.contains("grains 7 and 8"), "{m}");
}

#[test]
fn non_finite_and_mismatched_input_are_errors() {
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let p = [[0.0, 0.0], [1.0, bad], [2.0, 0.5]];
        let m = geometry_msg(cell_areas(&[5, 6, 7], &p));
        assert!(m.contains("grain 6") && m.contains("non-finite"), "{m}");
    }
    let m = geometry_msg(cell_areas(&[5, 6, 7], &[[0.0, 0.0], [1e61, 0.0], [0.0, 1.0]]));
    assert!(m.contains("grain 6"), "{m}");
    let m = geometry_msg(cell_areas(&[1, 2], &[[0.0, 0.0]]));
    assert!(m.contains("2 grain ids but 1 points"), "{m}");
}

#[test]
fn near_duplicates_give_finite_positive_areas() {
    let (nx, ny) = (9, 9);
    let (mut p, _) = square_lattice(nx, ny, 1.0);
    p.push([4.0 + 1e-9, 4.0 + 0.3e-9]); // next to site (4, 4) = index 40
    p.push([2.0, 6.0 + 1e-9]); // next to site (2, 6) = index 56
    let cells = cell_areas(&ids(p.len()), &p).unwrap();
    for c in &cells {
        if let Some(a) = c.area() {
            assert!(a.is_finite() && a > 0.0, "{a}");
        }
    }
    let pair = cells[40].area().unwrap() + cells[81].area().unwrap();
    assert!((pair - 1.0).abs() < 1e-6, "{pair}");
    let pair = cells[56].area().unwrap() + cells[82].area().unwrap();
    assert!((pair - 1.0).abs() < 1e-6, "{pair}");
    assert!(cells[81].area().unwrap() > 1e-12 && cells[81].area().unwrap() < 1.0);
    let clipped = hull_clipped_areas(&ids(p.len()), &p).unwrap();
    assert!(clipped.iter().all(|h| h.is_finite() && *h >= 0.0));
    assert!(rel(clipped.iter().sum::<f64>(), 64.0) < 1e-12);
    // Tiny coordinates are flushed to zero, so they collide with the origin.
    let m = geometry_msg(cell_areas(&[1, 2, 3], &[[0.0, 0.0], [1e-50, 0.0], [1.0, 1.0]]));
    assert!(m.contains("grains 1 and 2"), "{m}");
}

#[test]
fn collinear_points_are_all_unbounded() {
    let lines: [Vec<[f64; 2]>; 2] = [
        (0..10).map(|i| [i as f64 * 0.5, 3.0]).collect(),
        (0..10).map(|i| [i as f64, 2.0 * i as f64 - 1.0]).collect(),
    ];
    for p in &lines {
        let cells = cell_areas(&ids(p.len()), p).unwrap();
        assert_eq!(cells, vec![CellArea::Unbounded; p.len()]);
        assert_eq!(hull_clipped_areas(&ids(p.len()), p).unwrap(), vec![0.0; p.len()]);
    }
    // Nearly collinear (not exactly representable): finite, positive areas where bounded.
    let p: Vec<[f64; 2]> = (0..50).map(|i| [i as f64 * 0.1, i as f64 * 0.3]).collect();
    let cells = cell_areas(&ids(p.len()), &p).unwrap();
    let mut n_bounded = 0;
    for c in &cells {
        if let Some(a) = c.area() {
            assert!(a.is_finite() && a > 0.0, "{a}");
            n_bounded += 1;
        }
    }
    // Every hull site is unbounded; interior ones are bounded (huge cells) unless a circumcentre
    // overflows to infinity in f64 (here: one site).
    let tri = triangulate(&ids(p.len()), &p).unwrap();
    let mut on_hull = vec![false; p.len()];
    for e in tri.convex_hull() {
        on_hull[e.from().data().idx] = true;
    }
    let n_interior = on_hull.iter().filter(|&&h| !h).count();
    for (c, h) in cells.iter().zip(&on_hull) {
        assert!(!(c.is_bounded() && *h));
    }
    assert!(
        n_interior >= 30 && n_bounded + 3 >= n_interior,
        "{n_bounded} of {n_interior}"
    );
    eprintln!("nearly collinear: {n_bounded} of {n_interior} interior cells bounded");
    let clipped = hull_clipped_areas(&ids(p.len()), &p).unwrap();
    assert!(clipped.iter().all(|h| h.is_finite() && *h >= 0.0));
}

#[test]
fn zero_one_two_three_points() {
    assert!(cell_areas(&[], &[]).unwrap().is_empty());
    assert!(hull_clipped_areas(&[], &[]).unwrap().is_empty());
    assert_eq!(
        cell_areas(&[3], &[[1.0, 2.0]]).unwrap(),
        vec![CellArea::Unbounded]
    );
    assert_eq!(hull_clipped_areas(&[3], &[[1.0, 2.0]]).unwrap(), vec![0.0]);
    let two = [[0.0, 0.0], [1.0, 1.0]];
    assert_eq!(cell_areas(&[1, 2], &two).unwrap(), vec![CellArea::Unbounded; 2]);
    assert_eq!(hull_clipped_areas(&[1, 2], &two).unwrap(), vec![0.0; 2]);
    let three = [[0.0, 0.0], [2.0, 0.0], [0.0, 2.0]];
    assert_eq!(
        cell_areas(&[1, 2, 3], &three).unwrap(),
        vec![CellArea::Unbounded; 3]
    );
    let h = hull_clipped_areas(&[1, 2, 3], &three).unwrap();
    // Right angle at the origin: its cell ∩ triangle is the unit square; the others 1/2 each.
    assert!(rel(h[0], 1.0) < 1e-15 && rel(h[1], 0.5) < 1e-15 && rel(h[2], 0.5) < 1e-15);
}

#[test]
fn bench_points_are_deterministic_and_in_the_box() {
    let p = bench_points(1000, 42);
    assert_eq!(p, bench_points(1000, 42));
    assert_ne!(p, bench_points(1000, 43));
    let side = 1000f64.sqrt();
    assert!(
        p.iter()
            .all(|v| (0.0..side).contains(&v[0]) && (0.0..side).contains(&v[1]))
    );
    let cells = cell_areas(&ids(p.len()), &p).unwrap();
    let mut bounded: Vec<f64> = cells.iter().filter_map(|c| c.area()).collect();
    assert!(bounded.len() > 900, "{}", bounded.len());
    bounded.sort_by(f64::total_cmp);
    // Density 1: typical cells have unit area; a few sites just inside long hull edges have huge
    // (true) cells, which is why the mean is useless here.
    let median = bounded[bounded.len() / 2];
    assert!((0.8..1.2).contains(&median), "median cell area {median}");
    eprintln!(
        "bench_points(1000): largest bounded cell {:.3e}",
        bounded.last().unwrap()
    );
}
