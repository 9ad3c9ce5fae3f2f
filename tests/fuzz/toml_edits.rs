//! The TOML material the config fuzzers draw from: edge values, values of random types, and structured
//! edits of the valid default run.toml over its real key set.

use std::sync::OnceLock;

use proptest::prelude::*;
use tapas::run::config::RunConfig;

// ---------------------------------------------------------------------------------------------------------
// Values

/// Floats at the edges: zeros, ±1, NaN, ±inf, the extremes, subnormals, and anything.
pub fn edge_f64() -> impl Strategy<Value = f64> + Clone {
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
pub fn edge_i64() -> impl Strategy<Value = i64> + Clone {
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
pub fn value() -> impl Strategy<Value = toml::Value> + Clone {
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
pub fn default_doc() -> toml::Table {
    toml::from_str(&RunConfig::default().to_toml()).unwrap()
}

/// The real key set of run.toml: every table and every key, as paths, with its default value.
pub fn run_keys() -> &'static [(Vec<String>, toml::Value)] {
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
pub struct Typed {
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
pub enum Edit {
    /// Set the key at this index of the key set to a value of its own type.
    SetTyped(usize, Typed),
    /// Set the key (or table) at this index of the key set to a value of a random type.
    Set(usize, toml::Value),
    /// Remove the key (or the whole table).
    Remove(usize),
    /// Add a key that is not in the key set to the table of this key (top level for a top-level key).
    Extra(usize, String, toml::Value),
}

impl Edit {
    /// The kind of edit, as a tally label.
    pub fn kind(&self) -> &'static str {
        match self {
            Edit::SetTyped(..) => "edit: set a key to a value of its type",
            Edit::Set(..) => "edit: set a key to a value of any type",
            Edit::Remove(..) => "edit: remove a key or table",
            Edit::Extra(..) => "edit: add an unknown key",
        }
    }
}

pub fn edits() -> impl Strategy<Value = Vec<Edit>> {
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

pub fn apply(doc: &mut toml::Table, edits: &[Edit]) {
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
