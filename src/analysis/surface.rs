//! Free-surface profile z_s(x) of one static configuration and the depth z_s(x_i) − z_i of each grain
//! (Gago, Maza & Pugnaloni, Phys. Rev. E 91, 032207 (2015), Sec. III D: the layer of analysis follows the
//! free surface, which is not flat in wide cells).
//!
//! Algorithm (units of the grain diameter d = 1; cell x ∈ [0, L]):
//! 1. Grid: n = ⌈L / dx⌉ + 1 samples x_k = k L/(n − 1), so the spacing is at most [`SurfaceParams::dx`]
//!    and both walls are samples.
//! 2. Raw height: h_k = max over grains with |x_k − x_i| ≤ 1/2 of the grain's top, z_i + 1/2. A sample no
//!    grain covers takes the value of its nearest covered sample (ties: the left one).
//!    The top is used rather than the circular cap z_i + sqrt(1/4 − (x − x_i)²): the cap envelope of a
//!    row is scalloped, its running median sits near z + √3/4 ≈ z + 0.433 for touching grains, and that
//!    bias depends on the grain spacing. With tops, a flat row gives exactly z + 1/2, and the depth of a
//!    top-row grain is 1/2.
//! 3. Running median over a window spanning [`SurfaceParams::median_width`] (2m + 1 samples,
//!    m = round(width / (2 × grid spacing))). A single grain covers at most 1 d of the window, a
//!    minority of a 3 d window, so the median removes both a lone grain on top and a one-grain hole.
//! 4. Moving average over a window spanning [`SurfaceParams::smooth_width`], to follow the modulated
//!    surface without the staircase of the rows.
//!
//! Windows are truncated at the walls (a sample within half a window of a wall averages fewer samples),
//! so the filters there are less robust: a lone grain touching a wall may survive the median.

use crate::error::{Error, Result};

/// Parameters of the free-surface profile (all in grain diameters).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceParams {
    /// Largest grid spacing; the actual spacing divides L exactly (default 0.25).
    pub dx: f64,
    /// Span of the running-median window (default 3).
    pub median_width: f64,
    /// Span of the moving-average window (default 2).
    pub smooth_width: f64,
}

impl Default for SurfaceParams {
    fn default() -> Self {
        SurfaceParams {
            dx: 0.25,
            median_width: 3.0,
            smooth_width: 2.0,
        }
    }
}

impl SurfaceParams {
    /// Checks that every parameter is finite and positive; the error names the parameter.
    pub fn validate(&self) -> Result<()> {
        let named = [
            ("dx", self.dx),
            ("median_width", self.median_width),
            ("smooth_width", self.smooth_width),
        ];
        for (name, value) in named {
            if !(value.is_finite() && value > 0.0) {
                return Err(invalid(name, value, "a finite number > 0"));
            }
        }
        Ok(())
    }
}

/// A free-surface profile sampled on a regular grid: z[k] = z_s(x0 + k dx).
#[derive(Debug, Clone, PartialEq)]
pub struct Profile {
    /// Abscissa of the first sample (the left wall, 0).
    pub x0: f64,
    /// Grid spacing (d).
    pub dx: f64,
    /// Surface height at each sample (d).
    pub z: Vec<f64>,
}

impl Profile {
    /// z_s(x) by linear interpolation between samples; x outside the grid is clamped to its ends.
    /// NaN for an empty profile or a NaN `x`.
    pub fn at(&self, x: f64) -> f64 {
        let n = self.z.len();
        if n < 2 {
            return self.z.first().copied().unwrap_or(f64::NAN);
        }
        let t = ((x - self.x0) / self.dx).clamp(0.0, (n - 1) as f64);
        if t.is_nan() {
            return f64::NAN;
        }
        let k = (t.floor() as usize).min(n - 2);
        let w = t - k as f64;
        self.z[k] * (1.0 - w) + self.z[k + 1] * w
    }
}

/// Largest number of grid samples accepted (guards against a tiny `dx`).
const MAX_SAMPLES: usize = 10_000_000;

/// Free-surface profile of one configuration: grain centres (`xs`, `zs`) in a cell of width `width`.
///
/// Errors: empty or mismatched inputs, a non-finite coordinate or a centre outside [0, width] (naming the
/// grain index), `width` ≤ 0, a parameter ≤ 0 (naming it).
pub fn surface(xs: &[f64], zs: &[f64], width: f64, p: &SurfaceParams) -> Result<Profile> {
    check_input(xs, zs, width)?;
    p.validate()?;
    let n = (width / p.dx).ceil() as usize + 1;
    if n > MAX_SAMPLES {
        return Err(invalid("dx", p.dx, "at least width / 1e7"));
    }
    let dx = width / (n - 1) as f64;
    let raw = fill_gaps(raw_heights(xs, zs, n, dx));
    let median = running_median(&raw, half_window(p.median_width, dx));
    let z = moving_average(&median, half_window(p.smooth_width, dx));
    Ok(Profile { x0: 0.0, dx, z })
}

