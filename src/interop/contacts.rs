//! Contacts from `dump local` frames (LAMMPS `compute pair/local` + `property/local patom1 patom2`,
//! LIGGGHTS `compute pair/gran/local`): the columns' meanings, and the contact point, normal and
//! tangential force rebuilt from the grain positions as tapas stores its own contacts.

use std::collections::HashSet;

use crate::error::{Error, Result};
use crate::io::schema::ContactRow;

use super::lammps_dump::Frame;

/// What one column of a `dump local` frame holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Field {
    /// Atom id of the first atom (`patom1`, LIGGGHTS `id` 1st value).
    Id1,
    /// Atom id of the second atom.
    Id2,
    /// Normal force on atom 1 (LAMMPS `pair/local fx fy fz` of a granular pair style), component 0–2.
    Normal(usize),
    /// Tangential force on atom 1 (LAMMPS `p1 p2 p3` of `gran/hooke/history`), component 0–2.
    Tangential(usize),
    /// Total force on atom 1 (LIGGGHTS `force`), split by the positions, component 0–2.
    Total(usize),
    /// Distance of the two centres (LAMMPS `pair/local dist`): checked against the positions, which
    /// catches columns of two computes out of step.
    Dist,
    /// Anything else (positions, torques, history, …): not read.
    Skip,
}

/// The column layout of the reference LAMMPS output: `dump local … c_pl[1] c_pl[2] c_pf[1] … c_pf[7]` with
/// `compute pl all property/local patom1 patom2` and `compute pf all pair/local dist fx fy fz p1 p2 p3`.
pub const LAMMPS_LAYOUT: &str = "id1,id2,dist,fnx,fny,fnz,ftx,fty,ftz";
/// The column layout of LIGGGHTS `compute … pair/gran/local id force` (ids, periodic flag, force).
pub const LIGGGHTS_LAYOUT: &str = "id1,id2,_,fx,fy,fz";

/// Parses a comma-separated layout (`id1,id2,fnx,…`, `_` skips a column); ids and a full force (normal,
/// or total) are required.
pub fn parse_layout(text: &str) -> Result<Vec<Field>> {
    let bad = |why: String| Error::Parameter {
        name: "--contact-columns".into(),
        value: text.into(),
        allowed: format!(
            "comma-separated id1, id2, [dist,] fnx fny fnz [ftx fty ftz] or fx fy fz, `_` to skip ({why})"
        ),
    };
    let fields: Vec<Field> = text
        .split(',')
        .map(|t| {
            let t = t.trim();
            let axis = |s: &str| match s {
                "x" => Some(0),
                "y" => Some(1),
                "z" => Some(2),
                _ => None,
            };
            Ok(match t {
                "id1" => Field::Id1,
                "id2" => Field::Id2,
                "dist" => Field::Dist,
                "_" | "skip" => Field::Skip,
                _ => match (
                    t.get(..2),
                    t.get(2..).and_then(axis),
                    t.get(..1),
                    t.get(1..).and_then(axis),
                ) {
                    (Some("fn"), Some(a), _, _) => Field::Normal(a),
                    (Some("ft"), Some(a), _, _) => Field::Tangential(a),
                    (_, _, Some("f"), Some(a)) => Field::Total(a),
                    _ => return Err(bad(format!("unknown `{t}`"))),
                },
            })
        })
        .collect::<Result<_>>()?;
    let has = |f: Field| fields.contains(&f);
    if !(has(Field::Id1) && has(Field::Id2)) {
        return Err(bad("id1 and id2 are required".into()));
    }
    let normal = (0..3).all(|a| has(Field::Normal(a)));
    let total = (0..3).all(|a| has(Field::Total(a)));
    if normal == total {
        return Err(bad("give either fnx fny fnz or fx fy fz".into()));
    }
    if total && (0..3).any(|a| has(Field::Tangential(a))) {
        return Err(bad(
            "ft… with fx fy fz: the tangential part is taken from the total force".into(),
        ));
    }
    Ok(fields)
}

