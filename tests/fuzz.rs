//! Bounded fuzzing (proptest, fixed seed, failures kept in proptest-regressions/): the run.toml and
//! campaign.toml parsers and the Parquet table reader never panic or hang on arbitrary or mutated input,
//! their errors name the source, and what validation accepts is physically sound.

use std::cell::RefCell;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, OnceLock};
use std::time::{Duration, Instant};

use arrow::array::{ArrayRef, BooleanArray, Float64Array, Int64Array, StringArray, UInt32Array, UInt64Array};
use arrow::datatypes::{DataType, SchemaRef};
use arrow::record_batch::RecordBatch;
use proptest::prelude::*;
use proptest::test_runner::{
    Config as ProptestConfig, FileFailurePersistence, RngSeed, TestCaseResult, TestRunner,
};
use tapas::io::parquet::{merge_parts, write_table};
use tapas::io::schema;
use tapas::io::table::Table;
use tapas::run::campaign::CampaignConfig;
use tapas::run::config::RunConfig;

/// The seed of every property unless `PROPTEST_RNG_SEED` gives another.
const SEED: u64 = 0x7a9a5;
/// A single parse or read taking longer than this counts as a hang.
const SLOW: Duration = Duration::from_secs(2);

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

// ---------------------------------------------------------------------------------------------------------
// Values

/// Floats at the edges: zeros, ±1, NaN, ±inf, the extremes, subnormals, and anything.
fn edge_f64() -> impl Strategy<Value = f64> + Clone {
    prop_oneof![
        3 => prop::sample::select(vec![
            0.0,
            -0.0,
            1.0,
            -1.0,
            0.5,
            2.0,
            1e-4,
            1e6,
            1e-300,
            1e300,
            5e-324,
            f64::MIN_POSITIVE,
            f64::MAX,
            f64::MIN,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ]),
        2 => any::<f64>(),
        2 => -1e4..1e4f64,
    ]
}

/// Integers at the edges of the types the config uses (u32, u64, usize via TOML's i64), and anything.
fn edge_i64() -> impl Strategy<Value = i64> + Clone {
    prop_oneof![
        3 => prop::sample::select(vec![
            0,
            1,
            -1,
            2,
            100,
            i64::from(i32::MAX),
            i64::from(u32::MAX),
            i64::from(u32::MAX) + 1,
            i64::MAX,
            i64::MIN,
        ]),
        2 => any::<i64>(),
        2 => 0..1000i64,
    ]
}

fn leaf() -> impl Strategy<Value = toml::Value> + Clone {
    prop_oneof![
        edge_i64().prop_map(toml::Value::Integer),
        edge_f64().prop_map(toml::Value::Float),
        any::<bool>().prop_map(toml::Value::Boolean),
        prop_oneof![
            Just("quasi2d".to_string()),
            Just("planar".to_string()),
            "[ -~]{0,12}"
        ]
        .prop_map(toml::Value::String),
    ]
}

/// A TOML value of a random type: scalars, arrays (a descending ramp of Γ among them), an empty table.
fn value() -> impl Strategy<Value = toml::Value> + Clone {
    let floats = |v: Vec<f64>| toml::Value::Array(v.into_iter().map(toml::Value::Float).collect());
    prop_oneof![
        6 => leaf(),
        1 => prop::collection::vec(leaf(), 0..4).prop_map(toml::Value::Array),
        1 => prop::collection::vec(edge_f64(), 0..5).prop_map(floats),
        1 => prop::collection::vec(1e-3..100.0f64, 1..5).prop_map(move |mut v| {
            v.sort_by(|a, b| b.total_cmp(a));
            floats(v)
        }),
        1 => Just(toml::Value::Table(toml::Table::new())),
    ]
}

// ---------------------------------------------------------------------------------------------------------
// Structured edits of a valid document

/// The resolved default run.toml as a TOML table.
fn default_doc() -> toml::Table {
    toml::from_str(&RunConfig::default().to_toml()).unwrap()
}

