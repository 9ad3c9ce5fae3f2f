//! One writer per run directory (and per campaign tree): an advisory lock on a `.lock` file inside it,
//! taken with flock(2) through `std::fs::File::try_lock`, so the kernel releases it when its holder exits
//! or is killed (a `kill -9` leaves no stale lock). The holder writes its pid, host and start time into
//! the file, so a second writer's error names who holds it and since when.
//!
//! Writers (`simulate`, `--resume`, `campaign`, `import`) take it exclusive; the per-run stages, which
//! only add their own files, take it shared, so several of them run at once (as `make -j` does) but never
//! beside a writer. The tree-level commands (`ensemble`, `plot`, `report`) hold [`TreeLocks`]: shared on
//! every run and table set they read, exclusive on the table set or figures directory they write.

use std::fs::{File, OpenOptions, TryLockError};
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// Name of the lock file inside a locked directory.
pub const LOCK_FILE: &str = ".lock";

/// Whether `path` is a lock file of this protocol (`.lock` in a directory, `.<name>.lock` beside a path):
/// part of the locking, not an output.
pub fn is_lock_file(path: &Path) -> bool {
    path.file_name()
        .and_then(|n| n.to_str())
        .is_some_and(|n| n.starts_with('.') && n.ends_with(".lock"))
}

/// A held lock; released when dropped (or when the process ends).
#[derive(Debug)]
pub struct DirLock {
    _file: File,
    /// The directory locked.
    pub dir: PathBuf,
}

/// Exclusive or shared.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Access {
    /// One holder, nobody else: writers.
    Exclusive,
    /// Any number of holders, no exclusive one.
    Shared,
}

fn host() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|s| s.trim().to_string())
        .unwrap_or_else(|_| "unknown host".into())
}

fn now() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs())
}

/// The holder recorded in a lock file: "pid 123 on host since 2026-12-21 10:00:00 UTC". A record left by
/// a holder that has ended on this host (a lock file outlives its holders) names nobody.
fn describe_holder(text: &str) -> String {
    let mut it = text.split_whitespace();
    match (it.next(), it.next(), it.next()) {
        (Some(pid), Some(host_), Some(since)) if host_ != host() || Path::new("/proc").join(pid).exists() => {
            let since = since.parse::<u64>().map_or_else(|_| since.to_string(), utc);
            format!("pid {pid} on {host_} since {since}")
        }
        _ => "another process (no holder recorded)".into(),
    }
}

/// Seconds since the epoch as `YYYY-MM-DD HH:MM:SS UTC` (civil-from-days, proleptic Gregorian).
fn utc(secs: u64) -> String {
    let (days, rem) = ((secs / 86_400) as i64, secs % 86_400);
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}-{m:02}-{d:02} {:02}:{:02}:{:02} UTC",
        rem / 3600,
        rem / 60 % 60,
        rem % 60
    )
}

/// Takes the lock of `dir` (which must exist) without waiting; when another process holds it in a way
/// that excludes `access`, the error names the directory and the holder.
pub fn lock_dir(dir: &Path, access: Access) -> Result<DirLock> {
    lock_at(&dir.join(LOCK_FILE), dir, access)
}

/// The lock of a path that is replaced whole rather than written in place (a run directory an import
/// builds elsewhere and renames into place, a layer's ensemble tables): the file `.<name>.lock` beside it.
pub fn lock_beside(path: &Path, access: Access) -> Result<DirLock> {
    let mut name = std::ffi::OsString::from(".");
    name.push(path.file_name().unwrap_or_default());
    name.push(".lock");
    lock_at(&path.with_file_name(name), path, access)
}

/// The locks a tree-level command holds until it ends: shared on what it reads, exclusive on what it
/// writes. Every lock is tried without waiting, so two commands never wait on each other.
#[derive(Debug, Default)]
pub struct TreeLocks(Vec<DirLock>);

impl TreeLocks {
    /// Shared locks on the runs read, so none is read while its writer (a simulation, a resume) runs.
    pub fn read_runs(&mut self, runs: &[PathBuf]) -> Result<()> {
        for r in runs {
            self.0.push(lock_dir(r, Access::Shared)?);
        }
        Ok(())
    }

    /// A shared lock on a table set (named by one of its files) that another command writes.
    pub fn read(&mut self, table: &Path) -> Result<()> {
        self.0.push(lock_beside(table, Access::Shared)?);
        Ok(())
    }

    /// The exclusive lock on a table set this command writes (named by one of its files).
    pub fn write(&mut self, table: &Path) -> Result<()> {
        self.0.push(lock_beside(table, Access::Exclusive)?);
        Ok(())
    }

    /// The exclusive lock on an output directory, created if missing.
    pub fn write_dir(&mut self, dir: &Path) -> Result<()> {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        self.0.push(lock_dir(dir, Access::Exclusive)?);
        Ok(())
    }
}

