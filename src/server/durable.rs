//! Durable file writes: a file that exists under its final name is complete and on disk.
//! Each write goes to a uniquely named temporary file in the same directory, is flushed
//! with `fsync`, renamed over the final name, and the directory is flushed so the rename
//! itself survives a power cut. A failed write removes its temporary file.

use std::fs::{self, File, OpenOptions};
use std::io::{self, Write};
use std::path::{Path, PathBuf};

/// The suffix of temporary files; a restarted server removes any it finds.
pub const TMP_SUFFIX: &str = ".tmp";

/// Writes `bytes` to `path` atomically and durably (see the module doc).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> io::Result<()> {
    write_with(path, |f| f.write_all(bytes))
}

/// Like [`write_atomic`], with `fill` writing the content into the temporary file.
pub fn write_with(path: &Path, fill: impl FnOnce(&mut File) -> io::Result<()>) -> io::Result<()> {
    let tmp = temp_name(path)?;
    let result = (|| {
        let mut file = OpenOptions::new().write(true).create_new(true).open(&tmp)?;
        fill(&mut file)?;
        file.sync_all()?;
        drop(file);
        fs::rename(&tmp, path)?;
        sync_dir(path.parent().unwrap_or(Path::new(".")))
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result
}

/// Flushes a directory's entries (creations, renames, removals) to disk.
pub fn sync_dir(dir: &Path) -> io::Result<()> {
    File::open(dir)?.sync_all()
}

/// `.NAME.RANDOM.tmp` beside `path`: unique, so two writers never share one.
fn temp_name(path: &Path) -> io::Result<PathBuf> {
    let name = path
        .file_name()
        .and_then(|n| n.to_str())
        .ok_or_else(|| io::Error::other("a file to write needs a name"))?;
    let mut r = [0u8; 6];
    getrandom::fill(&mut r).map_err(|e| io::Error::other(e.to_string()))?;
    let hex: String = r.iter().map(|b| format!("{b:02x}")).collect();
    Ok(path.with_file_name(format!(".{name}.{hex}{TMP_SUFFIX}")))
}

/// Removes the temporary files a killed writer left in `dir`; returns how many.
pub fn remove_temp_files(dir: &Path) -> usize {
    let Ok(entries) = fs::read_dir(dir) else {
        return 0;
    };
    entries
        .flatten()
        .filter(|e| {
            e.file_name()
                .to_str()
                .is_some_and(|n| n.ends_with(TMP_SUFFIX))
        })
        .filter(|e| fs::remove_file(e.path()).is_ok())
        .count()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("toonwater-durable-{}-{name}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn a_write_replaces_the_file_and_leaves_no_temp_file() {
        let dir = scratch("ok");
        let path = dir.join("job.json");
        write_atomic(&path, b"one").unwrap();
        write_atomic(&path, b"two").unwrap();
        assert_eq!(fs::read(&path).unwrap(), b"two");
        assert_eq!(fs::read_dir(&dir).unwrap().count(), 1);
        fs::remove_dir_all(dir).unwrap();
    }

    #[test]
    fn a_failed_write_leaves_no_temp_file_and_the_old_content() {
        let dir = scratch("fail");
        // A non-empty directory under the final name: the rename fails, even for root.
        let path = dir.join("frame_000030.glb");
        fs::create_dir_all(path.join("blocker")).unwrap();
        assert!(write_atomic(&path, b"frame").is_err());
        let names: Vec<_> = fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, ["frame_000030.glb"]);
        fs::remove_dir_all(dir).unwrap();
    }

    #[test]
    fn leftover_temp_files_are_removed() {
        let dir = scratch("left");
        fs::write(dir.join(".job.json.0011aa.tmp"), b"x").unwrap();
        fs::write(dir.join("job.json"), b"{}").unwrap();
        assert_eq!(remove_temp_files(&dir), 1);
        assert!(dir.join("job.json").exists());
        fs::remove_dir_all(dir).unwrap();
    }
}