/// The contacts of one configuration from its `dump local` frame. `grain_of` maps an atom id to its grain
/// (None: no such atom), `xyz` are the grains' centres and `to_tapas` reorders a source vector's components
/// into tapas's (x width, y thickness, z vertical). Pairs that do not overlap (pair/local lists every pair
/// within the neighbour cutoff) are dropped, a pair listed twice is kept once, and rows come out sorted
/// by (i, j) with i < j and the forces on i.
pub fn contacts_of(
    frame: &Frame,
    layout: &[Field],
    grain_of: &dyn Fn(f64) -> Option<u32>,
    xyz: &[[f64; 3]],
    to_tapas: &dyn Fn([f64; 3]) -> [f64; 3],
) -> Result<Vec<ContactRow>> {
    if frame.columns.len() != layout.len() {
        return Err(frame.error(
            frame.header_line,
            format!(
                "{} columns, but --contact-columns names {} ({})",
                frame.columns.len(),
                layout.len(),
                frame.columns.join(" ")
            ),
        ));
    }
    let col = |f: Field| layout.iter().position(|g| *g == f);
    let c_id = [col(Field::Id1), col(Field::Id2)];
    let c_n: Vec<Option<usize>> = (0..3).map(|a| col(Field::Normal(a))).collect();
    let c_t: Vec<Option<usize>> = (0..3).map(|a| col(Field::Tangential(a))).collect();
    let c_f: Vec<Option<usize>> = (0..3).map(|a| col(Field::Total(a))).collect();
    let c_dist = col(Field::Dist);
    let mut seen = HashSet::new();
    let mut out = Vec::new();
    for row in 0..frame.rows() {
        let line = frame.row_line(row);
        let mut ends = [0u32; 2];
        for (end, c) in ends.iter_mut().zip(c_id) {
            let id = frame.get(row, c.unwrap_or_default());
            *end = grain_of(id).ok_or_else(|| {
                frame.error(
                    line,
                    format!("contact names atom {id}, absent from the configuration"),
                )
            })?;
        }
        let [a, b] = ends;
        if a == b {
            return Err(frame.error(line, format!("contact of atom grain {a} with itself")));
        }
        let vec3 = |cols: &[Option<usize>]| -> Option<[f64; 3]> {
            let v = [0, 1, 2].map(|k| cols[k].map(|c| frame.get(row, c)));
            Some(to_tapas([v[0]?, v[1]?, v[2]?]))
        };
        let (xa, xb) = (xyz[a as usize], xyz[b as usize]);
        let d = [xa[0] - xb[0], xa[1] - xb[1], xa[2] - xb[2]];
        let r = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        if let Some(c) = c_dist {
            let dist = frame.get(row, c);
            // Six significant digits (LAMMPS's default %g) still pass; a pair of other atoms does not.
            if (dist - r).abs() > 1e-5 * (1.0 + r) {
                return Err(frame.error(
                    line,
                    format!("dist {dist}, but the configuration puts these atoms {r} apart (columns of two computes out of step, or the wrong configuration)"),
                ));
            }
        }
        let overlap = 1.0 - r;
        let touching = overlap > 0.0 && r > 0.0;
        if !(touching && seen.insert((a.min(b), a.max(b)))) {
            continue;
        }
        // n points from the second grain to the first, as in tapas's own contacts.
        let n = d.map(|v| v / r);
        let (normal, tangential) = match vec3(&c_n) {
            Some(fnv) => (fnv, vec3(&c_t).unwrap_or([0.0; 3])),
            None => {
                let f = vec3(&c_f).unwrap_or([0.0; 3]);
                let fn_mag = f[0] * n[0] + f[1] * n[1] + f[2] * n[2];
                let fnv = n.map(|v| v * fn_mag);
                (fnv, [f[0] - fnv[0], f[1] - fnv[1], f[2] - fnv[2]])
            }
        };
        let lever = 0.5 - 0.5 * overlap;
        let point = [0, 1, 2].map(|k| xa[k] - n[k] * lever);
        // Stored with i < j: the forces then are those on the smaller id, the reaction of the ones on a.
        let (i, j, sign) = if a < b { (a, b, 1.0) } else { (b, a, -1.0) };
        out.push(ContactRow {
            i,
            j: i64::from(j),
            point,
            normal: normal.map(|v| sign * v),
            tangential: tangential.map(|v| sign * v),
            overlap,
        });
    }
    out.sort_by_key(|c| (c.i, c.j));
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layouts_parse() {
        assert_eq!(parse_layout(LAMMPS_LAYOUT).unwrap().len(), 9);
        assert_eq!(parse_layout(LIGGGHTS_LAYOUT).unwrap()[3], Field::Total(0));
        assert!(parse_layout("id1,id2,fx,fy").is_err());
        assert!(parse_layout("id1,id2,fx,fy,fz,ftx,fty,ftz").is_err());
        assert!(parse_layout("id1,id2,fx,fy,fq").is_err());
    }
}
