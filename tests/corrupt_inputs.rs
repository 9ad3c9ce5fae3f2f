//! Corrupt inputs to every reading stage (surface, layer, voronoi, stress, observables, ensemble, plot): each
//! input file truncated, not Parquet, empty, missing a column, with a column of the wrong type, with a NaN,
//! or (contacts) holding a tap that configs does not have. Every stage must fail naming the file (and the
//! column and row), never panic, and leave every output exactly as it was.

mod common;

use std::path::Path;
use std::time::Instant;

use arrow::datatypes::DataType;

use common::corrupt::{
    Case, Corruption, LAYER, Outcome, PARTITION, STAGES, Stage, describe, failures, fixture, run_all,
};

// ---------------------------------------------------------------------------------------------------------
// The matrix

/// The Parquet files `stage` reads, relative to the directory it is given.
fn inputs(stage: Stage) -> Vec<String> {
    let run = |f: &str| format!("{PARTITION}/{f}");
    match stage {
        Stage::Surface => vec!["configs.parquet".into()],
        Stage::Layer => vec!["configs.parquet".into(), "surface.parquet".into()],
        Stage::Voronoi => vec!["configs.parquet".into(), format!("layer_{LAYER}.parquet")],
        Stage::Stress => vec!["configs.parquet".into(), "contacts.parquet".into()],
        Stage::Observables => vec![
            "configs.parquet".into(),
            "contacts.parquet".into(),
            "profile.parquet".into(),
            format!("layer_{LAYER}.parquet"),
            format!("voronoi_{LAYER}.parquet"),
            "stress.parquet".into(),
        ],
        Stage::Ensemble => vec![run("taps.parquet"), run(&format!("observables_{LAYER}.parquet"))],
        // The ensemble table, then the inputs of the configuration picture (Fig. 2).
        Stage::Plot => vec![
            format!("ensemble_{LAYER}.parquet"),
            run("configs.parquet"),
            run("profile.parquet"),
            run(&format!("layer_{LAYER}.parquet")),
            run("taps.parquet"),
        ],
    }
}

/// The corruptions of an input file: truncated, not Parquet, empty, a column removed, a column mistyped, a
/// NaN placed (for a file with float columns).
fn file_corruptions(file: &str) -> Vec<Corruption> {
    use Corruption::*;
    let name = Path::new(file).file_name().unwrap().to_str().unwrap();
    let (missing, wrong, nan): (&str, (&str, DataType), Option<(&str, usize)>) = match name {
        "configs.parquet" => ("y", ("x", DataType::Float32), Some(("x", 137))),
        "contacts.parquet" => ("fnz", ("tap", DataType::Int64), Some(("fnz", 10))),
        "surface.parquet" => ("depth", ("grain", DataType::Int64), Some(("depth", 50))),
        "profile.parquet" => ("z_s", ("x", DataType::Float32), Some(("z_s", 5))),
        "stress.parquet" => ("szz", ("tap", DataType::Int64), Some(("sxx", 20))),
        "taps.parquet" => ("zcm_max", ("tap", DataType::Int64), Some(("zcm_rest", 1))),
        n if n.starts_with("layer_") => ("grain", ("tap", DataType::Int64), None),
        n if n.starts_with("voronoi_") => ("phi_local", ("area", DataType::Float32), Some(("area", 3))),
        n if n.starts_with("observables_") => ("phi_conf", ("tap", DataType::Int64), Some(("tr_sigma", 2))),
        n if n.starts_with("ensemble_") => ("phi_conf", ("n_grains", DataType::Int64), Some(("phi_conf", 0))),
        other => panic!("no corruptions defined for {other}"),
    };
    let mut v = vec![
        Truncated,
        NotParquet,
        Empty,
        MissingColumn(missing),
        WrongType(wrong.0, wrong.1),
    ];
    v.extend(nan.map(|(c, k)| Nan(c, k)));
    v
}

/// Every (stage, input file, corruption), and the unchanged-rewrite controls.
///
/// The inputs of plot's configuration picture are read by the same code as the per-run stages' inputs
/// (covered there with every corruption), and a plot run draws figures for about a second: they get two
/// corruptions each (truncated, NaN) and no control.
fn matrix() -> (Vec<Case>, Vec<Case>) {
    let (mut cases, mut controls) = (Vec::new(), Vec::new());
    for stage in STAGES {
        for (k, file) in inputs(stage).into_iter().enumerate() {
            let picture = stage == Stage::Plot && k > 0;
            let mut list = file_corruptions(&file);
            if file.ends_with("contacts.parquet") {
                list.push(Corruption::ForeignTap);
            }
            if picture {
                list.retain(|c| matches!(c, Corruption::Truncated | Corruption::Nan(..)));
            }
            for corruption in list {
                cases.push(Case {
                    stage,
                    file: file.clone(),
                    corruption,
                });
            }
            if !picture {
                controls.push(Case {
                    stage,
                    file,
                    corruption: Corruption::Identity,
                });
            }
        }
    }
    (cases, controls)
}

/// Cases of the matrix: per stage, the sum over its inputs of 6 corruptions (5 for a layer file, which has
/// no float column to hold a NaN), plus the foreign tap for contacts; plot's picture inputs 2 each (1 for
/// the layer file).
///
/// surface 6; layer 6 + 6; voronoi 6 + 5; stress 6 + 7; observables 6 + 7 + 6 + 5 + 6 + 6;
/// ensemble 6 + 6; plot 6 + (2 + 2 + 1 + 2).
const EXPECTED_CASES: usize = 6 + 12 + 11 + 13 + 36 + 12 + 13;
/// One control per (stage, input file), but plot's picture inputs.
const EXPECTED_CONTROLS: usize = 1 + 2 + 2 + 2 + 6 + 2 + 1;

