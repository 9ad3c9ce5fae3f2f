//! A LAMMPS and a LIGGGHTS tapping run, imported and taken through every stage, checked configuration by
//! configuration against the independent computation and the logs.

use std::collections::HashMap;
use std::path::Path;
use std::process::Command;

use super::*;
use tapas::io::schema::{self, run_col, stage_col};

/// Imports the dumps in `dir` into `tree` as realizations 0 and 1, runs every stage and the ensemble, and
/// checks each configuration's φ_conf and Tr Σ against [`independent`] and z_cm against the log.
/// Returns the largest differences (φ_conf, Tr Σ, z_cm).
pub(super) fn import_and_check(
    dir: &Path,
    program: &str,
    log: &str,
    force: &dyn Fn(&[f64]) -> [f64; 3],
) -> [f64; 3] {
    let tree = dir.join("tree");
    for r in ["0", "1"] {
        let pairs: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.file_name().unwrap().to_string_lossy().starts_with("pairs."))
            .map(|p| p.to_string_lossy().into_owned())
            .collect();
        let log_path = dir.join(log);
        let mut args = vec![
            "import",
            "lammps",
            "--program",
            program,
            "--pattern",
            "cfg.G{gamma}.k{tap}.txt",
            s(dir),
        ];
        args.extend([
            "--log",
            s(&log_path),
            "--width",
            "8.3",
            "--tree",
            s(&tree),
            "--realization",
            r,
            "--contacts",
        ]);
        args.extend(pairs.iter().map(String::as_str));
        tapas(&args);
    }
    stages(&tree);
    tapas(&["ensemble", s(&tree), "--layer", LAYER, "--k-avg", "2"]);
    let run = tree.join("L=8.3/h=12/realization=0");
    let obs = table(
        &run.join(schema::observables_file(LAYER)),
        schema::observables_schema(),
    );
    // The ensemble averages the two taps of each Γ of the ramp (the prepared pack is not one of them);
    // both realizations are the same dumps, so its mean is the mean over those two configurations.
    let ens = table(
        &tree.join(schema::ensemble_file(LAYER)),
        schema::ensemble_schema(),
    );
    let obs_taps = obs.u32(run_col::TAP).unwrap();
    for (row, &g) in ens.f64(run_col::GAMMA).unwrap().iter().enumerate() {
        // Two configurations in each of the two realizations.
        assert_eq!(ens.u32(schema::campaign_col::CONFIGS).unwrap()[row], 4, "Γ = {g}");
        let taps_of_g: Vec<usize> = (0..obs.len())
            .filter(|&k| expected_gamma(dir, obs_taps[k]) == g)
            .collect();
        let mean = taps_of_g
            .iter()
            .map(|&k| obs.f64(stage_col::PHI_CONF).unwrap()[k])
            .sum::<f64>()
            / 2.0;
        assert!(
            (ens.f64(stage_col::PHI_CONF).unwrap()[row] - mean).abs() < 1e-12,
            "Γ = {g}"
        );
    }
    assert_eq!(
        ens.len(),
        if program == "lammps" { 2 } else { 1 },
        "one ensemble row per Γ > 0"
    );
    let taps = table(&run.join(schema::TAPS_FILE), schema::taps_schema());
    let gamma: HashMap<u32, f64> = taps
        .u32(run_col::TAP)
        .unwrap()
        .iter()
        .copied()
        .zip(taps.f64(run_col::GAMMA).unwrap().iter().copied())
        .collect();
    let layer = members(&run);
    let log = log_lines(&dir.join(log));
    assert_eq!(log.len(), obs.len(), "one log line per stored configuration");
    let mut worst = [0.0_f64; 3];
    for (k, &tap) in obs.u32(run_col::TAP).unwrap().iter().enumerate() {
        let g = gamma[&tap];
        let cfg = dir.join(format!("cfg.G{g}.k{tap}.txt"));
        let pairs = dir.join(format!("pairs.G{g}.k{tap}.txt"));
        // Grain k is the k-th smallest atom id; the programs number atoms 1..N.
        let ids: Vec<u64> = layer[&tap].iter().map(|&g| u64::from(g) + 1).collect();
        assert!(ids.len() >= 10, "tap {tap}: {} layer grains", ids.len());
        let (phi, tr) = independent(&cfg, &pairs, &ids, force);
        let ours = (
            obs.f64(stage_col::PHI_CONF).unwrap()[k],
            obs.f64(stage_col::TR_SIGMA).unwrap()[k],
        );
        let zcm: f64 = log[k]["zcm"].parse().unwrap();
        let z_ours = obs.f64(stage_col::Z_CM).unwrap()[k];
        worst[0] = worst[0].max((phi - ours.0).abs());
        worst[1] = worst[1].max((tr - ours.1).abs() / tr.abs().max(1.0));
        worst[2] = worst[2].max((zcm - z_ours).abs());
        assert!(
            tr < -1.0 && (0.6..0.95).contains(&phi),
            "tap {tap}: φ {phi}, Tr Σ {tr}"
        );
    }
    eprintln!(
        "{program}: max |Δφ_conf| = {:.2e}, max |ΔTr Σ|/|Tr Σ| = {:.2e}, max |Δz_cm| (log) = {:.2e}",
        worst[0], worst[1], worst[2]
    );
    assert!(worst[0] < 1e-10 && worst[1] < 1e-9, "{worst:?}");
    worst
}

