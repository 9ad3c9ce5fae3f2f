//! run.toml: what a validated configuration must satisfy, the parse check the fuzzers share, the fuzzer of
//! structured edits of the default, and the degenerate configurations it once found.

use std::path::Path;

use proptest::prelude::*;
use proptest::test_runner::TestCaseError;
use tapas::run::campaign::CampaignConfig;
use tapas::run::config::RunConfig;

use crate::toml_edits::{apply, default_doc, edits, run_keys};
use crate::{Tally, fuzz};

// ---------------------------------------------------------------------------------------------------------
// What a validated configuration must satisfy

/// Degenerate configurations `validate()` must reject (each once a bug, each with a test below): the
/// fuzzers fail when a validated configuration falls into one.
pub fn known_gap(c: &RunConfig) -> Option<&'static str> {
    let t = &c.tap;
    let w = t.omega();
    let cycle = (2.0 * std::f64::consts::PI / (w * c.model.dt)).round();
    let tc0 = std::f64::consts::PI * (0.5 / c.model.kn).sqrt();
    let s = &c.static_criterion;
    if c.n_grains > u32::MAX as usize {
        Some("n_grains above the UInt32 grain ids")
    } else if 1 + t.gammas.len() as u64 * u64::from(t.taps_per_gamma) > u64::from(u32::MAX) {
        Some("total_taps overflows u32")
    } else if !(w.is_finite() && w > 0.0)
        || t.gammas
            .iter()
            .any(|&g| !(t.amplitude(g).is_finite() && t.amplitude(g) > 0.0))
        || !(1.0..=9.0e15).contains(&cycle)
    {
        Some("tap frequency and d_phys not bounded: ω, A or the cycle's steps degenerate")
    } else if c.model.dt > tc0 / 20.0 * (1.0 + 1e-12) {
        Some("dt unchecked when the contact is overdamped")
    } else if [s.damping_below, s.wake_force, s.settle_dt_below]
        .iter()
        .any(|&v| !(v.is_finite() && v >= 0.0))
    {
        Some("an opt-in acceleration's companion unchecked while the acceleration is off")
    } else {
        None
    }
}

