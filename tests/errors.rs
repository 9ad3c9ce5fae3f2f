//! Every engine error names what is wrong: the parameter, the grains, the step and the time.

mod common;

use common::{params, v3};
use tapas::sim::{Engine, Model, Params};

fn err(p: Params, pos: &[nalgebra::Vector3<f64>]) -> String {
    match Engine::new(p, pos, 1) {
        Ok(_) => panic!("expected an error"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn invalid_parameters_are_named() {
    let ok = params(Model::Quasi2d, 27.3);
    let one = [v3(3.0, 0.55, 3.0)];
    assert_eq!(
        err(ok.clone(), &[]),
        "parameter `n_grains` = 0 is invalid: allowed >= 1 grain"
    );
    assert_eq!(
        err(
            Params {
                width: 1.5,
                ..ok.clone()
            },
            &one
        ),
        "parameter `width` = 1.5 is invalid: allowed >= 2 d (L >= 2)"
    );
    assert_eq!(
        err(
            Params {
                kn: 0.0,
                ..ok.clone()
            },
            &one
        ),
        "parameter `kn` = 0 is invalid: allowed a finite number > 0"
    );
    assert_eq!(
        err(
            Params {
                kn: -5.0,
                ..ok.clone()
            },
            &one
        ),
        "parameter `kn` = -5 is invalid: allowed a finite number > 0"
    );
    assert_eq!(
        err(
            Params {
                mu: -0.1,
                ..ok.clone()
            },
            &one
        ),
        "parameter `mu` = -0.1 is invalid: allowed a finite number >= 0"
    );
    let msg = err(
        Params {
            dt: 5e-4,
            ..ok.clone()
        },
        &one,
    );
    assert!(
        msg.starts_with("parameter `dt` = 0.0005 is invalid: allowed <= t_c/20 = 3.5629e-4"),
        "{msg}"
    );
    assert!(
        Engine::new(ok, &one, 0)
            .err()
            .unwrap()
            .to_string()
            .contains("`threads` = 0")
    );
}

#[test]
fn overlapping_initial_positions_name_the_grains() {
    let p = params(Model::Quasi2d, 27.3);
    let pos = [v3(3.0, 0.55, 3.0), v3(5.0, 0.55, 3.0), v3(5.5, 0.55, 3.2)];
    let msg = err(p.clone(), &pos);
    assert!(
        msg.starts_with("initial configuration: grains 1 and 2 overlap by 4.6148e-1 d"),
        "{msg}"
    );
    let msg = err(p.clone(), &[v3(3.0, 0.55, 3.0), v3(0.3, 0.55, 5.0)]);
    assert!(
        msg.contains("grain 1 at (0.3000, 0.5500, 5.0000) overlaps the left wall by 2.0000e-1 d"),
        "{msg}"
    );
    let msg = err(p, &[v3(3.0, 0.55, f64::NAN)]);
    assert!(msg.contains("grain 0 has a non-finite position"), "{msg}");
}

#[test]
fn non_finite_state_stops_the_run_naming_grain_step_and_time() {
    let p = params(Model::Quasi2d, 27.3);
    let mut e = Engine::new(p, &[v3(3.0, 0.55, 3.0), v3(6.0, 0.55, 3.0)], 1).unwrap();
    e.run(10).unwrap();
    e.set_velocity(1, v3(f64::NAN, 0.0, 0.0));
    let msg = e.step().unwrap_err().to_string();
    assert_eq!(
        msg,
        "unstable integration at step 11 (t = 0.001100): non-finite state of grain(s) [1]"
    );
}

#[test]
fn excessive_overlap_stops_the_run_naming_the_grains() {
    // Head-on at relative speed 200: peak overlap u sqrt(m_eff/k_n) ≈ 0.45 d > 0.1 d.
    let p = Params {
        gravity: 0.0,
        ..params(Model::Quasi2d, 27.3)
    };
    let mut e = Engine::new(
        p,
        &[v3(5.0, 0.55, 10.0), v3(6.1, 0.55, 10.0), v3(9.0, 0.55, 10.0)],
        1,
    )
    .unwrap();
    e.set_velocity(0, v3(100.0, 0.0, 0.0));
    e.set_velocity(1, v3(-100.0, 0.0, 0.0));
    let msg = e.run(1000).unwrap_err().to_string();
    assert!(msg.starts_with("unstable integration at step "), "{msg}");
    assert!(msg.contains("grains 0 and 1 overlap by 1."), "{msg}");
    assert!(msg.ends_with("(limit 0.1 d)"), "{msg}");
}
