//! A coarser step for the end of a settle (opt-in `StaticCriterion::settle_dt`): a change of step keeps
//! velocity Verlet exact where it is exact, is refused where it would be unsafe, and a settle with it ends
//! static by the reference test at the reference step, bit-identically for one and two threads.

mod common;

use common::{omega, params, settled, state_bits, v3};
use tapas::run::simulate::run_cycle;
use tapas::sim::pack::{StaticCriterion, settle};
use tapas::sim::{Engine, Model};

fn coarse_criterion() -> StaticCriterion {
    StaticCriterion {
        settle_dt: 3.5e-4,
        settle_dt_below: 1e-3,
        ..StaticCriterion::default()
    }
}

/// A settled pack of 150 grains (L = 8.3) right after one Γ = 6 cycle.
fn after_cycle() -> Engine {
    let mut e = settled(params(Model::Quasi2d, 8.3), 150, 5, 1_500_000);
    let w = omega();
    run_cycle(&mut e, 6.0 / (w * w), w).unwrap();
    e
}

#[test]
fn a_change_of_step_keeps_free_fall_exact() {
    // Velocity Verlet is exact under a constant force whatever the step, so a grain falling freely
    // through steps of three sizes is on the parabola of the total time: z = z0 − g t²/2, v = −g t.
    let mut e = Engine::new(params(Model::Quasi2d, 8.3), &[v3(4.0, 0.55, 10.0)], 1).unwrap();
    e.run(1000).unwrap();
    e.set_dt(3e-4).unwrap();
    e.run(1000).unwrap();
    e.set_dt(1e-4).unwrap();
    e.run(500).unwrap();
    let t = 1000.0 * 1e-4 + 1000.0 * 3e-4 + 500.0 * 1e-4;
    let k = &e.kinematics()[0];
    assert!((e.time() - t).abs() < 1e-12, "time {} vs {t}", e.time());
    assert!((k.x.z - (10.0 - 0.5 * t * t)).abs() < 1e-12, "z = {}", k.x.z);
    assert!((k.v.z + t).abs() < 1e-12, "v_z = {}", k.v.z);
    assert_eq!(e.params().dt, 1e-4);
    assert_eq!(e.step_index(), 2500);
}

#[test]
fn a_change_of_step_is_refused_during_a_tap_and_beyond_the_collision_limit() {
    let mut e = settled(params(Model::Quasi2d, 8.3), 60, 2, 1_500_000);
    // 1e-3 would resolve a grain–grain collision (t_c = 7.1e-3) in 7 steps.
    let msg = e.set_dt(1e-3).unwrap_err().to_string();
    assert!(msg.contains("`dt` = 0.001") && msg.contains("t_c/20"), "{msg}");
    let w = omega();
    e.start_tap(2.0 / (w * w), w);
    e.run(10).unwrap();
    let msg = e.set_dt(2e-4).unwrap_err().to_string();
    assert!(msg.contains("cell at rest"), "{msg}");
    assert_eq!(e.params().dt, 1e-4);
}

#[test]
fn a_coarse_settle_ends_static_at_the_reference_step_in_fewer_steps() {
    let start = after_cycle();
    let p = start.params().clone();
    let snap = start.snapshot();
    let mut reference = Engine::from_snapshot(p.clone(), &snap, 1).unwrap();
    let r = settle(&mut reference, &StaticCriterion::default(), 2_000_000, |_| {}).unwrap();
    let mut e = Engine::from_snapshot(p, &snap, 1).unwrap();
    let mut coarse_checks = 0;
    let out = settle(&mut e, &coarse_criterion(), 2_000_000, |e| {
        coarse_checks += usize::from(e.params().dt == 3.5e-4);
    })
    .unwrap();
    eprintln!(
        "reference {} steps ({:.3} time units); coarse {} steps ({:.3}), {coarse_checks} checks at the coarse step",
        r.steps,
        reference.time() - start.time(),
        out.steps,
        e.time() - start.time()
    );
    assert!(r.reached && out.reached && out.rotation_settled);
    assert!(coarse_checks > 10, "{coarse_checks} checks at the coarse step");
    // The stored state: back at the run's step and static by the reference test there.
    assert_eq!(e.params().dt, 1e-4);
    assert!(StaticCriterion::default().holds_total(&e));
    assert!(
        out.steps < r.steps,
        "{} steps vs {} for the reference",
        out.steps,
        r.steps
    );
    // The same tap settles to nearly the same bed.
    let dz = (e.center_of_mass_z() - reference.center_of_mass_z()).abs();
    assert!(dz < 0.02, "centre of mass differs by {dz}");
}

