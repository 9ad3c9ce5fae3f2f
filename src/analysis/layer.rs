//! Membership of the layer of analysis: grains whose centres lie at a given depth below the free surface
//! and away from the side walls (Gago, Maza & Pugnaloni, Phys. Rev. E 91, 032207 (2015), Sec. III D:
//! a layer 3 d thick at 10 d below the surface, excluding centres less than 2 d from the side walls;
//! 15 d thick for fluctuations).
//!
//! Grain i is a member iff D ≤ depth_i ≤ D + T and wall_margin ≤ x_i ≤ L − wall_margin. All four bounds
//! are inclusive. Depths come from [`super::surface::depths`]. The base margin B (z_i ≥ B) needs heights, so
//! the layer stage applies it to these members (`analysis::stages::layer_stage`).
//!
//! The flat layer (`flat`, for the paper's comparison in Sec. III D) measures depth from the mean height
//! of the configuration's free-surface profile instead of the local surface: a horizontal band.

use crate::error::{Error, Result};

/// The name of the default layer definition ([`LayerParams::default`]), the default of every command that
/// takes a layer (and of the pipelines' `LAYER`, through `tapas defaults`).
pub const DEFAULT_NAME: &str = "D10_T3_M2";

/// The name of the default layer of the fluctuations ([`LayerParams::fluctuations`]: the paper's 15 d).
pub const FLUCT_NAME: &str = "D10_T15_M2";

/// Where the layer sits (all in grain diameters).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LayerParams {
    /// Depth D of the layer's top below the free surface (default 10).
    pub depth: f64,
    /// Thickness T of the layer (default 3; the paper uses 15 for fluctuations).
    pub thickness: f64,
    /// Least distance of a member's centre from either side wall (default 2).
    pub wall_margin: f64,
    /// Depth below the mean surface height (a horizontal band) instead of below the local surface.
    pub flat: bool,
    /// Least height of a member's centre above the base (default 0: none). Where the surface dips, a deep
    /// layer can reach the base; this keeps its bottom rows out, as the wall margin keeps the walls'.
    pub base_margin: f64,
}

impl Default for LayerParams {
    fn default() -> Self {
        LayerParams {
            depth: 10.0,
            thickness: 3.0,
            wall_margin: 2.0,
            flat: false,
            base_margin: 0.0,
        }
    }
}

impl LayerParams {
    /// The paper's layer of the fluctuations (Sec. III D): the default layer, 15 d thick.
    pub fn fluctuations() -> Self {
        LayerParams {
            thickness: 15.0,
            ..LayerParams::default()
        }
    }

    /// Checks depth ≥ 0, thickness > 0 and wall_margin ≥ 0, all finite; the error names the parameter.
    pub fn validate(&self) -> Result<()> {
        check("depth", self.depth, self.depth >= 0.0, "a finite number ≥ 0")?;
        check(
            "thickness",
            self.thickness,
            self.thickness > 0.0,
            "a finite number > 0",
        )?;
        let m = self.wall_margin;
        check("wall_margin", m, m >= 0.0, "a finite number ≥ 0")?;
        let b = self.base_margin;
        check("base_margin", b, b >= 0.0, "a finite number ≥ 0")
    }

    /// The parameters as stored in a layer file's metadata: `depth=10 thickness=3 wall_margin=2`, with
    /// ` flat=true` appended for a flat layer.
    pub fn to_metadata(&self) -> String {
        let flat = if self.flat { " flat=true" } else { "" };
        let base = if self.base_margin > 0.0 {
            format!(" base_margin={}", self.base_margin)
        } else {
            String::new()
        };
        format!(
            "depth={} thickness={} wall_margin={}{base}{flat}",
            self.depth, self.thickness, self.wall_margin
        )
    }

    /// The default name of this layer definition, e.g. `D10_T3_M2` (`D10_T3_M2_flat` when flat).
    pub fn default_name(&self) -> String {
        let flat = if self.flat { "_flat" } else { "" };
        let base = if self.base_margin > 0.0 {
            format!("_B{}", self.base_margin)
        } else {
            String::new()
        };
        format!(
            "D{}_T{}_M{}{base}{flat}",
            self.depth, self.thickness, self.wall_margin
        )
    }

