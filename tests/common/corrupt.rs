//! The runner of the corrupt-input tests: the pristine run and trees every case starts from (the whole chain
//! on one small simulated run), the stages as commands, the corruptions of a Parquet file, and running a
//! case: copy, corrupt, run the stage under a watchdog, and list what it did wrong.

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

use super::copy_tree;

const TAPAS: &str = env!("CARGO_BIN_EXE_tapas");
/// The layer of the chain: `layer --depth 2 --thickness 5` (wall margin 2 by default).
pub const LAYER: &str = "D2_T5_M2";
/// The run's place in the campaign tree used by `ensemble` and `plot`.
pub const PARTITION: &str = "L=10.3/h=11/realization=0";
/// A watchdog, not a time bound: a stage still running this long on a corrupt input (they take well under
/// a second) is hung, and is killed so that the case fails instead of blocking the test.
const TIMEOUT: Duration = Duration::from_secs(60);
/// The tap id given to the contacts of the last configuration by [`Corruption::ForeignTap`].
pub const FOREIGN_TAP: u32 = 99;

// ---------------------------------------------------------------------------------------------------------
// The pristine run and tree

pub struct Fixture {
    /// Scratch root of this test process.
    pub base: PathBuf,
    /// The pristine campaign tree of `ensemble`: two realizations (the same run twice), every stage's
    /// output, and the ensemble tables.
    pub tree: PathBuf,
    /// The pristine tree of `plot`: realization 0 only (the run it draws), the ensemble tables, the figures.
    pub plot_tree: PathBuf,
}

impl Fixture {
    pub fn run(&self) -> PathBuf {
        self.tree.join(PARTITION)
    }

    /// The pristine directory a stage is given (a copy of it, corrupted).
    pub fn root(&self, stage: Stage) -> PathBuf {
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
pub fn fixture() -> &'static Fixture {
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
        copy_tree(&tree, &plot_tree);
        copy_tree(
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

// ---------------------------------------------------------------------------------------------------------
// Stages, corruptions, cases

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    Surface,
    Layer,
    Voronoi,
    Stress,
    Observables,
    Ensemble,
    Plot,
}

pub const STAGES: [Stage; 7] = [
    Stage::Surface,
    Stage::Layer,
    Stage::Voronoi,
    Stage::Stress,
    Stage::Observables,
    Stage::Ensemble,
    Stage::Plot,
];

impl Stage {
    pub fn name(self) -> &'static str {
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

    pub fn args(self, root: &Path) -> Vec<String> {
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
pub enum Corruption {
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
    pub fn label(&self) -> String {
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

#[derive(Debug, Clone)]
pub struct Case {
    pub stage: Stage,
    /// The corrupted file, relative to the directory given to the stage.
    pub file: String,
    pub corruption: Corruption,
}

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

pub fn corrupt(path: &Path, c: &Corruption) {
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

/// Every file under `root` but `except` and the lock files (io::lock: the locking protocol, not
/// output): contents and modification time.
fn snapshot(root: &Path, except: &Path) -> BTreeMap<PathBuf, (Vec<u8>, SystemTime)> {
    let mut out = BTreeMap::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p != except && !tapas::io::lock::is_lock_file(&p) {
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

pub struct Outcome {
    /// Violated expectations; empty when the case behaved.
    pub problems: Vec<String>,
    /// The last line of stderr (the error), shortened.
    pub message: String,
    pub seconds: f64,
}

pub fn run_case(id: usize, case: &Case) -> Outcome {
    let fx = fixture();
    let root = fx.base.join("cases").join(format!("{id:03}"));
    let _ = std::fs::remove_dir_all(&root);
    copy_tree(&fx.root(case.stage), &root);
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
pub fn run_all(cases: &[Case]) -> Vec<Outcome> {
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

pub fn failures<'a>(cases: &'a [Case], outcomes: &'a [Outcome]) -> Vec<(&'a Case, &'a Outcome)> {
    cases
        .iter()
        .zip(outcomes)
        .filter(|(_, o)| !o.problems.is_empty())
        .collect()
}

pub fn describe(c: &Case, o: &Outcome) -> String {
    format!(
        "{} {} {}: {} | {}",
        c.stage.name(),
        c.file,
        c.corruption.label(),
        o.problems.join("; "),
        o.message
    )
}

/// Prints one line per case: its outcome, the former bug it regresses (`former_bug`), the stage's error.
pub fn print_table(
    title: &str,
    cases: &[Case],
    outcomes: &[Outcome],
    former_bug: impl Fn(&Case) -> Option<String>,
) {
    println!("\n{title}");
    println!(
        "{:<12} {:<52} {:<24} {:>6}  outcome",
        "stage", "file", "corruption", "s"
    );
    for (c, o) in cases.iter().zip(outcomes) {
        let verdict = match (o.problems.is_empty(), former_bug(c)) {
            (true, _) => "ok".to_string(),
            (false, Some(bug)) => format!("REGRESSION {bug}: {}", o.problems.join("; ")),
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