/// Every number the physics needs is finite and in range, the derived ramp quantities too, the counts do
/// not overflow, and the configuration survives its own round trip through run.toml.
pub fn physical(c: &RunConfig) -> Result<(), String> {
    let check = |ok: bool, what: &str| if ok { Ok(()) } else { Err(format!("{what}: {c:?}")) };
    let pos = |v: f64| v.is_finite() && v > 0.0;
    let nonneg = |v: f64| v.is_finite() && v >= 0.0;
    let m = &c.model;
    check(c.n_grains > 0 && c.threads > 0, "n_grains, threads > 0")?;
    check(
        c.n_grains <= u32::MAX as usize,
        "n_grains fits the UInt32 grain ids",
    )?;
    check(pos(m.width) && m.width >= 2.0, "width finite >= 2")?;
    for (name, v) in [
        ("dt", m.dt),
        ("kn", m.kn),
        ("thickness", m.thickness),
        ("skin", m.skin),
        ("max_overlap", m.max_overlap),
    ] {
        check(pos(v), &format!("model.{name} finite > 0"))?;
    }
    for (name, v) in [
        ("kt", m.kt),
        ("gamma_n", m.gamma_n),
        ("gamma_t", m.gamma_t),
        ("mu", m.mu),
    ] {
        check(nonneg(v), &format!("model.{name} finite >= 0"))?;
    }
    check(m.gravity.is_finite(), "gravity finite")?;
    // Explicit integration: at least 20 steps per undamped grain–grain collision, π sqrt(m_eff/k_n).
    let tc0 = std::f64::consts::PI * (0.5 / m.kn).sqrt();
    check(m.dt <= tc0 / 20.0 * (1.0 + 1e-12), "dt <= t_c(undamped)/20")?;
    let t = &c.tap;
    check(
        !t.gammas.is_empty() && t.gammas.iter().all(|&g| pos(g)),
        "Γ finite > 0",
    )?;
    check(t.gammas.windows(2).all(|w| w[0] > w[1]), "Γ descending")?;
    check(t.taps_per_gamma > 0, "taps_per_gamma > 0")?;
    check(pos(t.omega()), "ω finite > 0")?;
    check(t.gammas.iter().all(|&g| pos(t.amplitude(g))), "A finite > 0")?;
    let cycle = (2.0 * std::f64::consts::PI / (t.omega() * m.dt)).round();
    check((1.0..=9.0e15).contains(&cycle), "a tap cycle has 1..2^53 steps")?;
    let total =
        std::panic::catch_unwind(|| c.total_taps()).map_err(|_| format!("total_taps() panicked: {c:?}"))?;
    check(
        u64::from(total) == 1 + t.gammas.len() as u64 * u64::from(t.taps_per_gamma),
        "total_taps exact",
    )?;
    let s = &c.static_criterion;
    check(pos(s.ke_threshold) && s.check_every > 0, "static criterion")?;
    check((0.0..=1.0).contains(&s.min_support), "min_support in [0, 1]")?;
    check(
        s.sleep_speed == 0.0
            || (pos(s.sleep_speed) && s.sleep_steps > 0 && pos(s.wake_force) && s.damping == 0.0),
        "sleeping: speed, steps and wake force set, no drag",
    )?;
    check(
        s.settle_dt == 0.0
            || (pos(s.settle_dt) && s.settle_dt <= tc0 / 20.0 * (1.0 + 1e-12) && pos(s.settle_dt_below)),
        "coarse settle step: resolves a collision in 20 steps, with its threshold",
    )?;
    check(
        s.force_tolerance == 0.0 || pos(s.force_tolerance),
        "force balance: off or a finite tolerance > 0",
    )?;
    let a = c.prepare.area_fraction;
    check(a > 0.0 && a <= 0.5, "area_fraction in (0, 0.5]")?;
    let text = c.to_toml();
    check(!text.is_empty(), "to_toml is not empty")?;
    match RunConfig::from_toml(&text, "round-trip") {
        Ok(back) => check(&back == c, "round trip through to_toml is exact"),
        Err(e) => Err(format!("round trip fails: {e}: {text}")),
    }
}

/// The key named by a validation error, without an index (`tap.gammas[1]` → `tap.gammas`).
pub fn named_key(e: &tapas::Error) -> Option<String> {
    match e {
        tapas::Error::Parameter { name, .. } => Some(name.split('[').next().unwrap_or(name).to_string()),
        _ => None,
    }
}

/// Parses `text` as run.toml all the ways the crate does, and checks the outcome.
pub fn check_run_toml(text: &str, tally: &Tally) -> Result<(), TestCaseError> {
    let full = RunConfig::from_toml(text, "fuzz/run.toml");
    let parsed: Result<RunConfig, _> = toml::from_str(text);
    match &parsed {
        Err(_) => {
            tally.add("run.toml: TOML/serde error");
            match &full {
                Ok(_) => prop_assert!(false, "from_toml accepted what serde rejects"),
                Err(e) => prop_assert!(e.to_string().starts_with("fuzz/run.toml: "), "{e}"),
            }
        }
        Ok(cfg) => {
            let v = cfg.validate();
            prop_assert_eq!(v.is_ok(), full.is_ok(), "from_toml and validate disagree");
            match v {
                Ok(()) => match known_gap(cfg) {
                    None => {
                        tally.add("run.toml: valid, physical");
                        physical(cfg).map_err(TestCaseError::fail)?;
                    }
                    Some(gap) => prop_assert!(false, "validate() accepted a degenerate config: {gap}"),
                },
                Err(e) => {
                    let keys: Vec<String> = run_keys().iter().map(|(p, _)| p.join(".")).collect();
                    let key = named_key(&e);
                    tally.add(&format!("run.toml: invalid `{}`", key.as_deref().unwrap_or("?")));
                    prop_assert!(
                        key.as_ref().is_some_and(|k| keys.contains(k)),
                        "validation error names no key of run.toml: {e}"
                    );
                }
            }
        }
    }
    Ok(())
}