    /// Parses [`LayerParams::default_name`]'s format back (`D10_T3_M2`, `D5_T1.5_M2_B2_flat`): the
    /// definition whose default name is exactly `name`, else `None` (a custom name, `tapas layer --name`).
    pub fn from_name(name: &str) -> Option<LayerParams> {
        let flat = name.ends_with("_flat");
        let mut parts = name.strip_suffix("_flat").unwrap_or(name).split('_');
        let mut number = |tag: char| -> Option<f64> { parts.next()?.strip_prefix(tag)?.parse().ok() };
        let (depth, thickness, wall_margin) = (number('D')?, number('T')?, number('M')?);
        let base_margin = number('B').unwrap_or(0.0);
        let p = LayerParams {
            depth,
            thickness,
            wall_margin,
            flat,
            base_margin,
        };
        (p.default_name() == name).then_some(p)
    }

    /// Parses [`LayerParams::to_metadata`]'s format; `None` when a key is missing or not a number.
    pub fn from_metadata(text: &str) -> Option<LayerParams> {
        let get = |key: &str| {
            text.split_whitespace()
                .find_map(|kv| kv.strip_prefix(key)?.strip_prefix('='))
                .and_then(|v| v.parse::<f64>().ok())
        };
        Some(LayerParams {
            depth: get("depth")?,
            thickness: get("thickness")?,
            wall_margin: get("wall_margin")?,
            flat: text.split_whitespace().any(|kv| kv == "flat=true"),
            base_margin: get("base_margin").unwrap_or(0.0),
        })
    }
}

/// Depths below the mean of the surface profile `profile_z`: the depths of the flat layer.
pub fn flat_depths(profile_z: &[f64], zs: &[f64]) -> Vec<f64> {
    let mean = profile_z.iter().sum::<f64>() / profile_z.len().max(1) as f64;
    zs.iter().map(|z| mean - z).collect()
}

/// For each grain, whether it belongs to the layer, given its centre abscissa `xs[i]`, height `zs[i]`, its
/// depth below the free surface `depths[i]` and the cell width `width`: depth within the layer, at least
/// `wall_margin` from the side walls and at least `base_margin` above the base.
///
/// Errors: mismatched lengths, a non-finite x or depth (naming the grain index), `width` ≤ 0, an invalid
/// parameter, or a wall margin that leaves no room (2 wall_margin > width), each naming the culprit.
pub fn layer_members(
    xs: &[f64],
    zs: &[f64],
    depths: &[f64],
    width: f64,
    p: &LayerParams,
) -> Result<Vec<bool>> {
    p.validate()?;
    check_input(xs, zs, depths, width, p)?;
    let (top, bottom) = (p.depth, p.depth + p.thickness);
    let (left, right) = (p.wall_margin, width - p.wall_margin);
    let inside = |x: f64, z: f64, d: f64| {
        (top..=bottom).contains(&d) && (left..=right).contains(&x) && z >= p.base_margin
    };
    Ok((0..xs.len()).map(|i| inside(xs[i], zs[i], depths[i])).collect())
}

fn invalid(name: impl Into<String>, value: impl ToString, allowed: &str) -> Error {
    Error::Parameter {
        name: name.into(),
        value: value.to_string(),
        allowed: allowed.into(),
    }
}

fn check(name: &str, value: f64, ok: bool, allowed: &str) -> Result<()> {
    if value.is_finite() && ok {
        Ok(())
    } else {
        Err(invalid(name, value, allowed))
    }
}

