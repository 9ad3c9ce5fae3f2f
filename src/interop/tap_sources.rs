//! Where an imported configuration's Γ and tap index come from (a CSV manifest or a file-name pattern),
//! and the per-tap steps and energies read from a LAMMPS log (`TAPRESULT` / `SETTLED` lines).

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

use super::lammps_dump::at_line;

/// One configuration to import: its dump file, which frame of that file, and its tap.
#[derive(Debug, Clone, PartialEq)]
pub struct Entry {
    /// The dump file.
    pub file: PathBuf,
    /// 0-based frame of that file.
    pub frame: usize,
    /// Global tap index.
    pub tap: u32,
    /// Γ of the tap.
    pub gamma: f64,
    /// Amplitude A, when the manifest gives it.
    pub amplitude: Option<f64>,
    /// ω, when the manifest gives it.
    pub omega: Option<f64>,
    /// Where the entry was declared (manifest line or file name), for errors.
    pub origin: String,
    /// `tap` numbers the taps within its Γ only (a `{k}` pattern): the run's order comes from the dumps'
    /// timesteps.
    pub within_gamma: bool,
}

/// Reads a manifest CSV: a header naming at least `file`, `gamma`, `tap` (optionally `amplitude`,
/// `omega`), one row per configuration; `#` starts a comment. Files are relative to the manifest's
/// directory. Rows naming the same file take its frames in order.
pub fn read_manifest(path: &Path) -> Result<Vec<Entry>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let base = path.parent().unwrap_or(Path::new("."));
    let mut header: Option<Vec<String>> = None;
    let mut out = Vec::new();
    let mut frames: HashMap<PathBuf, usize> = HashMap::new();
    for (k, raw) in text.lines().enumerate() {
        let n = k + 1;
        let l = raw.split('#').next().unwrap_or("").trim();
        if l.is_empty() {
            continue;
        }
        let cells: Vec<&str> = l.split(',').map(str::trim).collect();
        let Some(h) = &header else {
            let h: Vec<String> = cells.iter().map(|c| c.to_ascii_lowercase()).collect();
            for need in ["file", "gamma", "tap"] {
                if !h.iter().any(|c| c == need) {
                    return Err(at_line(
                        path,
                        n,
                        format!("header lacks column `{need}` (needs file, gamma, tap)"),
                    ));
                }
            }
            header = Some(h);
            continue;
        };
        if cells.len() != h.len() {
            return Err(at_line(
                path,
                n,
                format!("{} cells where the header has {}", cells.len(), h.len()),
            ));
        }
        let cell = |name: &str| h.iter().position(|c| c == name).map(|i| cells[i]);
        let num = |name: &str| -> Result<Option<f64>> {
            match cell(name) {
                None | Some("") => Ok(None),
                Some(v) => v
                    .parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite() && *x >= 0.0)
                    .map(Some)
                    .ok_or_else(|| at_line(path, n, format!("column `{name}`: `{v}` is not a number ≥ 0"))),
            }
        };
        let file = base.join(cell("file").unwrap_or_default());
        let tap_text = cell("tap").unwrap_or_default();
        let tap = tap_text.parse::<u32>().map_err(|_| {
            at_line(
                path,
                n,
                format!("column `tap`: `{tap_text}` is not an integer ≥ 0"),
            )
        })?;
        let gamma = num("gamma")?.ok_or_else(|| at_line(path, n, "column `gamma` is empty"))?;
        let slot = frames.entry(file.clone()).or_insert(0);
        out.push(Entry {
            file,
            frame: *slot,
            tap,
            gamma,
            amplitude: num("amplitude")?,
            omega: num("omega")?,
            within_gamma: false,
            origin: format!("{}: line {n}", path.display()),
        });
        *slot += 1;
    }
    if out.is_empty() {
        return Err(Error::Format {
            path: path.to_path_buf(),
            what: "no configuration listed (a header `file,gamma,tap` and one row per configuration)".into(),
        });
    }
    Ok(out)
}

