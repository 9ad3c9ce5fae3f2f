//! The tree-level commands (`ensemble`, `plot`, `report`) on the committed sample, killed with SIGKILL at
//! 20 moments and run on a full disk: every output is afterwards either as it was before or complete (the
//! bytes of an uninterrupted run), never partial; a full disk is an error naming the file; a rerun then
//! completes every output.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

mod common;

use common::{copy_tree, is_root};

const TAPAS: &str = env!("CARGO_BIN_EXE_tapas");

fn tapas(args: &[&str]) {
    let o = Command::new(TAPAS).args(args).output().unwrap();
    assert!(
        o.status.success(),
        "tapas {args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// The outputs of the tree-level commands: every file at the tree's root and in its figures directory,
/// temporary names left out (a killed writer may leave its own; they are not outputs).
fn outputs(tree: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut out = BTreeMap::new();
    for dir in [tree.to_path_buf(), tree.join("figures")] {
        let Ok(entries) = std::fs::read_dir(&dir) else {
            continue;
        };
        for e in entries {
            let p = e.unwrap().path();
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            if p.is_file() && !name.contains(".tmp") && !tapas::io::lock::is_lock_file(&p) {
                out.insert(p.clone(), std::fs::read(&p).unwrap());
            }
        }
    }
    out
}

/// The sample copied to `tree` with every per-run stage run for two layers (D5_T3_M2, D3_T8_M2), and the
/// tree-level commands on it, in the order they depend on each other.
fn prepared_tree(tree: &Path) -> Vec<Vec<String>> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/sample/tree");
    let _ = std::fs::remove_dir_all(tree);
    copy_tree(&src, tree);
    let t = tree.to_str().unwrap().to_string();
    let f = tree.join("figures").to_str().unwrap().to_string();
    tapas(&["surface", &t]);
    tapas(&["stress", &t]);
    for (d, th) in [("5", "3"), ("3", "8")] {
        tapas(&["layer", &t, "--depth", d, "--thickness", th]);
        let name = format!("D{d}_T{th}_M2");
        tapas(&["voronoi", &t, "--layer", &name]);
        tapas(&["observables", &t, "--layer", &name]);
    }
    [
        vec!["ensemble", &t, "--layer", "D5_T3_M2", "--k-avg", "4"],
        vec!["ensemble", &t, "--layer", "D3_T8_M2", "--k-avg", "4"],
        vec![
            "plot",
            &t,
            "--layer",
            "D5_T3_M2",
            "--fluct-layer",
            "D3_T8_M2",
            "--out",
            &f,
        ],
        vec![
            "report",
            &t,
            "--layer",
            "D5_T3_M2",
            "--fluct-layer",
            "D3_T8_M2",
            "--k-avg",
            "4",
            "--figures",
            &f,
        ],
    ]
    .iter()
    .map(|c| c.iter().map(|s| s.to_string()).collect())
    .collect()
}

/// Whether output `p` is written by command `k` of [`prepared_tree`].
fn written_by(k: usize, p: &Path) -> bool {
    let n = p.file_name().unwrap().to_string_lossy().into_owned();
    match k {
        0 => n.contains("_D5_T3_M2."),
        1 => n.contains("_D3_T8_M2."),
        2 => n.starts_with("fig"),
        _ => {
            n.starts_with("report.")
                || ["pressure_depth", "thickness_sweep", "flat_layer"]
                    .iter()
                    .any(|f| n.starts_with(f))
        }
    }
}

fn run(c: &[String]) {
    tapas(&c.iter().map(String::as_str).collect::<Vec<_>>());
}

#[test]
fn killed_tree_commands_leave_each_output_as_it_was_or_complete() {
    let tree = std::env::temp_dir().join(format!("tapas-tree-faults-{}", std::process::id()));
    let commands = prepared_tree(&tree);
    // The complete outputs, and how long each command takes.
    let mut took = Vec::new();
    for c in &commands {
        let t0 = Instant::now();
        run(c);
        took.push(t0.elapsed());
    }
    let complete = outputs(&tree);
    assert!(complete.len() > 20, "{} outputs", complete.len());
    // Each kill starts from the complete tree; every other time the command's own outputs are removed
    // first, so "as before" is sometimes "absent". Moments spread over the command's duration, in a fixed
    // sequence so that a failure is repeatable.
    let mut killed = 0;
    for i in 0..20u32 {
        let k = (i as usize) % commands.len();
        for (p, bytes) in &complete {
            std::fs::write(p, bytes).unwrap();
            if i % 2 == 0 && written_by(k, p) {
                std::fs::remove_file(p).unwrap();
            }
        }
        let frac = f64::from((i * 7 + 3) % 20) / 20.0;
        let before = outputs(&tree);
        let mut child = Command::new(TAPAS)
            .args(&commands[k])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(took[k].mul_f64(frac) + Duration::from_millis(1));
        if child.try_wait().unwrap().is_none() {
            child.kill().unwrap();
            killed += 1;
        }
        child.wait().unwrap();
        for (p, bytes) in outputs(&tree) {
            let as_before = before.get(&p) == Some(&bytes);
            let whole = complete.get(&p) == Some(&bytes);
            assert!(
                as_before || whole,
                "kill {i} of {:?}: {} is partial",
                commands[k],
                p.display()
            );
        }
    }
    assert!(
        killed >= 10,
        "only {killed} of 20 commands were still running when killed"
    );
    // From nothing but the per-run files, reruns make every output with the bytes of the uninterrupted run.
    for p in complete.keys() {
        std::fs::remove_file(p).unwrap();
    }
    for c in &commands {
        run(c);
    }
    assert_eq!(outputs(&tree), complete);
    let _ = std::fs::remove_dir_all(&tree);
}

/// Fills the file system holding `dir` with one file, until the kernel says it is full.
fn fill(dir: &Path) -> PathBuf {
    use std::io::Write;
    let p = dir.join("filler");
    let mut f = std::fs::File::create(&p).unwrap();
    let block = vec![0u8; 4096];
    while f.write_all(&block).is_ok() {}
    let _ = f.sync_all();
    p
}

#[test]
fn a_full_disk_under_tree_commands_is_an_error_naming_the_file_and_leaves_no_partial_output() {
    if !is_root() {
        // Mounting a small file system needs root (CI runs as root, where this test is mandatory).
        eprintln!("skipped: not root, cannot mount a small tmpfs");
        return;
    }
    let base = std::env::temp_dir().join(format!("tapas-tree-disk-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&base);
    let mnt = base.join("small");
    std::fs::create_dir_all(&mnt).unwrap();
    let mounted = Command::new("mount")
        .args(["-t", "tmpfs", "-o", "size=64m", "tmpfs", mnt.to_str().unwrap()])
        .status()
        .unwrap();
    assert!(mounted.success(), "mount of a 64 MB tmpfs failed");
    let tree = mnt.join("tree");
    let result = || {
        let commands = prepared_tree(&tree);
        for c in &commands {
            run(c);
        }
        let complete = outputs(&tree);
        for (k, c) in commands.iter().enumerate() {
            // The command's own outputs removed, the disk filled: nothing of them may appear.
            for p in complete.keys().filter(|p| written_by(k, p)) {
                std::fs::remove_file(p).unwrap();
            }
            let before = outputs(&tree);
            let filler = fill(&mnt);
            let o = Command::new(TAPAS).args(c).output().unwrap();
            let err = String::from_utf8_lossy(&o.stderr).into_owned();
            assert_eq!(o.status.code(), Some(1), "{c:?}: {err}");
            assert!(!err.contains("panicked"), "{c:?}: {err}");
            assert!(
                err.contains(tree.to_str().unwrap()) && err.contains("No space left on device"),
                "{c:?}: {err}"
            );
            assert_eq!(outputs(&tree), before, "{c:?} left a partial output");
            let stray: Vec<_> = walk(&tree)
                .into_iter()
                .filter(|p| p.to_string_lossy().contains(".tmp"))
                .collect();
            assert!(stray.is_empty(), "{c:?} left temporary files {stray:?}");
            println!("{}: {}", c[0], err.lines().last().unwrap_or(""));
            // Space is back: the rerun makes the complete outputs.
            std::fs::remove_file(filler).unwrap();
            run(c);
        }
        assert_eq!(outputs(&tree), complete);
    };
    let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(result));
    let _ = Command::new("umount").arg(&mnt).status();
    if let Err(e) = r {
        std::panic::resume_unwind(e);
    }
    let _ = std::fs::remove_dir_all(&base);
}

/// Every file under `dir`.
fn walk(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            out.extend(walk(&p));
        } else {
            out.push(p);
        }
    }
    out
}

