//! The ensemble stage on synthetic campaign trees with known answers: realization means and standard
//! deviations over the last K_avg configurations, ensemble means and standard deviations over
//! realizations, √N_a scaling, ε from A, ω and h (Eq. 2) and measured (Eq. 1), and the guard rails.

use std::path::{Path, PathBuf};
use std::process::Command;

use tapas::ensemble::statistics::{EnsembleParams, ensemble};
use tapas::io::parquet::write_table;
use tapas::io::schema::{self, ColumnData, TapRow, batch_from, campaign_col};
use tapas::io::table::Table;
use tapas::run::config::RunConfig;

const TAPAS: &str = env!("CARGO_BIN_EXE_tapas");
const LAYER: &str = "D1_T2_M1";
const GAMMAS: [f64; 2] = [8.0, 4.0];
const TAPS_PER_GAMMA: u32 = 5;
const OMEGA: f64 = 2.0;

/// φ_conf of tap k of a run: a level per (h, Γ index), an offset per realization, a known pattern per tap.
fn phi(h: u32, r: u32, gi: u32, k: u32) -> f64 {
    0.80 + 0.002 * f64::from(h) - 0.01 * f64::from(gi) + 0.001 * f64::from(r) + 0.003 * f64::from(k % 3)
}
fn n_a(r: u32, k: u32) -> u32 {
    40 + r + (k % 2)
}
fn tr(h: u32, gi: u32, k: u32) -> f64 {
    -(f64::from(h) + f64::from(gi)) - 0.5 * f64::from(k % 4)
}
fn zcm_rest(k: u32) -> f64 {
    7.0 + 0.01 * f64::from(k % 5)
}
fn zcm_max(gi: u32, k: u32) -> f64 {
    30.0 - 10.0 * f64::from(gi) + 0.1 * f64::from(k)
}

struct Tap {
    tap: u32,
    gi: u32,
    tig: u32,
}

fn ramp() -> Vec<Tap> {
    let mut v = vec![Tap {
        tap: 0,
        gi: 0,
        tig: 0,
    }];
    for gi in 0..GAMMAS.len() as u32 {
        for tig in 0..TAPS_PER_GAMMA {
            v.push(Tap {
                tap: gi * TAPS_PER_GAMMA + tig + 1,
                gi,
                tig,
            });
        }
    }
    v
}

/// Writes run.toml, taps.parquet and the observables file of one synthetic run.
fn write_run(dir: &Path, width: f64, h: u32, r: u32, flagged_tap: Option<u32>) {
    std::fs::create_dir_all(dir).unwrap();
    let cfg = RunConfig {
        n_grains: (width * f64::from(h)).ceil() as usize,
        ..Default::default()
    };
    std::fs::write(dir.join("run.toml"), cfg.to_toml()).unwrap();
    let taps = ramp();
    let rows: Vec<TapRow> = taps
        .iter()
        .map(|t| {
            let prepared = t.tap == 0;
            let gamma = if prepared { 0.0 } else { GAMMAS[t.gi as usize] };
            TapRow {
                tap: t.tap,
                gamma_index: t.gi,
                tap_in_gamma: t.tig,
                gamma,
                amplitude: gamma / (OMEGA * OMEGA),
                omega: OMEGA,
                cycle_steps: if prepared { 0 } else { 30_000 },
                settle_steps: 1000,
                static_steps: 900,
                reached_static: flagged_tap != Some(t.tap),
                rotation_settled: true,
                ke_trans: 1e-7,
                ke_rot: 1e-7,
                zcm_rest: zcm_rest(t.tap),
                zcm_max: if prepared {
                    zcm_rest(0)
                } else {
                    zcm_max(t.gi, t.tap)
                },
                z_base_max: gamma / (OMEGA * OMEGA),
            }
        })
        .collect();
    write_table(
        &dir.join(schema::TAPS_FILE),
        schema::taps_schema(),
        &[],
        &[schema::taps_batch(&rows)],
    )
    .unwrap();
    let n = taps.len();
    let f = |g: &dyn Fn(&Tap) -> f64| ColumnData::F64(taps.iter().map(g).collect());
    let cols = vec![
        ColumnData::U32(taps.iter().map(|t| t.tap).collect()),
        ColumnData::U32(taps.iter().map(|t| n_a(r, t.tap)).collect()),
        f(&|t| phi(h, r, t.gi, t.tap)),
        f(&|t| phi(h, r, t.gi, t.tap) - 0.001),
        f(&|t| tr(h, t.gi, t.tap)),
        f(&|t| 0.5 * tr(h, t.gi, t.tap)),
        ColumnData::F64(vec![-0.1; n]),
        f(&|t| 0.5 * tr(h, t.gi, t.tap)),
        ColumnData::F64(vec![0.2; n]),
        ColumnData::F64(vec![0.2; n]),
        f(&|t| zcm_rest(t.tap)),
        ColumnData::F64(vec![0.3; n]),
        ColumnData::F64(vec![4.0; n]),
    ];
    let s = schema::observables_schema();
    let batch = batch_from(s.clone(), cols).unwrap();
    write_table(&dir.join(schema::observables_file(LAYER)), s, &[], &[batch]).unwrap();
}

