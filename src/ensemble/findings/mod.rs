//! The findings of Gago, Maza & Pugnaloni, Phys. Rev. E 91, 032207 (2015), measured on a campaign: each
//! claim of the paper (by section) as a number with its error and a verdict — reproduced, not
//! reproduced, or not resolved at this size (with what would resolve it).
//!
//! Every rule, threshold and its version are in [`rules`]; only points that pass the stationarity tests
//! enter ([`stationary`]). Errors are standard errors over realizations unless a finding says otherwise.

pub mod curves;
pub mod depth;
mod epsilon;
mod equivalence;
mod height;
mod layers;
pub mod rules;
pub mod stationary;
pub mod stats;
mod width;

pub use curves::{Axis, Curve, Q, System, read_systems};
pub use depth::{DepthProfile, read_depth_profiles};

/// What a measurement says about a claim.
#[derive(Debug, Clone, PartialEq)]
pub enum Verdict {
    /// The measurement shows the claim at the stated significance.
    Reproduced,
    /// The measurement contradicts the claim at the stated significance.
    NotReproduced,
    /// The error is too large to tell; the text says what would resolve it.
    NotResolved(String),
}

impl Verdict {
    /// The verdict as the report writes it.
    pub fn label(&self) -> String {
        match self {
            Verdict::Reproduced => "**reproduced**".into(),
            Verdict::NotReproduced => "**not reproduced**".into(),
            Verdict::NotResolved(what) => format!("**not resolved at this size** ({what})"),
        }
    }
    /// A short tag: `reproduced`, `not reproduced`, `not resolved`.
    pub fn tag(&self) -> &'static str {
        match self {
            Verdict::Reproduced => "reproduced",
            Verdict::NotReproduced => "not reproduced",
            Verdict::NotResolved(_) => "not resolved",
        }
    }
}

/// A table of a finding's measurements (Markdown-ready cells).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Detail {
    /// What the table shows.
    pub caption: String,
    /// Column headers.
    pub header: Vec<String>,
    /// Rows of cells.
    pub rows: Vec<Vec<String>>,
}

/// One finding of the paper, measured.
#[derive(Debug, Clone, PartialEq)]
pub struct Finding {
    /// `F1` … `F8`.
    pub id: &'static str,
    /// The paper's section.
    pub section: &'static str,
    /// The paper's statement.
    pub claim: &'static str,
    /// What was measured, in one line.
    pub measured: String,
    /// The headline value ± error.
    pub value: String,
    /// The verdict.
    pub verdict: Verdict,
    /// Tables behind the value.
    pub details: Vec<Detail>,
    /// Remarks (how the error was taken, what was left out).
    pub notes: Vec<String>,
    /// The measured numbers behind the value, by name: (name, value, error).
    pub numbers: Vec<(String, f64, f64)>,
}

impl Finding {
    /// The number `name` as (value, error).
    pub fn number(&self, name: &str) -> Option<(f64, f64)> {
        self.numbers.iter().find(|n| n.0 == name).map(|n| (n.1, n.2))
    }
}

impl Finding {
    fn unresolved(id: &'static str, section: &'static str, claim: &'static str, why: String) -> Finding {
        Finding {
            id,
            section,
            claim,
            measured: "–".into(),
            value: "–".into(),
            verdict: Verdict::NotResolved(why),
            details: Vec::new(),
            notes: Vec::new(),
            numbers: Vec::new(),
        }
    }
}

/// Everything the findings are computed from, read from stored tables only.
#[derive(Debug, Clone, Default)]
pub struct Inputs {
    /// Systems of the layer of the means (the paper: D = 10, T = 3).
    pub means: Vec<System>,
    /// Systems of the fluctuation layer (the paper: D = 10, T = 15).
    pub fluct: Vec<System>,
    /// The thickness sweep at the depth of the means: (T, systems), ascending T (F7; may be empty).
    pub thickness: Vec<(f64, Vec<System>)>,
    /// The flat (horizontal) layer at the depth and thickness of the means (F8; may be empty).
    pub flat: Vec<System>,
    /// −Tr Σ and −Σzz against depth per system (F6; may be empty).
    pub depth: Vec<DepthProfile>,
    /// Mean surface roughness per system (L, h, roughness), for F8.
    pub roughness: Vec<(f64, f64, f64)>,
}

/// Measures every finding F1–F8 on `inputs` (F1 and F4 in two parts each).
pub fn findings(inputs: &Inputs) -> Vec<Finding> {
    [
        height::f1_minimum(&inputs.means),
        width::f2_width(&inputs.means),
        width::f3_scaling(&inputs.fluct),
        epsilon::f4_epsilon(&inputs.means),
        layers::f5_syy(&inputs.means),
        depth::f6_pressure(&inputs.depth),
        layers::f7_thickness(&inputs.thickness),
        layers::f8_flat(&inputs.means, &inputs.flat, &inputs.roughness),
    ]
    .into_iter()
    .flatten()
    .collect()
}

/// One verdict from several (per height, per width): not reproduced when one is, reproduced when all
/// are, else the first unresolved; `none` when there are none.
fn combine(verdicts: Vec<Verdict>, none: Verdict) -> Verdict {
    if verdicts.is_empty() {
        none
    } else if verdicts.contains(&Verdict::NotReproduced) {
        Verdict::NotReproduced
    } else if verdicts.iter().all(|v| *v == Verdict::Reproduced) {
        Verdict::Reproduced
    } else {
        verdicts
            .into_iter()
            .find(|v| matches!(v, Verdict::NotResolved(_)))
            .expect("one unresolved")
    }
}

/// Systems grouped by a key (bits of h or of L), each group sorted by the other dimension.
fn group_by(systems: &[System], by_height: bool) -> Vec<Vec<&System>> {
    let mut groups: std::collections::BTreeMap<u64, Vec<&System>> = Default::default();
    for s in systems {
        let key = if by_height { s.height } else { s.width };
        groups.entry(key.to_bits()).or_default().push(s);
    }
    groups
        .into_values()
        .map(|mut g| {
            g.sort_by(|a, b| {
                let (ka, kb) = if by_height {
                    (a.width, b.width)
                } else {
                    (a.height, b.height)
                };
                ka.total_cmp(&kb)
            });
            g
        })
        .collect()
}

/// `0.8123 ± 0.0011` with a precision fitted to the error (two significant figures of it).
pub fn pm(value: f64, err: f64) -> String {
    if !value.is_finite() {
        return "–".into();
    }
    if !err.is_finite() || err <= 0.0 {
        return format!("{value:.4}");
    }
    let digits = (1 - err.log10().floor() as i32).clamp(0, 8) as usize;
    format!("{value:.digits$} ± {err:.digits$}")
}

/// A number to `d` decimals, or `–`.
fn num(v: f64, d: usize) -> String {
    if v.is_finite() {
        format!("{v:.d$}")
    } else {
        "–".into()
    }
}