fn lock_at(path: &Path, dir: &Path, access: Access) -> Result<DirLock> {
    let path = path.to_path_buf();
    let mut file = OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .open(&path)
        .map_err(|e| Error::io(&path, e))?;
    let got = match access {
        Access::Exclusive => file.try_lock(),
        Access::Shared => file.try_lock_shared(),
    };
    match got {
        Ok(()) => {}
        Err(TryLockError::WouldBlock) => {
            let mut text = String::new();
            let _ = file.read_to_string(&mut text);
            return Err(Error::Locked {
                path: dir.to_path_buf(),
                holder: describe_holder(&text),
            });
        }
        Err(TryLockError::Error(e)) => return Err(Error::io(&path, e)),
    }
    // Every holder records itself (readers too, the last one standing for them all). Fixed-width fields,
    // so two readers writing at once leave one whole record, never a mix of two lengths.
    let record = format!("{:>10} {:<64} {:>20}\n", std::process::id(), host(), now());
    let written = file
        .seek(SeekFrom::Start(0))
        .and_then(|_| file.write_all(record.as_bytes()))
        .and_then(|()| file.set_len(record.len() as u64));
    written.map_err(|e| Error::io(&path, e))?;
    Ok(DirLock {
        _file: file,
        dir: dir.to_path_buf(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::TestDir;

    #[test]
    fn a_second_writer_is_refused_with_the_holder_named() {
        let d = TestDir::new("lock");
        let held = lock_dir(&d.0, Access::Exclusive).unwrap();
        // flock locks belong to the open file description: a second open in this process conflicts too.
        let e = lock_dir(&d.0, Access::Exclusive).unwrap_err().to_string();
        assert!(e.contains(&format!("pid {}", std::process::id())), "{e}");
        assert!(e.contains(&d.0.display().to_string()), "{e}");
        assert!(lock_dir(&d.0, Access::Shared).is_err());
        drop(held);
        let a = lock_dir(&d.0, Access::Shared).unwrap();
        let _b = lock_dir(&d.0, Access::Shared).unwrap();
        assert!(lock_dir(&d.0, Access::Exclusive).is_err());
        drop(a);
    }

    #[test]
    fn a_directory_to_come_is_locked_beside_it() {
        let d = TestDir::new("lock-future");
        let run = d.0.join("realization=0");
        let held = lock_beside(&run, Access::Exclusive).unwrap();
        assert!(d.0.join(".realization=0.lock").is_file() && !run.exists());
        let e = lock_beside(&run, Access::Exclusive).unwrap_err().to_string();
        assert!(e.contains("realization=0") && e.contains("in use by pid"), "{e}");
        drop(held);
        assert!(lock_beside(&run, Access::Exclusive).is_ok());
    }

    #[test]
    fn tree_readers_share_and_exclude_the_writer_of_what_they_read() {
        let d = TestDir::new("lock-tree");
        let (run, table) = (d.0.join("run"), d.0.join("ensemble_A.parquet"));
        std::fs::create_dir_all(&run).unwrap();
        let mut plot = TreeLocks::default();
        plot.read_runs(std::slice::from_ref(&run)).unwrap();
        plot.read(&table).unwrap();
        plot.write_dir(&d.0.join("figures")).unwrap();
        // A second reader of the same tables is welcome; their writer and a resume of the run are not.
        TreeLocks::default().read(&table).unwrap();
        let e = TreeLocks::default().write(&table).unwrap_err().to_string();
        assert!(e.contains("ensemble_A.parquet: in use by pid"), "{e}");
        assert!(lock_dir(&run, Access::Exclusive).is_err());
        assert!(TreeLocks::default().write_dir(&d.0.join("figures")).is_err());
        // Another layer's tables are free.
        TreeLocks::default()
            .write(&d.0.join("ensemble_B.parquet"))
            .unwrap();
        drop(plot);
        TreeLocks::default().write(&table).unwrap();
        assert!(is_lock_file(&d.0.join(".ensemble_A.parquet.lock")) && is_lock_file(&run.join(LOCK_FILE)));
        assert!(!is_lock_file(&table) && !is_lock_file(&d.0.join("ensemble.lock")));
    }

    #[test]
    fn holder_times_read_as_utc() {
        assert_eq!(utc(0), "1970-01-01 00:00:00 UTC");
        assert_eq!(utc(1_798_000_000), "2026-12-23 04:26:40 UTC");
        assert_eq!(
            describe_holder("42 node7 0\n"),
            "pid 42 on node7 since 1970-01-01 00:00:00 UTC"
        );
        // A holder of this host that has ended is not named (pids stay below 2^22 on Linux).
        let ended = format!("999999999 {} 0", host());
        assert_eq!(describe_holder(&ended), "another process (no holder recorded)");
        let alive = format!("{} {} 0", std::process::id(), host());
        assert!(describe_holder(&alive).starts_with("pid "));
    }
}