/// The real key set of run.toml: every table and every key, as paths, with its default value.
fn run_keys() -> &'static [(Vec<String>, toml::Value)] {
    static KEYS: OnceLock<Vec<(Vec<String>, toml::Value)>> = OnceLock::new();
    KEYS.get_or_init(|| {
        let mut out = Vec::new();
        for (k, v) in default_doc() {
            if let toml::Value::Table(t) = &v {
                out.extend(t.iter().map(|(k2, v2)| (vec![k.clone(), k2.clone()], v2.clone())));
            }
            out.push((vec![k], v));
        }
        // The opt-in keys a default run.toml leaves out (zero = off), with valid values of their own.
        for (k2, v) in [
            ("settle_dt", toml::Value::Float(3.5e-4)),
            ("settle_dt_below", toml::Value::Float(1e-2)),
            ("force_tolerance", toml::Value::Float(1e-3)),
            ("sleep_speed", toml::Value::Float(1e-3)),
            ("sleep_steps", toml::Value::Integer(500)),
            ("wake_force", toml::Value::Float(0.3)),
            ("damping", toml::Value::Float(5.0)),
            ("damping_below", toml::Value::Float(1e-3)),
        ] {
            let path = vec!["static".to_string(), k2.to_string()];
            assert!(
                !out.iter().any(|(p, _)| *p == path),
                "{k2} is in the default run.toml"
            );
            out.push((path, v));
        }
        assert!(out.len() > 30, "{out:?}");
        out
    })
}

/// Material for a value of the same type as a key's default: the default scaled (floats), or an edge value.
#[derive(Debug, Clone)]
struct Typed {
    int: i64,
    float: f64,
    /// When set, a float key gets its default times this instead of `float`.
    scale: Option<f64>,
    boolean: bool,
    string: String,
    floats: Vec<f64>,
}

fn typed() -> impl Strategy<Value = Typed> {
    let scale = prop_oneof![
        1 => Just(None),
        2 => prop::sample::select(vec![1e-6, 1e-3, 0.1, 0.5, 0.99, 1.01, 2.0, 10.0, 1e3, 1e6]).prop_map(Some),
    ];
    let ramp = prop_oneof![
        3 => prop::collection::vec(1e-3..100.0f64, 1..5).prop_map(|mut v| {
            v.sort_by(|a, b| b.total_cmp(a));
            v
        }),
        1 => prop::collection::vec(edge_f64(), 0..5),
    ];
    let model = prop_oneof![
        Just("quasi2d".to_string()),
        Just("planar".to_string()),
        "[ -~]{0,8}"
    ];
    let int = prop_oneof![2 => 0..1000i64, 1 => edge_i64()];
    (int, edge_f64(), scale, any::<bool>(), model, ramp).prop_map(
        |(int, float, scale, boolean, string, floats)| Typed {
            int,
            float,
            scale,
            boolean,
            string,
            floats,
        },
    )
}

impl Typed {
    /// A value of the type of `default`.
    fn like(&self, default: &toml::Value) -> toml::Value {
        use toml::Value::*;
        match default {
            Integer(_) => Integer(self.int),
            Float(d) => Float(self.scale.map_or(self.float, |s| d * s)),
            Boolean(_) => Boolean(self.boolean),
            String(_) => String(self.string.clone()),
            Array(_) => Array(self.floats.iter().map(|&f| Float(f)).collect()),
            other => other.clone(),
        }
    }
}

/// One edit of a TOML document.
#[derive(Debug, Clone)]
enum Edit {
    /// Set the key at this index of the key set to a value of its own type.
    SetTyped(usize, Typed),
    /// Set the key (or table) at this index of the key set to a value of a random type.
    Set(usize, toml::Value),
    /// Remove the key (or the whole table).
    Remove(usize),
    /// Add a key that is not in the key set to the table of this key (top level for a top-level key).
    Extra(usize, String, toml::Value),
}

