//! Corrupt inputs to every reading stage (surface, layer, voronoi, stress, observables, ensemble, plot): each
//! input file truncated, not Parquet, empty, missing a column, with a column of the wrong type, with a NaN,
//! or (contacts) holding a tap that configs does not have. Every stage must fail naming the file (and the
//! column and row), never panic, and leave every output exactly as it was.

use std::collections::BTreeMap;
use std::fs::File;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, OnceLock};
use std::time::{Duration, Instant, SystemTime};

use arrow::array::{Array, ArrayRef, Float64Array, UInt32Array};
use arrow::compute::{cast, concat_batches};
use arrow::datatypes::{DataType, Field, Schema};
use arrow::record_batch::RecordBatch;
use parquet::arrow::ArrowWriter;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use parquet::file::metadata::KeyValue;
use parquet::file::properties::WriterProperties;

const TAPAS: &str = env!("CARGO_BIN_EXE_tapas");
/// The layer of the chain: `layer --depth 2 --thickness 5` (wall margin 2 by default).
const LAYER: &str = "D2_T5_M2";
/// The run's place in the campaign tree used by `ensemble` and `plot`.
const PARTITION: &str = "L=10.3/h=11/realization=0";
/// A stage that runs longer than this on a corrupt input counts as hung.
const TIMEOUT: Duration = Duration::from_secs(60);
/// The tap id given to the contacts of the last configuration by [`Corruption::ForeignTap`].
const FOREIGN_TAP: u32 = 99;

// ---------------------------------------------------------------------------------------------------------
// The pristine run and tree

struct Fixture {
    /// Scratch root of this test process.
    base: PathBuf,
    /// The pristine campaign tree of `ensemble`: two realizations (the same run twice), every stage's
    /// output, and the ensemble tables.
    tree: PathBuf,
    /// The pristine tree of `plot`: realization 0 only (the run it draws), the ensemble tables, the figures.
    plot_tree: PathBuf,
}

impl Fixture {
    fn run(&self) -> PathBuf {
        self.tree.join(PARTITION)
    }

    /// The pristine directory a stage is given (a copy of it, corrupted).
    fn root(&self, stage: Stage) -> PathBuf {
        match stage {
            Stage::Ensemble => self.tree.clone(),
            Stage::Plot => self.plot_tree.clone(),
            _ => self.run(),
        }
    }
}

