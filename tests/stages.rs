//! The analysis stages as commands on a simulated run: the chain surface → layer → voronoi → stress →
//! observables, two layer definitions side by side, and errors naming files and producing commands.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use tapas::io::parquet::read_metadata;
use tapas::io::schema::{self, stage_col};
use tapas::io::table::Table;

const TAPAS: &str = env!("CARGO_BIN_EXE_tapas");

/// One simulated run (N = 120, L = 10.3, h = 11; Γ = 6, 3 taps) shared by the tests; copied per test.
fn base_run() -> &'static Path {
    static RUN: OnceLock<PathBuf> = OnceLock::new();
    RUN.get_or_init(|| {
        let dir = std::env::temp_dir().join(format!("tapas-stages-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let cfg = dir.join("run.toml.in");
        std::fs::write(
            &cfg,
            "n_grains = 120\nseed = 5\n[model]\nwidth = 10.3\n[tap]\ngammas = [6.0]\ntaps_per_gamma = 3\n",
        )
        .unwrap();
        let run = dir.join("run");
        let o = Command::new(TAPAS)
            .args([
                "simulate",
                "--config",
                cfg.to_str().unwrap(),
                "--out",
                run.to_str().unwrap(),
            ])
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        run
    })
}

/// What the observables stage measures on [`base_run`] in the layer D = 3, T = 3 (tap 0, then the three
/// taps): N_a, φ_conf and the coordination number (with the grains renumbered in space order before each
/// tap, which changes the order of sums and so the trajectories, not the physics).
const MEASURED_N_A: [u32; 4] = [22, 19, 21, 20];
const MEASURED_PHI_CONF: [f64; 4] = [0.81896, 0.78927, 0.82390, 0.79776];
/// Contacts per layer grain: 92/22, 74/19, 91/21, 82/20.
const MEASURED_COORDINATION: [f64; 4] = [92.0 / 22.0, 74.0 / 19.0, 91.0 / 21.0, 82.0 / 20.0];

fn copy_run(name: &str) -> PathBuf {
    let src = base_run();
    let dst = src.parent().unwrap().join(name);
    let _ = std::fs::remove_dir_all(&dst);
    std::fs::create_dir_all(&dst).unwrap();
    for e in std::fs::read_dir(src).unwrap() {
        let p = e.unwrap().path();
        if p.is_file() {
            std::fs::copy(&p, dst.join(p.file_name().unwrap())).unwrap();
        }
    }
    dst
}

fn tapas(args: &[&str]) -> (bool, String) {
    let o = Command::new(TAPAS).args(args).output().unwrap();
    (
        o.status.success(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

fn ok(args: &[&str]) {
    let (success, err) = tapas(args);
    assert!(success, "tapas {args:?}: {err}");
}

fn f64_col(t: &Table, name: &str) -> Vec<f64> {
    t.f64(name).unwrap().to_vec()
}

#[test]
fn chain_gives_observables_its_inputs_imply_and_layers_live_side_by_side() {
    let run = copy_run("chain");
    let r = run.to_str().unwrap();
    ok(&["surface", r]);
    ok(&[
        "layer",
        r,
        "--depth",
        "3",
        "--thickness",
        "3",
        "--name",
        "shallow",
    ]);
    ok(&["layer", r, "--depth", "2", "--thickness", "5"]);
    // The same layer named by its default name: the same file, byte for byte.
    let by_flags = std::fs::read(run.join("layer_D2_T5_M2.parquet")).unwrap();
    ok(&["layer", r, "--from-name", "D2_T5_M2"]);
    assert!(std::fs::read(run.join("layer_D2_T5_M2.parquet")).unwrap() == by_flags);
    let (success, err) = tapas(&["layer", r, "--from-name", "shallow"]);
    assert!(
        !success && err.contains("--from-name shallow: not a layer's default name"),
        "{err}"
    );
    let (success, _) = tapas(&["layer", r, "--from-name", "D2_T5_M2", "--depth", "3"]);
    assert!(!success, "--from-name and --depth together");
    ok(&["voronoi", r, "--layer", "shallow"]);
    ok(&["stress", r]);
    ok(&["observables", r, "--layer", "shallow"]);
    assert!(run.join("layer_shallow.parquet").is_file() && run.join("layer_D2_T5_M2.parquet").is_file());
    let meta = read_metadata(&run.join("layer_shallow.parquet")).unwrap();
    let params = &meta.iter().find(|(k, _)| k == "tapas.stage_params").unwrap().1;
    assert_eq!(params, "depth=3 thickness=3 wall_margin=2");
    let obs = Table::read(
        &run.join(schema::observables_file("shallow")),
        &schema::observables_schema(),
    )
    .unwrap();
    assert_eq!(obs.len(), 4, "tap 0 and three taps");
    assert_eq!(obs.u32(schema::run_col::TAP).unwrap(), &[0, 1, 2, 3]);
    let (n_a, phi_conf, coordination) = (
        obs.u32(stage_col::N_A).unwrap(),
        f64_col(&obs, stage_col::PHI_CONF),
        f64_col(&obs, stage_col::COORDINATION),
    );
    eprintln!("N_a {n_a:?}, φ_conf {phi_conf:?}, coordination {coordination:?}");
    // Recomputed from the stage's own inputs: N_a the layer file's rows, φ_conf the mean φ_local of the
    // voronoi file, the coordination the contacts (walls included) of the layer grains.
    let layer = Table::read(&run.join("layer_shallow.parquet"), &schema::layer_schema()).unwrap();
    let voronoi = Table::read(&run.join("voronoi_shallow.parquet"), &schema::voronoi_schema()).unwrap();
    let contacts = Table::read(&run.join(schema::CONTACTS_FILE), &schema::contacts_schema()).unwrap();
    let (layer_tap, layer_grain) = (
        layer.u32(schema::run_col::TAP).unwrap(),
        layer.u32(schema::run_col::GRAIN).unwrap(),
    );
    let (voronoi_tap, phi_local) = (
        voronoi.u32(schema::run_col::TAP).unwrap(),
        f64_col(&voronoi, stage_col::PHI_LOCAL),
    );
    let (contact_tap, ci, cj) = (
        contacts.u32(schema::run_col::TAP).unwrap(),
        contacts.u32(schema::run_col::I).unwrap(),
        contacts.i64(schema::run_col::J).unwrap(),
    );
    for tap in 0..4u32 {
        let k = tap as usize;
        let members: Vec<u32> = (0..layer.len())
            .filter(|&r| layer_tap[r] == tap)
            .map(|r| layer_grain[r])
            .collect();
        assert_eq!(n_a[k] as usize, members.len(), "tap {tap}: N_a");
        let phis: Vec<f64> = (0..voronoi.len())
            .filter(|&r| voronoi_tap[r] == tap)
            .map(|r| phi_local[r])
            .collect();
        assert_eq!(phis.len(), members.len(), "tap {tap}: voronoi rows");
        let phi_mean = phis.iter().sum::<f64>() / phis.len() as f64;
        assert!(
            (phi_conf[k] - phi_mean).abs() < 1e-12,
            "tap {tap}: φ_conf {} vs {phi_mean}",
            phi_conf[k]
        );
        let touches = |g: u32| {
            (0..contacts.len())
                .filter(|&r| contact_tap[r] == tap && (ci[r] == g || cj[r] == i64::from(g)))
                .count()
        };
        let z = members.iter().map(|&g| touches(g)).sum::<usize>() as f64 / members.len() as f64;
        assert!(
            (coordination[k] - z).abs() < 1e-12,
            "tap {tap}: coordination {} vs {z}",
            coordination[k]
        );
    }
    // The run is seeded and bit-reproducible: the values it measures, to well under 1 %.
    assert_eq!(n_a, MEASURED_N_A, "N_a");
    for (k, (phi, z)) in phi_conf.iter().zip(&coordination).enumerate() {
        assert!((phi - MEASURED_PHI_CONF[k]).abs() < 5e-4, "tap {k}: φ_conf {phi}");
        assert!(
            (z - MEASURED_COORDINATION[k]).abs() < 5e-3,
            "tap {k}: coordination {z}"
        );
    }
    // The literal Σ is negative under compression; a static grain's tensor is symmetric to its torque
    // residual, so the layer means of Σxz and Σzx agree closely.
    let (sxz, szx) = (
        f64_col(&obs, stage_col::SIGMA[0][2]),
        f64_col(&obs, stage_col::SIGMA[2][0]),
    );
    for ((t, a), b) in f64_col(&obs, stage_col::TR_SIGMA).iter().zip(&sxz).zip(&szx) {
        assert!(*t < 0.0, "Tr Σ {t}");
        assert!((a - b).abs() < 0.02 * t.abs(), "Σxz {a} vs Σzx {b}");
    }
    // The stress file has every grain of every configuration.
    let st = Table::read(&run.join(schema::STRESS_FILE), &schema::stress_schema()).unwrap();
    assert_eq!(st.len(), 4 * 120);
}

#[test]
fn missing_inputs_name_the_file_and_the_command_that_produces_it() {
    let run = copy_run("missing");
    let r = run.to_str().unwrap();
    let (success, err) = tapas(&["voronoi", r, "--layer", "nope"]);
    assert!(
        !success && err.contains("layer_nope.parquet: input missing: produce it with `tapas layer`"),
        "{err}"
    );
    let (success, err) = tapas(&["layer", r]);
    assert!(
        !success && err.contains("surface.parquet: input missing: produce it with `tapas surface`"),
        "{err}"
    );
    let (success, err) = tapas(&["surface", run.join("no-such-dir").to_str().unwrap()]);
    assert!(!success && err.contains("no-such-dir"), "{err}");
}

#[test]
fn corrupt_inputs_are_rejected_with_the_file_named_and_nothing_written() {
    let run = copy_run("corrupt");
    let r = run.to_str().unwrap();
    let configs = run.join(schema::CONFIGS_FILE);
    let bytes = std::fs::read(&configs).unwrap();
    std::fs::write(&configs, &bytes[..bytes.len() / 2]).unwrap();
    let (success, err) = tapas(&["surface", r]);
    assert!(!success && err.contains("configs.parquet"), "{err}");
    assert!(
        !run.join(schema::SURFACE_FILE).exists(),
        "output written from a corrupt input"
    );
    std::fs::write(&configs, b"not parquet at all").unwrap();
    let (success, err) = tapas(&["stress", r]);
    assert!(!success && err.contains("configs.parquet"), "{err}");
    // A table with a wrong column type is named with the column.
    std::fs::copy(run.join(schema::TAPS_FILE), &configs).unwrap();
    let (success, err) = tapas(&["surface", r]);
    assert!(
        !success && err.contains("configs.parquet") && err.contains("missing column `grain`"),
        "{err}"
    );
}

#[test]
fn nan_coordinates_are_named_by_file_row_and_column() {
    let run = copy_run("nan");
    let mut xyz: Vec<[f64; 3]> = (0..120)
        .map(|k| [0.6 + (k % 9) as f64, 0.55, 0.5 + (k / 9) as f64])
        .collect();
    xyz[3][2] = f64::NAN;
    let batch = schema::configs_batch(0, &xyz);
    tapas::io::parquet::write_table(
        &run.join(schema::CONFIGS_FILE),
        schema::configs_schema(),
        &[],
        &[batch],
    )
    .unwrap();
    let (success, err) = tapas(&["surface", run.to_str().unwrap()]);
    assert!(
        !success && err.contains("configs.parquet: row 3: column `z` is NaN (must be finite)"),
        "{err}"
    );
    assert!(!run.join(schema::SURFACE_FILE).exists());
}