fn edits() -> impl Strategy<Value = Vec<Edit>> {
    let edit = prop_oneof![
        8 => (any::<usize>(), typed()).prop_map(|(k, v)| Edit::SetTyped(k, v)),
        2 => (any::<usize>(), value()).prop_map(|(k, v)| Edit::Set(k, v)),
        1 => any::<usize>().prop_map(Edit::Remove),
        1 => (any::<usize>(), "[a-z_]{1,10}", value()).prop_map(|(k, n, v)| Edit::Extra(k, n, v)),
    ];
    prop::collection::vec(edit, 1..5)
}

/// The table holding `path` (created, or replacing a non-table value, as needed).
fn table_at<'a>(doc: &'a mut toml::Table, path: &[String]) -> &'a mut toml::Table {
    let mut t = doc;
    for k in path {
        let slot = t
            .entry(k.clone())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        if !slot.is_table() {
            *slot = toml::Value::Table(toml::Table::new());
        }
        t = slot.as_table_mut().unwrap();
    }
    t
}

fn apply(doc: &mut toml::Table, edits: &[Edit]) {
    let keys = run_keys();
    for e in edits {
        let (k, set) = match e {
            Edit::SetTyped(k, _) | Edit::Set(k, _) | Edit::Remove(k) | Edit::Extra(k, ..) => (*k, e),
        };
        let (p, default) = &keys[k % keys.len()];
        let (parent, last) = (table_at(doc, &p[..p.len() - 1]), p[p.len() - 1].clone());
        match set {
            Edit::SetTyped(_, t) => {
                parent.insert(last, t.like(default));
            }
            Edit::Set(_, v) => {
                parent.insert(last, v.clone());
            }
            Edit::Remove(_) => {
                parent.remove(&last);
            }
            Edit::Extra(_, name, v) => {
                parent.insert(format!("{name}_x"), v.clone());
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------------------
// What a validated configuration must satisfy

/// Degenerate configurations `validate()` must reject (each once a bug, each with a test below): the
/// fuzzers fail when a validated configuration falls into one.
fn known_gap(c: &RunConfig) -> Option<&'static str> {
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
fn physical(c: &RunConfig) -> Result<(), String> {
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
fn named_key(e: &tapas::Error) -> Option<String> {
    match e {
        tapas::Error::Parameter { name, .. } => Some(name.split('[').next().unwrap_or(name).to_string()),
        _ => None,
    }
}

/// Parses `text` as run.toml all the ways the crate does, and checks the outcome.
fn check_run_toml(text: &str, tally: &Tally) -> Result<(), TestCaseError> {
    let t0 = Instant::now();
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
    prop_assert!(t0.elapsed() < SLOW, "parsing took {:?}", t0.elapsed());
    Ok(())
}

/// Parses `text` as campaign.toml and checks the outcome: every job of an accepted campaign is physical,
/// has N = ceil(h L) with int(N/L) = h, its seed, and its own directory.
fn check_campaign_toml(text: &str, tally: &Tally) -> Result<(), TestCaseError> {
    let t0 = Instant::now();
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
    prop_assert!(t0.elapsed() < SLOW, "parsing took {:?}", t0.elapsed());
    Ok(())
}

/// Campaign-level degeneracies `from_toml` must reject.
fn known_campaign_gap(c: &CampaignConfig) -> Option<&'static str> {
    let mut s: Vec<(u64, u32)> = c.systems.iter().map(|s| (s.width.to_bits(), s.height)).collect();
    s.sort();
    s.dedup();
    (s.len() < c.systems.len()).then_some("duplicate systems accepted")
}

// ---------------------------------------------------------------------------------------------------------
// Parquet files

/// Every table schema of the data contract, by name.
fn schemas() -> Vec<(&'static str, SchemaRef)> {
    vec![
        ("taps", schema::taps_schema()),
        ("configs", schema::configs_schema()),
        ("contacts", schema::contacts_schema()),
        ("surface", schema::surface_schema()),
        ("profile", schema::profile_schema()),
        ("layer", schema::layer_schema()),
        ("voronoi", schema::voronoi_schema()),
        ("stress", schema::stress_schema()),
        ("observables", schema::observables_schema()),
        ("realizations", schema::realizations_schema()),
        ("ensemble", schema::ensemble_schema()),
        ("collapse", schema::collapse_schema()),
    ]
}

/// A valid small table of `schema`: `rows` rows, every column filled by its type.
fn sample_batch(schema: &SchemaRef, rows: usize) -> RecordBatch {
    let columns: Vec<ArrayRef> = schema
        .fields()
        .iter()
        .enumerate()
        .map(|(c, f)| -> ArrayRef {
            let r = 0..rows;
            match f.data_type() {
                DataType::UInt32 => Arc::new(UInt32Array::from_iter_values(r.map(|k| (k / 7) as u32))),
                DataType::UInt64 => Arc::new(UInt64Array::from_iter_values(r.map(|k| (k * 1009) as u64))),
                DataType::Int64 => Arc::new(Int64Array::from_iter_values(r.map(|k| k as i64 - 5))),
                DataType::Float64 => Arc::new(Float64Array::from_iter_values(
                    r.map(|k| (k as f64 * 0.37 + c as f64).sin() * 10.0),
                )),
                DataType::Boolean => Arc::new(BooleanArray::from_iter(r.map(|k| Some(k % 3 == 0)))),
                DataType::Utf8 => Arc::new(StringArray::from_iter_values(r.map(|k| format!("s{k}")))),
                other => panic!("no sample for {other}"),
            }
        })
        .collect();
    RecordBatch::try_new(schema.clone(), columns).unwrap()
}

fn scratch() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let d = std::env::temp_dir().join(format!("tapas-fuzz-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    })
}

/// A valid file: name, schema, bytes, [`digest`] of its table.
type ValidFile = (String, SchemaRef, Vec<u8>, Vec<u64>);

/// Two valid files per schema, written by the crate's own writer (ZSTD, metadata): 40 rows in one row
/// group, and the same merged into row groups of 16 rows.
fn valid_files() -> &'static [ValidFile] {
    static FILES: OnceLock<Vec<ValidFile>> = OnceLock::new();
    FILES.get_or_init(|| {
        let mut out = Vec::new();
        for (name, s) in schemas() {
            let one = scratch().join(format!("valid-{name}.parquet"));
            let meta = [("tapas.run".to_string(), "{\"fuzz\":true}".to_string())];
            write_table(&one, s.clone(), &meta, &[sample_batch(&s, 40)]).unwrap();
            let three = scratch().join(format!("valid-{name}-groups.parquet"));
            assert_eq!(
                merge_parts(std::slice::from_ref(&one), &three, s.clone(), &meta, 16).unwrap(),
                40
            );
            for (label, path) in [(name.to_string(), one), (format!("{name}-groups"), three)] {
                let t = Table::read(&path, &s).unwrap();
                assert_eq!(t.len(), 40, "{label}");
                out.push((label, s.clone(), std::fs::read(&path).unwrap(), digest(&t, &s)));
            }
        }
        out
    })
}

/// Reads `bytes` as a table of `schema` from a file `name` in the scratch directory and checks the
/// outcome: no panic, no hang, an error names the file, a table read is one the reader promises (its
/// [`digest`] is returned).
fn check_read(
    name: &str,
    bytes: &[u8],
    schema: &SchemaRef,
    tally: &Tally,
) -> Result<Option<Vec<u64>>, TestCaseError> {
    let path = scratch().join(name);
    std::fs::write(&path, bytes).unwrap();
    let t0 = Instant::now();
    let r = match std::panic::catch_unwind(|| Table::read(&path, schema)) {
        Ok(r) => r,
        Err(p) => {
            let msg = p
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| p.downcast_ref::<String>().cloned())
                .unwrap_or_default();
            // The reader turns decoder panics into errors naming the file: any panic is a failure.
            prop_assert!(false, "Table::read panicked: {msg}");
            return Ok(None);
        }
    };
    prop_assert!(t0.elapsed() < SLOW, "reading took {:?}", t0.elapsed());
    match r {
        Err(e) => {
            let s = e.to_string();
            prop_assert!(
                s.contains(&*path.to_string_lossy()),
                "error does not name the file: {s}"
            );
            let what = s
                .split(": ")
                .nth(1)
                .unwrap_or("")
                .chars()
                .take(40)
                .collect::<String>();
            tally.add(&format!("error: {what}"));
            Ok(None)
        }
        Ok(t) => {
            tally.add("read Ok");
            for f in schema.fields() {
                match f.data_type() {
                    DataType::Float64 => {
                        let v = t.f64(f.name()).map_err(|e| TestCaseError::fail(e.to_string()))?;
                        prop_assert!(
                            v.iter().all(|x| x.is_finite()),
                            "non-finite `{}` accepted",
                            f.name()
                        );
                    }
                    DataType::UInt32 => {
                        t.u32(f.name()).map_err(|e| TestCaseError::fail(e.to_string()))?;
                    }
                    DataType::Int64 => {
                        t.i64(f.name()).map_err(|e| TestCaseError::fail(e.to_string()))?;
                    }
                    _ => {}
                }
            }
            Ok(Some(digest(&t, schema)))
        }
    }
}

/// The row count and every value (bits) of the numeric and boolean columns of `t`.
fn digest(t: &Table, schema: &SchemaRef) -> Vec<u64> {
    let mut out = vec![t.len() as u64];
    for f in schema.fields() {
        let n = f.name();
        match f.data_type() {
            DataType::Float64 => out.extend(t.f64(n).unwrap().iter().map(|v| v.to_bits())),
            DataType::UInt32 => out.extend(t.u32(n).unwrap().iter().map(|&v| u64::from(v))),
            DataType::Int64 => out.extend(t.i64(n).unwrap().iter().map(|&v| v as u64)),
            DataType::Boolean => out.extend(t.bools(n).unwrap().into_iter().map(u64::from)),
            _ => {}
        }
    }
    out
}

/// One mutation of a file's bytes.
#[derive(Debug, Clone)]
enum Mutation {
    /// XOR the byte at (position mod len) with a non-zero mask.
    Flip(usize, u8),
    /// The same, in the last 256 bytes (the footer: Thrift metadata, its length, the magic).
    FlipFooter(usize, u8),
    /// Keep the first (n mod len) bytes.
    Truncate(usize),
    /// Insert bytes at (position mod len).
    Insert(usize, Vec<u8>),
    /// Overwrite bytes from (position mod len).
    Overwrite(usize, Vec<u8>),
    /// Remove (n mod 64) bytes at (position mod len).
    Delete(usize, usize),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    let mask = 1..=255u8;
    let bytes = prop::collection::vec(any::<u8>(), 1..16);
    prop_oneof![
        3 => (any::<usize>(), mask.clone()).prop_map(|(p, m)| Mutation::Flip(p, m)),
        3 => (any::<usize>(), mask).prop_map(|(p, m)| Mutation::FlipFooter(p, m)),
        1 => any::<usize>().prop_map(Mutation::Truncate),
        1 => (any::<usize>(), bytes.clone()).prop_map(|(p, b)| Mutation::Insert(p, b)),
        2 => (any::<usize>(), bytes).prop_map(|(p, b)| Mutation::Overwrite(p, b)),
        1 => (any::<usize>(), any::<usize>()).prop_map(|(p, n)| Mutation::Delete(p, n)),
    ]
}

fn mutate(bytes: &mut Vec<u8>, m: &Mutation) {
    let len = bytes.len().max(1);
    match m {
        Mutation::Flip(p, x) => {
            if !bytes.is_empty() {
                bytes[p % len] ^= x;
            }
        }
        Mutation::FlipFooter(p, x) => {
            if !bytes.is_empty() {
                let tail = len.min(256);
                bytes[len - tail + p % tail] ^= x;
            }
        }
        Mutation::Truncate(n) => bytes.truncate(n % len),
        Mutation::Insert(p, b) => {
            let at = p % (bytes.len() + 1);
            bytes.splice(at..at, b.iter().copied());
        }
        Mutation::Overwrite(p, b) => {
            let at = p % len;
            for (k, v) in b.iter().enumerate() {
                if let Some(slot) = bytes.get_mut(at + k) {
                    *slot = *v;
                }
            }
        }
        Mutation::Delete(p, n) => {
            let at = p % len;
            let end = (at + n % 64).min(bytes.len());
            if at < end {
                bytes.drain(at..end);
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------------------
// The properties

/// Outcome counts of one property, printed at its end (visible with --nocapture).
#[derive(Default)]
struct Tally(RefCell<BTreeMap<String, usize>>);

impl Tally {
    fn add(&self, what: &str) {
        *self.0.borrow_mut().entry(what.to_string()).or_default() += 1;
    }
}

/// Runs `test` on `cases` values of `strategy` (see [`config`]), failures persisted in
/// `proptest-regressions/fuzz-<name>.txt`; prints the outcome counts and the time taken.
fn fuzz<S: Strategy>(name: &str, cases: u32, strategy: S, test: impl Fn(S::Value, &Tally) -> TestCaseResult)
where
    S::Value: std::fmt::Debug,
{
    let file: &'static str = Box::leak(format!("proptest-regressions/fuzz-{name}.txt").into_boxed_str());
    let mut cfg = config(cases);
    cfg.failure_persistence = Some(Box::new(FileFailurePersistence::Direct(file)));
    let cases = cfg.cases;
    let tally = Tally::default();
    let t0 = Instant::now();
    let result = TestRunner::new(cfg).run(&strategy, |v| test(v, &tally));
    println!("{name}: {cases} cases in {:.2} s", t0.elapsed().as_secs_f64());
    for (what, n) in tally.0.borrow().iter() {
        println!("  {n:>6}  {what}");
    }
    if let Err(e) = result {
        panic!("{name}: {e}");
    }
}

/// Arbitrary text, TOML-looking text, and the valid default with characters edited: both parsers return
/// Ok or an error naming the source, and what validates is physical.
#[test]
fn config_parsers_survive_arbitrary_text() {
    let text = prop_oneof![
        ".{0,200}",
        "([a-z_.]{1,12} ?= ?([0-9eE.+-]{1,10}|nan|inf|-inf|true|\"[a-z0-9]{0,6}\"|\\[[0-9., ]{0,20}\\])\n\
         |\\[{1,2}[a-z_]{1,8}\\]{1,2}\n){0,12}",
        (any::<usize>(), ".{0,4}", 0..8usize).prop_map(|(at, ins, del)| {
            let mut s: Vec<char> = RunConfig::default().to_toml().chars().collect();
            let at = at % s.len();
            let end = (at + del).min(s.len());
            s.splice(at..end, ins.chars());
            s.into_iter().collect::<String>()
        }),
    ];
    fuzz("text", 2048, text, |text, tally| {
        check_run_toml(&text, tally)?;
        check_campaign_toml(&text, tally)?;
        let campaign = format!("realizations = 2\n[[systems]]\nwidth = 13.3\nheight = 10\n[run]\n{text}");
        check_campaign_toml(&campaign, tally)
    });
}

/// The valid default run.toml with keys of the real key set set to random values of random TOML types
/// (NaN, ±inf, huge, negative, wrong types), keys or whole tables removed, unknown keys added: Ok or an
/// error naming the file or the key; what validates is physical.
#[test]
fn run_toml_mutations_validate_or_name_the_key() {
    fuzz("run-toml", 8192, edits(), |edits, tally| {
        let mut doc = default_doc();
        apply(&mut doc, &edits);
        match toml::to_string(&doc) {
            Ok(text) => check_run_toml(&text, tally),
            Err(_) => Ok(()),
        }
    });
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
    fuzz(
        "campaign-toml",
        2048,
        campaign_doc(),
        |doc, tally| match toml::to_string(&doc) {
            Ok(text) => check_campaign_toml(&text, tally),
            Err(_) => Ok(()),
        },
    );
}

/// Random bytes, bare or between the Parquet magic with a random footer length: an error naming the
/// file, for every schema.
#[test]
fn table_reader_rejects_random_bytes() {
    let input = (
        any::<usize>(),
        prop::collection::vec(any::<u8>(), 0..600),
        0..3u8,
        prop_oneof![Just(None), any::<u32>().prop_map(Some)],
    );
    fuzz(
        "random-bytes",
        2048,
        input,
        |(k, body, framing, footer_len), tally| {
            let all = schemas();
            let (name, s) = &all[k % all.len()];
            let mut bytes = Vec::new();
            if framing > 0 {
                bytes.extend_from_slice(b"PAR1");
            }
            bytes.extend_from_slice(&body);
            if framing > 1 {
                let n = footer_len.unwrap_or(body.len() as u32);
                bytes.extend_from_slice(&n.to_le_bytes());
                bytes.extend_from_slice(b"PAR1");
            }
            let read = check_read(&format!("random-{name}.parquet"), &bytes, s, tally)?;
            prop_assert!(read.is_none(), "random bytes read as a table");
            Ok(())
        },
    );
}

/// A valid file of each schema with 1–4 random byte flips (half of them in the footer), truncations,
/// insertions, overwrites or deletions: Ok (a table the reader promises) or an error naming the file;
/// the unmodified bytes read back whole.
#[test]
fn table_reader_survives_mutated_files() {
    let input = (any::<usize>(), prop::collection::vec(mutation(), 1..5));
    fuzz("mutated-files", 6144, input, |(k, mutations), tally| {
        let files = valid_files();
        let (name, s, valid, digest) = &files[k % files.len()];
        let mut bytes = valid.clone();
        for m in &mutations {
            mutate(&mut bytes, m);
        }
        let read = check_read(&format!("mutated-{name}.parquet"), &bytes, s, tally)?;
        if bytes == *valid {
            prop_assert_eq!(read.as_ref(), Some(digest));
        } else if let Some(d) = read {
            tally.add(if d == *digest {
                "  of which: the same values"
            } else {
                "  of which: other values (corruption not detected: no page checksums)"
            });
        }
        Ok(())
    });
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
    let t0 = Instant::now();
    let o = std::process::Command::new("sh")
        .args(["-c", &script])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(t0.elapsed() < Duration::from_secs(30), "took {:?}", t0.elapsed());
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

/// Flips one byte of file `k mod 24` of [`valid_files`] (the input proptest shrank a panic to, kept in
/// proptest-regressions/fuzz-mutated-files.txt) and asserts that reading it is an error naming the file.
fn assert_flip_is_an_error(k: usize, position: usize, mask: u8) {
    let files = valid_files();
    let (name, s, valid, _) = &files[k % files.len()];
    let mut bytes = valid.clone();
    let at = position % bytes.len();
    bytes[at] ^= mask;
    let path = scratch().join(format!("flip-{name}-{at}.parquet"));
    std::fs::write(&path, &bytes).unwrap();
    match std::panic::catch_unwind(|| Table::read(&path, s).map(|t| t.len())) {
        Err(_) => panic!(
            "Table::read panicked on {name} ({} bytes) with byte {at} ^ {mask}",
            bytes.len()
        ),
        Ok(r) => {
            let e = r.expect_err("a corrupt file read as a table");
            assert!(e.to_string().contains(&*path.to_string_lossy()), "{e}");
        }
    }
}

#[test]
fn table_reader_returns_an_error_for_a_flipped_dictionary_offset() {
    assert_flip_is_an_error(11517252204754554476, 14605333421286979387, 130);
}

#[test]
fn table_reader_returns_an_error_for_a_flipped_chunk_offset() {
    assert_flip_is_an_error(12648581684300694163, 5133695655845560067, 187);
}

#[test]
fn nominal_height_is_h_for_every_campaign_system() {
    let c = "realizations = 1\n[[systems]]\nwidth = 10.3\nheight = 30\n";
    let c = CampaignConfig::from_toml(c, "campaign.toml").unwrap();
    let job = &c.jobs(Path::new("root"))[0];
    assert_eq!(job.config.n_grains, 309);
    assert_eq!(job.config.nominal_height(), 30);
}
