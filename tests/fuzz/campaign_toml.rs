//! campaign.toml: the parse check the fuzzers share, the fuzzer of random systems, realizations, seeds and
//! edited run templates, and the degenerate campaigns it once found.

use std::path::{Path, PathBuf};

use proptest::prelude::*;
use proptest::test_runner::TestCaseError;
use tapas::run::campaign::CampaignConfig;

use crate::parquet_reader::scratch;
use crate::run_toml::{known_gap, named_key, physical};
use crate::toml_edits::{apply, default_doc, edge_f64, edge_i64, edits};
use crate::{Tally, fuzz};

/// Parses `text` as campaign.toml and checks the outcome: every job of an accepted campaign is physical,
/// has N = ceil(h L) with int(N/L) = h, its seed, and its own directory.
pub fn check_campaign_toml(text: &str, tally: &Tally) -> Result<(), TestCaseError> {
    match CampaignConfig::from_toml(text, "fuzz/campaign.toml") {
        Err(e) => {
            let s = e.to_string();
            match named_key(&e) {
                Some(k) => tally.add(&format!("campaign.toml: invalid `{k}`")),
                None => tally.add("campaign.toml: TOML/serde error"),
            }
            prop_assert!(
                s.starts_with("fuzz/campaign.toml: ") || named_key(&e).is_some(),
                "error names neither the file nor a key: {s}"
            );
        }
        Ok(c) => {
            let jobs = c.jobs(Path::new("root"));
            prop_assert_eq!(jobs.len(), c.systems.len() * c.realizations as usize);
            let mut dirs: Vec<&PathBuf> = jobs.iter().map(|j| &j.dir).collect();
            dirs.sort();
            dirs.dedup();
            match known_campaign_gap(&c) {
                None => {
                    tally.add("campaign.toml: valid");
                    prop_assert_eq!(dirs.len(), jobs.len(), "two jobs share a directory");
                }
                Some(gap) => prop_assert!(false, "from_toml accepted a degenerate campaign: {gap}"),
            }
            for (k, j) in jobs.iter().enumerate() {
                let s = &c.systems[k / c.realizations as usize];
                let r = (k % c.realizations as usize) as u64;
                prop_assert!(j.config.validate().is_ok());
                prop_assert_eq!(j.config.seed, c.seed_base.wrapping_add(r));
                if let Some(gap) = known_gap(&j.config) {
                    prop_assert!(false, "a job of an accepted campaign is degenerate: {gap}");
                } else {
                    physical(&j.config).map_err(TestCaseError::fail)?;
                    prop_assert_eq!(j.config.n_grains, (f64::from(s.height) * s.width).ceil() as usize);
                    prop_assert_eq!(j.config.nominal_height(), s.height, "int(N/L) != h for {:?}", s);
                }
            }
        }
    }
    Ok(())
}

/// Campaign-level degeneracies `from_toml` must reject.
fn known_campaign_gap(c: &CampaignConfig) -> Option<&'static str> {
    let mut s: Vec<(u64, u32)> = c.systems.iter().map(|s| (s.width.to_bits(), s.height)).collect();
    s.sort();
    s.dedup();
    (s.len() < c.systems.len()).then_some("duplicate systems accepted")
}

/// A campaign.toml: systems (plausible sizes mixed with edge values), realizations (bounded: see
/// `campaign_realizations_are_bounded_before_jobs_are_built`), seed_base, and an edited [run] template.
fn campaign_doc() -> impl Strategy<Value = toml::Table> {
    let width = prop_oneof![
        3 => prop::sample::select(vec![10.3, 13.3, 27.3]),
        1 => edge_f64(),
        1 => 2.0..80.0f64,
    ];
    let height = prop_oneof![
        3 => prop::sample::select(vec![10i64, 20]),
        1 => edge_i64(),
    ];
    let system = (width, height).prop_map(|(w, h)| {
        let mut t = toml::Table::new();
        t.insert("width".into(), toml::Value::Float(w));
        t.insert("height".into(), toml::Value::Integer(h));
        toml::Value::Table(t)
    });
    let realizations = prop_oneof![
        4 => 0..6i64,
        1 => prop::sample::select(vec![-1i64, 1000, i64::from(u32::MAX) + 1, i64::MAX]),
    ];
    (
        prop::collection::vec(system, 0..4),
        realizations,
        edge_i64(),
        any::<bool>(),
        edits(),
    )
        .prop_map(|(systems, r, seed_base, with_seed, edits)| {
            let mut run = default_doc();
            apply(&mut run, &edits);
            let mut doc = toml::Table::new();
            doc.insert("systems".into(), toml::Value::Array(systems));
            doc.insert("realizations".into(), toml::Value::Integer(r));
            if with_seed {
                doc.insert("seed_base".into(), toml::Value::Integer(seed_base));
            }
            doc.insert("run".into(), toml::Value::Table(run));
            doc
        })
}

