//! Bounded fuzzing (proptest, fixed seed, failures kept in proptest-regressions/): the run.toml and
//! campaign.toml parsers and the Parquet table reader never panic on arbitrary or mutated input, their
//! errors name the source, what validation accepts is physically sound, and every kind of input and every
//! outcome branch is exercised.

mod campaign_toml;
mod parquet_reader;
mod run_toml;
mod toml_edits;

use std::cell::{Cell, RefCell};
use std::collections::BTreeMap;
use std::time::Instant;

use proptest::prelude::*;
use proptest::test_runner::{
    Config as ProptestConfig, FileFailurePersistence, RngSeed, TestCaseResult, TestRunner,
};
use tapas::run::config::RunConfig;

use campaign_toml::check_campaign_toml;
use run_toml::check_run_toml;

/// The seed of every property unless `PROPTEST_RNG_SEED` gives another.
const SEED: u64 = 0x7a9a5;

/// `cases` cases (unless `PROPTEST_CASES` says otherwise), a fixed seed (unless `PROPTEST_RNG_SEED` says
/// otherwise), shrinking bounded to 10 s; failures are persisted by [`fuzz`].
fn config(cases: u32) -> ProptestConfig {
    let d = ProptestConfig::default();
    ProptestConfig {
        cases: if std::env::var_os("PROPTEST_CASES").is_some() {
            d.cases
        } else {
            cases
        },
        rng_seed: match d.rng_seed {
            RngSeed::Random => RngSeed::Fixed(SEED),
            fixed => fixed,
        },
        max_shrink_time: 10_000,
        ..d
    }
}

/// Counts of the inputs and outcomes of one property, by label.
#[derive(Default)]
pub struct Tally(RefCell<BTreeMap<String, usize>>);

impl Tally {
    pub fn add(&self, what: &str) {
        *self.0.borrow_mut().entry(what.to_string()).or_default() += 1;
    }
}

/// What one property ran: its tally, and how many inputs it checked.
pub struct Ran {
    pub name: String,
    /// Inputs checked: the cases and, first, the failures persisted in proptest-regressions/.
    pub calls: usize,
    /// The run drew the default case count from the fixed seed ([`SEED`]), so it is reproducible and every
    /// branch below is known to be reached by it.
    pub reproducible: bool,
    pub counts: BTreeMap<String, usize>,
}

impl Ran {
    /// The summed count of the labels starting with `prefix`.
    pub fn count(&self, prefix: &str) -> usize {
        self.counts
            .iter()
            .filter(|(k, _)| k.starts_with(prefix))
            .map(|(_, n)| n)
            .sum()
    }

    /// `n` distinct labels start with `prefix` (every schema, every file drawn), on the reproducible run.
    pub fn assert_kinds(&self, prefix: &str, n: usize) {
        if !self.reproducible {
            return;
        }
        let kinds = self.counts.keys().filter(|k| k.starts_with(prefix)).count();
        assert_eq!(
            kinds, n,
            "{}: kinds of `{prefix}…`; tally {:?}",
            self.name, self.counts
        );
    }

    /// Every label prefix in `prefixes` was counted at least once: no kind of input and no branch went
    /// unexercised. Checked on the reproducible run only: fewer cases or another seed may miss rare ones.
    pub fn assert_each_ran(&self, prefixes: &[&str]) {
        if !self.reproducible {
            return;
        }
        let missing: Vec<&&str> = prefixes.iter().filter(|p| self.count(p) == 0).collect();
        assert!(
            missing.is_empty(),
            "{}: never ran {missing:?}; tally {:?}",
            self.name,
            self.counts
        );
    }

    /// The labels starting with `prefix` were counted `per_call` times per input (one outcome per check).
    pub fn assert_per_call(&self, prefix: &str, per_call: usize) {
        assert_eq!(
            self.count(prefix),
            per_call * self.calls,
            "{}: outcomes `{prefix}…` of {} inputs; tally {:?}",
            self.name,
            self.calls,
            self.counts
        );
    }
}

/// Runs `test` on `cases` values of `strategy` (see [`config`]), failures persisted in
/// `proptest-regressions/fuzz-<name>.txt`; prints the tally (visible with --nocapture) and returns it.
pub fn fuzz<S: Strategy>(
    name: &str,
    default_cases: u32,
    strategy: S,
    test: impl Fn(S::Value, &Tally) -> TestCaseResult,
) -> Ran
where
    S::Value: std::fmt::Debug,
{
    let file: &'static str = Box::leak(format!("proptest-regressions/fuzz-{name}.txt").into_boxed_str());
    let mut cfg = config(default_cases);
    cfg.failure_persistence = Some(Box::new(FileFailurePersistence::Direct(file)));
    let cases = cfg.cases as usize;
    let reproducible =
        cases == default_cases as usize && matches!(cfg.rng_seed, RngSeed::Fixed(s) if s == SEED);
    let tally = Tally::default();
    let calls = Cell::new(0usize);
    let t0 = Instant::now();
    let result = TestRunner::new(cfg).run(&strategy, |v| {
        calls.set(calls.get() + 1);
        test(v, &tally)
    });
    println!("{name}: {cases} cases in {:.2} s", t0.elapsed().as_secs_f64());
    let counts = tally.0.into_inner();
    for (what, n) in &counts {
        println!("  {n:>6}  {what}");
    }
    if let Err(e) = result {
        panic!("{name}: {e}");
    }
    let calls = calls.get();
    assert!(calls >= cases, "{name}: {calls} inputs checked of {cases} cases");
    Ran {
        name: name.to_string(),
        calls,
        reproducible,
        counts,
    }
}

/// Arbitrary text, TOML-looking text, and the valid default with characters edited: both parsers return
/// Ok or an error naming the source, and what validates is physical.
#[test]
fn config_parsers_survive_arbitrary_text() {
    let text = prop_oneof![
        ".{0,200}".prop_map(|s| ("input: arbitrary", s)),
        "([a-z_.]{1,12} ?= ?([0-9eE.+-]{1,10}|nan|inf|-inf|true|\"[a-z0-9]{0,6}\"|\\[[0-9., ]{0,20}\\])\n\
         |\\[{1,2}[a-z_]{1,8}\\]{1,2}\n){0,12}"
            .prop_map(|s| ("input: TOML-looking", s)),
        (any::<usize>(), ".{0,4}", 0..8usize).prop_map(|(at, ins, del)| {
            let mut s: Vec<char> = RunConfig::default().to_toml().chars().collect();
            let at = at % s.len();
            let end = (at + del).min(s.len());
            s.splice(at..end, ins.chars());
            ("input: edited default", s.into_iter().collect::<String>())
        }),
    ];
    let ran = fuzz("text", 2048, text, |(kind, text), tally| {
        tally.add(kind);
        check_run_toml(&text, tally)?;
        check_campaign_toml(&text, tally)?;
        let campaign = format!("realizations = 2\n[[systems]]\nwidth = 13.3\nheight = 10\n[run]\n{text}");
        check_campaign_toml(&campaign, tally)
    });
    ran.assert_per_call("input: ", 1);
    // One outcome per parse: the text as run.toml, as campaign.toml, and under a campaign's [run].
    ran.assert_per_call("run.toml: ", 1);
    ran.assert_per_call("campaign.toml: ", 2);
    ran.assert_each_ran(&[
        "input: arbitrary",
        "input: TOML-looking",
        "input: edited default",
        "run.toml: TOML/serde error",
        "run.toml: invalid `",
        "run.toml: valid, physical",
        "campaign.toml: TOML/serde error",
        "campaign.toml: valid",
    ]);
}
