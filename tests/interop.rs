//! LAMMPS and LIGGGHTS runs imported into run directories and analysed by every stage, checked against a
//! computation of φ_conf and Tr Σ written here from the dump files (half-plane Voronoi cells, contact sums),
//! z_cm against the log; the round trip tapas → LAMMPS data file → LAMMPS `run 0` → import; extended XYZ
//! read by ASE. A test whose program is not installed says so and passes (CI installs them all).

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use tapas::io::schema::{self, run_col, stage_col};
use tapas::io::table::Table;

const TAPAS: &str = env!("CARGO_BIN_EXE_tapas");
const LAYER: &str = "D3_T4_M2";
const WIDTH: f64 = 8.3;

fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tapas-interop-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn tapas(args: &[&str]) -> String {
    let o = Command::new(TAPAS).args(args).output().unwrap();
    assert!(
        o.status.success(),
        "tapas {args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// The program on PATH, or None with the message saying the test is skipped.
fn program(name: &str, package: &str) -> Option<PathBuf> {
    let found = std::env::var_os("PATH").and_then(|p| {
        std::env::split_paths(&p)
            .map(|d| d.join(name))
            .find(|f| f.is_file())
    });
    if found.is_none() {
        eprintln!(
            "SKIPPED: `{name}` is not installed (Debian: apt-get install {package}; .ci/run installs it)"
        );
    }
    found
}

fn run_program(bin: &Path, dir: &Path, input: &str, log: &str) {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests").join(input);
    // A private copy: LAMMPS re-reads its input on every `jump SELF`.
    std::fs::copy(&src, dir.join("in.case")).unwrap();
    let o = Command::new(bin)
        .current_dir(dir)
        .env("OMP_NUM_THREADS", "1")
        .args([
            "-in",
            "in.case",
            "-var",
            "init",
            "init.data",
            "-log",
            log,
            "-screen",
            "none",
        ])
        .output()
        .unwrap();
    let tail = std::fs::read_to_string(dir.join(log)).unwrap_or_default();
    assert!(
        o.status.success() && tail.contains("ALLDONE"),
        "{}: {}",
        bin.display(),
        &tail[tail.len().saturating_sub(3000)..]
    );
}

/// A dilute column of `n` grains on a jittered lattice (deterministic), as a data file with the box `lo`.
fn write_init(path: &Path, n: usize, lo: [f64; 3], hi_margin: f64) {
    let mut state = 12345u64;
    let mut jitter = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((state >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.1
    };
    let per_row = 6;
    let mut text = String::new();
    let mut top: f64 = 0.0;
    let mut rows = Vec::new();
    for k in 0..n {
        let (i, j) = (k % per_row, k / per_row);
        let x = 0.7 + i as f64 * (WIDTH - 1.4) / (per_row - 1) as f64 + jitter();
        let y = 0.55 + jitter();
        let z = 0.7 + j as f64 * 1.25;
        top = top.max(z);
        rows.push(format!("{} 1 1.0 1.909859317 {x:.6} {y:.6} {z:.6}\n", k + 1));
    }
    text.push_str(&format!(
        "dilute column\n\n{n} atoms\n1 atom types\n\n{} {} xlo xhi\n{} {} ylo yhi\n{} {} zlo zhi\n\nAtoms # sphere\n\n",
        lo[0],
        WIDTH - lo[0],
        lo[1],
        1.1 - lo[1],
        lo[2],
        top + hi_margin
    ));
    text.extend(rows);
    std::fs::write(path, text).unwrap();
}

/// One frame of a dump written by the programs: column names and rows (an independent reader).
fn read_dump(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let mut cols = Vec::new();
    for l in lines.by_ref() {
        if let Some(c) = l
            .strip_prefix("ITEM: ATOMS")
            .or_else(|| l.strip_prefix("ITEM: ENTRIES"))
        {
            cols = c.split_whitespace().map(String::from).collect();
            break;
        }
    }
    let rows = lines
        .map(|l| l.split_whitespace().map(|t| t.parse().unwrap()).collect())
        .collect();
    (cols, rows)
}

/// Positions by atom id.
fn positions(path: &Path) -> HashMap<u64, [f64; 3]> {
    let (cols, rows) = read_dump(path);
    let at = |n: &str| cols.iter().position(|c| c == n).unwrap();
    let (id, x, y, z) = (at("id"), at("x"), at("y"), at("z"));
    rows.iter().map(|r| (r[id] as u64, [r[x], r[y], r[z]])).collect()
}

/// Area of the Voronoi cell of `p` among `others` in the x–z plane: a square clipped by the bisector of
/// every neighbour within 4 d (the cells of grains 3 d below the surface are closed well inside that).
fn voronoi_area(p: [f64; 2], others: &[[f64; 2]]) -> f64 {
    let mut poly = vec![
        [p[0] - 5.0, p[1] - 5.0],
        [p[0] + 5.0, p[1] - 5.0],
        [p[0] + 5.0, p[1] + 5.0],
        [p[0] - 5.0, p[1] + 5.0],
    ];
    for q in others {
        let d = [q[0] - p[0], q[1] - p[1]];
        if d == [0.0, 0.0] || d[0].hypot(d[1]) > 4.0 {
            continue;
        }
        let m = [(p[0] + q[0]) / 2.0, (p[1] + q[1]) / 2.0];
        let side = |v: [f64; 2]| (v[0] - m[0]) * d[0] + (v[1] - m[1]) * d[1];
        let mut out = Vec::new();
        for k in 0..poly.len() {
            let (a, b) = (poly[k], poly[(k + 1) % poly.len()]);
            let (sa, sb) = (side(a), side(b));
            if sa <= 0.0 {
                out.push(a);
            }
            if (sa < 0.0) != (sb < 0.0) && sa != sb {
                let t = sa / (sa - sb);
                out.push([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
            }
        }
        poly = out;
    }
    let n = poly.len();
    (0..n)
        .map(|k| poly[k][0] * poly[(k + 1) % n][1] - poly[(k + 1) % n][0] * poly[k][1])
        .sum::<f64>()
        .abs()
        / 2.0
}

/// φ_conf and the layer mean of Tr Σ of one configuration from its dumps: `members` are atom ids,
/// `total_force` gives the force on atom 1 of a contact row.
fn independent(
    cfg: &Path,
    pairs: &Path,
    members: &[u64],
    total_force: &dyn Fn(&[f64]) -> [f64; 3],
) -> (f64, f64) {
    let pos = positions(cfg);
    let pts: Vec<[f64; 2]> = pos.values().map(|p| [p[0], p[2]]).collect();
    let phi: f64 = members
        .iter()
        .map(|m| std::f64::consts::FRAC_PI_4 / voronoi_area([pos[m][0], pos[m][2]], &pts))
        .sum::<f64>()
        / members.len() as f64;
    let mut trace: HashMap<u64, f64> = HashMap::new();
    for r in read_dump(pairs).1 {
        let (a, b) = (r[0] as u64, r[1] as u64);
        let (xa, xb) = (pos[&a], pos[&b]);
        let d = [xa[0] - xb[0], xa[1] - xb[1], xa[2] - xb[2]];
        let dist = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        if dist >= 1.0 {
            continue;
        }
        // The contact point sits at d/2 − δ/2 from each centre along the line of centres.
        let arm = 0.5 - 0.5 * (1.0 - dist);
        let f = total_force(&r);
        let n = d.map(|v| v / dist);
        *trace.entry(a).or_default() += -n[0] * arm * f[0] - n[2] * arm * f[2];
        *trace.entry(b).or_default() += n[0] * arm * -f[0] + n[2] * arm * -f[2];
    }
    let tr = members
        .iter()
        .map(|m| trace.get(m).copied().unwrap_or(0.0))
        .sum::<f64>()
        / members.len() as f64;
    (phi, tr)
}

fn table(path: &Path, schema: arrow::datatypes::SchemaRef) -> Table {
    Table::read(path, &schema).unwrap()
}

/// Layer members (grain ids) per tap.
fn members(run: &Path) -> HashMap<u32, Vec<u32>> {
    let t = table(&run.join(schema::layer_file(LAYER)), schema::layer_schema());
    let g = t.u32(run_col::GRAIN).unwrap();
    t.groups(run_col::TAP)
        .unwrap()
        .into_iter()
        .map(|(k, r)| (k, g[r].to_vec()))
        .collect()
}

/// `SETTLED` / `TAPRESULT` lines of a log as key–value maps.
fn log_lines(path: &Path) -> Vec<HashMap<String, String>> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .filter(|l| l.starts_with("TAPRESULT ") || l.starts_with("SETTLED "))
        .map(|l| {
            l.split_whitespace()
                .skip(1)
                .filter_map(|t| t.split_once('='))
                .map(|(k, v)| (k.into(), v.into()))
                .collect()
        })
        .collect()
}

/// Γ of tap `tap` from the dump file names in `dir` (`cfg.G<gamma>.k<tap>.txt`).
fn expected_gamma(dir: &Path, tap: u32) -> f64 {
    std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.file_name().to_string_lossy().into_owned()))
        .find_map(|n| {
            n.strip_suffix(&format!(".k{tap}.txt"))?
                .strip_prefix("cfg.G")?
                .parse()
                .ok()
        })
        .unwrap()
}

fn stages(tree: &Path) {
    tapas(&["surface", s(tree)]);
    tapas(&["layer", s(tree), "--depth", "3", "--thickness", "4"]);
    tapas(&["voronoi", s(tree), "--layer", LAYER]);
    tapas(&["stress", s(tree)]);
    tapas(&["observables", s(tree), "--layer", LAYER]);
}

/// Imports the dumps in `dir` into `tree` as realizations 0 and 1, runs every stage and the ensemble, and
/// checks each configuration's φ_conf and Tr Σ against [`independent`] and z_cm against the log.
/// Returns the largest differences (φ_conf, Tr Σ, z_cm).
fn import_and_check(dir: &Path, program: &str, log: &str, force: &dyn Fn(&[f64]) -> [f64; 3]) -> [f64; 3] {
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
    let _ = std::fs::remove_dir_all(&dir);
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

/// ASE reads the extended XYZ export with the positions of configs.parquet and the stages' arrays.
fn check_xyz_with_ase(run: &Path) {
    let ok = Command::new("python3")
        .args(["-c", "import ase"])
        .status()
        .is_ok_and(|s| s.success());
    if !ok {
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
