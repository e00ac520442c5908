//! Atomic replacement of a file: write a temporary file in the target's directory, flush and
//! fsync it, then rename it over the target. Readers see the old file or the new one, never a
//! part; on any failure the temporary file is removed and the target is left as it was.

use std::fs::{self, File, OpenOptions};
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use crate::OutputError;

/// Writes `bytes` to `path` atomically (temporary file, fsync, rename), for small non-Parquet
/// files such as checkpoints and JSON.
///
/// The parent directory must exist. An existing file at `path` is replaced only on success.
pub fn atomic_write(path: &Path, bytes: &[u8]) -> Result<(), OutputError> {
    let inner = || -> io::Result<()> {
        let (temp, mut file) = TempPath::create(path)?;
        file.write_all(bytes)?;
        temp.persist(file)
    };
    inner().map_err(|e| OutputError::Io(e).at(path))
}

/// A temporary file beside its target, removed on drop unless [`TempPath::persist`]ed.
#[derive(Debug)]
pub(crate) struct TempPath {
    temp: PathBuf,
    target: PathBuf,
    armed: bool,
}

impl TempPath {
    /// Creates a new, empty temporary file `.{name}.tmp-{pid}-{n}` in the directory of
    /// `target`; `n` counts within the process, so concurrent writers never share one.
    pub(crate) fn create(target: &Path) -> io::Result<(TempPath, File)> {
        static COUNTER: AtomicU64 = AtomicU64::new(0);
        let name = target.file_name().ok_or_else(|| {
            io::Error::new(io::ErrorKind::InvalidInput, "the path does not name a file")
        })?;
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let mut temp_name = std::ffi::OsString::from(".");
        temp_name.push(name);
        temp_name.push(format!(".tmp-{}-{n}", std::process::id()));
        let temp = target.with_file_name(temp_name);
        let file = OpenOptions::new().write(true).create_new(true).open(&temp)?;
        Ok((TempPath { temp, target: target.to_path_buf(), armed: true }, file))
    }

    /// Flushes `file` to disk, closes it and renames the temporary file over the target, then
    /// syncs the directory (best effort: not every file system supports it).
    pub(crate) fn persist(mut self, mut file: File) -> io::Result<()> {
        file.flush()?;
        file.sync_all()?;
        drop(file);
        fs::rename(&self.temp, &self.target)?;
        self.armed = false;
        sync_dir(&self.target);
        Ok(())
    }
}

impl Drop for TempPath {
    fn drop(&mut self) {
        if self.armed {
            let _ = fs::remove_file(&self.temp);
        }
    }
}

/// Syncs the directory holding `path`, so that the rename itself is durable.
fn sync_dir(path: &Path) {
    #[cfg(unix)]
    {
        let dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => Path::new("."),
        };
        if let Ok(d) = File::open(dir) {
            let _ = d.sync_all();
        }
    }
    #[cfg(not(unix))]
    let _ = path;
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::ErrorKind;

    /// A fresh directory under the system temporary directory, removed on drop.
    pub(crate) struct TestDir(pub(crate) PathBuf);

    impl TestDir {
        pub(crate) fn new(tag: &str) -> TestDir {
            static COUNTER: AtomicU64 = AtomicU64::new(0);
            let n = COUNTER.fetch_add(1, Ordering::Relaxed);
            let dir =
                std::env::temp_dir().join(format!("phcf-output-{tag}-{}-{n}", std::process::id()));
            let _ = fs::remove_dir_all(&dir);
            fs::create_dir_all(&dir).unwrap();
            TestDir(dir)
        }

        /// The directory's entries, sorted by name.
        pub(crate) fn entries(&self) -> Vec<String> {
            let mut v: Vec<String> = fs::read_dir(&self.0)
                .unwrap()
                .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
                .collect();
            v.sort();
            v
        }
    }

    impl Drop for TestDir {
        fn drop(&mut self) {
            let _ = fs::remove_dir_all(&self.0);
        }
    }

    #[test]
    fn atomic_write_creates_and_replaces() {
        let dir = TestDir::new("atomic");
        let path = dir.0.join("state.json");
        atomic_write(&path, b"{\"step\": 1}").unwrap();
        assert_eq!(fs::read(&path).unwrap(), b"{\"step\": 1}");
        atomic_write(&path, b"{}").unwrap();
        assert_eq!(fs::read(&path).unwrap(), b"{}");
        assert_eq!(dir.entries(), ["state.json"]);
    }

    #[test]
    fn atomic_write_into_a_missing_directory_fails_cleanly() {
        let dir = TestDir::new("atomic-missing");
        let path = dir.0.join("no-such-dir").join("state.json");
        let e = atomic_write(&path, b"x").unwrap_err();
        assert_eq!(e.kind(), ErrorKind::Io);
        assert!(e.to_string().starts_with(&path.display().to_string()), "{e}");
        assert!(dir.entries().is_empty());
    }

    #[test]
    fn a_dropped_temp_path_leaves_nothing_and_keeps_the_target() {
        let dir = TestDir::new("atomic-drop");
        let path = dir.0.join("out.bin");
        fs::write(&path, b"old").unwrap();
        let (temp, mut file) = TempPath::create(&path).unwrap();
        file.write_all(b"new").unwrap();
        assert_eq!(dir.entries().len(), 2);
        drop(temp);
        assert_eq!(dir.entries(), ["out.bin"]);
        assert_eq!(fs::read(&path).unwrap(), b"old");
    }
}