fn tree(name: &str) -> PathBuf {
    let t = std::env::temp_dir().join(format!("tapas-ensemble-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&t);
    t
}

fn run_dir(t: &Path, width: f64, h: u32, r: u32) -> PathBuf {
    t.join(format!("L={width}"))
        .join(format!("h={h}"))
        .join(format!("realization={r}"))
}

fn standard_tree(name: &str) -> PathBuf {
    let t = tree(name);
    for h in [15, 18] {
        for r in 0..3 {
            write_run(&run_dir(&t, 10.5, h, r), 10.5, h, r, None);
        }
    }
    t
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}
fn sd(v: &[f64]) -> f64 {
    let m = mean(v);
    (v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (v.len() - 1) as f64).sqrt()
}

/// Taps of the averaging window: the last k of Γ index gi.
fn window(gi: u32, k: u32) -> Vec<u32> {
    (TAPS_PER_GAMMA - k..TAPS_PER_GAMMA)
        .map(|tig| gi * TAPS_PER_GAMMA + tig + 1)
        .collect()
}

#[test]
fn realization_and_ensemble_statistics_match_direct_computation() {
    let t = standard_tree("stats");
    let k = 3;
    let out = ensemble(
        &t,
        &EnsembleParams {
            layer: LAYER.into(),
            k_avg: k,
        },
    )
    .unwrap();
    assert!(out.warnings.is_empty(), "{:?}", out.warnings);
    assert_eq!(out.rows.len(), 4);
    for row in &out.rows {
        let h = row.height as u32;
        let gi = row.gamma_index;
        assert_eq!(row.gamma, GAMMAS[gi as usize]);
        assert_eq!(row.realizations, 3);
        assert_eq!(row.configs, 3 * k);
        assert_eq!(row.n_grains, (10.5 * row.height).ceil() as u32);
        let aw = row.amplitude * row.omega;
        assert!((row.eps_eq2 - (1.0 + aw * aw / (2.0 * row.height))).abs() < 1e-14);
        let (mut phis, mut dphis, mut scaled, mut eps, mut nas) = (vec![], vec![], vec![], vec![], vec![]);
        for r in 0..3 {
            let w = window(gi, k);
            let p: Vec<f64> = w.iter().map(|&tap| phi(h, r, gi, tap)).collect();
            let na = mean(&w.iter().map(|&tap| f64::from(n_a(r, tap))).collect::<Vec<_>>());
            phis.push(mean(&p));
            dphis.push(sd(&p));
            scaled.push(sd(&p) * na.sqrt());
            nas.push(na);
            eps.push(mean(
                &w.iter()
                    .map(|&tap| zcm_max(gi, tap) / zcm_rest(tap - 1))
                    .collect::<Vec<_>>(),
            ));
        }
        let close = |a: f64, b: f64, what: &str| assert!((a - b).abs() < 1e-12, "{what}: {a} vs {b}");
        close(row.phi.mean, mean(&phis), "φ");
        close(row.phi.err, sd(&phis), "φ err");
        close(row.dphi.mean, mean(&dphis), "Δφ");
        close(row.dphi.err, sd(&dphis), "Δφ err");
        close(row.dphi_sqrt_na.mean, mean(&scaled), "Δφ√N_a");
        close(row.n_a, mean(&nas), "N_a");
        close(row.eps_measured.mean, mean(&eps), "ε measured");
        let trs: Vec<f64> = window(gi, k).iter().map(|&tap| tr(h, gi, tap)).collect();
        // Tr Σ does not depend on the realization: error bar 0, fluctuation the window's sd.
        close(row.tr.mean, mean(&trs), "TrΣ");
        close(row.tr.err, 0.0, "TrΣ err");
        close(row.dtr.mean, sd(&trs), "ΔTrΣ");
    }
    // The realization table: one row per (system, realization, Γ), in key order.
    assert_eq!(out.realizations[0], ColumnData::F64(vec![10.5; 12]));
    let mut heights = vec![15.0; 6];
    heights.extend([18.0; 6]);
    assert_eq!(out.realizations[1], ColumnData::F64(heights));
    assert_eq!(
        out.realizations[2],
        ColumnData::U32(vec![0, 0, 1, 1, 2, 2, 0, 0, 1, 1, 2, 2])
    );
}

#[test]
fn guard_rails_warn_and_count() {
    let t = tree("guards");
    for h in [15, 18] {
        for r in 0..3 {
            // Realization 2 of h = 18 is missing; tap 9 (in Γ index 1's window) of h = 15, r = 1 is flagged.
            if h == 18 && r == 2 {
                continue;
            }
            let flagged = (h == 15 && r == 1).then_some(9);
            write_run(&run_dir(&t, 10.5, h, r), 10.5, h, r, flagged);
        }
    }
    let out = ensemble(
        &t,
        &EnsembleParams {
            layer: LAYER.into(),
            k_avg: 10,
        },
    )
    .unwrap();
    let all = out.warnings.join("\n");
    assert!(all.contains("h=18: realization(s) 2 missing"), "{all}");
    assert!(all.contains("only 5 configurations (K_avg = 10)"), "{all}");
    assert!(all.contains("h=15/realization=1 at Γ = 4: 1 of 5 taps"), "{all}");
    let flagged_total: u32 = {
        let s = schema::ensemble_schema();
        let k = s.index_of(campaign_col::FLAGGED).unwrap();
        match &out.ensemble[k] {
            ColumnData::U32(v) => v.iter().sum(),
            _ => unreachable!(),
        }
    };
    assert_eq!(flagged_total, 1);
    let h18: Vec<_> = out.rows.iter().filter(|r| r.height == 18.0).collect();
    assert!(h18.iter().all(|r| r.realizations == 2 && r.configs == 10));
}

#[test]
fn missing_inputs_and_bad_trees_are_errors_naming_the_file() {
    let t = standard_tree("missing");
    let victim = run_dir(&t, 10.5, 18, 1).join(schema::observables_file(LAYER));
    std::fs::remove_file(&victim).unwrap();
    let e = ensemble(
        &t,
        &EnsembleParams {
            layer: LAYER.into(),
            k_avg: 3,
        },
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains(victim.to_str().unwrap()) && e.contains("tapas observables"),
        "{e}"
    );

    let e = ensemble(
        &t,
        &EnsembleParams {
            layer: LAYER.into(),
            k_avg: 1,
        },
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("k-avg"), "{e}");

    // A run outside the hive layout.
    let flat = tree("flat");
    write_run(&flat.join("run"), 10.5, 15, 0, None);
    let e = ensemble(
        &flat,
        &EnsembleParams {
            layer: LAYER.into(),
            k_avg: 3,
        },
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("not in a campaign tree"), "{e}");
}

#[test]
fn the_command_writes_three_tables_and_prints_the_collapse() {
    let t = standard_tree("cmd");
    let o = Command::new(TAPAS)
        .args(["ensemble", t.to_str().unwrap(), "--layer", LAYER, "--k-avg", "3"])
        .output()
        .unwrap();
    let (stdout, stderr) = (
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr),
    );
    assert!(o.status.success(), "{stderr}");
    let ens = Table::read(&t.join(schema::ensemble_file(LAYER)), &schema::ensemble_schema()).unwrap();
    assert_eq!(ens.len(), 4);
    let rt = Table::read(
        &t.join(schema::realizations_file(LAYER)),
        &schema::realizations_schema(),
    )
    .unwrap();
    assert_eq!(rt.len(), 12);
    let ct = Table::read(&t.join(schema::collapse_file(LAYER)), &schema::collapse_schema()).unwrap();
    // One width with two heights whose ranges overlap on every axis: one row per observable (φ, Tr Σ)
    // and axis (Γ, ε of Eq. 2, ε measured), in that order. The ranges follow from the ramp Γ = 8, 4:
    // ε_eq2 = 1 + (Γ/ω)²/(2h) spans [1 + 4/30, 1 + 16/30] at h = 15 and [1 + 4/36, 1 + 16/36] at h = 18;
    // ε measured does not depend on h here (zcm_max and zcm_rest do not), so both curves share it.
    assert_eq!(ct.len(), 6);
    assert_eq!(ct.u32(campaign_col::CURVES).unwrap(), &[2; 6]);
    let eps_measured = |gi: u32| {
        mean(
            &window(gi, 3)
                .iter()
                .map(|&tap| zcm_max(gi, tap) / zcm_rest(tap - 1))
                .collect::<Vec<_>>(),
        )
    };
    let lo = [GAMMAS[1], 1.0 + 4.0 / 30.0, eps_measured(1)];
    let hi = [GAMMAS[0], 1.0 + 16.0 / 36.0, eps_measured(0)];
    let (x_lo, x_hi, spread) = (
        ct.f64(campaign_col::X_LO).unwrap(),
        ct.f64(campaign_col::X_HI).unwrap(),
        ct.f64(campaign_col::SPREAD).unwrap(),
    );
    for k in 0..6 {
        assert!((x_lo[k] - lo[k % 3]).abs() < 1e-12, "row {k}: x_lo {}", x_lo[k]);
        assert!((x_hi[k] - hi[k % 3]).abs() < 1e-12, "row {k}: x_hi {}", x_hi[k]);
    }
    // Where both curves share their abscissae (Γ, ε measured) the spread is the constant gap between the
    // heights: φ rises 0.002 per unit h, Tr Σ falls 1 per unit h, over h = 15 → 18.
    for (k, gap) in [(0, 0.006), (2, 0.006), (3, 3.0), (5, 3.0)] {
        assert!(
            (spread[k] - gap).abs() < 1e-9,
            "row {k}: spread {} vs {gap}",
            spread[k]
        );
    }
    assert!(
        stdout.contains("collapse of the h-curves") && stdout.contains("gamma"),
        "{stdout}"
    );
    // Re-running overwrites atomically and gives identical files.
    let before = std::fs::read(t.join(schema::ensemble_file(LAYER))).unwrap();
    let o = Command::new(TAPAS)
        .args(["ensemble", t.to_str().unwrap(), "--layer", LAYER, "--k-avg", "3"])
        .output()
        .unwrap();
    assert!(o.status.success());
    assert_eq!(
        before,
        std::fs::read(t.join(schema::ensemble_file(LAYER))).unwrap()
    );
}