/// A file-name pattern such as `cfg.G{gamma}.k{tap}.txt` (`{tap}`: the run's tap index) or
/// `cfg.G{gamma}.k{k}.txt` (`{k}`: the tap within its Γ, the run's order then taken from the dumps'
/// timesteps): literal text and the two placeholders.
#[derive(Debug, Clone, PartialEq)]
pub struct Pattern {
    text: String,
    parts: Vec<Part>,
}

#[derive(Debug, Clone, PartialEq)]
enum Part {
    Literal(String),
    Gamma,
    Tap,
    K,
}

impl Pattern {
    /// Parses a pattern; it must hold `{gamma}` once and one of `{tap}`, `{k}` once.
    pub fn parse(text: &str) -> Result<Pattern> {
        let bad = |why: &str| Error::Parameter {
            name: "--pattern".into(),
            value: text.into(),
            allowed: format!("a file name with `{{gamma}}` and one of `{{tap}}`, `{{k}}` once each ({why})"),
        };
        let mut parts = Vec::new();
        let mut rest = text;
        while let Some(open) = rest.find('{') {
            if open > 0 {
                parts.push(Part::Literal(rest[..open].into()));
            }
            let close = rest[open..].find('}').ok_or_else(|| bad("an unclosed `{`"))? + open;
            parts.push(match &rest[open + 1..close] {
                "gamma" => Part::Gamma,
                "tap" => Part::Tap,
                "k" => Part::K,
                other => return Err(bad(&format!("unknown placeholder `{{{other}}}`"))),
            });
            rest = &rest[close + 1..];
        }
        if !rest.is_empty() {
            parts.push(Part::Literal(rest.into()));
        }
        let count = |p: Part| parts.iter().filter(|q| **q == p).count();
        if count(Part::Gamma) != 1 || count(Part::Tap) + count(Part::K) != 1 {
            return Err(bad("each placeholder exactly once"));
        }
        if parts
            .windows(2)
            .any(|w| !matches!(w[0], Part::Literal(_)) && !matches!(w[1], Part::Literal(_)))
        {
            return Err(bad("text between the placeholders"));
        }
        Ok(Pattern {
            text: text.into(),
            parts,
        })
    }

    /// (Γ, tap) of a file name matching the pattern, or `None`.
    pub fn capture(&self, name: &str) -> Option<(f64, u32)> {
        let (mut gamma, mut tap) = (None, None);
        let mut rest = name;
        for (k, p) in self.parts.iter().enumerate() {
            match p {
                Part::Literal(l) => rest = rest.strip_prefix(l.as_str())?,
                Part::Gamma | Part::Tap | Part::K => {
                    // A placeholder ends where the next literal starts (the last one wherever the name does).
                    let end = match self.parts.get(k + 1) {
                        Some(Part::Literal(l)) if k + 2 == self.parts.len() => {
                            rest.strip_suffix(l.as_str())?.len()
                        }
                        Some(Part::Literal(l)) => rest.find(l.as_str())?,
                        _ => rest.len(),
                    };
                    let v = &rest[..end];
                    if *p == Part::Gamma {
                        gamma = Some(v.parse::<f64>().ok().filter(|g| g.is_finite() && *g >= 0.0)?);
                    } else {
                        tap = Some(v.parse::<u32>().ok()?);
                    }
                    rest = &rest[end..];
                }
            }
        }
        Some((gamma?, tap?)).filter(|_| rest.is_empty())
    }

    /// Whether the pattern numbers taps within each Γ (`{k}`).
    pub fn within_gamma(&self) -> bool {
        self.parts.contains(&Part::K)
    }

    /// One entry per file (directories are listed: their files matching the pattern, sorted); a file
    /// given by name that does not match is an error.
    pub fn entries(&self, inputs: &[PathBuf]) -> Result<Vec<Entry>> {
        let mut out = Vec::new();
        for input in inputs {
            let files = if input.is_dir() {
                let mut v: Vec<PathBuf> = std::fs::read_dir(input)
                    .map_err(|e| Error::io(input, e))?
                    .filter_map(|e| e.ok().map(|e| e.path()))
                    .filter(|p| p.is_file() && self.capture(&file_name(p)).is_some())
                    .collect();
                v.sort();
                v
            } else {
                vec![input.clone()]
            };
            for f in files {
                let (gamma, tap) = self.capture(&file_name(&f)).ok_or_else(|| Error::Format {
                    path: f.clone(),
                    what: format!("file name does not match --pattern `{}`", self.text),
                })?;
                out.push(Entry {
                    origin: f.display().to_string(),
                    file: f,
                    frame: 0,
                    tap,
                    gamma,
                    amplitude: None,
                    omega: None,
                    within_gamma: self.within_gamma(),
                });
            }
        }
        if out.is_empty() {
            return Err(Error::Parameter {
                name: "--pattern".into(),
                value: self.text.clone(),
                allowed: "a pattern matching at least one of the given files".into(),
            });
        }
        Ok(out)
    }
}

