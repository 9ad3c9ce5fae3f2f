//! Reader of LAMMPS and LIGGGHTS text dumps (`dump custom`, `dump local`, `write_dump`, plain or gzip):
//! frames of named numeric columns, every error naming the file and the line.

use std::io::Read;
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// What a frame lists: atoms (`ITEM: ATOMS`) or local entries such as contacts (`ITEM: ENTRIES`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FrameKind {
    /// `dump custom` / `write_dump … custom`: one row per atom.
    Atoms,
    /// `dump local` / `write_dump … local`: one row per local datum (a pair, a contact).
    Local,
}

/// One frame of a dump file.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// The file it was read from.
    pub path: PathBuf,
    /// 1-based line of its `ITEM: TIMESTEP`.
    pub line: usize,
    /// 1-based line of its `ITEM: ATOMS` or `ITEM: ENTRIES` header.
    pub header_line: usize,
    /// Atoms or local entries.
    pub kind: FrameKind,
    /// The LAMMPS timestep.
    pub timestep: u64,
    /// Box bounds lo, hi per axis (absent in frames without `ITEM: BOX BOUNDS`).
    pub bounds: Option<[[f64; 2]; 3]>,
    /// Column names as in the header.
    pub columns: Vec<String>,
    /// Values, row after row (`rows × columns.len()`).
    pub values: Vec<f64>,
}

impl Frame {
    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.values.len() / self.columns.len().max(1)
    }
    /// Index of column `name`.
    pub fn column(&self, name: &str) -> Option<usize> {
        self.columns.iter().position(|c| c == name)
    }
    /// Value of row `row`, column index `c`.
    pub fn get(&self, row: usize, c: usize) -> f64 {
        self.values[row * self.columns.len() + c]
    }
    /// 1-based file line of data row `row`.
    pub fn row_line(&self, row: usize) -> usize {
        self.header_line + 1 + row
    }
    /// An error at `line` of this frame's file.
    pub fn error(&self, line: usize, what: impl std::fmt::Display) -> Error {
        at_line(&self.path, line, what)
    }
}

/// A [`Error::Format`] naming `path` and its 1-based `line`.
pub fn at_line(path: &Path, line: usize, what: impl std::fmt::Display) -> Error {
    Error::Format {
        path: path.to_path_buf(),
        what: format!("line {line}: {what}"),
    }
}

/// The bytes of `path`, gunzipped when the name ends in `.gz` or the content starts with the gzip magic.
pub fn read_bytes(path: &Path) -> Result<Vec<u8>> {
    let raw = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    gunzip(path, raw)
}

/// `raw` (the bytes of `path`) gunzipped when they start with the gzip magic, else as they are.
pub fn gunzip(path: &Path, raw: Vec<u8>) -> Result<Vec<u8>> {
    if raw.starts_with(&[0x1f, 0x8b]) {
        let mut out = Vec::new();
        flate2::read::MultiGzDecoder::new(raw.as_slice())
            .read_to_end(&mut out)
            .map_err(|e| Error::Format {
                path: path.to_path_buf(),
                what: format!("gzip stream damaged or truncated: {e}"),
            })?;
        return Ok(out);
    }
    Ok(raw)
}

/// Every frame of the dump file `path`, in file order.
pub fn read_frames(path: &Path) -> Result<Vec<Frame>> {
    let bytes = read_bytes(path)?;
    parse_frames(path, &bytes)
}

/// Lines with their 1-based numbers.
struct Lines<'a> {
    path: &'a Path,
    inner: std::iter::Enumerate<std::str::Lines<'a>>,
    last: usize,
}

impl<'a> Lines<'a> {
    fn next(&mut self) -> Option<(usize, &'a str)> {
        let (k, l) = self.inner.next()?;
        self.last = k + 1;
        Some((k + 1, l))
    }
    /// The next line, or an error saying what was expected at the end of the file.
    fn expect(&mut self, what: &str) -> Result<(usize, &'a str)> {
        let last = self.last;
        self.next().ok_or_else(|| {
            at_line(
                self.path,
                last + 1,
                format!("end of file where {what} was expected (truncated dump)"),
            )
        })
    }
}

