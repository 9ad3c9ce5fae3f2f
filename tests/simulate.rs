//! The simulate stage end to end: files and schema, static configurations that balance, resume after a
//! SIGKILL giving identical files, and the command-line errors.

use std::path::{Path, PathBuf};
use std::process::Command;

use tapas::io::parquet::read_metadata;
use tapas::io::schema::{self, run_col};
use tapas::io::table::Table;

const TAPAS: &str = env!("CARGO_BIN_EXE_tapas");

/// N = 100 grains, L = 10.3 (h = 9), Γ = 8 then 4, 3 taps each.
const SMALL_RUN: &str = r#"
n_grains = 100
seed = 42
[model]
width = 10.3
[tap]
gammas = [8.0, 4.0]
taps_per_gamma = 3
"#;

fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tapas-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn tapas(args: &[&str]) -> std::process::Output {
    Command::new(TAPAS).args(args).output().unwrap()
}

fn f64s(t: &Table, name: &str) -> Vec<f64> {
    t.f64(name).unwrap().to_vec()
}

fn u32s(t: &Table, name: &str) -> Vec<u32> {
    t.u32(name).unwrap().to_vec()
}

fn concat(path: &Path, schema: arrow::datatypes::SchemaRef) -> Table {
    Table::read(path, &schema).unwrap()
}

