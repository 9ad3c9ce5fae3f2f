//! Nothing is lost: a run SIGKILLed at 20 pseudo-random moments and resumed each time ends byte-identical to
//! an uninterrupted run, and no reader ever sees a partial Parquet file; a killed campaign finishes only its
//! missing runs; files do not depend on worker or thread counts; a full disk is an error naming the file,
//! and the run resumes once space is back.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::Duration;

use tapas::io::schema;
use tapas::io::table::Table;

mod common;

use common::is_root;

const TAPAS: &str = env!("CARGO_BIN_EXE_tapas");

/// N = 60 grains, L = 8.3 (h = 7), Γ = 6 then 4, 3 taps each: 7 configurations, a few seconds.
const RUN: &str =
    "n_grains = 60\nseed = 9\n[model]\nwidth = 8.3\n[tap]\ngammas = [6.0, 4.0]\ntaps_per_gamma = 3\n";

fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tapas-rel-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn tapas(args: &[&str]) -> Output {
    Command::new(TAPAS).args(args).output().unwrap()
}

/// `tapas simulate --config CFG --out OUT`, not started.
fn simulate_cmd(cfg: &Path, out: &Path) -> Command {
    let mut c = Command::new(TAPAS);
    c.args(["simulate", "--config"]).arg(cfg).arg("--out").arg(out);
    c
}

fn simulate(cfg: &Path, out: &Path, extra: &[&str]) -> Output {
    simulate_cmd(cfg, out).args(extra).output().unwrap()
}

/// `tapas campaign --config CFG --out TREE --jobs JOBS`, not started.
fn campaign_cmd(cfg: &str, tree: &Path, jobs: &str) -> Command {
    let mut c = Command::new(TAPAS);
    c.args(["campaign", "--config", cfg, "--out"])
        .arg(tree)
        .args(["--jobs", jobs]);
    c
}

fn write_cfg(dir: &Path) -> PathBuf {
    write_named_cfg(dir, "run.in.toml", RUN)
}

fn write_named_cfg(dir: &Path, name: &str, text: &str) -> PathBuf {
    let cfg = dir.join(name);
    std::fs::write(&cfg, text).unwrap();
    cfg
}

/// Every file below `dir` (relative path → bytes), lock files (who held the run, not its data) left out.
fn files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.file_name() != Some(tapas::io::lock::LOCK_FILE.as_ref()) {
                let rel = p.strip_prefix(dir).unwrap().to_string_lossy().into_owned();
                out.push((rel, std::fs::read(&p).unwrap()));
            }
        }
    }
    out.sort();
    out
}

/// The schema of a run file or part by its name (`configs.parquet`, `parts/contacts-000004.parquet`, …).
fn schema_of(name: &str) -> Option<arrow::datatypes::SchemaRef> {
    let base = name.rsplit('/').next()?;
    if base.ends_with(".tmp") || !base.ends_with(".parquet") {
        return None;
    }
    Some(if base.starts_with("taps") {
        schema::taps_schema()
    } else if base.starts_with("configs") {
        schema::configs_schema()
    } else if base.starts_with("contacts") {
        schema::contacts_schema()
    } else {
        panic!("unexpected Parquet file {name}")
    })
}

/// Every Parquet file a reader can see under its final name reads completely, schema and values checked.
fn assert_readable(dir: &Path) -> usize {
    let mut n = 0;
    for (name, _) in files(dir) {
        if let Some(s) = schema_of(&name) {
            Table::read(&dir.join(&name), &s).unwrap_or_else(|e| panic!("a reader sees a broken file: {e}"));
            n += 1;
        }
    }
    n
}

