//! One writer per run directory (and per campaign tree): an advisory lock on a `.lock` file inside it,
//! taken with flock(2) through `std::fs::File::try_lock`, so the kernel releases it when its holder exits
//! or is killed (a `kill -9` leaves no stale lock). The holder writes its pid, host and start time into
//! the file, so a second writer's error names who holds it and since when.
//!
//! Writers (`simulate`, `--resume`, `campaign`, `import`) take it exclusive; the stages that only add
//! their own files (the per-run stages, `ensemble`, `plot`, `report`) take it shared, so several of them
//! run at once (as `make -j` does) but never beside a writer.

use std::fs::{File, OpenOptions, TryLockError};
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// Name of the lock file inside a locked directory.
pub const LOCK_FILE: &str = ".lock";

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

/// The holder recorded in a lock file: "pid 123 on host since 2026-12-21 10:00:00 UTC".
fn describe_holder(text: &str) -> String {
    let mut it = text.split_whitespace();
    match (it.next(), it.next(), it.next()) {
        (Some(pid), Some(host), Some(since)) => {
            let since = since.parse::<u64>().map_or_else(|_| since.to_string(), utc);
            format!("pid {pid} on {host} since {since}")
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

/// The lock of a directory that does not exist yet (an import builds it elsewhere and renames it into
/// place): the file `.<name>.lock` beside it.
pub fn lock_future_dir(dir: &Path, access: Access) -> Result<DirLock> {
    let mut name = std::ffi::OsString::from(".");
    name.push(dir.file_name().unwrap_or_default());
    name.push(".lock");
    lock_at(&dir.with_file_name(name), dir, access)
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
    if access == Access::Exclusive {
        let record = format!("{} {} {}\n", std::process::id(), host(), now());
        let written = file
            .set_len(0)
            .and_then(|()| file.seek(SeekFrom::Start(0)))
            .and_then(|_| file.write_all(record.as_bytes()));
        written.map_err(|e| Error::io(&path, e))?;
    }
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
        let held = lock_future_dir(&run, Access::Exclusive).unwrap();
        assert!(d.0.join(".realization=0.lock").is_file() && !run.exists());
        let e = lock_future_dir(&run, Access::Exclusive).unwrap_err().to_string();
        assert!(e.contains("realization=0") && e.contains("in use by pid"), "{e}");
        drop(held);
        assert!(lock_future_dir(&run, Access::Exclusive).is_ok());
    }

    #[test]
    fn holder_times_read_as_utc() {
        assert_eq!(utc(0), "1970-01-01 00:00:00 UTC");
        assert_eq!(utc(1_798_000_000), "2026-12-23 04:26:40 UTC");
        assert_eq!(
            describe_holder("42 node7 0\n"),
            "pid 42 on node7 since 1970-01-01 00:00:00 UTC"
        );
    }
}
