//! `tapas report` and the stages it reads on the committed sample (data/sample): the flat layer and the
//! thickness sweep against a direct selection of the stored depths, every figure of the paper's list, and
//! report.html opened in headless Chromium with every figure drawn where the page puts it.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use tapas::io::schema::{self, run_col, stage_col};
use tapas::io::table::Table;

mod common;

use common::copy_tree;

const TAPAS: &str = env!("CARGO_BIN_EXE_tapas");

fn tapas(args: &[&str]) -> String {
    let o = Command::new(TAPAS).args(args).output().unwrap();
    assert!(
        o.status.success(),
        "tapas {args:?} failed:\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// The sample with every stage of the report run: means D5_T3, fluctuations D3_T8, the thickness sweep
/// centred where D3_T8 is (7 d: D6_T2, D5_T4, D4_T6), the flat D5_T3; ensembles, figures and the report.
fn analysed_sample() -> PathBuf {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/sample/tree");
    let tree = std::env::temp_dir().join(format!("tapas-report-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tree);
    copy_tree(&src, &tree);
    let t = tree.to_str().unwrap();
    tapas(&["surface", t]);
    tapas(&["stress", t]);
    let layers = [
        ("5", "3", false),
        ("3", "8", false),
        ("6", "2", false),
        ("5", "4", false),
        ("4", "6", false),
        ("5", "3", true),
    ];
    for (d, th, flat) in layers {
        let mut args = vec!["layer", t, "--depth", d, "--thickness", th];
        if flat {
            args.push("--flat");
        }
        tapas(&args);
        let name = format!("D{d}_T{th}_M2{}", if flat { "_flat" } else { "" });
        tapas(&["voronoi", t, "--layer", &name]);
        tapas(&["observables", t, "--layer", &name]);
        tapas(&["ensemble", t, "--layer", &name, "--k-avg", "4"]);
    }
    let figs = tree.join("figures");
    let f = figs.to_str().unwrap();
    tapas(&[
        "plot",
        t,
        "--layer",
        "D5_T3_M2",
        "--fluct-layer",
        "D3_T8_M2",
        "--out",
        f,
    ]);
    tapas(&[
        "report",
        t,
        "--layer",
        "D5_T3_M2",
        "--fluct-layer",
        "D3_T8_M2",
        "--k-avg",
        "4",
        "--figures",
        f,
    ]);
    tree
}

/// Per tap, the grains a layer file holds.
fn members(path: &Path) -> HashMap<u32, Vec<u32>> {
    let t = Table::read(path, &schema::layer_schema()).unwrap();
    let mut m: HashMap<u32, Vec<u32>> = HashMap::new();
    for (tap, g) in t
        .u32(run_col::TAP)
        .unwrap()
        .iter()
        .zip(t.u32(run_col::GRAIN).unwrap())
    {
        m.entry(*tap).or_default().push(*g);
    }
    m
}

/// The layer selected directly from the stored tables: depth (local, or below the mean profile height
/// when `flat`) in [d, d + t], x at least 2 from both walls.
fn direct(run: &Path, width: f64, d: f64, t: f64, flat: bool) -> HashMap<u32, Vec<u32>> {
    let c = Table::read(&run.join(schema::CONFIGS_FILE), &schema::configs_schema()).unwrap();
    let s = Table::read(&run.join(schema::SURFACE_FILE), &schema::surface_schema()).unwrap();
    let p = Table::read(&run.join(schema::PROFILE_FILE), &schema::profile_schema()).unwrap();
    let mut mean_z: HashMap<u32, (f64, usize)> = HashMap::new();
    for (tap, z) in p
        .u32(run_col::TAP)
        .unwrap()
        .iter()
        .zip(p.f64(stage_col::SURFACE_Z).unwrap())
    {
        let e = mean_z.entry(*tap).or_default();
        e.0 += z;
        e.1 += 1;
    }
    let (tap, grain, x, z) = (
        c.u32(run_col::TAP).unwrap(),
        c.u32(run_col::GRAIN).unwrap(),
        c.f64(run_col::X).unwrap(),
        c.f64(run_col::Z).unwrap(),
    );
    let depth = s.f64(stage_col::DEPTH).unwrap();
    let mut m: HashMap<u32, Vec<u32>> = HashMap::new();
    for k in 0..c.len() {
        let dep = if flat {
            let (sum, n) = mean_z[&tap[k]];
            sum / n as f64 - z[k]
        } else {
            depth[k]
        };
        if (d..=d + t).contains(&dep) && (2.0..=width - 2.0).contains(&x[k]) {
            m.entry(tap[k]).or_default().push(grain[k]);
        }
    }
    m
}

#[test]
fn report_on_the_sample() {
    let tree = analysed_sample();
    let run = tree.join("L=20.3/h=18/realization=0");

    // The flat layer and the sweep hold exactly the grains a direct selection picks, tap by tap.
    for (name, d, t, flat) in [
        ("D5_T3_M2_flat", 5.0, 3.0, true),
        ("D6_T2_M2", 6.0, 2.0, false),
        ("D4_T6_M2", 4.0, 6.0, false),
    ] {
        let got = members(&run.join(schema::layer_file(name)));
        let want = direct(&run, 20.3, d, t, flat);
        assert_eq!(got.len(), want.len(), "{name}: taps");
        for (tap, g) in &want {
            assert_eq!(got.get(tap), Some(g), "{name}: tap {tap}");
        }
        // φ_conf of the observables is the mean φ_local of the layer's own Voronoi file.
        let v = Table::read(&run.join(schema::voronoi_file(name)), &schema::voronoi_schema()).unwrap();
        let o = Table::read(
            &run.join(schema::observables_file(name)),
            &schema::observables_schema(),
        )
        .unwrap();
        let (vt, phi) = (v.u32(run_col::TAP).unwrap(), v.f64(stage_col::PHI_LOCAL).unwrap());
        for (k, tap) in o.u32(run_col::TAP).unwrap().iter().enumerate() {
            let mine: Vec<f64> = vt
                .iter()
                .zip(phi)
                .filter(|(t, _)| *t == tap)
                .map(|(_, p)| *p)
                .collect();
            let mean = mine.iter().sum::<f64>() / mine.len() as f64;
            assert!(
                (o.f64(stage_col::PHI_CONF).unwrap()[k] - mean).abs() < 1e-12,
                "{name}: tap {tap}"
            );
            assert_eq!(o.u32(stage_col::N_A).unwrap()[k] as usize, mine.len());
            assert_eq!(mine.len(), want[tap].len());
        }
    }
    // The flat band differs from the surface-following one somewhere (the sample's surfaces are not flat).
    let follow = members(&run.join(schema::layer_file("D5_T3_M2")));
    let flat = members(&run.join(schema::layer_file("D5_T3_M2_flat")));
    assert!(follow.iter().any(|(t, g)| flat.get(t) != Some(g)));

    // Every figure of the list, as SVG and PNG.
    let figs = tree.join("figures");
    for n in [
        "fig1_systems",
        "fig2_configuration",
        "fig3_phi_gamma",
        "fig4_tr_gamma",
        "fig5_fluctuations",
        "fig6_tr_phi",
        "fig7_phase",
        "fig8_epsilon",
        "fig8_epsilon_readings",
        "pressure_depth",
        "thickness_sweep",
        "flat_layer",
    ] {
        for ext in ["svg", "png"] {
            let p = figs.join(format!("{n}.{ext}"));
            assert!(
                p.is_file() && std::fs::metadata(&p).unwrap().len() > 1000,
                "{}",
                p.display()
            );
        }
    }

    // The report: one row per finding with a verdict, every figure embedded in the HTML.
    let md = std::fs::read_to_string(figs.join("report.md")).unwrap();
    for id in ["F1a", "F1b", "F2", "F3", "F4a", "F4b", "F5", "F6", "F7", "F8"] {
        let row = md
            .lines()
            .find(|l| l.starts_with(&format!("| {id} |")))
            .unwrap_or_else(|| panic!("{id}: {md}"));
        assert!(
            [
                "**reproduced**",
                "**not reproduced**",
                "**not resolved at this size**"
            ]
            .iter()
            .any(|v| row.contains(v)),
            "{row}"
        );
    }
    // The stationarity section names the rules and every point its table marks non-stationary.
    let stat = md
        .split("## Stationarity")
        .nth(1)
        .expect("a stationarity section");
    let stat = stat.split("## Relaxation").next().unwrap();
    assert!(stat.contains("**Rules**: findings-rules 2"), "{stat}");
    let left = stat
        .lines()
        .find(|l| l.starts_with("**Left out** (layer of the means)"))
        .expect("the list of points left out");
    let flagged: Vec<&str> = stat.lines().filter(|l| l.ends_with("| **no** |")).collect();
    for row in &flagged {
        let cells: Vec<&str> = row.trim_start_matches("| ").split(" | ").collect();
        assert!(
            left.contains(&format!("{}, Γ = {}", cells[0], cells[1])),
            "{row} not in {left}"
        );
    }
    let rows = stat.lines().filter(|l| l.starts_with("| L = ")).count();
    assert_eq!(rows, 16, "4 systems × 4 Γ: {stat}");
    if flagged.is_empty() {
        assert!(left.ends_with("none."), "{left}");
    }
    let html = std::fs::read_to_string(figs.join("report.html")).unwrap();
    assert_eq!(html.matches("src=\"data:image/svg+xml;base64,").count(), 12);
    assert!(
        !html.contains("http://") && !html.contains("https://"),
        "the page must not need the network"
    );
    screenshot_shows_every_figure(&figs.join("report.html"), 12);
}

fn chromium() -> Option<String> {
    ["chromium", "chromium-browser", "google-chrome"]
        .into_iter()
        .find(|c| {
            Command::new(c)
                .arg("--version")
                .output()
                .is_ok_and(|o| o.status.success())
        })
        .map(String::from)
}

/// Opens the page in headless Chromium: a script records each image's box and decoded size into the
/// title (read back from the dumped DOM), then a screenshot of the whole page is taken and each box must
/// hold a drawn figure (many distinct, non-white pixels).
fn screenshot_shows_every_figure(page: &Path, n: usize) {
    let Some(browser) = chromium() else {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI must have chromium (.ci/run installs it)"
        );
        eprintln!("chromium not found: the screenshot check is skipped here");
        return;
    };
    let dir = page.parent().unwrap();
    let probe = dir.join("probe.html");
    let script = "<script>window.addEventListener('load',()=>{const r=[...document.images].map(i=>{const b=i.getBoundingClientRect();\
                  return [Math.round(b.left),Math.round(b.top+window.scrollY),Math.round(b.width),Math.round(b.height),i.naturalWidth].join(',')});\
                  document.title='BOXES '+r.join(';')+' H '+document.documentElement.scrollHeight;});</script>";
    let html = std::fs::read_to_string(page)
        .unwrap()
        .replace("</body>", &format!("{script}</body>"));
    std::fs::write(&probe, html).unwrap();
    let url = format!("file://{}", probe.display());
    let common = [
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--hide-scrollbars",
        "--window-size=1200,900",
    ];
    let dom = Command::new(&browser)
        .args(common)
        .args(["--virtual-time-budget=5000", "--dump-dom", &url])
        .output()
        .unwrap();
    let dom = String::from_utf8_lossy(&dom.stdout);
    let title = dom
        .split("BOXES ")
        .nth(1)
        .and_then(|t| t.split("</title>").next())
        .expect("the probe ran");
    let (boxes, height) = title.split_once(" H ").unwrap();
    let height: u32 = height.trim().parse().unwrap();
    let boxes: Vec<Vec<i64>> = boxes
        .split(';')
        .map(|b| b.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(boxes.len(), n, "{title}");
    let shot = dir.join("shot.png");
    let size = format!("--window-size=1200,{height}");
    let o = Command::new(&browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--hide-scrollbars",
            &size,
        ])
        .arg(format!("--screenshot={}", shot.display()))
        .arg(&url)
        .output()
        .unwrap();
    assert!(
        shot.is_file(),
        "no screenshot: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let img = image::open(&shot).unwrap().to_rgb8();
    for b in &boxes {
        let (x, y, w, h, natural) = (b[0], b[1], b[2], b[3], b[4]);
        assert!(
            natural > 0 && w > 100 && h > 100,
            "image not decoded or too small: {b:?}"
        );
        let (mut ink, mut total) = (0u64, 0u64);
        for yy in (y + 2..(y + h - 2).min(img.height() as i64)).step_by(3) {
            for xx in (x + 2..(x + w - 2).min(img.width() as i64)).step_by(3) {
                let p = img.get_pixel(xx as u32, yy as u32);
                total += 1;
                if p.0.iter().any(|&c| c < 200) {
                    ink += 1;
                }
            }
        }
        // Axes, tick labels, markers and lines: a drawn figure inks well over 1 % of its area; an empty
        // or broken image box is white (or a single glyph).
        assert!(
            total > 0 && ink * 100 > total,
            "figure at {b:?} looks blank ({ink} of {total} pixels inked)"
        );
    }
}
