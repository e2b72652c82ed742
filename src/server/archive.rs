//! A job's `archive.tar`: its output files in frame order and `manifest.json` (the spec
//! and each file's size and SHA-256), written so that the same spec gives the same bytes
//! on any backend and any machine: fixed modes, owners and times (the Unix epoch, as
//! reproducible builds do), no user names.

use std::io::Write;

use serde::Serialize;
use sha2::{Digest, Sha256};

use super::jobs::JobSpec;

/// Format name written into the manifest.
pub const FORMAT: &str = "toonwater-job-archive/1";

/// One file in the manifest.
#[derive(Debug, Serialize)]
struct Entry {
    name: String,
    bytes: u64,
    sha256: String,
}

/// An archive being written.
pub struct Archive<W: Write> {
    tar: tar::Builder<W>,
    files: Vec<Entry>,
}

/// The manifest document.
#[derive(Serialize)]
struct Manifest<'a> {
    format: &'static str,
    spec: &'a JobSpec,
    files: &'a [Entry],
}

impl<W: Write> Archive<W> {
    /// Starts an archive on `w`.
    pub fn new(w: W) -> Self {
        Archive {
            tar: tar::Builder::new(w),
            files: Vec::new(),
        }
    }

    /// Appends the file `name` with `bytes`.
    pub fn add(&mut self, name: &str, bytes: &[u8]) -> std::io::Result<()> {
        append(&mut self.tar, name, bytes)?;
        self.files.push(Entry {
            name: name.to_owned(),
            bytes: bytes.len() as u64,
            sha256: hex(&Sha256::digest(bytes)),
        });
        Ok(())
    }

    /// Appends `manifest.json` for `spec` and ends the archive; returns the writer.
    pub fn finish(mut self, spec: &JobSpec) -> std::io::Result<W> {
        let manifest = serde_json::to_vec_pretty(&Manifest {
            format: FORMAT,
            spec,
            files: &self.files,
        })
        .map_err(std::io::Error::other)?;
        append(&mut self.tar, "manifest.json", &manifest)?;
        self.tar.into_inner()
    }
}

fn append<W: Write>(tar: &mut tar::Builder<W>, name: &str, bytes: &[u8]) -> std::io::Result<()> {
    let mut header = tar::Header::new_gnu();
    header.set_size(bytes.len() as u64);
    header.set_mode(0o644);
    header.set_mtime(0);
    header.set_uid(0);
    header.set_gid(0);
    header.set_entry_type(tar::EntryType::Regular);
    header.set_cksum();
    tar.append_data(&mut header, name, bytes)
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec() -> JobSpec {
        serde_json::from_value(serde_json::json!({"preset": "drop", "frames": 2})).unwrap()
    }

    fn build() -> Vec<u8> {
        let mut a = Archive::new(Vec::new());
        a.add("frame_000001.glb", b"one").unwrap();
        a.add("frame_000002.glb", b"two!").unwrap();
        a.finish(&spec()).unwrap()
    }

    #[test]
    fn the_same_files_give_the_same_bytes_and_a_manifest_of_them() {
        let bytes = build();
        assert_eq!(bytes, build());
        let mut tar = tar::Archive::new(&bytes[..]);
        let mut names = Vec::new();
        let mut manifest = None;
        for e in tar.entries().unwrap() {
            let mut e = e.unwrap();
            let name = e.path().unwrap().to_string_lossy().into_owned();
            if name == "manifest.json" {
                manifest = Some(serde_json::from_reader::<_, serde_json::Value>(&mut e).unwrap());
            }
            names.push(name);
        }
        assert_eq!(
            names,
            ["frame_000001.glb", "frame_000002.glb", "manifest.json"]
        );
        let m = manifest.unwrap();
        assert_eq!(m["format"], FORMAT);
        assert_eq!(m["files"][1]["bytes"], 4);
        // SHA-256 of "one".
        assert_eq!(
            m["files"][0]["sha256"],
            "7692c3ad3540bb803c020b3aee66cd8887123234ea0c6e7143c0add73ff431ed"
        );
    }
}