/// campaign.toml with random systems, realizations, seeds and an edited run template: Ok or an error
/// naming the file or the key; every job of an accepted campaign is physical and has its own directory.
#[test]
fn campaign_toml_mutations_validate_or_name_the_key() {
    let ran = fuzz("campaign-toml", 2048, campaign_doc(), |doc, tally| {
        let systems = doc["systems"].as_array().map_or(0, Vec::len);
        tally.add(&format!("input: {systems} system(s)"));
        tally.add(if doc.contains_key("seed_base") {
            "input: seed_base given"
        } else {
            "input: seed_base by default"
        });
        match toml::to_string(&doc) {
            Ok(text) => check_campaign_toml(&text, tally),
            Err(_) => {
                tally.add("campaign.toml: not serializable as TOML");
                Ok(())
            }
        }
    });
    ran.assert_per_call("campaign.toml: ", 1);
    ran.assert_each_ran(&[
        "input: 0 system(s)",
        "input: 1 system(s)",
        "input: 2 system(s)",
        "input: 3 system(s)",
        "input: seed_base given",
        "input: seed_base by default",
        "campaign.toml: invalid `",
        "campaign.toml: valid",
    ]);
}

#[test]
fn campaign_rejects_duplicate_systems() {
    let c =
        "realizations = 1\n[[systems]]\nwidth = 13.3\nheight = 10\n[[systems]]\nwidth = 13.3\nheight = 10\n";
    match CampaignConfig::from_toml(c, "campaign.toml") {
        Ok(c) => panic!(
            "accepted: jobs {:?}",
            c.jobs(Path::new("root"))
                .iter()
                .map(|j| &j.dir)
                .collect::<Vec<_>>()
        ),
        Err(e) => assert!(e.to_string().contains("systems"), "{e}"),
    }
}

#[test]
fn campaign_realizations_are_bounded_before_jobs_are_built() {
    let dir = scratch().join("huge-campaign");
    std::fs::create_dir_all(&dir).unwrap();
    let cfg = dir.join("campaign.toml");
    std::fs::write(
        &cfg,
        "realizations = 4294967295\n[[systems]]\nwidth = 13.3\nheight = 10\n",
    )
    .unwrap();
    // Run in a child under a 1 GB address-space limit: in this process the allocation would abort the
    // whole test binary.
    let script = format!(
        "ulimit -v 1000000; exec '{}' campaign --config '{}' --out '{}' --list > /dev/null",
        env!("CARGO_BIN_EXE_tapas"),
        cfg.display(),
        dir.join("out").display()
    );
    let o = std::process::Command::new("sh")
        .args(["-c", &script])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && o.status.code() == Some(1),
        "{:?}: {err}",
        o.status
    );
    assert!(
        err.contains("realizations") && !err.contains("memory allocation"),
        "{err}"
    );
}

#[test]
fn nominal_height_is_h_for_every_campaign_system() {
    let c = "realizations = 1\n[[systems]]\nwidth = 10.3\nheight = 30\n";
    let c = CampaignConfig::from_toml(c, "campaign.toml").unwrap();
    let job = &c.jobs(Path::new("root"))[0];
    assert_eq!(job.config.n_grains, 309);
    assert_eq!(job.config.nominal_height(), 30);
}
