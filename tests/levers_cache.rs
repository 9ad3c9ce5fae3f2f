//! The chain cache of `tapas levers`: a reuse gives a chain's samples bit for bit, and a file that an
//! engine change, other settings or damage made stale is recomputed, never trusted.

use std::path::{Path, PathBuf};

use tapas::analysis::layer::LayerParams;
use tapas::perf::levers::{
    LeversParams, Measured, Sample, SettleVariant, default_chains, default_settles, measure,
};

fn params(dir: &Path) -> LeversParams {
    LeversParams {
        width: 13.3,
        height: 8,
        gammas: vec![16.0],
        taps_per_gamma: 2,
        warmup: 0,
        seeds: vec![3],
        layer: LayerParams {
            depth: 3.0,
            thickness: 2.0,
            ..Default::default()
        },
        // The campaign's settle as the reference: the cheapest that reaches rest.
        settles: vec![SettleVariant {
            name: "paper".into(),
            criterion: tapas::run::preset::SettlePreset::quick().criterion,
            ballistic: true,
            ballistic_grains: true,
        }],
        chains: default_chains()
            .into_iter()
            .filter(|v| v.name == "paper.toml settle")
            .collect(),
        max_settle_steps: 3_000_000,
        cache: Some(dir.to_path_buf()),
    }
}

fn sample_bits(s: &Sample) -> [u64; 6] {
    let o = &s.obs;
    let n_a = o.n_a as u64;
    [
        o.phi.to_bits(),
        o.trace.to_bits(),
        o.zcm.to_bits(),
        n_a,
        s.settle_steps,
        s.cpu.to_bits(),
    ]
}

/// Every reference sample's observables, steps and CPU seconds as bits.
fn bits(m: &Measured) -> Vec<[u64; 6]> {
    m.runs[0].paired[0].iter().map(|t| sample_bits(&t[0])).collect()
}

/// The same for the chain lever.
fn chain_bits(m: &Measured) -> Vec<[u64; 6]> {
    m.runs[0].chains[0][0].iter().map(sample_bits).collect()
}

/// The cache file of `dir` whose name starts with `prefix`.
fn cache_file(dir: &Path, prefix: &str) -> PathBuf {
    let files: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|f| f.file_name().unwrap().to_str().unwrap().starts_with(prefix))
        .collect();
    assert_eq!(files.len(), 1, "{files:?}");
    files[0].clone()
}

#[test]
fn a_cached_chain_is_reused_exactly_and_a_stale_one_is_recomputed() {
    let dir = std::env::temp_dir().join(format!("tapas-levers-cache-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let p = params(&dir);
    let log = |_: &str| {};

    let first = measure(&p, 1, log).unwrap();
    assert!(!first.runs[0].reference_cached);
    assert_eq!(first.runs[0].chains_cached, [false]);
    let file = cache_file(&dir, "reference_");
    assert!(file.file_name().unwrap().to_str().unwrap().contains("seed3"));
    let kept = std::fs::read(&file).unwrap();
    let chain_file = cache_file(&dir, "paper.toml_settle_");

    // Reused: the same samples to the bit, CPU seconds included (they are the first run's).
    let again = measure(&p, 1, log).unwrap();
    assert!(again.runs[0].reference_cached);
    assert_eq!(again.runs[0].chains_cached, [true]);
    assert_eq!(bits(&again), bits(&first));
    assert_eq!(chain_bits(&again), chain_bits(&first));
    assert_eq!(bits(&first).len(), 2);
    assert_ne!(chain_bits(&first), bits(&first), "two different chains");

    // A first tap that no longer matches (as after a change of the engine's arithmetic): recomputed, and
    // the file rewritten with the true fingerprint.
    let mut c: serde_json::Value = serde_json::from_slice(&kept).unwrap();
    let fp = c["first_tap"].as_u64().unwrap();
    c["first_tap"] = serde_json::json!(fp ^ 1);
    std::fs::write(&file, serde_json::to_vec(&c).unwrap()).unwrap();
    let stale = measure(&p, 1, log).unwrap();
    assert!(!stale.runs[0].reference_cached);
    assert_eq!(stale.runs[0].chains_cached, [true], "its own file is untouched");
    let obs = |m: &Measured| bits(m).iter().map(|b| b[..5].to_vec()).collect::<Vec<_>>();
    assert_eq!(obs(&stale), obs(&first), "the chain is deterministic");
    let rewritten: serde_json::Value = serde_json::from_slice(&std::fs::read(&file).unwrap()).unwrap();
    assert_eq!(rewritten["first_tap"].as_u64(), Some(fp));

    // Other settings under the same file name (the step cap is not in the name): recomputed.
    let other = LeversParams {
        max_settle_steps: 2_999_999,
        ..params(&dir)
    };
    assert!(!measure(&other, 1, log).unwrap().runs[0].reference_cached);

    // A damaged file: recomputed, not an error.
    std::fs::write(&file, b"{\"key\": 1").unwrap();
    std::fs::write(&chain_file, b"").unwrap();
    let damaged = measure(&p, 1, log).unwrap();
    assert!(!damaged.runs[0].reference_cached);
    assert_eq!(damaged.runs[0].chains_cached, [false]);
    assert_eq!(obs(&damaged), obs(&first));
    let chain_obs = |m: &Measured| chain_bits(m).iter().map(|b| b[..5].to_vec()).collect::<Vec<_>>();
    assert_eq!(chain_obs(&damaged), chain_obs(&first));
    let restored = measure(&p, 1, log).unwrap();
    assert!(restored.runs[0].reference_cached);
    assert_eq!(restored.runs[0].chains_cached, [true]);

    // With a settle lever beside the reference the paired run is needed: the cache is not used.
    let mut paired = params(&dir);
    paired.settles.push(default_settles().remove(1));
    paired.chains.clear();
    assert!(!measure(&paired, 1, log).unwrap().runs[0].reference_cached);
    std::fs::remove_dir_all(&dir).unwrap();
}