fn number<T: std::str::FromStr>(path: &Path, line: usize, text: &str, what: &str) -> Result<T> {
    text.trim()
        .parse()
        .map_err(|_| at_line(path, line, format!("`{}` is not {what}", text.trim())))
}

/// Parses the frames of a dump held in `bytes` (already decompressed); `path` names it in errors.
pub fn parse_frames(path: &Path, bytes: &[u8]) -> Result<Vec<Frame>> {
    let text = std::str::from_utf8(bytes).map_err(|e| Error::Format {
        path: path.to_path_buf(),
        what: format!("not a text dump (invalid UTF-8 at byte {})", e.valid_up_to()),
    })?;
    let mut lines = Lines {
        path,
        inner: text.lines().enumerate(),
        last: 0,
    };
    let mut frames = Vec::new();
    while let Some((n, l)) = lines.next() {
        if l.trim().is_empty() {
            continue;
        }
        if l.trim() != "ITEM: TIMESTEP" {
            return Err(at_line(
                path,
                n,
                format!("`{}` where `ITEM: TIMESTEP` was expected", l.trim()),
            ));
        }
        frames.push(parse_frame(&mut lines, n)?);
    }
    if frames.is_empty() {
        return Err(Error::Format {
            path: path.to_path_buf(),
            what: "no frame (an empty file, not a LAMMPS dump)".into(),
        });
    }
    Ok(frames)
}

fn parse_frame(lines: &mut Lines, start: usize) -> Result<Frame> {
    let path = lines.path;
    let (n, l) = lines.expect("the timestep")?;
    let timestep: u64 = number(path, n, l, "a timestep (an integer ≥ 0)")?;
    let mut rows: Option<usize> = None;
    let mut bounds = None;
    loop {
        let (n, l) = lines.expect("an `ITEM:` line")?;
        let item = l.trim();
        if item == "ITEM: NUMBER OF ATOMS" || item == "ITEM: NUMBER OF ENTRIES" {
            let (n, l) = lines.expect("the number of rows")?;
            rows = Some(number(path, n, l, "a row count (an integer ≥ 0)")?);
        } else if item.starts_with("ITEM: BOX BOUNDS") {
            let mut b = [[0.0; 2]; 3];
            for axis in &mut b {
                let (n, l) = lines.expect("a box bounds line")?;
                let v: Vec<&str> = l.split_ascii_whitespace().collect();
                if v.len() < 2 {
                    return Err(at_line(path, n, "box bounds line with fewer than 2 values"));
                }
                for (slot, t) in axis.iter_mut().zip(&v) {
                    *slot = number(path, n, t, "a number")?;
                }
            }
            bounds = Some(b);
        } else if item == "ITEM: TIME" || item == "ITEM: UNITS" {
            lines.expect("the value of the item above")?;
        } else if let Some(rest) = item
            .strip_prefix("ITEM: ATOMS")
            .map(|r| (FrameKind::Atoms, r))
            .or_else(|| item.strip_prefix("ITEM: ENTRIES").map(|r| (FrameKind::Local, r)))
        {
            let (kind, names) = rest;
            let count = rows.ok_or_else(|| at_line(path, n, "column header before `ITEM: NUMBER OF …`"))?;
            return parse_rows(lines, start, n, kind, names, count, timestep, bounds);
        } else {
            return Err(at_line(path, n, format!("unknown item `{item}`")));
        }
    }
}

