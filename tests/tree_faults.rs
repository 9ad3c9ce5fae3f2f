//! The tree-level commands (`ensemble`, `plot`, `report`) killed with SIGKILL at 20 moments on the
//! committed sample: every output is afterwards either as it was before the kill or complete (the bytes
//! of an uninterrupted run), never partial; a rerun then completes it.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

mod common;

use common::copy_tree;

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
            if p.is_file() && !name.contains(".tmp") && name != ".lock" {
                out.insert(p.clone(), std::fs::read(&p).unwrap());
            }
        }
    }
    out
}

#[test]
fn killed_tree_commands_leave_each_output_as_it_was_or_complete() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/sample/tree");
    let tree = std::env::temp_dir().join(format!("tapas-tree-faults-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tree);
    copy_tree(&src, &tree);
    let t = tree.to_str().unwrap().to_string();
    let figs = tree.join("figures");
    let f = figs.to_str().unwrap().to_string();
    tapas(&["surface", &t]);
    tapas(&["stress", &t]);
    for (d, th) in [("5", "3"), ("3", "8")] {
        tapas(&["layer", &t, "--depth", d, "--thickness", th]);
        let name = format!("D{d}_T{th}_M2");
        tapas(&["voronoi", &t, "--layer", &name]);
        tapas(&["observables", &t, "--layer", &name]);
    }
    let commands: Vec<Vec<String>> = [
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
    .collect();
    // The complete outputs, and how long each command takes.
    let mut took = Vec::new();
    for c in &commands {
        let t0 = Instant::now();
        tapas(&c.iter().map(String::as_str).collect::<Vec<_>>());
        took.push(t0.elapsed());
    }
    let complete = outputs(&tree);
    assert!(complete.len() > 20, "{} outputs", complete.len());
    // Which outputs each command writes, by name.
    let mine = |k: usize, p: &Path| {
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
    };
    // Each kill starts from the complete tree; every other time the command's own outputs are removed
    // first, so "as before" is sometimes "absent". Moments spread over the command's duration, in a fixed
    // sequence so that a failure is repeatable.
    let mut killed = 0;
    for i in 0..20u32 {
        let k = (i as usize) % commands.len();
        for (p, bytes) in &complete {
            std::fs::write(p, bytes).unwrap();
            if i % 2 == 0 && mine(k, p) {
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
        tapas(&c.iter().map(String::as_str).collect::<Vec<_>>());
    }
    assert_eq!(outputs(&tree), complete);
    let _ = std::fs::remove_dir_all(&tree);
}
