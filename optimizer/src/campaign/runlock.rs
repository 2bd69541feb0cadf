//! One process per run directory: an exclusive lock on `DIR/run.lock`, held for as long as a
//! campaign writes the directory (`quadcpg optimize`, Python's `Campaign`, the Ray driver).
//!
//! The lock is the operating system's advisory file lock (`flock` on Unix, `LockFileEx` on
//! Windows, through `std::fs::File::try_lock`), so it goes with the process however the process
//! ends: a campaign killed with SIGKILL leaves no lock behind, and its resume is not blocked.
//! While held, the file holds the holder's process id, which a refused second process names;
//! released, it is empty.

use std::fs::{File, OpenOptions, TryLockError};
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

use crate::error::OptimizerError;

/// The lock's file name in the run directory.
pub const LOCK: &str = "run.lock";

/// The held lock of one run directory; dropping it releases it.
#[derive(Debug)]
pub struct RunLock {
    file: File,
    path: PathBuf,
}

fn io(what: &str, path: &Path, e: std::io::Error) -> OptimizerError {
    OptimizerError::Io(format!("{}: cannot {what}: {e}", path.display()))
}

/// "run directory DIR is in use by process N", read from the lock file (its holder writes its id
/// there as soon as it holds it; a holder caught before it wrote is "another process").
fn in_use(dir: &Path, file: &mut File) -> OptimizerError {
    let mut text = String::new();
    let holder = match file
        .read_to_string(&mut text)
        .ok()
        .and_then(|_| text.trim().parse::<u32>().ok())
    {
        Some(pid) if pid == std::process::id() => format!(
            "process {pid} (this process: another campaign object still holds it; finish or drop it first)"
        ),
        Some(pid) => format!("process {pid}"),
        None => "another process".to_string(),
    };
    OptimizerError::Input(format!(
        "run directory {} is in use by {holder}; wait for it to end or stop it (its lock: {})",
        dir.display(),
        dir.join(LOCK).display()
    ))
}

impl RunLock {
    /// Takes the lock of the existing directory `dir` (creating `dir/run.lock` if missing), or
    /// refuses, naming the process that holds it.
    pub fn acquire(dir: &Path) -> Result<Self, OptimizerError> {
        let path = dir.join(LOCK);
        let mut file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(|e| io("open the lock", &path, e))?;
        match file.try_lock() {
            Ok(()) => {}
            Err(TryLockError::WouldBlock) => return Err(in_use(dir, &mut file)),
            Err(TryLockError::Error(e)) => return Err(io("lock", &path, e)),
        }
        let id = format!("{}\n", std::process::id());
        file.set_len(0)
            .and_then(|()| file.seek(SeekFrom::Start(0)))
            .and_then(|_| file.write_all(id.as_bytes()))
            .and_then(|()| file.flush())
            .map_err(|e| io("write the lock", &path, e))?;
        Ok(Self { file, path })
    }

    /// Refuses when another process (or another campaign object of this one) holds `dir`'s lock;
    /// creates nothing (a directory without a lock file is free).
    pub fn check_free(dir: &Path) -> Result<(), OptimizerError> {
        let path = dir.join(LOCK);
        let Ok(mut file) = File::open(&path) else {
            return Ok(());
        };
        match file.try_lock() {
            Ok(()) => {
                let _ = file.unlock();
                Ok(())
            }
            Err(TryLockError::WouldBlock) => Err(in_use(dir, &mut file)),
            Err(TryLockError::Error(e)) => Err(io("lock", &path, e)),
        }
    }

    /// The lock file's path.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Drop for RunLock {
    /// Empties the file (no holder), then unlocks; closing the file would release it anyway.
    fn drop(&mut self) {
        let _ = self.file.set_len(0);
        let _ = self.file.unlock();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("quadcpg-runlock-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn a_second_lock_on_one_directory_is_refused_naming_the_holder_until_the_first_is_dropped() {
        let d = scratch("second");
        let first = RunLock::acquire(&d).unwrap();
        let pid = std::process::id().to_string();
        assert_eq!(std::fs::read_to_string(first.path()).unwrap().trim(), pid);
        for e in [
            RunLock::acquire(&d).unwrap_err(),
            RunLock::check_free(&d).unwrap_err(),
        ] {
            let m = e.to_string();
            assert!(matches!(e, OptimizerError::Input(_)), "{m}");
            assert!(
                m.contains("is in use by process") && m.contains(&pid),
                "{m}"
            );
            assert!(m.contains(&d.display().to_string()), "{m}");
        }
        drop(first);
        assert_eq!(
            std::fs::read_to_string(d.join(LOCK)).unwrap(),
            "",
            "released: empty"
        );
        RunLock::check_free(&d).unwrap();
        let again = RunLock::acquire(&d).unwrap();
        drop(again);
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn checking_a_directory_without_a_lock_file_creates_nothing() {
        let d = scratch("free");
        RunLock::check_free(&d).unwrap();
        RunLock::check_free(&d.join("missing")).unwrap();
        assert_eq!(std::fs::read_dir(&d).unwrap().count(), 0);
        let _ = std::fs::remove_dir_all(&d);
    }
}