/// Depth z_s(x_i) − z_i of each grain below the surface (positive inside the pack).
/// `xs` and `zs` must have the same length (extra entries of the longer one are ignored).
pub fn depths(profile: &Profile, xs: &[f64], zs: &[f64]) -> Vec<f64> {
    debug_assert_eq!(xs.len(), zs.len());
    xs.iter().zip(zs).map(|(&x, &z)| profile.at(x) - z).collect()
}

/// Roughness of the surface: the (population) standard deviation of z_s over the profile's samples.
/// NaN for an empty profile.
pub fn roughness(profile: &Profile) -> f64 {
    let n = profile.z.len() as f64;
    let mean = profile.z.iter().sum::<f64>() / n;
    let var = profile.z.iter().map(|z| (z - mean).powi(2)).sum::<f64>() / n;
    var.sqrt()
}

fn invalid(name: impl Into<String>, value: impl ToString, allowed: &str) -> Error {
    Error::Parameter {
        name: name.into(),
        value: value.to_string(),
        allowed: allowed.into(),
    }
}

fn check_input(xs: &[f64], zs: &[f64], width: f64) -> Result<()> {
    if !(width.is_finite() && width > 0.0) {
        return Err(invalid("width", width, "a finite number > 0"));
    }
    if xs.is_empty() {
        return Err(invalid("grains", 0, "at least one grain"));
    }
    if xs.len() != zs.len() {
        let value = format!("{} x and {} z", xs.len(), zs.len());
        return Err(invalid("grains", value, "as many z as x coordinates"));
    }
    for (i, (&x, &z)) in xs.iter().zip(zs).enumerate() {
        if !(x.is_finite() && (0.0..=width).contains(&x)) {
            return Err(invalid(format!("x[{i}]"), x, &format!("finite, in [0, {width}]")));
        }
        if !z.is_finite() {
            return Err(invalid(format!("z[{i}]"), z, "a finite number"));
        }
    }
    Ok(())
}

/// Upper envelope of the grain tops on the grid; NaN where no grain covers a sample.
fn raw_heights(xs: &[f64], zs: &[f64], n: usize, dx: f64) -> Vec<f64> {
    let mut h = vec![f64::NAN; n];
    let last = (n - 1) as f64;
    for (&x, &z) in xs.iter().zip(zs) {
        let lo = ((x - 0.5) / dx).ceil().max(0.0);
        let hi = ((x + 0.5) / dx).floor().min(last);
        if lo > hi {
            continue;
        }
        for hk in &mut h[lo as usize..=hi as usize] {
            // f64::max ignores the NaN of an uncovered sample.
            *hk = hk.max(z + 0.5);
        }
    }
    h
}

/// Replaces each NaN by its nearest non-NaN sample (ties: the left one). Input has at least one grain
/// centre in [0, L], hence at least one covered sample.
fn fill_gaps(h: Vec<f64>) -> Vec<f64> {
    let n = h.len();
    let mut left = vec![None; n];
    let mut last = None;
    for k in 0..n {
        if !h[k].is_nan() {
            last = Some(k);
        }
        left[k] = last;
    }
    let mut out = h.clone();
    let mut next = None;
    for k in (0..n).rev() {
        if !h[k].is_nan() {
            next = Some(k);
            continue;
        }
        let from = match (left[k], next) {
            (Some(l), Some(r)) => Some(if k - l <= r - k { l } else { r }),
            (l, r) => l.or(r),
        };
        out[k] = from.map_or(f64::NAN, |s| h[s]);
    }
    out
}

/// Half-width in samples of a window spanning `width` on a grid of spacing `dx`.
fn half_window(width: f64, dx: f64) -> usize {
    (0.5 * width / dx).round() as usize
}

/// Samples k − m ..= k + m, truncated at the ends.
fn window(k: usize, m: usize, n: usize) -> std::ops::RangeInclusive<usize> {
    k.saturating_sub(m)..=(k + m).min(n - 1)
}