fn check_input(xs: &[f64], zs: &[f64], depths: &[f64], width: f64, p: &LayerParams) -> Result<()> {
    check("width", width, width > 0.0, "a finite number > 0")?;
    let m = p.wall_margin;
    check(
        "wall_margin",
        m,
        2.0 * m <= width,
        &format!("at most width / 2 = {}", width / 2.0),
    )?;
    if xs.len() != depths.len() || xs.len() != zs.len() {
        let value = format!("{} x, {} z and {} depths", xs.len(), zs.len(), depths.len());
        return Err(invalid("grains", value, "as many z and depths as x coordinates"));
    }
    for (i, ((&x, &z), &d)) in xs.iter().zip(zs).zip(depths).enumerate() {
        check(&format!("x[{i}]"), x, true, "a finite number")?;
        check(&format!("z[{i}]"), z, true, "a finite number")?;
        check(&format!("depth[{i}]"), d, true, "a finite number")?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn count(v: &[bool]) -> usize {
        v.iter().filter(|&&b| b).count()
    }

    #[test]
    fn defaults_are_the_papers() {
        let p = LayerParams::default();
        assert_eq!((p.depth, p.thickness, p.wall_margin), (10.0, 3.0, 2.0));
    }

    #[test]
    fn depth_window_is_inclusive_at_both_ends() {
        // One column of grains at x = 5, depths 0, 0.5, ..., 20 (41 grains).
        let depths: Vec<f64> = (0..=40).map(|k| 0.5 * k as f64).collect();
        let xs = vec![5.0; depths.len()];
        let m = layer_members(&xs, &vec![20.0; xs.len()], &depths, 10.0, &LayerParams::default()).unwrap();
        // 10, 10.5, ..., 13: seven grains, both 10 and 13 included.
        assert_eq!(count(&m), 7);
        assert!(m[20] && m[26] && !m[19] && !m[27]);
    }

    #[test]
    fn wall_margin_is_inclusive_and_excludes_grains_near_walls() {
        // One row at depth 11, x = 0.5, 1.0, ..., 19.5 in a cell of width 20.
        let xs: Vec<f64> = (1..40).map(|k| 0.5 * k as f64).collect();
        let depths = vec![11.0; xs.len()];
        let m = layer_members(&xs, &vec![20.0; xs.len()], &depths, 20.0, &LayerParams::default()).unwrap();
        // x in [2, 18]: 2.0, 2.5, ..., 18.0, 33 grains.
        assert_eq!(count(&m), 33);
        let first = xs.iter().position(|&x| x == 2.0).unwrap();
        let last = xs.iter().position(|&x| x == 18.0).unwrap();
        assert!(m[first] && m[last] && !m[first - 1] && !m[last + 1]);
    }

    #[test]
    fn both_conditions_are_required() {
        let xs = [1.0, 5.0, 5.0, 9.5, 5.0];
        let depths = [11.0, 11.0, 9.9, 12.0, 13.1];
        let m = layer_members(&xs, &vec![20.0; xs.len()], &depths, 10.0, &LayerParams::default()).unwrap();
        assert_eq!(m, vec![false, true, false, false, false]);
        let thick = LayerParams {
            thickness: 15.0,
            wall_margin: 0.0,
            ..LayerParams::default()
        };
        let m = layer_members(&xs, &vec![20.0; xs.len()], &depths, 10.0, &thick).unwrap();
        assert_eq!(m, vec![true, true, false, true, true]);
    }

    fn err_text(xs: &[f64], depths: &[f64], width: f64, p: LayerParams) -> String {
        layer_members(xs, &vec![20.0; xs.len()], depths, width, &p)
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn bad_input_is_named() {
        let p = LayerParams::default();
        assert!(err_text(&[1.0], &[1.0, 2.0], 10.0, p).contains("grains"));
        assert!(err_text(&[1.0, f64::NAN], &[1.0, 2.0], 10.0, p).contains("x[1]"));
        assert!(err_text(&[1.0, 2.0], &[1.0, f64::INFINITY], 10.0, p).contains("depth[1]"));
        assert!(err_text(&[1.0], &[1.0], -1.0, p).contains("width"));
        assert!(err_text(&[1.0], &[1.0], 3.0, p).contains("wall_margin"));
        for (name, q) in [
            ("depth", LayerParams { depth: -1.0, ..p }),
            ("thickness", LayerParams { thickness: 0.0, ..p }),
            (
                "wall_margin",
                LayerParams {
                    wall_margin: f64::NAN,
                    ..p
                },
            ),
        ] {
            assert!(err_text(&[1.0], &[1.0], 10.0, q).contains(name), "{name}");
        }
        assert!(layer_members(&[], &[], &[], 10.0, &p).unwrap().is_empty());
    }

    #[test]
    fn base_margin_keeps_layer_grains_off_the_base() {
        // Five grains in the depth window, at heights 0.5 … 2.5: a margin of 1.5 keeps the three at
        // z ≥ 1.5, and the boundary grain is in.
        let xs = [5.0; 5];
        let zs = [0.5, 1.0, 1.5, 2.0, 2.5];
        let depths = [11.0; 5];
        let p = LayerParams {
            base_margin: 1.5,
            ..LayerParams::default()
        };
        let m = layer_members(&xs, &zs, &depths, 10.0, &p).unwrap();
        assert_eq!(m, vec![false, false, true, true, true]);
        let err = layer_members(&xs, &zs[..4], &depths, 10.0, &p)
            .unwrap_err()
            .to_string();
        assert!(err.contains("5 x, 4 z and 5 depths"), "{err}");
    }

    #[test]
    fn flat_depths_are_below_the_mean_surface() {
        // A tilted profile from 9 to 11 (mean 10): a grain at z = 4 is 6 below it wherever it sits.
        let d = flat_depths(&[9.0, 9.5, 10.0, 10.5, 11.0], &[4.0, 10.0, 12.0]);
        assert_eq!(d, vec![6.0, 0.0, -2.0]);
    }

    #[test]
    fn names_round_trip_and_the_default_name_is_the_default() {
        assert_eq!(LayerParams::default().default_name(), DEFAULT_NAME);
        assert_eq!(LayerParams::from_name(DEFAULT_NAME), Some(LayerParams::default()));
        assert_eq!(LayerParams::fluctuations().default_name(), FLUCT_NAME);
        for p in [
            LayerParams {
                depth: 5.0,
                thickness: 1.5,
                wall_margin: 2.0,
                flat: true,
                base_margin: 2.0,
            },
            LayerParams {
                depth: 17.0,
                thickness: 1.0,
                wall_margin: 0.5,
                flat: false,
                base_margin: 0.0,
            },
            LayerParams {
                flat: true,
                ..LayerParams::default()
            },
        ] {
            assert_eq!(
                LayerParams::from_name(&p.default_name()),
                Some(p),
                "{}",
                p.default_name()
            );
        }
        // Names tapas does not give: custom, incomplete, or spelt otherwise than the default name.
        for name in [
            "custom",
            "D10_T3",
            "D10_T3_M2_X1",
            "D10.0_T3_M2",
            "D10_T3_M2_B0",
            "D10_T3_M2_flat_B2",
        ] {
            assert_eq!(LayerParams::from_name(name), None, "{name}");
        }
    }

    #[test]
    fn metadata_round_trips() {
        let p = LayerParams {
            depth: 10.0,
            thickness: 15.0,
            wall_margin: 2.5,
            flat: false,
            base_margin: 0.0,
        };
        assert_eq!(LayerParams::from_metadata(&p.to_metadata()), Some(p));
        let flat = LayerParams { flat: true, ..p };
        assert_eq!(LayerParams::from_metadata(&flat.to_metadata()), Some(flat));
        assert_eq!(flat.default_name(), "D10_T15_M2.5_flat");
        assert_eq!(p.default_name(), "D10_T15_M2.5");
        let based = LayerParams {
            base_margin: 2.0,
            ..flat
        };
        assert_eq!(LayerParams::from_metadata(&based.to_metadata()), Some(based));
        assert_eq!(based.default_name(), "D10_T15_M2.5_B2_flat");
        assert_eq!(
            LayerParams::from_metadata("depth=1 thickness=x wall_margin=2"),
            None
        );
    }
}