/// The valid default run.toml with keys of the real key set set to random values of random TOML types
/// (NaN, ±inf, huge, negative, wrong types), keys or whole tables removed, unknown keys added: Ok or an
/// error naming the file or the key; what validates is physical.
#[test]
fn run_toml_mutations_validate_or_name_the_key() {
    let ran = fuzz("run-toml", 8192, edits(), |edits, tally| {
        for e in &edits {
            tally.add(e.kind());
        }
        let mut doc = default_doc();
        apply(&mut doc, &edits);
        match toml::to_string(&doc) {
            Ok(text) => check_run_toml(&text, tally),
            Err(_) => {
                tally.add("run.toml: not serializable as TOML");
                Ok(())
            }
        }
    });
    ran.assert_per_call("run.toml: ", 1);
    ran.assert_each_ran(&[
        "edit: set a key to a value of its type",
        "edit: set a key to a value of any type",
        "edit: remove a key or table",
        "edit: add an unknown key",
        "run.toml: TOML/serde error",
        "run.toml: invalid `",
        "run.toml: valid, physical",
    ]);
}

// ---------------------------------------------------------------------------------------------------------
// Known gaps, each shown by its minimal input (skipped by the properties above through `known_gap`)

/// `text` under a minimal valid run.toml must be rejected, naming `key`.
fn assert_rejected(extra: &str, key: &str) {
    let text = format!("n_grains = 20\n{extra}");
    match RunConfig::from_toml(&text, "run.toml") {
        Ok(c) => panic!("accepted ({:?}): {text}", known_gap(&c)),
        Err(e) => assert!(e.to_string().contains(&format!("`{key}`")), "{e}"),
    }
}

#[test]
fn validation_bounds_the_ramp_so_total_taps_fits_u32() {
    assert_rejected(
        "[tap]\ngammas = [6.0]\ntaps_per_gamma = 4294967295\n",
        "tap.taps_per_gamma",
    );
    assert_rejected(
        "[tap]\ngammas = [6.0, 5.0]\ntaps_per_gamma = 2147483648\n",
        "tap.taps_per_gamma",
    );
}

#[test]
fn validation_bounds_the_tap_frequency_and_d_phys() {
    assert_rejected("[tap]\nfrequency_hz = 1e-300\n", "tap.frequency_hz");
    assert_rejected("[tap]\nd_phys = 1e-300\n", "tap.d_phys");
    assert_rejected("[tap]\nfrequency_hz = 1e9\n", "tap.frequency_hz");
}

#[test]
fn validation_checks_dt_when_the_contact_is_overdamped() {
    assert_rejected("[model]\ngamma_n = 1000.0\ndt = 0.01\n", "model.dt");
}

#[test]
fn validation_checks_the_companions_of_accelerations_that_are_off() {
    assert_rejected("[static]\nsettle_dt_below = nan\n", "static.settle_dt_below");
    assert_rejected("[static]\nwake_force = -1.0\n", "static.wake_force");
    assert_rejected("[static]\ndamping_below = inf\n", "static.damping_below");
}

#[test]
fn validation_bounds_n_grains_by_the_uint32_grain_ids() {
    match RunConfig::from_toml("n_grains = 5000000000\n", "run.toml") {
        Ok(_) => panic!("n_grains = 5e9 accepted"),
        Err(e) => assert!(e.to_string().contains("`n_grains`"), "{e}"),
    }
    let c = "realizations = 1\n[[systems]]\nwidth = 5e172\nheight = 10\n";
    match CampaignConfig::from_toml(c, "campaign.toml") {
        Ok(c) => panic!(
            "accepted, n_grains = {}",
            c.jobs(Path::new("."))[0].config.n_grains
        ),
        Err(e) => assert!(
            e.to_string().contains("n_grains") || e.to_string().contains("width"),
            "{e}"
        ),
    }
}
