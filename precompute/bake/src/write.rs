//! Atomic table writes. On Linux the bytes go to an unnamed temporary file in the target's
//! folder (`O_TMPFILE`), are flushed to disk, and only then get a name (`linkat` through
//! `/proc/self/fd`): straight under the target's name when there is no file there yet, else under
//! `<name>.tmp-<pid>` renamed over the target at once. A process killed while writing (even with
//! SIGKILL in the last milliseconds of a bake) leaves nothing behind: the kernel frees an
//! unnamed file with its last descriptor. Elsewhere, and on filesystems without `O_TMPFILE`, the
//! bytes go to `<name>.tmp-<pid>` beside the target, are flushed, and the file is renamed over the
//! target (a killed process may leave that `.tmp-<pid>` file behind; the next bake of the same
//! target removes stale temporaries of its own name). Either way a bake that fails or is killed
//! midway never leaves a partial table under the target name and never damages an existing one.
//! A program that handles Ctrl-C or SIGTERM calls [`remove_live_temporaries`] before it exits, so
//! that even a named temporary goes. After the rename (or link) the directory is synced too, so
//! that a power cut cannot leave the new name pointing at nothing.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

pub use crate::scene::uri::same_file;

/// The temporaries being written now; `closed` once they were removed for an exit.
struct Live {
    files: Vec<PathBuf>,
    closed: bool,
}

impl Live {
    const fn new() -> Self {
        Self {
            files: Vec::new(),
            closed: false,
        }
    }

    /// Registers `tmp` as being written; `false` once closed.
    fn register(&mut self, tmp: &Path) -> bool {
        if !self.closed {
            self.files.push(tmp.to_path_buf());
        }
        !self.closed
    }

    fn unregister(&mut self, tmp: &Path) {
        self.files.retain(|f| f != tmp);
    }

    /// Closes the registry and removes its files; returns those removed.
    fn remove_all(&mut self) -> Vec<PathBuf> {
        self.closed = true;
        std::mem::take(&mut self.files)
            .into_iter()
            .filter(|f| std::fs::remove_file(f).is_ok())
            .collect()
    }
}

static LIVE: Mutex<Live> = Mutex::new(Live::new());

fn live() -> std::sync::MutexGuard<'static, Live> {
    LIVE.lock().unwrap_or_else(|p| p.into_inner())
}

/// Removes every temporary file this process is writing now and refuses new writes; returns
/// the files removed. For a signal handler about to exit the process: a write that has not
/// started fails with an error instead of leaving a file behind. Any thread may call it.
pub fn remove_live_temporaries() -> Vec<PathBuf> {
    live().remove_all()
}

/// Syncs a directory (after a rename in it) where the platform allows it.
fn sync_dir(dir: &Path) -> std::io::Result<()> {
    #[cfg(unix)]
    {
        std::fs::File::open(dir)?.sync_all()
    }
    #[cfg(not(unix))]
    {
        let _ = dir;
        Ok(())
    }
}

/// An I/O error while writing a table, naming the file.
#[derive(Debug, thiserror::Error)]
#[error("{path}: {what}: {source}")]
pub struct WriteError {
    /// The file being written (the target, or its temporary).
    pub path: PathBuf,
    /// The step that failed.
    pub what: &'static str,
    /// The cause.
    pub source: std::io::Error,
}

/// The temporary file name used while writing `target` from this process.
pub fn temp_path(target: &Path) -> PathBuf {
    let name = target
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "table".into());
    target.with_file_name(format!("{name}.tmp-{}", std::process::id()))
}

/// Writes `bytes` to `target` atomically (an unnamed temporary file on Linux, else a named one;
/// `fsync`; link or rename into place). Creates the parent directory when missing.
pub fn write_atomic(target: &Path, bytes: &[u8]) -> Result<(), WriteError> {
    write_atomic_with(target, bytes, Temporary::Unnamed, &mut || {})
}

/// How [`write_atomic_with`] holds the bytes before they get the target's name.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Temporary {
    /// `O_TMPFILE` where the platform and filesystem have it, else [`Temporary::Named`].
    Unnamed,
    /// `<name>.tmp-<pid>` beside the target (the tests' way to reach the fallback).
    #[cfg_attr(not(test), allow(dead_code))]
    Named,
}

