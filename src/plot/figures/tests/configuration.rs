//! The configuration picture: equal aspect, grains of one diameter, highlighted layer grains, and
//! its errors on bad input.

use plotters::prelude::*;

use super::{png_size, tmp_dir};
use crate::plot::figures::*;
use crate::plot::picture::{GRAIN_EDGE, LAYER_FILL};
use crate::plot::render::{Drawing, render_rgb};

/// A hexagonal pack of 105 grains in a cell of width 10, with a flat surface and a layer 2–4 d deep.
fn picture() -> ConfigPicture {
    let (mut x, mut z) = (vec![], vec![]);
    for j in 0..11 {
        let odd = j % 2 == 1;
        for i in 0..(if odd { 9 } else { 10 }) {
            x.push(0.5 + i as f64 + if odd { 0.5 } else { 0.0 });
            z.push(0.5 + j as f64 * 3f64.sqrt() / 2.0);
        }
    }
    let top = z.iter().cloned().fold(f64::NEG_INFINITY, f64::max) + 0.5;
    let in_layer = z.iter().map(|&zz| (2.0..=4.0).contains(&(top - zz))).collect();
    let profile_x: Vec<f64> = (0..=20).map(|k| k as f64 * 0.5).collect();
    let profile_z = profile_x.iter().map(|_| top).collect();
    ConfigPicture {
        title: "L = 10, h = 10, realization 0, tap 100, Γ = 4".into(),
        width: 10.0,
        x,
        z,
        in_layer,
        profile_x,
        profile_z,
        layer_depths: [2.0, 4.0],
    }
}

#[test]
fn configuration_picture_has_equal_aspect_and_unit_diameter_grains() {
    register_fonts();
    let dir = tmp_dir("config");
    let pic = picture();
    assert_eq!(pic.x.len(), 105);
    let n_layer = pic.in_layer.iter().filter(|&&b| b).count();
    assert!(n_layer > 10 && n_layer < 50, "{n_layer}");
    let paths = configuration_figure(&pic, &dir, "fig2_config").unwrap();
    assert_eq!(
        paths,
        vec![dir.join("fig2_config.png"), dir.join("fig2_config.svg")]
    );
    let svg = std::fs::read_to_string(&paths[1]).unwrap();
    let t = svg.trim();
    assert!(t.starts_with("<svg") && t.ends_with("</svg>"));
    assert!(svg.contains("Γ = 4") && svg.contains("x (d)") && svg.contains("z (d)"));
    assert!(!svg.contains("NaN"));
    // Every grain is a circle; layer grains get a fill and an outline.
    assert!(svg.matches("<circle").count() >= 105 + n_layer, "circles");

    let p = Picture::new(&pic).unwrap();
    let png = std::fs::read(&paths[0]).unwrap();
    assert_eq!(png_size(&png), p.size());
    // Equal aspect: pixels per d are the same along x (width 10) and z.
    let (pw, ph) = p.plot_size();
    let zrange = ph as f64 / p.scale();
    assert!((pw as f64 / p.scale() - 10.0).abs() < 0.01);
    let top = pic.profile_z[0];
    assert!(
        zrange > top && zrange < top + 1.5,
        "z range {zrange} vs surface {top}"
    );

    // Grain diameter 1 d: the exact highlight colour covers about n_layer · π r² pixels, r = scale/2.
    let buf = render_rgb(&p).unwrap();
    let count = |c: RGBColor| {
        buf.chunks(3)
            .filter(|q| (q[0], q[1], q[2]) == (c.0, c.1, c.2))
            .count()
    };
    let r = p.scale() / 2.0;
    let expect = n_layer as f64 * std::f64::consts::PI * r * r;
    let got = count(LAYER_FILL) as f64;
    assert!(
        got > 0.6 * expect && got < 1.1 * expect,
        "layer fill {got} px vs {expect}"
    );
    assert!(count(GRAIN_EDGE) > 105 - n_layer, "grey outlines drawn");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn configuration_picture_rejects_bad_input() {
    let dir = tmp_dir("config-bad");
    let mut pic = picture();
    pic.in_layer.pop();
    match configuration_figure(&pic, &dir, "bad") {
        Err(Error::Format { path, what }) => {
            assert_eq!(path, dir.join("bad.svg"));
            assert!(what.contains("in_layer"), "{what}");
        }
        other => panic!("expected a format error, got {other:?}"),
    }
    let empty = ConfigPicture {
        width: 10.0,
        ..Default::default()
    };
    // An untitled picture still draws.
    let mut untitled = picture();
    untitled.title.clear();
    let paths = configuration_figure(&untitled, &dir, "untitled").unwrap();
    assert_eq!(paths.len(), 2);
    std::fs::remove_dir_all(&dir).unwrap();
    let e = configuration_figure(&empty, &dir, "empty").unwrap_err();
    assert!(e.to_string().contains("nothing to plot"), "{e}");
    assert!(!dir.exists());
}