/// Holds `path` locked as a writer does (flock through `File::try_lock`), until dropped.
fn hold(path: &Path, exclusive: bool) -> std::fs::File {
    let f = std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(path)
        .unwrap();
    if exclusive {
        f.try_lock().unwrap();
    } else {
        f.try_lock_shared().unwrap();
    }
    f
}

#[test]
fn tree_commands_refuse_what_another_process_writes_and_say_what_and_who() {
    let tree = std::env::temp_dir().join(format!("tapas-tree-locks-{}", std::process::id()));
    let commands = prepared_tree(&tree);
    let refused = |c: &[String], what: &Path| {
        let o = Command::new(TAPAS).args(c).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr).into_owned();
        assert_eq!(o.status.code(), Some(1), "{c:?}: {err}");
        assert!(
            err.contains(&format!("{}: in use by", what.display())),
            "{c:?}: {err}"
        );
        assert_eq!(err.matches("in use by").count(), 1, "{err}");
    };
    let runs: Vec<PathBuf> = walk(&tree)
        .into_iter()
        .filter(|p| p.ends_with("taps.parquet"))
        .map(|p| p.parent().unwrap().to_path_buf())
        .collect();
    // A run being simulated or resumed: no tree-level command reads it.
    let writer = hold(&runs[1].join(".lock"), true);
    refused(&commands[0], &runs[1]);
    drop(writer);
    run(&commands[0]);
    run(&commands[1]);
    // A layer's tables being rewritten: plot and report wait for them, another layer's ensemble does not.
    let table = tree.join("ensemble_D3_T8_M2.parquet");
    let writer = hold(&tree.join(".ensemble_D3_T8_M2.parquet.lock"), true);
    refused(&commands[2], &table);
    refused(&commands[3], &table);
    run(&commands[0]);
    drop(writer);
    // Tables being read: a second ensemble of that layer is refused; figures being written: report too.
    let reader = hold(&tree.join(".ensemble_D5_T3_M2.parquet.lock"), false);
    refused(&commands[0], &tree.join("ensemble_D5_T3_M2.parquet"));
    run(&commands[2]);
    drop(reader);
    let figures = tree.join("figures");
    let plotting = hold(&figures.join(".lock"), true);
    refused(&commands[3], &figures);
    drop(plotting);
    run(&commands[3]);
    let _ = std::fs::remove_dir_all(&tree);
}