#[test]
fn lammps_tapping_run_through_every_stage() {
    let Some(lmp) = program("lmp", "lammps") else {
        return;
    };
    let dir = tmpdir("lammps");
    write_init(&dir.join("init.data"), 100, [-0.5, -0.5, -1.0], 3.0);
    run_program(&lmp, &dir, "lammps/in.tap_small", "log.lammps");
    // pair/local: normal force on atom 1 in columns 4–6, tangential in 7–9.
    let force = |r: &[f64]| [r[3] + r[6], r[4] + r[7], r[5] + r[8]];
    let worst = import_and_check(&dir, "lammps", "log.lammps", &force);
    // The log prints z_cm with 12 decimals.
    assert!(worst[2] < 2e-12, "{worst:?}");
    let run = dir.join("tree/L=8.3/h=12/realization=0");
    let taps = table(&run.join(schema::TAPS_FILE), schema::taps_schema());
    let log = log_lines(&dir.join("log.lammps"));
    for (k, l) in log.iter().enumerate().skip(1) {
        let steps = |n: &str| l[n].parse::<u64>().unwrap();
        assert_eq!(taps.u64(run_col::CYCLE_STEPS).unwrap()[k], 30014);
        assert_eq!(
            taps.u64(run_col::SETTLE_STEPS).unwrap()[k],
            steps("steps_total") - 30014
        );
        assert_eq!(
            taps.u64(run_col::STATIC_STEPS).unwrap()[k],
            steps("steps_trans") - 30014
        );
        let ke: f64 = l["ketr"].parse().unwrap();
        let ours = taps.f64(run_col::KE_TRANS).unwrap()[k];
        assert!(
            (ours - ke).abs() <= 1e-3 * ke,
            "tap {k}: KE {ours} from the dump, {ke} in the log"
        );
        let rot: f64 = l["kerot"].parse().unwrap();
        let settled = taps.bools(run_col::ROTATION_SETTLED).unwrap()[k];
        assert_eq!(settled, ours + rot < 1e-6, "tap {k}");
    }
    let gammas = taps.f64(run_col::GAMMA).unwrap();
    assert_eq!(gammas, &[0.0, 8.0, 8.0, 4.0, 4.0]);
    let amp = taps.f64(run_col::AMPLITUDE).unwrap()[1];
    assert!((amp - 8.0 / 2.0934_f64.powi(2)).abs() < 1e-3, "{amp}");
    let info: serde_json::Value =
        serde_json::from_str(&tapas(&["info", s(&dir.join("tree")), "--json"])).unwrap();
    assert_eq!(info["runs"].as_array().unwrap().len(), 2);
    assert_eq!(info["runs"][0]["imported_from"], "lammps");
    let text = tapas(&["info", s(&dir.join("tree"))]);
    assert!(
        text.contains("2 run(s), 2 complete")
            && text.contains("stages:")
            && text.contains("ensemble_D3_T4_M2"),
        "{text}"
    );
    check_xyz_with_ase(&run);
    taps_numbered_within_gamma(&dir, &run);
    let _ = std::fs::remove_dir_all(&dir);
}

