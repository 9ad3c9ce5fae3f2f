//! The round trip tapas → LAMMPS data file → LAMMPS `run 0` → import, and ASE reading the XYZ export.

use std::collections::HashMap;
use std::path::Path;
use std::process::Command;

use super::*;
use tapas::io::schema::{self, run_col, stage_col};

/// ASE reads the extended XYZ export with the positions of configs.parquet and the stages' arrays.
pub(super) fn check_xyz_with_ase(run: &Path) {
    let ok = Command::new("python3")
        .args(["-c", "import ase"])
        .status()
        .is_ok_and(|s| s.success());
    if !ok {
        assert!(
            std::env::var_os("CI").is_none(),
            "python3 cannot import ase and CI is set (pip install ase; .ci/run installs it)"
        );
        eprintln!("SKIPPED: python3 cannot import ase (pip install ase; .ci/run installs it)");
        return;
    }
    let xyz = run.join("configs.xyz");
    tapas(&["export", "xyz", s(run), "--out", s(&xyz)]);
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/external/read_xyz_ase.py");
    let o = Command::new("python3").arg(script).arg(&xyz).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let frames: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let configs = table(&run.join(schema::CONFIGS_FILE), schema::configs_schema());
    let (x, z) = (configs.f64(run_col::X).unwrap(), configs.f64(run_col::Z).unwrap());
    let stress = table(&run.join(schema::STRESS_FILE), schema::stress_schema());
    let (sxx, szz) = (
        stress.f64(stage_col::SIGMA[0][0]).unwrap(),
        stress.f64(stage_col::SIGMA[2][2]).unwrap(),
    );
    let depth = table(&run.join(schema::SURFACE_FILE), schema::surface_schema());
    let depth = depth.f64(stage_col::DEPTH).unwrap();
    let groups = configs.groups(run_col::TAP).unwrap();
    let frames = frames.as_array().unwrap();
    assert_eq!(frames.len(), groups.len());
    let layer = members(run);
    for (f, (tap, rows)) in frames.iter().zip(groups) {
        assert_eq!(f["tap"], tap);
        let cell = f["cell"].as_array().unwrap();
        assert_eq!((cell[0].as_f64(), cell[1].as_f64()), (Some(WIDTH), Some(1.1)));
        let pos = f["positions"].as_array().unwrap();
        for (k, row) in rows.clone().enumerate() {
            let p = pos[k].as_array().unwrap();
            // serde_json's float parsing may land one unit in the last place away from Python's repr.
            let close =
                |a: &serde_json::Value, b: f64| (a.as_f64().unwrap() - b).abs() <= 1e-14 * b.abs().max(1.0);
            assert!(
                close(&p[0], x[row]) && close(&p[2], z[row]),
                "tap {tap} grain {k}: {p:?}"
            );
            assert!(
                close(&f["tr_sigma"][k], sxx[row] + szz[row]),
                "tap {tap} grain {k}"
            );
            assert!(close(&f["depth"][k], depth[row]), "tap {tap} grain {k}");
            let inside = layer[&tap].contains(&(k as u32));
            assert_eq!(f[format!("in_{LAYER}")][k].as_i64().unwrap(), i64::from(inside));
            let phi = f[format!("phi_local_{LAYER}")][k].as_f64().unwrap();
            assert_eq!(inside, phi > 0.3, "grain {k}: φ_local {phi}");
        }
    }
}