fn run_small(dir: &Path) {
    let cfg = dir.join("run.in.toml");
    std::fs::write(&cfg, SMALL_RUN).unwrap();
    let out = dir.join("run");
    let o = tapas(&[
        "simulate",
        "--config",
        cfg.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn small_run_stores_static_balanced_configurations() {
    let dir = tmpdir("small");
    run_small(&dir);
    let run = dir.join("run");
    for f in [schema::TAPS_FILE, schema::CONFIGS_FILE, schema::CONTACTS_FILE] {
        assert!(run.join(f).is_file(), "{f} missing");
        let meta = read_metadata(&run.join(f)).unwrap();
        assert!(
            meta.iter()
                .any(|(k, v)| k == "tapas.run" && v.contains("\"n_grains\":100")),
            "{f}: {meta:?}"
        );
        assert!(meta.iter().any(|(k, _)| k == "tapas.schema_version"));
    }
    assert!(!run.join("parts").exists(), "parts left behind");
    let taps = concat(&run.join(schema::TAPS_FILE), schema::taps_schema());
    assert_eq!(taps.len(), 7);
    assert_eq!(u32s(&taps, run_col::TAP), (0..7).collect::<Vec<u32>>());
    assert_eq!(
        f64s(&taps, run_col::GAMMA),
        vec![0.0, 8.0, 8.0, 8.0, 4.0, 4.0, 4.0]
    );
    let reached = taps.bools(run_col::REACHED_STATIC).unwrap();
    assert_eq!(
        reached.iter().filter(|r| **r).count(),
        7,
        "every tap reached the static criterion"
    );
    let spun = taps.bools(run_col::ROTATION_SETTLED).unwrap();
    for (k, (t, r)) in f64s(&taps, run_col::KE_TRANS)
        .iter()
        .zip(f64s(&taps, run_col::KE_ROT))
        .enumerate()
    {
        assert!(*t < 1e-6, "stored state {k} has translational KE {t}");
        assert!(
            !spun[k] || t + r < 1e-6,
            "state {k} flagged settled with total KE {}",
            t + r
        );
    }
    // The flight: Γ = 8 lifts the centre of mass well above its rest height.
    let (zr, zm) = (f64s(&taps, run_col::ZCM_REST), f64s(&taps, run_col::ZCM_MAX));
    assert!(zm[1] > zr[1] + 1.0, "zcm_max {} vs rest {}", zm[1], zr[1]);
    assert_eq!(zm[0], zr[0]);

    let configs = concat(&run.join(schema::CONFIGS_FILE), schema::configs_schema());
    assert_eq!(configs.len(), 700);
    let contacts = concat(&run.join(schema::CONTACTS_FILE), schema::contacts_schema());
    // Force balance per grain: Σ contact forces + m g = 0 to the residual vibration of a state with KE < 1e-6.
    let tap = u32s(&contacts, run_col::TAP);
    let i = u32s(&contacts, run_col::I);
    let j = contacts.i64(run_col::J).unwrap().to_vec();
    let f = [run_col::FNX, run_col::FNY, run_col::FNZ].map(|c| f64s(&contacts, c));
    let t = [run_col::FTX, run_col::FTY, run_col::FTZ].map(|c| f64s(&contacts, c));
    let mut net = vec![[0.0f64; 3]; 700];
    for k in 0..contacts.len() {
        let force = [f[0][k] + t[0][k], f[1][k] + t[1][k], f[2][k] + t[2][k]];
        let gi = tap[k] as usize * 100 + i[k] as usize;
        for a in 0..3 {
            net[gi][a] += force[a];
        }
        if j[k] >= 0 {
            let gj = tap[k] as usize * 100 + j[k] as usize;
            for a in 0..3 {
                net[gj][a] -= force[a];
            }
        }
    }
    // At mean KE < 1e-6 per grain the grains still vibrate in their contacts: a grain of kinetic energy E
    // oscillating on a spring k_n carries a force fluctuation of amplitude sqrt(2 k_n E) (0.45 m g at
    // E = 1e-6). So the per-grain balance is bounded in RMS by sqrt(2 k_n <KE>), and typical grains do much
    // better; the total over the bed (walls against weight) holds to ~1 %.
    let mut imbalance: Vec<f64> = net
        .iter()
        .map(|n| (n[0].powi(2) + n[1].powi(2) + (n[2] - 1.0).powi(2)).sqrt())
        .collect();
    imbalance.sort_by(f64::total_cmp);
    let rms = (imbalance.iter().map(|x| x * x).sum::<f64>() / imbalance.len() as f64).sqrt();
    let median = imbalance[imbalance.len() / 2];
    let ke_max = f64s(&taps, run_col::KE_TRANS)
        .iter()
        .zip(f64s(&taps, run_col::KE_ROT))
        .map(|(t, r)| t + r)
        .fold(0.0, f64::max);
    let bound = (2.0 * 1e5 * ke_max).sqrt();
    eprintln!(
        "per-grain force imbalance: median {median:.3e}, rms {rms:.3e}, max {:.3e} m g (bound {bound:.3e})",
        imbalance[699]
    );
    assert!(rms < bound, "rms imbalance {rms} above sqrt(2 k_n KE) = {bound}");
    assert!(median < 0.02, "median imbalance {median} m g");
    for t in 0..7 {
        let total: [f64; 3] = (0..100).fold([0.0; 3], |acc, g| {
            let n = net[t * 100 + g];
            [acc[0] + n[0], acc[1] + n[1], acc[2] + n[2] - 1.0]
        });
        assert!(total[2].abs() < 0.02 * 100.0, "tap {t}: bed imbalance {total:?}");
    }
    // Walls appear with their codes; the base carries the column.
    assert!(j.contains(&-1) && j.iter().all(|&c| c >= -5));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn killed_and_resumed_run_gives_identical_files() {
    let dir = tmpdir("resume");
    run_small(&dir);
    let reference = dir.join("run");
    let cfg = dir.join("run.in.toml");
    let out = dir.join("killed");
    // Kill at three moments (prep, mid-ramp, late), resuming in between.
    let mut p = Command::new(TAPAS)
        .args([
            "simulate",
            "--config",
            cfg.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(700));
    let _ = p.kill();
    let _ = p.wait();
    for delay in [2500, 4000] {
        let mut p = Command::new(TAPAS)
            .args(["simulate", "--resume", out.to_str().unwrap()])
            .spawn()
            .unwrap();
        std::thread::sleep(std::time::Duration::from_millis(delay));
        let _ = p.kill();
        let _ = p.wait();
    }
    let o = tapas(&["simulate", "--resume", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in [
        schema::TAPS_FILE,
        schema::CONFIGS_FILE,
        schema::CONTACTS_FILE,
        "run.toml",
    ] {
        let a = std::fs::read(reference.join(f)).unwrap();
        let b = std::fs::read(out.join(f)).unwrap();
        assert!(a == b, "{f} differs after kill and resume");
    }
    // Resuming a complete run does nothing but clear parts a crash after the last merge left behind.
    std::fs::create_dir_all(out.join("parts")).unwrap();
    std::fs::write(out.join("parts").join("taps-000003.parquet"), b"stale").unwrap();
    let o = tapas(&["simulate", "--resume", out.to_str().unwrap()]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("run already complete"));
    assert!(!out.join("parts").exists());
    // A start interrupted right after run.toml is resumed by the campaign logic, not refused.
    let fresh = dir.join("fresh");
    std::fs::create_dir_all(&fresh).unwrap();
    std::fs::copy(out.join("run.toml"), fresh.join("run.toml")).unwrap();
    let o = tapas(&["simulate", "--resume", fresh.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        std::fs::read(fresh.join("configs.parquet")).unwrap()
            == std::fs::read(out.join("configs.parquet")).unwrap()
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_inputs_give_named_errors() {
    let dir = tmpdir("bad");
    let cfg = dir.join("bad.toml");
    let cases = [
        ("n_grains = 10\nseeed = 3\n", "unknown field `seeed`"),
        (
            "[tap]\ngammas = [5.0, 10.0]\n",
            "parameter `tap.gammas[1]` = 10 is invalid: allowed < 5 (a descending ramp)",
        ),
        ("[model]\nmu = -0.5\n", "parameter `model.mu` = -0.5 is invalid"),
        ("n_grains = 0\n", "parameter `n_grains` = 0 is invalid"),
    ];
    for (text, expect) in cases {
        std::fs::write(&cfg, text).unwrap();
        let o = tapas(&[
            "simulate",
            "--config",
            cfg.to_str().unwrap(),
            "--out",
            dir.join("x").to_str().unwrap(),
        ]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && err.contains(expect), "{text:?}: {err}");
        assert!(
            !dir.join("x").join("run.toml").exists(),
            "{text:?}: output written"
        );
    }
    // An existing non-empty directory without --resume or --force.
    std::fs::write(&cfg, SMALL_RUN).unwrap();
    let full = dir.join("full");
    std::fs::create_dir_all(&full).unwrap();
    std::fs::write(full.join("something"), "x").unwrap();
    let o = tapas(&[
        "simulate",
        "--config",
        cfg.to_str().unwrap(),
        "--out",
        full.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("use --resume to continue a run, --force to replace it"),
        "{err}"
    );
    // A missing config file is named.
    let o = tapas(&[
        "simulate",
        "--config",
        "no/such.toml",
        "--out",
        full.to_str().unwrap(),
    ]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("no/such.toml"));
    // init-config prints a config that parses back.
    let o = tapas(&["init-config"]);
    std::fs::write(&cfg, &o.stdout).unwrap();
    assert!(tapas::run::config::RunConfig::from_toml(&String::from_utf8_lossy(&o.stdout), "x").is_ok());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn campaign_skips_finished_runs_and_fills_missing_ones() {
    let dir = tmpdir("campaign");
    let cfg = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/external/campaign.toml");
    let tree = dir.join("tree");
    let o = tapas(&[
        "campaign",
        "--config",
        cfg,
        "--out",
        tree.to_str().unwrap(),
        "--jobs",
        "2",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let first = std::fs::read(tree.join("L=8.3/h=6/realization=1/configs.parquet")).unwrap();
    // Remove one run's output: only that run is redone, and it comes out identical.
    std::fs::remove_dir_all(tree.join("L=8.3/h=6/realization=1")).unwrap();
    let o = tapas(&[
        "campaign",
        "--config",
        cfg,
        "--out",
        tree.to_str().unwrap(),
        "--jobs",
        "1",
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert_eq!(err.matches("skipped (complete)").count(), 3, "{err}");
    assert_eq!(err.matches(": new (3 taps").count(), 1, "{err}");
    assert!(std::fs::read(tree.join("L=8.3/h=6/realization=1/configs.parquet")).unwrap() == first);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_run_is_made_again_from_its_own_run_toml() {
    let dir = tmpdir("remake");
    run_small(&dir);
    let run = dir.join("run");
    let again = dir.join("again");
    let record = run.join("run.toml");
    let o = tapas(&[
        "simulate",
        "--config",
        record.to_str().unwrap(),
        "--out",
        again.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(!err.contains("warning"), "same version, no warning: {err}");
    for f in ["run.toml", "taps.parquet", "configs.parquet", "contacts.parquet"] {
        assert!(
            std::fs::read(run.join(f)).unwrap() == std::fs::read(again.join(f)).unwrap(),
            "{f}"
        );
    }
    // `tapas info RUN` prints the command.
    let o = tapas(&["info", run.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains(&format!("re-make: tapas simulate --config {}", record.display())),
        "{text}"
    );
    // A record of another version is read, with a warning.
    let old = dir.join("old.toml");
    let text = std::fs::read_to_string(&record).unwrap();
    std::fs::write(&old, text.replace(env!("CARGO_PKG_VERSION"), "0.0.1")).unwrap();
    let o = tapas(&[
        "simulate",
        "--config",
        old.to_str().unwrap(),
        "--out",
        dir.join("third").to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        o.status.success() && err.contains("written by tapas 0.0.1"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_second_writer_on_a_run_stops_at_once_naming_the_holder() {
    let dir = tmpdir("second-writer");
    let cfg = dir.join("run.in.toml");
    // Long enough that the first writer is still running when the second starts.
    std::fs::write(
        &cfg,
        SMALL_RUN.replace("taps_per_gamma = 3", "taps_per_gamma = 12"),
    )
    .unwrap();
    let out = dir.join("run");
    let mut first = Command::new(TAPAS)
        .args([
            "simulate",
            "--config",
            cfg.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // Wait until the first writer holds the lock (its run.toml is written under it).
    let t0 = std::time::Instant::now();
    while !out.join("run.toml").is_file() && t0.elapsed().as_secs() < 60 {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let o = tapas(&["simulate", "--resume", out.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "{err}");
    assert!(
        err.contains(&format!("pid {}", first.id())) && err.contains("in use by"),
        "{err}"
    );
    assert_eq!(err.matches("in use by").count(), 1, "said once: {err}");
    first.kill().unwrap();
    first.wait().unwrap();
    // Killed: the kernel released the lock, so a resume goes on at once.
    let o = tapas(&["simulate", "--resume", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.join("taps.parquet").is_file());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_second_campaign_on_one_tree_leaves_held_runs_alone_and_asks_for_a_retry() {
    let dir = tmpdir("two-campaigns");
    let cfg = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/external/campaign.toml");
    let tree = dir.join("tree");
    let args = [
        "campaign",
        "--config",
        cfg,
        "--out",
        tree.to_str().unwrap(),
        "--jobs",
        "1",
    ];
    let first = Command::new(TAPAS)
        .args(args)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let run0 = tree.join("L=8.3/h=6/realization=0");
    let t0 = std::time::Instant::now();
    while !run0.join("run.toml").is_file() && t0.elapsed().as_secs() < 60 {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let second = tapas(&args);
    let first = first.wait_with_output().unwrap();
    let (e1, e2) = (
        String::from_utf8_lossy(&first.stderr),
        String::from_utf8_lossy(&second.stderr),
    );
    // Each process leaves alone what the other holds: whichever met a held run exits 75.
    let held = |o: &std::process::Output, e: &str| {
        e.contains("skipped (in use) by pid") == (o.status.code() == Some(75))
    };
    assert!(held(&first, &e1) && held(&second, &e2), "{e1}\n{e2}");
    assert!(
        e2.contains("skipped (in use) by pid"),
        "the second met the first's run 0: {e2}"
    );
    // Run again: everything is complete, and the same bytes as a lone campaign.
    let o = tapas(&args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        o.status.success() && err.matches("skipped (complete)").count() == 4,
        "{err}"
    );
    let lone = dir.join("lone");
    let o = tapas(&[
        "campaign",
        "--config",
        cfg,
        "--out",
        lone.to_str().unwrap(),
        "--jobs",
        "2",
    ]);
    assert!(o.status.success());
    for r in 0..2 {
        for f in ["taps.parquet", "configs.parquet", "contacts.parquet"] {
            let p = format!("L=8.3/h=6/realization={r}/{f}");
            assert!(
                std::fs::read(tree.join(&p)).unwrap() == std::fs::read(lone.join(&p)).unwrap(),
                "{p}"
            );
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