// ---------------------------------------------------------------------------------------------------------
// Regressions: cases that once failed (found by this matrix), each also checked by its own test below.

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Bug {
    /// `observables` ignores contacts whose tap has no configuration: exit 0, coordination 0 written.
    ObservablesForeignTap,
    /// `ensemble` reports an unreadable Parquet file with the tree's path, not the file's.
    EnsembleUnnamedFile,
    /// `ensemble` skips a 0-byte taps or observables file: the realization drops out, exit 0.
    EnsembleEmptySkipped,
    /// `ensemble` does not check column types: `tap` as Int64 is accepted, exit 0.
    EnsembleTypesUnchecked,
    /// `ensemble` reports a NaN as a non-finite statistic of the tree, without the file and row.
    EnsembleNanUnnamed,
    /// `plot` rewrites figures 3–8 before it reads the inputs of figure 2, then fails.
    PlotWritesBeforeReading,
}

/// The bug a case runs into, if it is a known one.
fn known_bug(c: &Case) -> Option<Bug> {
    use Corruption::*;
    match (c.stage, &c.corruption) {
        (Stage::Observables, ForeignTap) => Some(Bug::ObservablesForeignTap),
        (Stage::Ensemble, Truncated | NotParquet) => Some(Bug::EnsembleUnnamedFile),
        (Stage::Ensemble, Empty) => Some(Bug::EnsembleEmptySkipped),
        (Stage::Ensemble, WrongType(..)) => Some(Bug::EnsembleTypesUnchecked),
        (Stage::Ensemble, Nan(..)) => Some(Bug::EnsembleNanUnnamed),
        (Stage::Plot, _) if !c.file.starts_with("ensemble_") => Some(Bug::PlotWritesBeforeReading),
        _ => None,
    }
}

/// [`common::corrupt::print_table`] with the former bug of each case.
fn print_table(title: &str, cases: &[Case], outcomes: &[Outcome]) {
    common::corrupt::print_table(title, cases, outcomes, |c| known_bug(c).map(|b| format!("{b:?}")));
}

#[test]
fn every_stage_rejects_every_corrupt_input_naming_it_and_writes_nothing() {
    let (cases, controls) = matrix();
    assert_eq!(cases.len(), EXPECTED_CASES, "the corruption matrix changed size");
    assert_eq!(controls.len(), EXPECTED_CONTROLS, "the control set changed size");
    let t0 = Instant::now();
    fixture();
    println!("fixture: {:.1} s", t0.elapsed().as_secs_f64());
    // The controls first: a table rewritten unchanged by this test's writer is accepted by every stage, so a
    // corrupt case fails because of its corruption, not because of how the file was rewritten.
    let control_outcomes = run_all(&controls);
    print_table(
        "controls (input rewritten unchanged: the stage must succeed)",
        &controls,
        &control_outcomes,
    );
    let outcomes = run_all(&cases);
    print_table("corrupt inputs", &cases, &outcomes);
    let known = cases.iter().filter(|c| known_bug(c).is_some()).count();
    let fixed: Vec<String> = cases
        .iter()
        .zip(&outcomes)
        .filter(|(c, o)| known_bug(c).is_some() && o.problems.is_empty())
        .map(|(c, _)| format!("{} {} {}", c.stage.name(), c.file, c.corruption.label()))
        .collect();
    println!(
        "\n{} cases ({} on former bugs, {} of those pass{}), {} controls, {:.1} s",
        cases.len(),
        known,
        fixed.len(),
        if fixed.is_empty() {
            String::new()
        } else {
            format!(": {}", fixed.join(", "))
        },
        controls.len(),
        t0.elapsed().as_secs_f64()
    );
    let bad_controls: Vec<String> = failures(&controls, &control_outcomes)
        .into_iter()
        .map(|(c, o)| describe(c, o))
        .collect();
    assert!(
        bad_controls.is_empty(),
        "controls failed:\n{}",
        bad_controls.join("\n")
    );
    let unexpected: Vec<String> = failures(&cases, &outcomes)
        .into_iter()
        .map(|(c, o)| describe(c, o))
        .collect();
    assert!(
        unexpected.is_empty(),
        "unexpected failures:\n{}",
        unexpected.join("\n")
    );
}

/// Runs the cases of the matrix that hit `bug`; they must all behave.
fn check_bug(bug: Bug) {
    let cases: Vec<Case> = matrix()
        .0
        .into_iter()
        .filter(|c| known_bug(c) == Some(bug))
        .collect();
    assert!(!cases.is_empty(), "no case for {bug:?}");
    let outcomes = run_all(&cases);
    print_table(&format!("{bug:?}"), &cases, &outcomes);
    let bad: Vec<String> = failures(&cases, &outcomes)
        .into_iter()
        .map(|(c, o)| describe(c, o))
        .collect();
    assert!(bad.is_empty(), "{bug:?}:\n{}", bad.join("\n"));
}

#[test]
fn observables_rejects_contacts_of_a_tap_without_configuration() {
    check_bug(Bug::ObservablesForeignTap);
}

#[test]
fn ensemble_names_an_unreadable_file() {
    check_bug(Bug::EnsembleUnnamedFile);
}

#[test]
fn ensemble_rejects_an_empty_file() {
    check_bug(Bug::EnsembleEmptySkipped);
}

#[test]
fn ensemble_rejects_a_mistyped_column() {
    check_bug(Bug::EnsembleTypesUnchecked);
}

#[test]
fn ensemble_names_a_nan_by_file_row_and_column() {
    check_bug(Bug::EnsembleNanUnnamed);
}

#[test]
fn plot_writes_nothing_when_a_picture_input_is_corrupt() {
    check_bug(Bug::PlotWritesBeforeReading);
}
