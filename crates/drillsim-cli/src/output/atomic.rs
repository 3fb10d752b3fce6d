//! Files that appear whole or not at all: under a failed write, a full disk, and SIGINT or
//! SIGTERM.
//!
//! Every file is first written completely under a hidden temporary name in its own directory
//! (`.name.tmp-PID-N`) and then renamed into place. A set of files (one run's CSV, JSON and
//! pictures) is staged whole before any of it is renamed, and the renames follow in one burst
//! under a lock, so the set on disk is the previous one or the new one, never a mix.
//!
//! [`install_signal_cleanup`] starts a thread that, on SIGINT or SIGTERM, takes the same lock,
//! removes every temporary file in flight (and an output folder the run made and left empty)
//! and exits with 128 + the signal number. A signal during a burst of renames therefore waits
//! for the burst, which takes microseconds; a signal at any other time loses nothing finished.
//! A temporary is created under the lock too, so none can appear after the handler has looked.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Mutex, MutexGuard};

/// What a signal must clean up: temporaries being written, folders to remove if still empty.
struct Pending {
    temporaries: Vec<PathBuf>,
    empty_folders: Vec<PathBuf>,
}

static PENDING: Mutex<Pending> = Mutex::new(Pending {
    temporaries: Vec::new(),
    empty_folders: Vec::new(),
});

static NEXT: AtomicU64 = AtomicU64::new(0);

/// The lock, also after a panic on another thread (the lists stay meaningful).
fn pending() -> MutexGuard<'static, Pending> {
    PENDING.lock().unwrap_or_else(|e| e.into_inner())
}

/// Starts the thread that cleans up on SIGINT and SIGTERM (see the module docs).
#[cfg(unix)]
pub fn install_signal_cleanup() -> std::io::Result<()> {
    use signal_hook::consts::{SIGINT, SIGTERM};
    let mut signals = signal_hook::iterator::Signals::new([SIGINT, SIGTERM])?;
    std::thread::Builder::new()
        .name("signal-cleanup".into())
        .spawn(move || {
            if let Some(signal) = signals.forever().next() {
                let p = pending();
                for t in &p.temporaries {
                    let _ = std::fs::remove_file(t);
                }
                for d in &p.empty_folders {
                    let _ = std::fs::remove_dir(d);
                }
                let name = if signal == SIGINT { "SIGINT" } else { "SIGTERM" };
                eprintln!(
                    "drillsim: interrupted by {name}; unfinished output removed, finished files left as they were"
                );
                // Exits while holding the lock: no rename can follow the clean-up.
                std::process::exit(128 + signal);
            }
        })?;
    Ok(())
}

/// Without Unix signals there is nothing to install; failed writes still clean up.
#[cfg(not(unix))]
pub fn install_signal_cleanup() -> std::io::Result<()> {
    Ok(())
}

/// An output folder made by this process, removed if a signal arrives while it is empty.
/// Dropping the guard forgets it.
pub struct FolderGuard(PathBuf);

impl FolderGuard {
    /// Registers `dir` (made by the caller just before).
    pub fn new(dir: &Path) -> FolderGuard {
        pending().empty_folders.push(dir.to_path_buf());
        FolderGuard(dir.to_path_buf())
    }
}

impl Drop for FolderGuard {
    fn drop(&mut self) {
        let mut p = pending();
        if let Some(i) = p.empty_folders.iter().rposition(|d| *d == self.0) {
            p.empty_folders.swap_remove(i);
        }
    }
}

/// A file written whole under its temporary name, not yet in place.
struct Staged {
    temporary: PathBuf,
    destination: PathBuf,
}

/// A fresh temporary beside `destination`, registered for the signal clean-up.
fn create_temporary(destination: &Path) -> std::io::Result<(Staged, std::fs::File)> {
    let dir = destination.parent().unwrap_or(Path::new("."));
    let name = destination
        .file_name()
        .and_then(|n| n.to_str())
        .unwrap_or("out");
    let temporary = dir.join(format!(
        ".{name}.tmp-{}-{}",
        std::process::id(),
        NEXT.fetch_add(1, Ordering::Relaxed)
    ));
    let file = {
        let mut p = pending();
        let f = std::fs::File::create(&temporary)?;
        p.temporaries.push(temporary.clone());
        f
    };
    Ok((
        Staged {
            temporary,
            destination: destination.to_path_buf(),
        },
        file,
    ))
}

/// Writes `bytes` under a fresh temporary name beside `destination`.
fn stage(destination: &Path, bytes: &[u8]) -> std::io::Result<Staged> {
    let (staged, mut file) = create_temporary(destination)?;
    match file.write_all(bytes).and_then(|()| file.sync_all()) {
        Ok(()) => Ok(staged),
        Err(e) => {
            discard(std::slice::from_ref(&staged));
            Err(e)
        }
    }
}

/// Removes staged temporaries and forgets them.
fn discard(staged: &[Staged]) {
    let mut p = pending();
    for s in staged {
        let _ = std::fs::remove_file(&s.temporary);
        p.temporaries.retain(|t| *t != s.temporary);
    }
}