/// The same dumps named with the tap counted within each Γ (cfg.G8.k1, cfg.G8.k2, cfg.G4.k1, …): `{tap}`
/// refuses them and points to `{k}`; `{k}` orders them by timestep into the run `{tap}` made from the
/// original names, column for column.
fn taps_numbered_within_gamma(dir: &Path, run: &Path) {
    let renamed = dir.join("within_gamma");
    std::fs::create_dir_all(&renamed).unwrap();
    let taps = table(&run.join(schema::TAPS_FILE), schema::taps_schema());
    let gammas = taps.f64(run_col::GAMMA).unwrap();
    let mut within: HashMap<u64, u32> = HashMap::new();
    for (tap, &g) in gammas.iter().enumerate() {
        let k = within.entry(g.to_bits()).or_insert(0);
        *k += 1;
        let from = dir.join(format!("cfg.G{g}.k{tap}.txt"));
        std::fs::copy(&from, renamed.join(format!("cfg.G{g}.k{k}.txt"))).unwrap();
    }
    let out = renamed.join("run");
    let import = |pattern: &str| {
        Command::new(env!("CARGO_BIN_EXE_tapas"))
            .args([
                "import",
                "lammps",
                "--program",
                "lammps",
                "--pattern",
                pattern,
                s(&renamed),
            ])
            .args(["--width", "8.3", "--out", s(&out)])
            .output()
            .unwrap()
    };
    let refused = import("cfg.G{gamma}.k{tap}.txt");
    let err = String::from_utf8_lossy(&refused.stderr);
    assert!(
        !refused.status.success() && err.contains("given twice") && err.contains("`{k}`"),
        "{err}"
    );
    let ok = import("cfg.G{gamma}.k{k}.txt");
    assert!(ok.status.success(), "{}", String::from_utf8_lossy(&ok.stderr));
    let mine = table(&out.join(schema::TAPS_FILE), schema::taps_schema());
    for c in [run_col::TAP, run_col::GAMMA_INDEX, run_col::TAP_IN_GAMMA] {
        assert_eq!(mine.u32(c).unwrap(), taps.u32(c).unwrap(), "{c}");
    }
    assert_eq!(mine.f64(run_col::GAMMA).unwrap(), gammas);
    let (a, b) = (
        table(&out.join(schema::CONFIGS_FILE), schema::configs_schema()),
        table(&run.join(schema::CONFIGS_FILE), schema::configs_schema()),
    );
    for c in [run_col::X, run_col::Z] {
        assert_eq!(a.f64(c).unwrap(), b.f64(c).unwrap(), "{c}");
    }
}

#[test]
fn liggghts_run_through_every_stage() {
    let Some(liggghts) = program("liggghts", "liggghts") else {
        return;
    };
    let dir = tmpdir("liggghts");
    // LIGGGHTS's primitive walls are planes at the box's faces: the box is the cell.
    write_init(&dir.join("init.data"), 100, [0.0, 0.0, 0.0], 3.0);
    run_program(&liggghts, &dir, "liggghts/in.tap_small", "log.liggghts");
    // pair/gran/local id force: ids, a periodic flag, then the total force on atom 1.
    let force = |r: &[f64]| [r[3], r[4], r[5]];
    let worst = import_and_check(&dir, "liggghts", "log.liggghts", &force);
    // LIGGGHTS prints z_cm with 20 digits.
    assert!(worst[2] < 1e-12, "{worst:?}");
    let run = dir.join("tree/L=8.3/h=12/realization=0");
    let taps = table(&run.join(schema::TAPS_FILE), schema::taps_schema());
    for (k, l) in log_lines(&dir.join("log.liggghts")).iter().enumerate() {
        let ke: f64 = l["ketr"].parse().unwrap();
        let ours = taps.f64(run_col::KE_TRANS).unwrap()[k];
        assert!(
            (ours - ke).abs() <= 1e-9 * ke.max(1e-30) + 1e-25,
            "tap {k}: {ours} vs {ke}"
        );
        // No ω in the dump: the rotational energy comes from the log.
        assert_eq!(
            taps.f64(run_col::KE_ROT).unwrap()[k],
            l["kerot"].parse::<f64>().unwrap()
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