#[test]
fn round_trip_through_a_lammps_data_file() {
    let Some(lmp) = program("lmp", "lammps") else {
        return;
    };
    let dir = tmpdir("roundtrip");
    let cfg = dir.join("run.in.toml");
    std::fs::write(
        &cfg,
        "n_grains = 100\nseed = 3\n[model]\nwidth = 8.3\n[tap]\ngammas = [6.0]\ntaps_per_gamma = 1\n",
    )
    .unwrap();
    let ours = dir.join("tapas");
    tapas(&["simulate", "--config", s(&cfg), "--out", s(&ours)]);
    let data = dir.join("tap.data");
    tapas(&["export", "lammps-data", s(&ours), "--tap", "1", "--out", s(&data)]);
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/lammps/in.run0");
    std::fs::copy(src, dir.join("in.run0")).unwrap();
    let o = Command::new(&lmp)
        .current_dir(&dir)
        .args([
            "-in", "in.run0", "-var", "data", "tap.data", "-log", "log.run0", "-screen", "none",
        ])
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "{}",
        std::fs::read_to_string(dir.join("log.run0")).unwrap_or_default()
    );
    std::fs::write(dir.join("manifest.csv"), "file,gamma,tap\nrestart.cfg.txt,6,1\n").unwrap();
    let back = dir.join("back");
    let contacts = dir.join("restart.pairs.txt");
    tapas(&[
        "import",
        "lammps",
        "--manifest",
        s(&dir.join("manifest.csv")),
        "--contacts",
        s(&contacts),
        "--width",
        "8.3",
        "--out",
        s(&back),
    ]);
    for run in [&ours, &back] {
        stages(run);
    }
    let read = |run: &Path| table(&run.join(schema::CONFIGS_FILE), schema::configs_schema());
    let (a, b) = (read(&ours), read(&back));
    let tap1 = a
        .groups(run_col::TAP)
        .unwrap()
        .into_iter()
        .find(|(t, _)| *t == 1)
        .unwrap()
        .1;
    let mut err: f64 = 0.0;
    for c in [run_col::X, run_col::Y, run_col::Z] {
        let (u, v) = (&a.f64(c).unwrap()[tap1.clone()], b.f64(c).unwrap());
        assert_eq!(u.len(), v.len());
        err = u.iter().zip(v).map(|(p, q)| (p - q).abs()).fold(err, f64::max);
    }
    eprintln!("round trip: max position error {err:e}");
    assert!(err <= 1e-12, "{err}");
    // Stages that depend on positions only give the same output; compare tap 1 of ours with the import.
    let obs = |run: &Path| {
        table(
            &run.join(schema::observables_file(LAYER)),
            schema::observables_schema(),
        )
    };
    let (oa, ob) = (obs(&ours), obs(&back));
    let k = oa
        .u32(run_col::TAP)
        .unwrap()
        .iter()
        .position(|&t| t == 1)
        .unwrap();
    for c in [
        stage_col::PHI_CONF,
        stage_col::PHI_CONF_AREA,
        stage_col::Z_CM,
        stage_col::ROUGHNESS,
    ] {
        assert!(
            (oa.f64(c).unwrap()[k] - ob.f64(c).unwrap()[0]).abs() < 1e-12,
            "{c}"
        );
    }
    assert_eq!(
        oa.u32(stage_col::N_A).unwrap()[k],
        ob.u32(stage_col::N_A).unwrap()[0]
    );
    let phi_local = |run: &Path| -> Vec<(u32, f64)> {
        let t = table(&run.join(schema::voronoi_file(LAYER)), schema::voronoi_schema());
        let (tap, g, phi) = (
            t.u32(run_col::TAP).unwrap(),
            t.u32(run_col::GRAIN).unwrap(),
            t.f64(stage_col::PHI_LOCAL).unwrap(),
        );
        (0..t.len())
            .filter(|&r| tap[r] == 1)
            .map(|r| (g[r], phi[r]))
            .collect()
    };
    let (va, vb) = (phi_local(&ours), phi_local(&back));
    assert_eq!(va.len(), vb.len());
    for ((ga, pa), (gb, pb)) in va.iter().zip(&vb) {
        assert!(
            ga == gb && (pa - pb).abs() < 1e-12,
            "grain {ga}: φ_local {pa} vs {pb}"
        );
    }
    // Grain–grain contacts: the same pairs and overlaps. LAMMPS restarts at rest (a data file has no
    // velocities, no tangential history), so its normal force is the spring k_n δ alone; tapas's stored one
    // adds the damping of the residual velocities (|v| ~ 1e-3, m_eff γ_n |v| < 0.2).
    type Forces = HashMap<(u32, i64), ([f64; 3], f64)>;
    let forces = |run: &Path, tap: u32| -> Forces {
        let t = table(&run.join(schema::CONTACTS_FILE), schema::contacts_schema());
        let r = t
            .groups(run_col::TAP)
            .unwrap()
            .into_iter()
            .find(|(k, _)| *k == tap)
            .unwrap()
            .1;
        let (i, j, overlap) = (
            t.u32(run_col::I).unwrap(),
            t.i64(run_col::J).unwrap(),
            t.f64(run_col::OVERLAP).unwrap(),
        );
        let f = [
            t.f64(run_col::FNX).unwrap(),
            t.f64(run_col::FNY).unwrap(),
            t.f64(run_col::FNZ).unwrap(),
        ];
        let on_smaller =
            |k: usize| [0, 1, 2].map(|a| if i64::from(i[k]) < j[k] { f[a][k] } else { -f[a][k] });
        let key = |k: usize| (i[k].min(j[k] as u32), j[k].max(i64::from(i[k])));
        r.filter(|&k| j[k] >= 0)
            .map(|k| (key(k), (on_smaller(k), overlap[k])))
            .collect()
    };
    let (fa, fb) = (forces(&ours, 1), forces(&back, 1));
    assert_eq!(fa.len(), fb.len(), "the same grain–grain contacts");
    let (mut spring, mut damping) = (0.0_f64, 0.0_f64);
    for (key, (u, delta)) in &fa {
        let (v, delta_back) = fb[key];
        assert!(
            (delta - delta_back).abs() < 1e-12,
            "{key:?}: overlap {delta} vs {delta_back}"
        );
        let magnitude = v.iter().map(|c| c * c).sum::<f64>().sqrt();
        spring = spring.max((magnitude - 1e5 * delta).abs() / (1e5 * delta));
        damping = damping.max((0..3).map(|a| (u[a] - v[a]).abs()).fold(0.0, f64::max));
    }
    eprintln!(
        "round trip: {} contacts; LAMMPS |f_n| vs k_n δ: {spring:.2e} relative; tapas − LAMMPS normal force: {damping:.2e}",
        fa.len()
    );
    assert!(spring < 1e-9 && damping < 0.2, "{spring} {damping}");
    // info over both runs and an interrupted one (run.toml, no taps.parquet).
    let stopped = dir.join("stopped");
    std::fs::create_dir_all(&stopped).unwrap();
    std::fs::copy(ours.join("run.toml"), stopped.join("run.toml")).unwrap();
    let text = tapas(&["info", s(&dir)]);
    assert!(text.contains("3 run(s), 2 complete, 1 incomplete"), "{text}");
    assert!(
        text.contains("stopped: INCOMPLETE") && text.contains("[imported from lammps]"),
        "{text}"
    );
    assert!(text.contains("tapas: taps Γ×K 0×1 6×1"), "{text}");
    let _ = std::fs::remove_dir_all(&dir);
}