/// Writes every (path, bytes) whole, then renames them all into place in one burst and
/// removes the `stale` paths (files of an older set that the new set does not have). On any
/// failure no temporary file is left; a failure before the burst leaves the old set as it was.
pub fn write_set(files: &[(PathBuf, &[u8])], stale: &[PathBuf]) -> anyhow::Result<()> {
    write_set_with(vec![], files, stale)
}

/// A file written in pieces under its temporary name (a long replay's time series, which is
/// never held in memory whole), put in place with a set by [`write_set_with`]; dropped
/// unfinished, its temporary is removed.
pub struct StreamedFile {
    staged: Option<Staged>,
    writer: Option<std::io::BufWriter<std::fs::File>>,
}

impl StreamedFile {
    /// Creates the temporary of `destination`.
    pub fn create(destination: &Path) -> anyhow::Result<StreamedFile> {
        let (staged, file) = create_temporary(destination)
            .map_err(|e| anyhow::anyhow!("cannot write '{}': {e}", destination.display()))?;
        Ok(StreamedFile {
            staged: Some(staged),
            writer: Some(std::io::BufWriter::with_capacity(1 << 16, file)),
        })
    }

    /// Where to write.
    pub fn writer(&mut self) -> &mut std::io::BufWriter<std::fs::File> {
        self.writer.as_mut().expect("open until committed")
    }

    /// Flushes and syncs the file: it is ready to be renamed.
    fn finish(&mut self) -> anyhow::Result<Staged> {
        let staged = self.staged.take().expect("finished once");
        let w = self.writer.take().expect("finished once");
        let done = w
            .into_inner()
            .map_err(|e| e.into_error())
            .and_then(|f| f.sync_all());
        match done {
            Ok(()) => Ok(staged),
            Err(e) => {
                let path = staged.destination.display().to_string();
                discard(std::slice::from_ref(&staged));
                Err(anyhow::anyhow!("cannot write '{path}': {e}"))
            }
        }
    }
}

impl Drop for StreamedFile {
    fn drop(&mut self) {
        self.writer.take();
        if let Some(s) = self.staged.take() {
            discard(std::slice::from_ref(&s));
        }
    }
}

/// [`write_set`] with files already written in pieces: all of them renamed in one burst.
pub fn write_set_with(
    streamed: Vec<StreamedFile>,
    files: &[(PathBuf, &[u8])],
    stale: &[PathBuf],
) -> anyhow::Result<()> {
    let mut staged = Vec::with_capacity(files.len() + streamed.len());
    for mut f in streamed {
        match f.finish() {
            Ok(s) => staged.push(s),
            Err(e) => {
                discard(&staged);
                return Err(e);
            }
        }
    }
    for (path, bytes) in files {
        match stage(path, bytes) {
            Ok(s) => staged.push(s),
            Err(e) => {
                discard(&staged);
                anyhow::bail!("cannot write '{}': {e}", path.display());
            }
        }
    }
    let mut p = pending();
    let mut failed = None;
    for s in &staged {
        if failed.is_none() {
            if let Err(e) = std::fs::rename(&s.temporary, &s.destination) {
                failed = Some(anyhow::anyhow!(
                    "cannot write '{}': {e}",
                    s.destination.display()
                ));
            }
        }
        if failed.is_some() {
            let _ = std::fs::remove_file(&s.temporary);
        }
        p.temporaries.retain(|t| *t != s.temporary);
    }
    if let Some(e) = failed {
        return Err(e);
    }
    for old in stale {
        if old.is_file() {
            let _ = std::fs::remove_file(old);
        }
    }
    Ok(())
}

/// Writes one file whole: the previous content or the new one, never a part.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    write_set(&[(path.to_path_buf(), bytes)], &[])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("drillsim-atomic-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn listing(d: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn a_set_replaces_the_old_one_and_its_stale_files() {
        let d = scratch("set");
        write_set(
            &[(d.join("a"), b"old a"), (d.join("extra"), b"old extra")],
            &[],
        )
        .unwrap();
        write_set(&[(d.join("a"), b"new a")], &[d.join("extra")]).unwrap();
        assert_eq!(listing(&d), ["a"]);
        assert_eq!(std::fs::read(d.join("a")).unwrap(), b"new a");
        assert!(!pending().temporaries.iter().any(|t| t.starts_with(&d)));
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn a_failed_write_leaves_the_old_set_and_no_temporary() {
        let d = scratch("fail");
        write_atomic(&d.join("a"), b"old").unwrap();
        // The second file's folder does not exist: staging fails after the first is staged.
        let e =
            write_set(&[(d.join("a"), b"new"), (d.join("missing/b"), b"new")], &[]).unwrap_err();
        assert!(e.to_string().contains("missing/b"), "{e}");
        assert_eq!(listing(&d), ["a"]);
        assert_eq!(std::fs::read(d.join("a")).unwrap(), b"old");
        std::fs::remove_dir_all(&d).unwrap();
    }
}
