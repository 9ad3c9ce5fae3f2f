//! `tapas export lammps-data`: one stored configuration as a LAMMPS data file (atom_style sphere, diameter
//! 1, density 6/π so that each grain's mass is 1), to restart it in LAMMPS; positions written exactly.

use std::fmt::Write as _;
use std::path::Path;

use crate::error::Result;
use crate::io::run_dir::atomic_write;

use super::export_xyz::RunView;

/// Density of a unit-diameter sphere of unit mass, 6/π.
pub const UNIT_SPHERE_DENSITY: f64 = 6.0 / std::f64::consts::PI;

/// The data file text of tap `tap` of the run in `dir`. Atom id k + 1 is grain k. The box holds the cell
/// (x in [0, L], y in [0, thickness], z from the base) and every centre with half a diameter to spare.
pub fn lammps_data_text(dir: &Path, tap: u32) -> Result<String> {
    let run = RunView::read(dir)?;
    let c = run.select(&[tap])?[0];
    let lo_hi = |axis: usize, lo: f64, hi: f64| {
        let (mut a, mut b) = (lo, hi);
        for p in &c.xyz {
            a = a.min(p[axis] - 0.5);
            b = b.max(p[axis] + 0.5);
        }
        (a, b)
    };
    let (xlo, xhi) = lo_hi(0, 0.0, run.width);
    let (ylo, yhi) = lo_hi(1, 0.0, run.thickness);
    let (zlo, zhi) = lo_hi(2, 0.0, 1.0);
    let mut s = String::new();
    let _ = writeln!(
        s,
        "LAMMPS data file from tapas: tap {tap} of a run of {} grains (atom_style sphere)\n",
        c.xyz.len()
    );
    let _ = writeln!(s, "{} atoms\n1 atom types\n", c.xyz.len());
    let _ = writeln!(
        s,
        "{xlo} {xhi} xlo xhi\n{ylo} {yhi} ylo yhi\n{zlo} {} zlo zhi\n",
        zhi + 1.0
    );
    let _ = writeln!(s, "Atoms # sphere\n");
    for (g, p) in c.xyz.iter().enumerate() {
        // Rust's shortest representation reads back to the same double (LAMMPS parses with strtod).
        let _ = writeln!(
            s,
            "{} 1 1 {UNIT_SPHERE_DENSITY} {} {} {}",
            g + 1,
            p[0],
            p[1],
            p[2]
        );
    }
    Ok(s)
}

/// Writes [`lammps_data_text`] to `out` atomically; returns the number of atoms.
pub fn export_lammps_data(dir: &Path, tap: u32, out: &Path) -> Result<usize> {
    let text = lammps_data_text(dir, tap)?;
    let atoms = text
        .lines()
        .nth(2)
        .and_then(|l| l.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or(0);
    atomic_write(out, text.as_bytes())?;
    Ok(atoms)
}