fn file_name(p: &Path) -> String {
    p.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// What a LAMMPS log says about the configuration stored at one timestep.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LogTap {
    /// Steps of the driven cycle.
    pub cycle_steps: u64,
    /// Steps after the cycle until the configuration was stored.
    pub settle_steps: u64,
    /// Steps after the cycle until the translational criterion held.
    pub static_steps: u64,
    /// Whether translational plus rotational KE fell below the threshold (`total_reached=1`).
    pub rotation_settled: Option<bool>,
    /// Mean translational KE per grain.
    pub ke_trans: Option<f64>,
    /// Mean rotational KE per grain.
    pub ke_rot: Option<f64>,
    /// Centre-of-mass height printed by the input (4 decimals).
    pub zcm: Option<f64>,
}

/// The `SETTLED step=…` and `TAPRESULT … s0=… ncyc=… steps_trans=… steps_total=…` lines of a log
/// (the convention of the reference inputs), keyed by the timestep at which the configuration was stored.
pub fn read_log(path: &Path) -> Result<HashMap<u64, LogTap>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let mut out = HashMap::new();
    for (k, l) in text.lines().enumerate() {
        let (settled, rest) = if let Some(r) = l.strip_prefix("SETTLED ") {
            (true, r)
        } else if let Some(r) = l.strip_prefix("TAPRESULT ") {
            (false, r)
        } else {
            continue;
        };
        let kv: HashMap<&str, &str> = rest
            .split_whitespace()
            .filter_map(|t| t.split_once('='))
            .collect();
        let int = |key: &str| -> Result<u64> {
            let v = kv
                .get(key)
                .ok_or_else(|| at_line(path, k + 1, format!("`{key}=` missing")))?;
            v.parse()
                .map_err(|_| at_line(path, k + 1, format!("`{key}={v}` is not an integer ≥ 0")))
        };
        let real = |key: &str| {
            kv.get(key)
                .and_then(|v| v.parse::<f64>().ok())
                .filter(|v| v.is_finite())
        };
        let mut t = LogTap {
            ke_trans: real("ketr"),
            ke_rot: real("kerot"),
            zcm: real("zcm"),
            ..LogTap::default()
        };
        let step = if settled {
            let s = int("step")?;
            (t.settle_steps, t.static_steps) = (s, s);
            s
        } else {
            let (s0, ncyc, trans, total) =
                (int("s0")?, int("ncyc")?, int("steps_trans")?, int("steps_total")?);
            t.cycle_steps = ncyc;
            t.settle_steps = total.saturating_sub(ncyc);
            t.static_steps = trans.saturating_sub(ncyc);
            t.rotation_settled = kv.get("total_reached").map(|v| *v == "1");
            s0 + total
        };
        out.insert(step, t);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pattern_captures_gamma_and_tap() {
        let p = Pattern::parse("cfg.G{gamma}.k{tap}.txt").unwrap();
        assert_eq!(p.capture("cfg.G12.5.k7.txt"), Some((12.5, 7)));
        assert_eq!(p.capture("cfg.G12.5.k7.txt.gz"), None);
        assert_eq!(p.capture("cfg.Gx.k7.txt"), None);
        let gz = Pattern::parse("cfg.G{gamma}.k{tap}.txt.gz").unwrap();
        assert_eq!(gz.capture("cfg.G3.k0.txt.gz"), Some((3.0, 0)));
        assert!(Pattern::parse("cfg{gamma}{tap}").is_err());
        assert!(Pattern::parse("cfg.{tap}").is_err());
    }
}