#[test]
fn a_coarse_settle_is_bit_identical_for_one_and_two_threads() {
    let start = after_cycle();
    let snap = start.snapshot();
    let run = |threads| {
        let mut e = Engine::from_snapshot(start.params().clone(), &snap, threads).unwrap();
        let out = settle(&mut e, &coarse_criterion(), 2_000_000, |_| {}).unwrap();
        (out.steps, e.time().to_bits(), state_bits(&e))
    };
    let (one, two) = (run(1), run(2));
    assert_eq!((one.0, one.1), (two.0, two.1));
    assert!(one.2 == two.2, "states differ between 1 and 2 threads");
}

fn paper_campaign() -> tapas::run::campaign::CampaignConfig {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/pipelines/paper.toml");
    let text = std::fs::read_to_string(path).unwrap();
    tapas::run::campaign::CampaignConfig::from_toml(&text, path).unwrap()
}

#[test]
fn the_paper_campaign_settles_with_the_quick_settle() {
    // `tapas bench-lammps` and `tapas levers` time `SettlePreset::quick()` as the campaign's settle, so
    // the two must not drift apart.
    let c = paper_campaign();
    let quick = tapas::run::preset::SettlePreset::quick();
    assert!(quick.is_used_by(&c.run));
    assert!(c.run.model.ballistic && c.run.model.ballistic_grains);
    // Its coarse step starts on a landed bed, and the criterion is the translational one at 1e-5.
    let p = quick.criterion;
    assert_eq!((p.settle_dt, p.settle_dt_below), (3.5e-4, 1e-2));
    assert_eq!((p.include_rotation, p.ke_threshold), (false, 1e-5));
}

#[test]
fn the_paper_settle_chain_levers_run_the_paper_campaigns_model_and_criterion() {
    // The chains that measure the campaign's settle as a whole must be that settle, with and without
    // predicted velocities at 2e-4 on top (the width is the levers system's).
    let c = paper_campaign();
    let chains = tapas::perf::levers::default_chains();
    let find = |name: &str| chains.iter().find(|v| v.name == name).unwrap().clone();
    let unit_width = |p: &tapas::sim::Params| tapas::sim::Params {
        width: 1.0,
        ..p.clone()
    };
    let campaign = unit_width(&c.run.model);
    let settle = find("paper.toml settle");
    assert_eq!(unit_width(&settle.params), campaign);
    assert_eq!(settle.criterion, c.run.static_criterion);
    let predicted = find("paper.toml settle with predicted velocity at dt 2e-4");
    let expected = tapas::sim::Params {
        dt: 2e-4,
        predicted_velocity: true,
        ..campaign
    };
    assert_eq!(unit_width(&predicted.params), expected);
    assert_eq!(predicted.criterion, c.run.static_criterion);
    // The whole tap at the coarse step of the settle.
    let coarse = find("paper.toml settle with predicted velocity at dt 3.5e-4");
    let expected = tapas::sim::Params {
        dt: 3.5e-4,
        predicted_velocity: true,
        ..campaign.clone()
    };
    assert_eq!(unit_width(&coarse.params), expected);
    assert_eq!(coarse.criterion, c.run.static_criterion);

    // Its parts, each left out in turn: every other setting stays the campaign's.
    let reference = StaticCriterion::default();
    let no_coarse = find("paper.toml settle without the coarse step");
    assert_eq!(unit_width(&no_coarse.params), campaign);
    assert_eq!(
        StaticCriterion {
            settle_dt: p_dt(&c.run.static_criterion).0,
            settle_dt_below: p_dt(&c.run.static_criterion).1,
            ..no_coarse.criterion
        },
        c.run.static_criterion
    );
    assert_eq!(p_dt(&no_coarse.criterion), p_dt(&reference));
    let criterion = find("paper.toml settle with the reference criterion");
    assert_eq!(unit_width(&criterion.params), campaign);
    assert_eq!(
        criterion.criterion,
        StaticCriterion {
            settle_dt: c.run.static_criterion.settle_dt,
            settle_dt_below: c.run.static_criterion.settle_dt_below,
            ..reference
        }
    );
    let stepped = find("paper.toml settle without ballistic flight");
    assert_eq!(
        unit_width(&stepped.params),
        unit_width(&tapas::sim::Params::default())
    );
    assert_eq!(
        unit_width(&tapas::run::preset::SettlePreset::quick().model(stepped.params.clone())),
        campaign
    );
    assert_eq!(stepped.criterion, c.run.static_criterion);
}

/// A criterion's coarse settle step and the energy below which it starts.
fn p_dt(c: &StaticCriterion) -> (f64, f64) {
    (c.settle_dt, c.settle_dt_below)
}