#[test]
fn sigkill_at_twenty_moments_loses_nothing_and_never_exposes_a_partial_file() {
    let dir = tmpdir("kill");
    // 13 configurations, ~14 s uninterrupted: longer than the 20 kills below take (preparation ~0.7 s).
    let cfg = write_named_cfg(
        &dir,
        "long.toml",
        &RUN.replace("taps_per_gamma = 3", "taps_per_gamma = 6"),
    );
    let reference = dir.join("reference");
    let o = simulate(&cfg, &reference, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = dir.join("killed");
    // Delays from a fixed LCG, 100–700 ms: moments spread over preparation, cycles, settles and writes.
    let mut state: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut delay = || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        Duration::from_millis(100 + (state >> 33) % 600)
    };
    let (mut kills, mut seen, mut completed) = (0, 0, 0);
    // Kills that found stored taps (so landed after the preparation), and the number of distinct amounts
    // of progress they found; a kill that finds no progress since the last one lengthens every later delay
    // (kept after progress resumes, so a loaded machine does not fall back to delays too short for it).
    let (mut after_prep, mut states, mut last, mut extra) = (0, std::collections::BTreeSet::new(), 0, 0u64);
    // A killed-and-resumed run that completes must equal the uninterrupted one, byte for byte.
    let compare = |out: &Path, kills: u32| {
        let (a, b) = (files(&reference), files(out));
        let names = |v: &[(String, Vec<u8>)]| v.iter().map(|f| f.0.clone()).collect::<Vec<_>>();
        assert_eq!(names(&a), names(&b));
        for ((name, x), (_, y)) in a.iter().zip(&b) {
            if name != "checkpoint.bin" {
                assert!(x == y, "{name} differs after {kills} kills and resumes");
            }
        }
    };
    while kills < 20 {
        let mut cmd = if out.join("run.toml").is_file() {
            let mut c = Command::new(TAPAS);
            c.args(["simulate", "--resume"]).arg(&out);
            c
        } else {
            simulate_cmd(&cfg, &out)
        };
        let mut p = cmd
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(delay() + Duration::from_millis(extra));
        if let Some(status) = p.try_wait().unwrap() {
            // The run finished before this kill (a fast machine): check it, then go on with a fresh run.
            assert!(status.success());
            compare(&out, kills);
            completed += 1;
            std::fs::remove_dir_all(&out).unwrap();
            (last, extra) = (0, 0);
            continue;
        }
        p.kill().unwrap();
        p.wait().unwrap();
        kills += 1;
        seen += assert_readable(&out);
        let stored = std::fs::read_dir(out.join("parts"))
            .map(|d| {
                d.filter(|e| {
                    e.as_ref()
                        .is_ok_and(|e| e.file_name().to_string_lossy().starts_with("taps-"))
                })
                .count()
            })
            .unwrap_or(0);
        if stored > 0 {
            after_prep += 1;
            states.insert(stored);
        }
        if stored <= last {
            extra += 300;
        }
        last = stored;
    }
    assert!(
        after_prep >= 10 && states.len() >= 5,
        "kills after the preparation: {after_prep}, progress states {states:?}"
    );
    if out.join("run.toml").is_file() {
        let o = tapas(&["simulate", "--resume", out.to_str().unwrap()]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        compare(&out, kills);
        completed += 1;
    }
    assert!(completed >= 1);
    println!(
        "{kills} SIGKILLs ({after_prep} after the preparation, at {} distinct stored-tap counts), {seen} visible \
         Parquet files checked between them, all complete; {completed} killed-and-resumed runs byte-identical \
         to the uninterrupted one",
        states.len()
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn killed_campaign_finishes_only_its_missing_runs_and_files_do_not_depend_on_jobs_or_threads() {
    let dir = tmpdir("campaign");
    let cfg = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/external/campaign.toml");
    let (one, two, killed) = (dir.join("one"), dir.join("two"), dir.join("killed"));
    for (tree, jobs) in [(&one, "1"), (&two, "2")] {
        let o = campaign_cmd(cfg, tree, jobs).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let (a, b) = (files(&one), files(&two));
    assert_eq!(a.len(), b.len());
    for ((name, x), (n2, y)) in a.iter().zip(&b) {
        assert_eq!(name, n2);
        assert!(x == y, "{name}: 1 and 2 workers differ");
    }
    // Kill the campaign once some runs are complete.
    let mut p = campaign_cmd(cfg, &killed, "1")
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let first = killed.join("L=8.3/h=6/realization=1/taps.parquet");
    while !first.is_file() {
        // Waiting ends with the run complete or the campaign gone; gone first is a failed run.
        let exited = p.try_wait().unwrap().is_some();
        assert!(
            !exited || first.is_file(),
            "campaign exited before L=8.3/h=6/realization=1 was complete"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(300));
    p.kill().unwrap();
    p.wait().unwrap();
    let complete = [
        "L=8.3/h=6/realization=0",
        "L=8.3/h=6/realization=1",
        "L=10.3/h=5/realization=0",
        "L=10.3/h=5/realization=1",
    ]
    .iter()
    .filter(|r| killed.join(r).join("taps.parquet").is_file())
    .count();
    let o = campaign_cmd(cfg, &killed, "2").output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert_eq!(err.matches("skipped (complete)").count(), complete, "{err}");
    assert_eq!(
        err.matches(": new (").count() + err.matches(": resumed (").count(),
        4 - complete,
        "{err}"
    );
    for ((name, x), (_, y)) in a.iter().zip(&files(&killed)) {
        if !name.ends_with("checkpoint.bin") {
            assert!(x == y, "{name} differs after the campaign was killed and re-run");
        }
    }
    // One realization with 2 force threads gives the same files as with 1.
    let run_cfg = write_cfg(&dir);
    let (t1, t2) = (dir.join("t1"), dir.join("t2"));
    assert!(simulate(&run_cfg, &t1, &["--threads", "1"]).status.success());
    assert!(simulate(&run_cfg, &t2, &["--threads", "2"]).status.success());
    for f in [schema::TAPS_FILE, schema::CONFIGS_FILE, schema::CONTACTS_FILE] {
        assert!(
            std::fs::read(t1.join(f)).unwrap() == std::fs::read(t2.join(f)).unwrap(),
            "{f}: threads differ"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn full_disk_is_an_error_naming_the_file_and_the_run_resumes_when_space_is_back() {
    if !is_root() {
        // Mounting a small file system needs root (CI runs as root, where this test is mandatory).
        eprintln!("skipped: not root, cannot mount a small tmpfs");
        return;
    }
    let dir = tmpdir("disk");
    let cfg = write_cfg(&dir);
    let reference = dir.join("reference");
    assert!(simulate(&cfg, &reference, &[]).status.success());
    let mnt = dir.join("small");
    std::fs::create_dir_all(&mnt).unwrap();
    let mount = |opts: &str| {
        Command::new("mount")
            .args(["-t", "tmpfs", "-o", opts, "tmpfs", mnt.to_str().unwrap()])
            .status()
            .unwrap()
    };
    assert!(mount("size=96k").success(), "mount of a 96 kB tmpfs failed");
    let out = mnt.join("run");
    let o = simulate(&cfg, &out, &[]);
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    let result = || {
        assert_eq!(o.status.code(), Some(1), "{err}");
        assert!(!err.contains("panicked"), "{err}");
        assert!(
            err.contains(out.to_str().unwrap()) && err.contains("No space left on device"),
            "{err}"
        );
        assert!(
            assert_readable(&out) > 0,
            "nothing was stored before the disk filled"
        );
        // Space is back: the run resumes and ends identical to the uninterrupted one.
        let grow = Command::new("mount")
            .args(["-o", "remount,size=64m", mnt.to_str().unwrap()])
            .status()
            .unwrap();
        assert!(grow.success());
        let o = tapas(&["simulate", "--resume", out.to_str().unwrap()]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        for f in [schema::TAPS_FILE, schema::CONFIGS_FILE, schema::CONTACTS_FILE] {
            assert!(
                std::fs::read(reference.join(f)).unwrap() == std::fs::read(out.join(f)).unwrap(),
                "{f}"
            );
        }
    };
    let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(result));
    let _ = Command::new("umount").arg(&mnt).status();
    if let Err(e) = r {
        std::panic::resume_unwind(e);
    }
    println!("disk full: {}", err.lines().last().unwrap_or(""));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Resident set size of process `pid` in kB (VmRSS of /proc/PID/status), if readable.
fn rss_kb(pid: u32) -> Option<u64> {
    let text = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let line = text.lines().find(|l| l.starts_with("VmRSS:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

/// Configurations written so far by a running simulate (part files of the configs table).
fn stored_taps(run: &Path) -> usize {
    std::fs::read_dir(run.join("parts"))
        .map(|d| {
            d.filter_map(|e| e.ok())
                .filter(|e| e.file_name().to_string_lossy().starts_with("configs-"))
                .count()
        })
        .unwrap_or(0)
}

#[test]
fn resident_memory_stays_flat_over_a_thousand_taps() {
    if rss_kb(std::process::id()).is_none() {
        eprintln!("skipped: no /proc/PID/status on this system");
        return;
    }
    // 1001 configurations of a small column (N = 18, L = 4.3); a 330 Hz tap (3000-step cycle) at low Γ
    // keeps each tap short: memory per tap is what is measured, not physics.
    let dir = tmpdir("memory");
    let cfg = write_named_cfg(
        &dir,
        "run.in.toml",
        "n_grains = 18\nseed = 5\n[model]\nwidth = 4.3\n[tap]\ngammas = [3.0, 2.0]\ntaps_per_gamma = 500\n\
         frequency_hz = 330.0\n",
    );
    let run = dir.join("run");
    let mut child = simulate_cmd(&cfg, &run)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // (taps stored, RSS kB) every 100 ms while the taps run. The final merge is not the steady state: it
    // starts once all parts exist and then deletes them, so the part count falls again; sampling stops at
    // the first count past 990.
    let mut samples: Vec<(usize, u64)> = Vec::new();
    let mut taps_done = false;
    loop {
        if child.try_wait().unwrap().is_some() {
            break;
        }
        let taps = stored_taps(&run);
        taps_done |= taps > 990;
        if let Some(kb) = rss_kb(child.id())
            && taps >= 1
            && !taps_done
        {
            samples.push((taps, kb));
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let taps = Table::read(&run.join("taps.parquet"), &schema::taps_schema()).unwrap();
    assert_eq!(taps.len(), 1001);
    // Steady state: after the first 100 taps (allocator warm-up) against the last 100 before the merge.
    let window = |lo: usize, hi: usize| -> Vec<u64> {
        samples
            .iter()
            .filter(|(t, _)| (lo..hi).contains(t))
            .map(|s| s.1)
            .collect()
    };
    let (early, late) = (window(100, 200), window(890, 991));
    assert!(
        !early.is_empty() && !late.is_empty(),
        "too few samples: {samples:?}"
    );
    let max_early = *early.iter().max().unwrap();
    let max_late = *late.iter().max().unwrap();
    let min_all = samples.iter().map(|s| s.1).min().unwrap();
    let max_all = samples.iter().map(|s| s.1).max().unwrap();
    eprintln!(
        "RSS over {} samples: taps 100-200 max {max_early} kB, taps 890-990 max {max_late} kB, whole run {min_all}-{max_all} kB",
        samples.len()
    );
    // Flat: the last hundred taps use at most 1 MB more than taps 100-200 (1 kB per tap would be 0.8 MB).
    assert!(
        max_late <= max_early + 1024,
        "resident memory grew from {max_early} kB to {max_late} kB"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
