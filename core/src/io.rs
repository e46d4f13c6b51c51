//! Output helpers: files are written atomically (to a temporary sibling, then renamed), so a
//! crash never leaves a half-written result behind.

use std::io::Write;
use std::path::Path;

/// Write `bytes` to `path` atomically: a temporary file in the same directory is written,
/// flushed to disk, then renamed over `path`.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = dir.join(format!(".{name}.tmp{}", std::process::id()));
    let written = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    written.map_err(|e| {
        // never leave the partial temporary behind (a full disk, a vanished directory)
        let _ = std::fs::remove_file(&tmp);
        std::io::Error::new(e.kind(), format!("{}: {e}", path.display()))
    })
}

/// Remove the temporaries [`write_atomic`] leaves when its process is killed mid-write
/// (`.NAME.tmpPID`) from `dir` and its immediate subdirectories; call it only while holding
/// the directory's [`OutputLock`], so that no live writer owns them. Returns what it removed.
pub fn remove_stale_temporaries(dir: &Path) -> std::io::Result<Vec<std::path::PathBuf>> {
    let is_temporary = |name: &str| {
        name.starts_with('.')
            && name
                .rsplit_once(".tmp")
                .is_some_and(|(_, pid)| !pid.is_empty() && pid.bytes().all(|b| b.is_ascii_digit()))
    };
    let mut removed = Vec::new();
    let mut dirs = vec![dir.to_path_buf()];
    for entry in std::fs::read_dir(dir)? {
        let entry = entry?;
        if entry.file_type()?.is_dir() {
            dirs.push(entry.path());
        }
    }
    for d in dirs {
        for entry in std::fs::read_dir(&d)? {
            let entry = entry?;
            if entry.file_type()?.is_file() && is_temporary(&entry.file_name().to_string_lossy()) {
                std::fs::remove_file(entry.path())?;
                removed.push(entry.path());
            }
        }
    }
    Ok(removed)
}

/// A lock on an output directory for the life of a run: the file `.talus.lock` holding the
/// process id, created exclusively. A second run into the same directory is refused while
/// the first is alive; a lock left by a process that no longer exists (a kill -9) is taken
/// over. Dropping the lock removes the file.
#[derive(Debug)]
pub struct OutputLock {
    path: std::path::PathBuf,
}

impl OutputLock {
    /// The lock file's name.
    pub const FILE: &'static str = ".talus.lock";

    /// Lock `dir`; the error says who holds it.
    pub fn acquire(dir: &Path) -> Result<Self, String> {
        let path = dir.join(Self::FILE);
        for _ in 0..2 {
            match std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(&path)
            {
                Ok(mut f) => {
                    write!(f, "{}", std::process::id())
                        .map_err(|e| format!("{}: {e}", path.display()))?;
                    return Ok(Self { path });
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                    let holder = std::fs::read_to_string(&path).unwrap_or_default();
                    let pid = holder.trim().parse::<u32>().ok();
                    if pid.is_some_and(process_alive) {
                        return Err(format!(
                            "{} is in use by another talus process (pid {}); wait for it, or \
                             use another --out",
                            dir.display(),
                            holder.trim()
                        ));
                    }
                    // stale: its process is gone
                    let _ = std::fs::remove_file(&path);
                }
                Err(e) => return Err(format!("{}: {e}", path.display())),
            }
        }
        Err(format!("{}: cannot take the lock", path.display()))
    }
}

impl Drop for OutputLock {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

/// Whether a process with this id exists (Linux: `/proc/PID`; elsewhere every holder is
/// taken as alive, so a stale lock must be removed by hand).
fn process_alive(pid: u32) -> bool {
    if pid == std::process::id() {
        return true;
    }
    if Path::new("/proc/self").exists() {
        Path::new(&format!("/proc/{pid}")).exists()
    } else {
        true
    }
}

#[cfg(test)]
mod tests {
    use super::{OutputLock, remove_stale_temporaries, write_atomic};

    #[test]
    fn stale_temporaries_are_removed_and_nothing_else() {
        let dir = std::env::temp_dir().join(format!("talus-stale-{}", std::process::id()));
        let run = dir.join("run_0");
        std::fs::create_dir_all(&run).unwrap();
        write_atomic(&run.join("series.csv"), b"time\n").unwrap();
        std::fs::write(run.join(".checkpoint.json.tmp4242"), b"half").unwrap();
        std::fs::write(dir.join(".summary.json.tmp7"), b"half").unwrap();
        std::fs::write(dir.join("notes.tmp1"), b"a user's file").unwrap();
        std::fs::write(dir.join(".hidden.tmpx"), b"not ours").unwrap();
        let mut removed = remove_stale_temporaries(&dir).unwrap();
        removed.sort();
        assert_eq!(
            removed,
            vec![
                dir.join(".summary.json.tmp7"),
                run.join(".checkpoint.json.tmp4242")
            ]
        );
        assert!(run.join("series.csv").exists() && dir.join("notes.tmp1").exists());
        assert!(dir.join(".hidden.tmpx").exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_lock_refuses_a_second_holder_and_a_stale_one_is_taken_over() {
        let dir = std::env::temp_dir().join(format!("talus-lock-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let first = OutputLock::acquire(&dir).unwrap();
        let e = OutputLock::acquire(&dir).unwrap_err();
        assert!(e.contains("in use by another talus process"), "{e}");
        drop(first);
        assert!(!dir.join(OutputLock::FILE).exists());
        // a lock whose process is gone (pid beyond the kernel's maximum)
        std::fs::write(dir.join(OutputLock::FILE), "4294967295").unwrap();
        let taken = OutputLock::acquire(&dir).unwrap();
        drop(taken);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn atomic_write_replaces_and_leaves_no_temporary() {
        let dir = std::env::temp_dir().join(format!("talus-io-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("a.txt");
        super::write_atomic(&p, b"one").unwrap();
        super::write_atomic(&p, b"two").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"two");
        let names: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names.len(), 1, "{names:?}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

/// `text` as one CSV field (RFC 4180): as it is, or in double quotes with inner quotes
/// doubled when it holds a comma, a quote or a line break (a criterion label such as
/// `Drucker-Prager (fit: compression, φ 35°)` must stay one column).
pub fn csv_field(text: &str) -> std::borrow::Cow<'_, str> {
    if text.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", text.replace('"', "\"\"")).into()
    } else {
        text.into()
    }
}

#[cfg(test)]
mod csv_field_tests {
    use super::csv_field;

    #[test]
    fn fields_with_separators_are_quoted_and_others_are_not() {
        assert_eq!(csv_field("mohr-coulomb"), "mohr-coulomb");
        assert_eq!(csv_field("DP (a, b)"), "\"DP (a, b)\"");
        assert_eq!(csv_field("say \"x\""), "\"say \"\"x\"\"\"");
    }
}