fn tapas_ok(args: &[&str]) {
    let o = Command::new(TAPAS).args(args).output().unwrap();
    assert!(
        o.status.success(),
        "tapas {args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// One simulated run (N = 120, L = 10.3, h = 11; Γ = 6, 3 taps) with the full chain, placed twice in a
/// campaign tree with its ensemble tables, and once in a tree with the figures; built once per process.
fn fixture() -> &'static Fixture {
    static FIXTURE: OnceLock<Fixture> = OnceLock::new();
    FIXTURE.get_or_init(|| {
        let base = std::env::temp_dir().join(format!("tapas-corrupt-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&base);
        std::fs::create_dir_all(&base).unwrap();
        let cfg = base.join("run.toml.in");
        std::fs::write(
            &cfg,
            "n_grains = 120\nseed = 5\n[model]\nwidth = 10.3\n[tap]\ngammas = [6.0]\ntaps_per_gamma = 3\n",
        )
        .unwrap();
        let tree = base.join("tree");
        let run = tree.join(PARTITION);
        std::fs::create_dir_all(run.parent().unwrap()).unwrap();
        let (c, r, t) = (
            cfg.to_str().unwrap(),
            run.to_str().unwrap(),
            tree.to_str().unwrap(),
        );
        tapas_ok(&["simulate", "--config", c, "--out", r]);
        tapas_ok(&["surface", r]);
        tapas_ok(&["stress", r]);
        tapas_ok(&["layer", r, "--depth", "2", "--thickness", "5"]);
        tapas_ok(&["voronoi", r, "--layer", LAYER]);
        tapas_ok(&["observables", r, "--layer", LAYER]);
        let plot_tree = base.join("plot-tree");
        copy_dir(&tree, &plot_tree);
        copy_dir(
            &run,
            &tree.join(PARTITION.replace("realization=0", "realization=1")),
        );
        tapas_ok(&["ensemble", t, "--layer", LAYER, "--k-avg", "3"]);
        for f in std::fs::read_dir(&tree).unwrap() {
            let p = f.unwrap().path();
            if p.is_file() {
                std::fs::copy(&p, plot_tree.join(p.file_name().unwrap())).unwrap();
            }
        }
        let figures = plot_tree.join("figures");
        let pt = plot_tree.to_str().unwrap();
        tapas_ok(&["plot", pt, "--layer", LAYER, "--out", figures.to_str().unwrap()]);
        for f in [
            "surface.parquet",
            "profile.parquet",
            "stress.parquet",
            "layer_D2_T5_M2.parquet",
            "voronoi_D2_T5_M2.parquet",
            "observables_D2_T5_M2.parquet",
        ] {
            assert!(run.join(f).is_file(), "{f} not written by the chain");
        }
        assert!(plot_tree.join("ensemble_D2_T5_M2.parquet").is_file());
        assert!(figures.join("fig2_configuration.png").is_file());
        Fixture {
            base,
            tree,
            plot_tree,
        }
    })
}

fn copy_dir(src: &Path, dst: &Path) {
    std::fs::create_dir_all(dst).unwrap();
    for e in std::fs::read_dir(src).unwrap() {
        let p = e.unwrap().path();
        let to = dst.join(p.file_name().unwrap());
        if p.is_dir() {
            copy_dir(&p, &to);
        } else {
            std::fs::copy(&p, &to).unwrap();
        }
    }
}

// ---------------------------------------------------------------------------------------------------------
// The matrix

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Stage {
    Surface,
    Layer,
    Voronoi,
    Stress,
    Observables,
    Ensemble,
    Plot,
}

const STAGES: [Stage; 7] = [
    Stage::Surface,
    Stage::Layer,
    Stage::Voronoi,
    Stage::Stress,
    Stage::Observables,
    Stage::Ensemble,
    Stage::Plot,
];

impl Stage {
    fn name(self) -> &'static str {
        match self {
            Stage::Surface => "surface",
            Stage::Layer => "layer",
            Stage::Voronoi => "voronoi",
            Stage::Stress => "stress",
            Stage::Observables => "observables",
            Stage::Ensemble => "ensemble",
            Stage::Plot => "plot",
        }
    }

    /// The Parquet files the stage reads, relative to the directory it is given.
    fn inputs(self) -> Vec<String> {
        let run = |f: &str| format!("{PARTITION}/{f}");
        let names: Vec<String> = match self {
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
        };
        names
    }

    fn args(self, root: &Path) -> Vec<String> {
        let r = root.to_str().unwrap().to_string();
        let v: Vec<&str> = match self {
            Stage::Surface => vec!["surface", &r],
            Stage::Layer => vec!["layer", &r, "--depth", "2", "--thickness", "5"],
            Stage::Voronoi => vec!["voronoi", &r, "--layer", LAYER],
            Stage::Stress => vec!["stress", &r],
            Stage::Observables => vec!["observables", &r, "--layer", LAYER],
            Stage::Ensemble => vec!["ensemble", &r, "--layer", LAYER, "--k-avg", "3"],
            Stage::Plot => {
                let out = root.join("figures");
                return ["plot", &r, "--layer", LAYER, "--out", out.to_str().unwrap()]
                    .map(String::from)
                    .to_vec();
            }
        };
        v.into_iter().map(String::from).collect()
    }
}

#[derive(Debug, Clone, PartialEq)]
enum Corruption {
    /// The first half of the bytes.
    Truncated,
    /// A text file.
    NotParquet,
    /// Zero bytes.
    Empty,
    /// The table rewritten without this column.
    MissingColumn(&'static str),
    /// The table rewritten with this column cast to this type.
    WrongType(&'static str, DataType),
    /// The table rewritten with a NaN in this Float64 column at this row.
    Nan(&'static str, usize),
    /// Contacts: the rows of the last tap relabelled to [`FOREIGN_TAP`], a tap configs does not have.
    ForeignTap,
    /// Control: the table read and rewritten unchanged (the stage must succeed).
    Identity,
}

impl Corruption {
    fn label(&self) -> String {
        match self {
            Corruption::Truncated => "truncated".into(),
            Corruption::NotParquet => "not parquet".into(),
            Corruption::Empty => "empty".into(),
            Corruption::MissingColumn(c) => format!("missing `{c}`"),
            Corruption::WrongType(c, t) => format!("`{c}` as {t}"),
            Corruption::Nan(c, k) => format!("NaN `{c}` row {k}"),
            Corruption::ForeignTap => format!("contacts tap {FOREIGN_TAP}"),
            Corruption::Identity => "rewritten unchanged".into(),
        }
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

#[derive(Debug, Clone)]
struct Case {
    stage: Stage,
    /// The corrupted file, relative to the directory given to the stage.
    file: String,
    corruption: Corruption,
}

/// Every (stage, input file, corruption), and the unchanged-rewrite controls.
///
/// The inputs of plot's configuration picture are read by the same code as the per-run stages' inputs
/// (covered there with every corruption), and a plot run draws figures for about a second: they get two
/// corruptions each (truncated, NaN) and no control.
fn matrix() -> (Vec<Case>, Vec<Case>) {
    let (mut cases, mut controls) = (Vec::new(), Vec::new());
    for stage in STAGES {
        for (k, file) in stage.inputs().into_iter().enumerate() {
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
// Corrupting a file

fn read_parquet(path: &Path) -> (RecordBatch, Vec<KeyValue>) {
    let builder = ParquetRecordBatchReaderBuilder::try_new(File::open(path).unwrap()).unwrap();
    let kv: Vec<KeyValue> = builder
        .metadata()
        .file_metadata()
        .key_value_metadata()
        .cloned()
        .unwrap_or_default()
        .into_iter()
        .filter(|e| e.key != "ARROW:schema")
        .collect();
    let schema = builder.schema().clone();
    let batches: Vec<RecordBatch> = builder.build().unwrap().map(|b| b.unwrap()).collect();
    (concat_batches(&schema, &batches).unwrap(), kv)
}

fn write_parquet(path: &Path, batch: &RecordBatch, kv: Vec<KeyValue>) {
    let props = WriterProperties::builder()
        .set_key_value_metadata(Some(kv))
        .build();
    let mut w = ArrowWriter::try_new(File::create(path).unwrap(), batch.schema(), Some(props)).unwrap();
    w.write(batch).unwrap();
    w.close().unwrap();
}

/// `batch` with column `name` replaced by `array` (its field typed as the array).
fn replace_column(batch: &RecordBatch, name: &str, array: ArrayRef) -> RecordBatch {
    let k = batch.schema().index_of(name).unwrap();
    let mut fields: Vec<Field> = batch
        .schema()
        .fields()
        .iter()
        .map(|f| f.as_ref().clone())
        .collect();
    fields[k] = Field::new(name, array.data_type().clone(), false);
    let mut columns = batch.columns().to_vec();
    columns[k] = array;
    RecordBatch::try_new(Arc::new(Schema::new(fields)), columns).unwrap()
}

fn corrupt(path: &Path, c: &Corruption) {
    let rewrite = |f: &dyn Fn(&RecordBatch) -> RecordBatch| {
        let (batch, kv) = read_parquet(path);
        write_parquet(path, &f(&batch), kv);
    };
    match c {
        Corruption::Truncated => {
            let bytes = std::fs::read(path).unwrap();
            std::fs::write(path, &bytes[..bytes.len() / 2]).unwrap();
        }
        Corruption::NotParquet => {
            std::fs::write(path, "tap,grain,x\n0,0,1.5\nthis is a CSV file, not Parquet\n").unwrap()
        }
        Corruption::Empty => std::fs::write(path, b"").unwrap(),
        Corruption::MissingColumn(name) => rewrite(&|b| {
            let k = b.schema().index_of(name).unwrap();
            let keep: Vec<usize> = (0..b.num_columns()).filter(|&i| i != k).collect();
            b.project(&keep).unwrap()
        }),
        Corruption::WrongType(name, t) => rewrite(&|b| {
            let a = cast(b.column_by_name(name).unwrap(), t).unwrap();
            replace_column(b, name, a)
        }),
        Corruption::Nan(name, row) => rewrite(&|b| {
            let a = b.column_by_name(name).unwrap();
            let a = a.as_any().downcast_ref::<Float64Array>().unwrap();
            assert!(*row < a.len(), "{}: row {row} of {}", path.display(), a.len());
            let mut v = a.values().to_vec();
            v[*row] = f64::NAN;
            replace_column(b, name, Arc::new(Float64Array::from(v)))
        }),
        Corruption::ForeignTap => rewrite(&|b| {
            let a = b.column_by_name("tap").unwrap();
            let a = a.as_any().downcast_ref::<UInt32Array>().unwrap();
            let last = a.values().iter().copied().max().unwrap();
            let v: Vec<u32> = a
                .values()
                .iter()
                .map(|&t| if t == last { FOREIGN_TAP } else { t })
                .collect();
            replace_column(b, "tap", Arc::new(UInt32Array::from(v)))
        }),
        Corruption::Identity => rewrite(&|b| b.clone()),
    }
}

// ---------------------------------------------------------------------------------------------------------
// Running one case

/// Every file under `root` but `except`: contents and modification time.
fn snapshot(root: &Path, except: &Path) -> BTreeMap<PathBuf, (Vec<u8>, SystemTime)> {
    let mut out = BTreeMap::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p != except {
                let mtime = p.metadata().unwrap().modified().unwrap();
                out.insert(
                    p.strip_prefix(root).unwrap().to_path_buf(),
                    (std::fs::read(&p).unwrap(), mtime),
                );
            }
        }
    }
    out
}

/// What changed between two snapshots, one entry per file.
fn changes(
    before: &BTreeMap<PathBuf, (Vec<u8>, SystemTime)>,
    after: &BTreeMap<PathBuf, (Vec<u8>, SystemTime)>,
) -> Vec<String> {
    let mut out = Vec::new();
    for (p, (bytes, mtime)) in after {
        match before.get(p) {
            None => out.push(format!("{} created", p.display())),
            Some((b, _)) if b != bytes => out.push(format!("{} rewritten with other bytes", p.display())),
            Some((_, m)) if m != mtime => out.push(format!("{} rewritten (mtime changed)", p.display())),
            Some(_) => {}
        }
    }
    for p in before.keys().filter(|p| !after.contains_key(*p)) {
        out.push(format!("{} removed", p.display()));
    }
    out
}

/// Runs tapas with `args`, stdout and stderr to files in `logs`; kills it after [`TIMEOUT`].
fn run_tapas(args: &[String], logs: &Path) -> (Option<i32>, String, Duration) {
    let (out, err) = (logs.with_extension("stdout"), logs.with_extension("stderr"));
    let t0 = Instant::now();
    let mut child = Command::new(TAPAS)
        .args(args)
        .stdin(Stdio::null())
        .stdout(File::create(&out).unwrap())
        .stderr(File::create(&err).unwrap())
        .spawn()
        .unwrap();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break Some(s);
        }
        if t0.elapsed() > TIMEOUT {
            child.kill().unwrap();
            child.wait().unwrap();
            break None;
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    let stderr = std::fs::read_to_string(&err).unwrap_or_default();
    (status.and_then(|s| s.code()), stderr, t0.elapsed())
}

struct Outcome {
    /// Violated expectations; empty when the case behaved.
    problems: Vec<String>,
    /// The last line of stderr (the error), shortened.
    message: String,
    seconds: f64,
}

fn run_case(id: usize, case: &Case) -> Outcome {
    let fx = fixture();
    let root = fx.base.join("cases").join(format!("{id:03}"));
    let _ = std::fs::remove_dir_all(&root);
    copy_dir(&fx.root(case.stage), &root);
    let target = root.join(&case.file);
    assert!(target.is_file(), "{} is not an input", target.display());
    corrupt(&target, &case.corruption);
    let before = snapshot(&root, &target);
    let logs = fx.base.join("logs");
    std::fs::create_dir_all(&logs).unwrap();
    let (code, stderr, took) = run_tapas(&case.stage.args(&root), &logs.join(format!("{id:03}")));
    let after = snapshot(&root, &target);

    let mut problems = Vec::new();
    let control = case.corruption == Corruption::Identity;
    match code {
        None => problems.push(format!("hung: killed after {} s", TIMEOUT.as_secs())),
        Some(0) if !control => problems.push("exit code 0".into()),
        Some(c) if c != 0 && control => problems.push(format!("exit code {c} on an intact input")),
        _ => {}
    }
    if stderr.contains("panicked") {
        problems.push("panicked".into());
    }
    if !control {
        let path = target.display().to_string();
        if !stderr.contains(&path) {
            problems.push("error does not name the file".into());
        }
        let column = match &case.corruption {
            Corruption::MissingColumn(c) | Corruption::WrongType(c, _) | Corruption::Nan(c, _) => Some(*c),
            _ => None,
        };
        // Named as `c` (tapas) or "c" (polars).
        if let Some(c) = column
            && !stderr.contains(&format!("`{c}`"))
            && !stderr.contains(&format!("\"{c}\""))
        {
            problems.push(format!("error does not name column `{c}`"));
        }
        if let Corruption::Nan(_, k) = case.corruption
            && !stderr.contains(&format!("row {k}"))
        {
            problems.push(format!("error does not name row {k}"));
        }
        if case.corruption == Corruption::ForeignTap && !stderr.contains(&format!("tap {FOREIGN_TAP}")) {
            problems.push(format!("error does not name tap {FOREIGN_TAP}"));
        }
        problems.extend(changes(&before, &after));
    }
    if let Some(tmp) = after.keys().find(|p| p.to_string_lossy().ends_with(".tmp")) {
        problems.push(format!("{} left behind", tmp.display()));
    }
    let message = stderr
        .lines()
        .rev()
        .find(|l| !l.trim().is_empty())
        .unwrap_or("")
        .replace(&format!("{}/", root.display()), "");
    if problems.is_empty() {
        let _ = std::fs::remove_dir_all(&root);
    }
    Outcome {
        problems,
        message,
        seconds: took.as_secs_f64(),
    }
}

/// Ids of the case directories: unique over the test process (tests run concurrently).
static CASE_ID: AtomicUsize = AtomicUsize::new(0);

/// Runs `cases` on a few workers; outcomes in the order of `cases`.
fn run_all(cases: &[Case]) -> Vec<Outcome> {
    fixture();
    let next = Mutex::new(0usize);
    let results: Mutex<Vec<(usize, Outcome)>> = Mutex::new(Vec::new());
    let workers = std::thread::available_parallelism()
        .map_or(2, |n| n.get())
        .clamp(1, 4);
    std::thread::scope(|s| {
        for _ in 0..workers {
            s.spawn(|| {
                loop {
                    let k = {
                        let mut g = next.lock().unwrap();
                        *g += 1;
                        *g - 1
                    };
                    let Some(case) = cases.get(k) else { break };
                    let o = run_case(CASE_ID.fetch_add(1, Ordering::Relaxed), case);
                    results.lock().unwrap().push((k, o));
                }
            });
        }
    });
    let mut r = results.into_inner().unwrap();
    r.sort_by_key(|(k, _)| *k);
    r.into_iter().map(|(_, o)| o).collect()
}

fn print_table(title: &str, cases: &[Case], outcomes: &[Outcome]) {
    println!("\n{title}");
    println!(
        "{:<12} {:<52} {:<24} {:>6}  outcome",
        "stage", "file", "corruption", "s"
    );
    for (c, o) in cases.iter().zip(outcomes) {
        let verdict = match (o.problems.is_empty(), known_bug(c)) {
            (true, _) => "ok".to_string(),
            (false, Some(bug)) => format!("REGRESSION {bug:?}: {}", o.problems.join("; ")),
            (false, None) => format!("FAIL: {}", o.problems.join("; ")),
        };
        let msg: String = o.message.chars().take(150).collect();
        println!(
            "{:<12} {:<52} {:<24} {:>6.2}  {verdict} | {msg}",
            c.stage.name(),
            c.file,
            c.corruption.label(),
            o.seconds
        );
    }
}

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

fn failures<'a>(cases: &'a [Case], outcomes: &'a [Outcome]) -> Vec<(&'a Case, &'a Outcome)> {
    cases
        .iter()
        .zip(outcomes)
        .filter(|(_, o)| !o.problems.is_empty())
        .collect()
}

fn describe(c: &Case, o: &Outcome) -> String {
    format!(
        "{} {} {}: {} | {}",
        c.stage.name(),
        c.file,
        c.corruption.label(),
        o.problems.join("; "),
        o.message
    )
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
