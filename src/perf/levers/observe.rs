//! The observables of one static configuration (φ_conf, Tr Σ, z_cm of a layer), computed in process
//! from the engine's state with the same functions as the analysis stages.

use crate::analysis::layer::{LayerParams, layer_members};
use crate::analysis::stress::{Contact, force_moments, trace_xz};
use crate::analysis::surface::{SurfaceParams, depths, surface};
use crate::analysis::voronoi::{CellArea, cell_areas, phi_local};
use crate::error::{Error, Result};
use crate::sim::Engine;

/// The layer observables of one static configuration (paper Sec. III C), computed in process with the
/// same functions as the stages.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LayerObservables {
    /// φ_conf: mean Voronoi φ_local over the layer.
    pub phi: f64,
    /// Layer mean of Tr Σ = Σxx + Σzz (negative under compression).
    pub trace: f64,
    /// Centre-of-mass height of the whole pack.
    pub zcm: f64,
    /// Layer population N_a.
    pub n_a: usize,
}

/// φ_conf, Tr Σ and z_cm of the engine's current state, for the layer `layer` below the default surface.
pub fn layer_observables(engine: &Engine, layer: &LayerParams) -> Result<LayerObservables> {
    let width = engine.params().width;
    let kin = engine.kinematics();
    let xs: Vec<f64> = kin.iter().map(|k| k.x.x).collect();
    let zs: Vec<f64> = kin.iter().map(|k| k.x.z).collect();
    let profile = surface(&xs, &zs, width, &SurfaceParams::default())?;
    let members = layer_members(&xs, &zs, &depths(&profile, &xs, &zs), width, layer)?;
    let ids: Vec<u32> = (0..kin.len() as u32).collect();
    let points: Vec<[f64; 2]> = xs.iter().zip(&zs).map(|(&x, &z)| [x, z]).collect();
    let areas = cell_areas(&ids, &points)?;
    let positions: Vec<[f64; 3]> = kin.iter().map(|k| [k.x.x, k.x.y, k.x.z]).collect();
    let contacts: Vec<Contact> = engine.contacts().iter().map(stress_contact).collect();
    let sigma = force_moments(&contacts, &positions)?;
    let (mut phi, mut trace, mut n_a) = (0.0, 0.0, 0usize);
    for (i, _) in members.iter().enumerate().filter(|(_, m)| **m) {
        let CellArea::Bounded(a) = areas[i] else {
            return Err(Error::Geometry(format!(
                "layer grain {i} has an unbounded Voronoi cell"
            )));
        };
        phi += phi_local(a);
        trace += trace_xz(&sigma[i]);
        n_a += 1;
    }
    if n_a == 0 {
        return Err(Error::Geometry(format!(
            "the layer D{} T{} is empty: the column is too short for it",
            layer.depth, layer.thickness
        )));
    }
    Ok(LayerObservables {
        phi: phi / n_a as f64,
        trace: trace / n_a as f64,
        zcm: engine.center_of_mass_z(),
        n_a,
    })
}

/// An engine contact as the stress stage reads it (normal and tangential force summed).
pub fn stress_contact(c: &crate::sim::ContactRecord) -> Contact {
    let f = c.normal + c.tangential;
    Contact {
        i: c.i,
        j: crate::run::simulate::body_code(c.other),
        point: [c.point.x, c.point.y, c.point.z],
        force_on_i: [f.x, f.y, f.z],
    }
}