fn running_median(h: &[f64], m: usize) -> Vec<f64> {
    let mut buf = Vec::with_capacity(2 * m + 1);
    (0..h.len())
        .map(|k| {
            buf.clear();
            buf.extend_from_slice(&h[window(k, m, h.len())]);
            buf.sort_unstable_by(f64::total_cmp);
            let c = buf.len() / 2;
            if buf.len() % 2 == 1 {
                buf[c]
            } else {
                0.5 * (buf[c - 1] + buf[c])
            }
        })
        .collect()
}

fn moving_average(h: &[f64], m: usize) -> Vec<f64> {
    let mut prefix = Vec::with_capacity(h.len() + 1);
    prefix.push(0.0);
    for v in h {
        prefix.push(prefix.last().unwrap() + v);
    }
    (0..h.len())
        .map(|k| {
            let w = window(k, m, h.len());
            let count = (w.end() - w.start() + 1) as f64;
            (prefix[w.end() + 1] - prefix[*w.start()]) / count
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    const ROW: f64 = 0.866_025_403_784_438_6; // √3/2, the row spacing of a touching hexagonal pack

    /// A hexagonal pack of `rows` touching rows in a cell of width `width`; odd rows shifted by 1/2.
    fn hex_pack(width: f64, rows: usize) -> (Vec<f64>, Vec<f64>) {
        let (mut xs, mut zs) = (Vec::new(), Vec::new());
        for j in 0..rows {
            let mut x = 0.5 + 0.5 * (j % 2) as f64;
            while x <= width - 0.5 {
                xs.push(x);
                zs.push(0.5 + j as f64 * ROW);
                x += 1.0;
            }
        }
        (xs, zs)
    }

    fn top_z(rows: usize) -> f64 {
        0.5 + (rows - 1) as f64 * ROW
    }

    fn max_diff(a: &Profile, b: &Profile) -> f64 {
        a.z.iter()
            .zip(&b.z)
            .map(|(u, v)| (u - v).abs())
            .fold(0.0, f64::max)
    }

    /// Index of the top-row grain closest to x = `x`.
    fn top_grain_near(xs: &[f64], zs: &[f64], top: f64, x: f64) -> usize {
        (0..xs.len())
            .filter(|&i| zs[i] == top)
            .min_by(|&a, &b| (xs[a] - x).abs().total_cmp(&(xs[b] - x).abs()))
            .unwrap()
    }

    const L: f64 = 30.3;
    const ROWS: usize = 12;

    #[test]
    fn flat_pack_gives_flat_surface_at_top_row_plus_half() {
        let (xs, zs) = hex_pack(L, ROWS);
        let prof = surface(&xs, &zs, L, &SurfaceParams::default()).unwrap();
        let expect = top_z(ROWS) + 0.5;
        // Away from the walls (the layer's wall margin): the top row ends 1.3 d short of the right wall,
        // and the truncated median there sees mostly the row below.
        let xs_grid = (0..prof.z.len()).map(|k| k as f64 * prof.dx);
        let worst = (xs_grid.zip(&prof.z))
            .filter(|(x, _)| (2.0..=L - 2.0).contains(x))
            .map(|(_, z)| (z - expect).abs())
            .fold(0.0, f64::max);
        assert!(worst < 0.05, "worst deviation {worst}");
        assert!(roughness(&prof) < 0.05, "roughness {}", roughness(&prof));
        assert!(prof.dx <= 0.25 && (prof.dx * (prof.z.len() - 1) as f64 - L).abs() < 1e-9);
    }

    #[test]
    fn top_row_depths_are_half_a_diameter() {
        let (xs, zs) = hex_pack(L, ROWS);
        let prof = surface(&xs, &zs, L, &SurfaceParams::default()).unwrap();
        let d = depths(&prof, &xs, &zs);
        for i in (0..xs.len()).filter(|&i| zs[i] == top_z(ROWS)) {
            assert!((d[i] - 0.5).abs() < 0.05, "grain {i}: depth {}", d[i]);
        }
        // Grain 0 is in the bottom row, z = 0.5: its depth is the top-row height.
        assert!((d[0] - top_z(ROWS)).abs() < 0.05, "bottom depth {}", d[0]);
    }

    /// Columns of grains at x = k + 1/2 whose top grain follows 20 + A sin(2πx/λ).
    fn sine_pack(width: f64, a: f64, lambda: f64) -> (Vec<f64>, Vec<f64>) {
        let (mut xs, mut zs) = (Vec::new(), Vec::new());
        let mut x = 0.5;
        while x <= width - 0.5 {
            let mut z = 20.0 + a * (std::f64::consts::TAU * x / lambda).sin();
            while z >= 0.5 {
                xs.push(x);
                zs.push(z);
                z -= 1.0;
            }
            x += 1.0;
        }
        (xs, zs)
    }

    #[test]
    fn modulated_surface_is_followed_at_crests_and_troughs() {
        let (a, lambda, width) = (3.0, 20.0, 60.0);
        let (xs, zs) = sine_pack(width, a, lambda);
        let prof = surface(&xs, &zs, width, &SurfaceParams::default()).unwrap();
        for x in [5.0, 15.0, 25.0, 35.0, 45.0, 55.0] {
            let expect = 20.5 + a * (std::f64::consts::TAU * x / lambda).sin();
            let err = (prof.at(x) - expect).abs();
            assert!(err < 0.3, "x = {x}: z_s = {}, expected {expect}", prof.at(x));
        }
        // A sine of amplitude A has standard deviation A/√2; the filters shave a little off the extremes.
        let r = roughness(&prof);
        assert!((r - a / 2f64.sqrt()).abs() < 0.15, "roughness {r}");
    }

    #[test]
    fn one_grain_hole_in_top_row_barely_changes_profile() {
        let (mut xs, mut zs) = hex_pack(L, ROWS);
        let p = SurfaceParams::default();
        let before = surface(&xs, &zs, L, &p).unwrap();
        let i = top_grain_near(&xs, &zs, top_z(ROWS), L / 2.0);
        xs.remove(i);
        zs.remove(i);
        let after = surface(&xs, &zs, L, &p).unwrap();
        let diff = max_diff(&before, &after);
        assert!(diff < 0.2, "hole changed the profile by {diff}");
    }

    #[test]
    fn lone_grain_on_top_barely_raises_profile() {
        let (mut xs, mut zs) = hex_pack(L, ROWS);
        let p = SurfaceParams::default();
        let before = surface(&xs, &zs, L, &p).unwrap();
        let i = top_grain_near(&xs, &zs, top_z(ROWS), L / 2.0);
        // Resting on grains i and i + 1 of the top row.
        xs.push(xs[i] + 0.5);
        zs.push(top_z(ROWS) + ROW);
        let after = surface(&xs, &zs, L, &p).unwrap();
        let diff = max_diff(&before, &after);
        assert!(diff < 0.2, "lone grain raised the profile by {diff}");
    }

    #[test]
    fn interpolation_is_linear_and_clamped() {
        let prof = Profile {
            x0: 0.0,
            dx: 0.5,
            z: vec![1.0, 2.0, 4.0],
        };
        assert_eq!(prof.at(0.25), 1.5);
        assert_eq!(prof.at(0.75), 3.0);
        assert_eq!(prof.at(-3.0), 1.0);
        assert_eq!(prof.at(9.0), 4.0);
        assert_eq!(prof.at(1.0), 4.0);
    }

    #[test]
    fn uncovered_samples_take_the_nearest_covered_value() {
        let h = fill_gaps(vec![f64::NAN, 1.0, f64::NAN, f64::NAN, 3.0, f64::NAN]);
        assert_eq!(h, vec![1.0, 1.0, 1.0, 3.0, 3.0, 3.0]);
    }

    fn err_text(r: Result<Profile>) -> String {
        r.unwrap_err().to_string()
    }

    #[test]
    fn bad_input_is_named() {
        let p = SurfaceParams::default();
        assert!(err_text(surface(&[], &[], 10.0, &p)).contains("grains"));
        assert!(err_text(surface(&[1.0], &[1.0, 2.0], 10.0, &p)).contains("grains"));
        let zs = [0.5, 0.5, f64::NAN];
        assert!(err_text(surface(&[1.0, 2.0, 3.0], &zs, 10.0, &p)).contains("z[2]"));
        let xs = [1.0, f64::INFINITY];
        assert!(err_text(surface(&xs, &[0.5, 0.5], 10.0, &p)).contains("x[1]"));
        assert!(err_text(surface(&[1.0, 12.0], &[0.5, 0.5], 10.0, &p)).contains("x[1]"));
        assert!(err_text(surface(&[1.0], &[0.5], 0.0, &p)).contains("width"));
        for (name, q) in [
            ("dx", SurfaceParams { dx: 0.0, ..p }),
            (
                "median_width",
                SurfaceParams {
                    median_width: -1.0,
                    ..p
                },
            ),
            (
                "smooth_width",
                SurfaceParams {
                    smooth_width: f64::NAN,
                    ..p
                },
            ),
        ] {
            assert!(
                err_text(surface(&[1.0], &[0.5], 10.0, &q)).contains(name),
                "{name}"
            );
        }
        let tiny = SurfaceParams { dx: 1e-9, ..p };
        assert!(err_text(surface(&[1.0], &[0.5], 10.0, &tiny)).contains("dx"));
    }
}
