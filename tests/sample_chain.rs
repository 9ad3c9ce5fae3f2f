//! The whole analysis chain on the committed sample campaign (data/sample): every stage, the ensemble and
//! every figure, checked for content — SVGs well formed with their axis labels, PNGs of the stated size
//! with ink in the text regions.

use std::path::{Path, PathBuf};
use std::process::Command;

use tapas::io::schema;
use tapas::io::table::Table;

mod common;

use common::copy_tree;

const TAPAS: &str = env!("CARGO_BIN_EXE_tapas");

fn tapas(args: &[&str]) -> String {
    let o = Command::new(TAPAS).args(args).output().unwrap();
    let (out, err) = (
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr),
    );
    assert!(o.status.success(), "tapas {args:?} failed:\n{err}");
    out.into_owned()
}

fn sample_copy(name: &str) -> PathBuf {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/sample/tree");
    let dst = std::env::temp_dir().join(format!("tapas-sample-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dst);
    copy_tree(&src, &dst);
    dst
}

#[test]
fn chain_on_the_sample_produces_every_figure() {
    let tree = sample_copy("chain");
    let t = tree.to_str().unwrap();
    tapas(&["surface", t]);
    tapas(&["stress", t]);
    for (d, th) in [("5", "3"), ("3", "8")] {
        tapas(&["layer", t, "--depth", d, "--thickness", th]);
        let name = format!("D{d}_T{th}_M2");
        tapas(&["voronoi", t, "--layer", &name]);
        tapas(&["observables", t, "--layer", &name]);
        let printed = tapas(&["ensemble", t, "--layer", &name, "--k-avg", "4"]);
        assert!(printed.contains("collapse of the h-curves"), "{printed}");
    }
    let ens = Table::read(
        &tree.join(schema::ensemble_file("D5_T3_M2")),
        &schema::ensemble_schema(),
    )
    .unwrap();
    // 4 systems × 4 Γ, 2 realizations each, 4 configurations per realization and Γ.
    assert_eq!(ens.len(), 16);
    assert!(
        ens.u32(schema::campaign_col::REALIZATIONS)
            .unwrap()
            .iter()
            .all(|&r| r == 2)
    );
    assert!(
        ens.u32(schema::campaign_col::CONFIGS)
            .unwrap()
            .iter()
            .all(|&c| c == 8)
    );
    let phi = ens.f64(schema::stage_col::PHI_CONF).unwrap();
    // Between the projected random and hexagonal limits (as the stage tests bound φ_conf).
    assert!(phi.iter().all(|&p| (0.75..0.91).contains(&p)), "{phi:?}");

    let figs = tree.join("figures");
    let listed = tapas(&[
        "plot",
        t,
        "--layer",
        "D5_T3_M2",
        "--fluct-layer",
        "D3_T8_M2",
        "--out",
        figs.to_str().unwrap(),
    ]);
    let names = [
        "fig2_configuration",
        "fig3_phi_gamma",
        "fig4_tr_gamma",
        "fig5_fluctuations",
        "fig6_tr_phi",
        "fig7_phase",
        "fig8_epsilon",
    ];
    for n in names {
        let svg = figs.join(format!("{n}.svg"));
        let png = figs.join(format!("{n}.png"));
        assert!(listed.contains(svg.to_str().unwrap()), "{listed}");
        check_svg(&svg);
        check_png(&png);
    }
    // No temporary files left behind.
    for e in std::fs::read_dir(&figs).unwrap() {
        let p = e.unwrap().path();
        assert!(!p.to_string_lossy().ends_with(".tmp"), "{}", p.display());
    }
}

fn check_svg(path: &Path) {
    let text = std::fs::read_to_string(path).unwrap();
    let body = text.trim();
    assert!(
        body.starts_with("<svg") || body.starts_with("<?xml"),
        "{}",
        path.display()
    );
    assert!(body.ends_with("</svg>"), "{}", path.display());
    assert!(
        !text.contains("NaN") && !text.contains("inf"),
        "{}",
        path.display()
    );
    assert!(
        text.matches("<text").count() >= 5,
        "{}: too little text",
        path.display()
    );
    // Tags balance (a cheap well-formedness check without an XML parser).
    let opens = text.matches("<g").count();
    let closes = text.matches("</g>").count();
    assert_eq!(opens, closes, "{}", path.display());
}

fn check_png(path: &Path) {
    let img = image::open(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .to_rgb8();
    let (w, h) = img.dimensions();
    assert!(w >= 1000 && h >= 600, "{}: {w}×{h}", path.display());
    // Ink in the top band (titles) and the bottom band (axis labels): dark pixels on a light background.
    let dark_in = |y0: u32, y1: u32| {
        (y0..y1)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .filter(|&(x, y)| img.get_pixel(x, y).0.iter().map(|&c| u32::from(c)).sum::<u32>() < 200)
            .count()
    };
    assert!(dark_in(0, h / 8) > 50, "{}: no text at the top", path.display());
    assert!(
        dark_in(h - h / 8, h) > 50,
        "{}: no text at the bottom",
        path.display()
    );
}