#[allow(clippy::too_many_arguments)]
fn parse_rows(
    lines: &mut Lines,
    start: usize,
    header_line: usize,
    kind: FrameKind,
    names: &str,
    count: usize,
    timestep: u64,
    bounds: Option<[[f64; 2]; 3]>,
) -> Result<Frame> {
    let path = lines.path;
    let columns: Vec<String> = names.split_ascii_whitespace().map(str::to_string).collect();
    if columns.is_empty() {
        return Err(at_line(path, header_line, "no column names after the item"));
    }
    if let Some((k, c)) = columns
        .iter()
        .enumerate()
        .find(|(k, c)| columns[..*k].contains(c))
    {
        return Err(at_line(
            path,
            header_line,
            format!("column `{c}` listed twice (at {k})"),
        ));
    }
    let width = columns.len();
    let mut values = Vec::with_capacity(count * width);
    for row in 0..count {
        let Some((n, l)) = lines.next() else {
            return Err(at_line(
                path,
                lines.last + 1,
                format!("frame of line {start} truncated: end of file after {row} of {count} rows"),
            ));
        };
        let before = values.len();
        for (c, t) in l.split_ascii_whitespace().enumerate() {
            if c >= width {
                break;
            }
            let v: f64 = t
                .parse()
                .map_err(|_| at_line(path, n, format!("column `{}`: `{t}` is not a number", columns[c])))?;
            if !v.is_finite() {
                return Err(at_line(
                    path,
                    n,
                    format!("column `{}`: {t} is not finite", columns[c]),
                ));
            }
            values.push(v);
        }
        let got = l.split_ascii_whitespace().count();
        if got != width || values.len() - before != width {
            let what = if l.trim_start().starts_with("ITEM:") {
                format!(
                    "frame of line {start} truncated: `{}` after {row} of {count} rows",
                    l.trim()
                )
            } else {
                format!("{got} values where the header (line {header_line}) has {width} columns")
            };
            return Err(at_line(path, n, what));
        }
    }
    Ok(Frame {
        path: path.to_path_buf(),
        line: start,
        header_line,
        kind,
        timestep,
        bounds,
        columns,
        values,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const TWO_FRAMES: &str = "ITEM: TIMESTEP\n100\nITEM: NUMBER OF ATOMS\n2\nITEM: BOX BOUNDS ff ff ff\n0 10\n0 1.1\n-1 20\nITEM: ATOMS id x y z\n2 1.5 0.5 0.5\n1 3.5 0.55 0.5\nITEM: TIMESTEP\n200\nITEM: NUMBER OF ENTRIES\n1\nITEM: ENTRIES c_p[1] c_p[2]\n1 2\n";

    #[test]
    fn reads_atoms_and_local_frames() {
        let f = parse_frames(Path::new("d.txt"), TWO_FRAMES.as_bytes()).unwrap();
        assert_eq!(f.len(), 2);
        assert_eq!(
            (f[0].kind, f[0].timestep, f[0].rows()),
            (FrameKind::Atoms, 100, 2)
        );
        assert_eq!(f[0].get(1, f[0].column("x").unwrap()), 3.5);
        assert_eq!(f[0].bounds.unwrap()[2], [-1.0, 20.0]);
        assert_eq!(f[0].row_line(1), 11);
        assert_eq!(
            (f[1].kind, f[1].line, f[1].columns.len()),
            (FrameKind::Local, 12, 2)
        );
    }

    #[test]
    fn errors_name_the_line() {
        let cut = &TWO_FRAMES[..TWO_FRAMES.find("1 3.5").unwrap()];
        let e = parse_frames(Path::new("d.txt"), cut.as_bytes())
            .unwrap_err()
            .to_string();
        assert!(e.contains("d.txt: line 11") && e.contains("truncated"), "{e}");
        let bad = TWO_FRAMES.replace("3.5 0.55", "3.5 x");
        let e = parse_frames(Path::new("d.txt"), bad.as_bytes())
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 11: column `y`: `x` is not a number"), "{e}");
        let nan = TWO_FRAMES.replace("3.5 0.55", "nan 0.55");
        let e = parse_frames(Path::new("d.txt"), nan.as_bytes())
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 11: column `x`"), "{e}");
    }

    #[test]
    fn reads_gzip() {
        use std::io::Write;
        let dir = std::env::temp_dir().join(format!("tapas-dump-gz-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("d.txt.gz");
        let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
        gz.write_all(TWO_FRAMES.as_bytes()).unwrap();
        std::fs::write(&p, gz.finish().unwrap()).unwrap();
        assert_eq!(read_frames(&p).unwrap().len(), 2);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