/// [`write_atomic`] with the kind of temporary and a hook called once the bytes are on disk,
/// just before they are named (the tests look at the folder there).
fn write_atomic_with(
    target: &Path,
    bytes: &[u8],
    temporary: Temporary,
    synced: &mut dyn FnMut(),
) -> Result<(), WriteError> {
    if let Some(dir) = target.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|source| WriteError {
            path: dir.to_path_buf(),
            what: "cannot create the output directory",
            source,
        })?;
    }
    remove_stale_temporaries(target);
    let dir = match target.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    #[cfg(target_os = "linux")]
    if temporary == Temporary::Unnamed {
        if let Some(result) = unnamed::write(dir, target, bytes, synced) {
            return result.and_then(|()| {
                sync_dir(dir).map_err(|source| WriteError {
                    path: dir.to_path_buf(),
                    what: "cannot sync the directory after the rename",
                    source,
                })
            });
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = temporary;
    write_named(dir, target, bytes, synced)
}

/// The portable path: the bytes under `<name>.tmp-<pid>`, `fsync`, rename over `target`.
fn write_named(
    dir: &Path,
    target: &Path,
    bytes: &[u8],
    synced: &mut dyn FnMut(),
) -> Result<(), WriteError> {
    let tmp = temp_path(target);
    if !live().register(&tmp) {
        return Err(exiting(tmp));
    }
    let result = (|| {
        let mut file = std::fs::File::create(&tmp).map_err(|source| WriteError {
            path: tmp.clone(),
            what: "cannot create the temporary file",
            source,
        })?;
        file.write_all(bytes)
            .and_then(|()| file.sync_all())
            .map_err(|source| WriteError {
                path: tmp.clone(),
                what: "cannot write the temporary file",
                source,
            })?;
        drop(file);
        synced();
        std::fs::rename(&tmp, target).map_err(|source| WriteError {
            path: target.to_path_buf(),
            what: "cannot rename the temporary file into place",
            source,
        })?;
        sync_dir(dir).map_err(|source| WriteError {
            path: dir.to_path_buf(),
            what: "cannot sync the directory after the rename",
            source,
        })
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    live().unregister(&tmp);
    result
}

/// The refusal of a write that starts while the process is exiting.
fn exiting(path: PathBuf) -> WriteError {
    WriteError {
        path,
        what: "not written: the process is exiting",
        source: std::io::Error::from(std::io::ErrorKind::Interrupted),
    }
}

/// Linux: an unnamed temporary (`O_TMPFILE`) named only once its bytes are on disk.
#[cfg(target_os = "linux")]
mod unnamed {
    use std::io::Write;
    use std::os::fd::AsRawFd;
    use std::path::Path;

    use rustix::fs::{AtFlags, Mode, OFlags, CWD};
    use rustix::io::Errno;

    use super::{exiting, live, temp_path, WriteError};

    /// Writes `bytes` to `target` through an unnamed file in `dir`; `None` when the platform
    /// cannot (no `O_TMPFILE` on this filesystem, no `/proc`): the caller falls back to a named
    /// temporary. Does not sync `dir`.
    pub(super) fn write(
        dir: &Path,
        target: &Path,
        bytes: &[u8],
        synced: &mut dyn FnMut(),
    ) -> Option<Result<(), WriteError>> {
        if !Path::new("/proc/self/fd").is_dir() {
            return None;
        }
        // 0o666 less the umask, as `File::create` gives a named file.
        let fd = rustix::fs::open(
            dir,
            OFlags::TMPFILE | OFlags::WRONLY | OFlags::CLOEXEC,
            Mode::from_raw_mode(0o666),
        )
        .ok()?;
        let mut file = std::fs::File::from(fd);
        if let Err(source) = file.write_all(bytes).and_then(|()| file.sync_all()) {
            return Some(Err(WriteError {
                path: target.to_path_buf(),
                what: "cannot write the table (unnamed temporary file)",
                source,
            }));
        }
        synced();
        let proc_path = format!("/proc/self/fd/{}", file.as_raw_fd());
        let link =
            |to: &Path| rustix::fs::linkat(CWD, &proc_path, CWD, to, AtFlags::SYMLINK_FOLLOW);
        if live().closed {
            return Some(Err(exiting(target.to_path_buf())));
        }
        // No file under the target's name yet: the link alone puts the table in place.
        match link(target) {
            Ok(()) => return Some(Ok(())),
            Err(Errno::EXIST) => {}
            // Linking refused here (a security module, an odd /proc): the named way.
            Err(_) => return None,
        }
        // Replacing a table: a name of its own for the instant between link and rename.
        let tmp = temp_path(target);
        if !live().register(&tmp) {
            return Some(Err(exiting(tmp)));
        }
        let result = link(&tmp)
            .map_err(|e| WriteError {
                path: tmp.clone(),
                what: "cannot create the temporary file",
                source: e.into(),
            })
            .and_then(|()| {
                std::fs::rename(&tmp, target).map_err(|source| {
                    let _ = std::fs::remove_file(&tmp);
                    WriteError {
                        path: target.to_path_buf(),
                        what: "cannot rename the temporary file into place",
                        source,
                    }
                })
            });
        live().unregister(&tmp);
        Some(result)
    }
}

/// Removes `<target>.tmp-<pid>` files whose process no longer runs (left by a killed bake).
/// Best effort: errors are ignored, and on systems without `/proc` only our own pid is removed.
fn remove_stale_temporaries(target: &Path) {
    let (Some(dir), Some(name)) = (target.parent(), target.file_name()) else {
        return;
    };
    let dir = if dir.as_os_str().is_empty() {
        Path::new(".")
    } else {
        dir
    };
    let prefix = format!("{}.tmp-", name.to_string_lossy());
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    let proc_known = Path::new("/proc/self").exists();
    for entry in entries.flatten() {
        let file_name = entry.file_name().to_string_lossy().into_owned();
        let Some(pid) = file_name.strip_prefix(&prefix) else {
            continue;
        };
        let Ok(pid) = pid.parse::<u32>() else {
            continue;
        };
        let dead = if pid == std::process::id() {
            true
        } else {
            proc_known && !Path::new(&format!("/proc/{pid}")).exists()
        };
        if dead {
            let _ = std::fs::remove_file(entry.path());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("facetlod-write-test-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn writes_replace_and_leave_no_temporary() {
        let dir = scratch("replace");
        let target = dir.join("a.facetlod");
        write_atomic(&target, b"first").unwrap();
        write_atomic(&target, b"second").unwrap();
        assert_eq!(std::fs::read(&target).unwrap(), b"second");
        let names: Vec<_> = std::fs::read_dir(&dir).unwrap().flatten().collect();
        assert_eq!(names.len(), 1, "only the table remains");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_failed_write_keeps_the_old_file() {
        let dir = scratch("fail");
        let target = dir.join("b.facetlod");
        write_atomic(&target, b"old").unwrap();
        // A directory where the temporary file should go makes the write fail.
        std::fs::create_dir_all(temp_path(&target)).unwrap();
        std::fs::write(temp_path(&target).join("x"), b"block").unwrap();
        assert!(write_atomic(&target, b"new").is_err());
        assert_eq!(std::fs::read(&target).unwrap(), b"old");
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// The names in `dir`, sorted.
    fn names(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    /// Whether `dir`'s filesystem takes `O_TMPFILE` (all of Linux's usual ones; overlayfs
    /// before Linux 6.6 does not, and the write falls back to a named temporary there).
    fn unnamed_supported(dir: &Path) -> bool {
        #[cfg(target_os = "linux")]
        {
            use rustix::fs::{Mode, OFlags};
            let ok = rustix::fs::open(
                dir,
                OFlags::TMPFILE | OFlags::WRONLY,
                Mode::from_raw_mode(0o600),
            )
            .is_ok();
            if !ok {
                eprintln!(
                    "{}: no O_TMPFILE here; only the fallback is checked",
                    dir.display()
                );
            }
            ok && Path::new("/proc/self/fd").is_dir()
        }
        #[cfg(not(target_os = "linux"))]
        {
            let _ = dir;
            false
        }
    }

    #[test]
    fn a_kill_after_the_bytes_are_written_leaves_no_temporary() {
        // The hook runs once the bytes are on disk and before they are named: where a SIGKILL
        // in the last milliseconds of a bake lands. On Linux nothing but the old table may be
        // in the folder then (an unnamed `O_TMPFILE`), for a new table and for a replaced one.
        let dir = scratch("unnamed");
        let target = dir.join("e.facetlod");
        let mut seen = Vec::new();
        write_atomic_with(&target, b"first", Temporary::Unnamed, &mut || {
            seen.push(names(&dir))
        })
        .unwrap();
        write_atomic_with(&target, b"second", Temporary::Unnamed, &mut || {
            seen.push(names(&dir))
        })
        .unwrap();
        assert_eq!(std::fs::read(&target).unwrap(), b"second");
        assert_eq!(names(&dir), vec!["e.facetlod"], "only the table remains");
        if unnamed_supported(&dir) {
            assert_eq!(
                seen,
                vec![vec![], vec!["e.facetlod".to_string()]],
                "nothing named before the link"
            );
        }
        // The portable fallback names its temporary (which a kill there would leave) and still
        // ends with the table alone.
        let mut named = Vec::new();
        write_atomic_with(&target, b"third", Temporary::Named, &mut || {
            named = names(&dir)
        })
        .unwrap();
        assert_eq!(
            named,
            vec![
                "e.facetlod".to_string(),
                format!("e.facetlod.tmp-{}", std::process::id())
            ]
        );
        assert_eq!(std::fs::read(&target).unwrap(), b"third");
        assert_eq!(names(&dir), vec!["e.facetlod"]);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[cfg(unix)]
    #[test]
    fn tables_get_the_same_permissions_either_way() {
        use std::os::unix::fs::PermissionsExt;
        let dir = scratch("mode");
        let (a, b) = (dir.join("a.facetlod"), dir.join("b.facetlod"));
        write_atomic_with(&a, b"x", Temporary::Unnamed, &mut || {}).unwrap();
        write_atomic_with(&b, b"x", Temporary::Named, &mut || {}).unwrap();
        let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode(&a), mode(&b));
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn live_temporaries_are_removed_on_request() {
        // A registry of its own: closing the process-wide one would stop the other tests'
        // writes.
        let dir = scratch("live");
        let tmp = dir.join("d.facetlod.tmp-live");
        std::fs::write(&tmp, b"partial").unwrap();
        let mut reg = Live::new();
        assert!(reg.register(&tmp));
        let done = dir.join("done.tmp");
        assert!(reg.register(&done));
        reg.unregister(&done);
        assert_eq!(reg.remove_all(), vec![tmp.clone()]);
        assert!(!tmp.exists());
        assert!(!reg.register(&dir.join("late.tmp")), "closed: no new write");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn stale_temporaries_of_dead_processes_are_removed() {
        let dir = scratch("stale");
        let target = dir.join("c.facetlod");
        // pid 0 never names a user process, and u32::MAX - 1 is above any pid_max.
        let stale = dir.join(format!("c.facetlod.tmp-{}", u32::MAX - 1));
        std::fs::write(&stale, b"partial").unwrap();
        write_atomic(&target, b"ok").unwrap();
        if Path::new("/proc/self").exists() {
            assert!(!stale.exists());
        }
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn same_file_sees_through_dot_dot_links_and_missing_folders() {
        let dir = scratch("same");
        let a = dir.join("a.glb");
        std::fs::write(&a, b"model").unwrap();
        let b = dir.join("b.glb");
        std::fs::write(&b, b"model").unwrap();
        assert!(same_file(&a, &a));
        assert!(!same_file(&a, &b), "equal bytes, different files");
        // `missing/..` is the folder itself once a write creates `missing`.
        assert!(same_file(&dir.join("missing/../a.glb"), &a));
        assert!(same_file(&dir.join("./a.glb"), &a));
        assert!(!same_file(&dir.join("new.facetlod"), &a));
        #[cfg(unix)]
        {
            let link = dir.join("hard.glb");
            std::fs::hard_link(&a, &link).unwrap();
            assert!(same_file(&link, &a));
            let sym = dir.join("sym.glb");
            std::os::unix::fs::symlink(&a, &sym).unwrap();
            assert!(same_file(&sym, &a));
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
