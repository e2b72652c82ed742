//! The byte layout: magic, version, tagged sections in a fixed order, the CRC-32 digest
//! last (docs/checkpoint.md has the table). [`Writer`] lays sections down; [`split`] checks
//! the framing and the digest and hands back each section's payload; [`Cursor`] reads
//! little-endian fields from one payload without ever indexing past its end.

use super::CHECKPOINT_VERSION;
use super::error::CheckpointError;
use glam::Vec3;

/// The first eight bytes of every checkpoint.
pub(super) const MAGIC: [u8; 8] = *b"TOONWCKP";

/// Bytes of a section header: a 4-byte tag and a u64 payload length.
const SECTION_HEADER: usize = 12;

/// One section: its tag in the file and its name in errors and docs.
#[derive(Clone, Copy, Debug)]
pub(super) struct Section {
    /// Four ASCII bytes.
    pub(super) tag: [u8; 4],
    /// Name used in errors and in docs/checkpoint.md.
    pub(super) name: &'static str,
}

/// The scene JSON, UTF-8.
pub(super) const SCENE: Section = Section {
    tag: *b"SCNE",
    name: "scene",
};
/// Frame counter, initial speed, last speed and acceleration, energy reference.
pub(super) const RUN: Section = Section {
    tag: *b"RUNS",
    name: "run",
};
/// The health after the last frame.
pub(super) const HEALTH: Section = Section {
    tag: *b"HLTH",
    name: "health",
};
/// Particles each emitter has emitted.
pub(super) const EMITTERS: Section = Section {
    tag: *b"EMIT",
    name: "emitters",
};
/// Particle positions.
pub(super) const POSITION: Section = Section {
    tag: *b"POSN",
    name: "position",
};
/// Particle velocities.
pub(super) const VELOCITY: Section = Section {
    tag: *b"VELO",
    name: "velocity",
};
/// Particle densities.
pub(super) const DENSITY: Section = Section {
    tag: *b"DENS",
    name: "density",
};
/// Particle ids.
pub(super) const ID: Section = Section {
    tag: *b"PIDS",
    name: "id",
};
/// The solver's warm-start pressures.
pub(super) const WARM: Section = Section {
    tag: *b"WARM",
    name: "warm_start",
};
/// The neighbour grid's occupied cells.
pub(super) const GRID: Section = Section {
    tag: *b"GRID",
    name: "grid",
};
/// The CRC-32 of everything before its four bytes.
pub(super) const DIGEST: Section = Section {
    tag: *b"CRC3",
    name: "digest",
};

/// The data sections, in the order the file holds them (the digest follows).
pub(super) const ORDER: [Section; 10] = [
    SCENE, RUN, HEALTH, EMITTERS, POSITION, VELOCITY, DENSITY, ID, WARM, GRID,
];

/// Lays a checkpoint down: header, sections, digest.
pub(super) struct Writer {
    out: Vec<u8>,
}

impl Writer {
    /// A checkpoint with room for about `capacity` bytes, header written.
    pub(super) fn new(capacity: usize) -> Self {
        let mut out = Vec::with_capacity(capacity);
        out.extend_from_slice(&MAGIC);
        out.extend_from_slice(&CHECKPOINT_VERSION.to_le_bytes());
        Self { out }
    }

    /// Appends section `s` with the payload `write` puts into the buffer it is given.
    pub(super) fn section(&mut self, s: Section, write: impl FnOnce(&mut Vec<u8>)) {
        self.out.extend_from_slice(&s.tag);
        let at = self.out.len();
        self.out.extend_from_slice(&0u64.to_le_bytes());
        write(&mut self.out);
        let len = (self.out.len() - at - 8) as u64;
        self.out[at..at + 8].copy_from_slice(&len.to_le_bytes());
    }

    /// Appends the digest section and returns the bytes.
    pub(super) fn finish(mut self) -> Vec<u8> {
        self.out.extend_from_slice(&DIGEST.tag);
        self.out.extend_from_slice(&4u64.to_le_bytes());
        let crc = crc32fast::hash(&self.out);
        self.out.extend_from_slice(&crc.to_le_bytes());
        self.out
    }
}

/// Little-endian appends for section payloads.
pub(super) trait Put {
    /// Appends a u8.
    fn u8(&mut self, v: u8);
    /// Appends a u32.
    fn u32(&mut self, v: u32);
    /// Appends a u64.
    fn u64(&mut self, v: u64);
    /// Appends an f32's bits.
    fn f32(&mut self, v: f32);
    /// Appends an f64's bits.
    fn f64(&mut self, v: f64);
    /// Appends f32s.
    fn f32s(&mut self, v: &[f32]);
    /// Appends vectors as x, y, z f32s.
    fn vec3s(&mut self, v: &[Vec3]);
}

impl Put for Vec<u8> {
    fn u8(&mut self, v: u8) {
        self.push(v);
    }
    fn u32(&mut self, v: u32) {
        self.extend_from_slice(&v.to_le_bytes());
    }
    fn u64(&mut self, v: u64) {
        self.extend_from_slice(&v.to_le_bytes());
    }
    fn f32(&mut self, v: f32) {
        self.extend_from_slice(&v.to_le_bytes());
    }
    fn f64(&mut self, v: f64) {
        self.extend_from_slice(&v.to_le_bytes());
    }
    fn f32s(&mut self, v: &[f32]) {
        self.reserve(4 * v.len());
        for &x in v {
            self.f32(x);
        }
    }
    fn vec3s(&mut self, v: &[Vec3]) {
        self.reserve(12 * v.len());
        for x in v {
            self.f32s(&x.to_array());
        }
    }
}

/// Checks the header, the framing of every section in [`ORDER`] and the digest, and
/// returns the data sections' payloads in that order.
pub(super) fn split(bytes: &[u8]) -> Result<[&[u8]; ORDER.len()], CheckpointError> {
    if bytes.len() < MAGIC.len() {
        return Err(if MAGIC.starts_with(bytes) {
            CheckpointError::Truncated { section: "header" }
        } else {
            CheckpointError::BadMagic
        });
    }
    let (magic, rest) = bytes.split_at(MAGIC.len());
    if magic != MAGIC {
        return Err(CheckpointError::BadMagic);
    }
    let Some((version, mut rest)) = rest.split_first_chunk::<4>() else {
        return Err(CheckpointError::Truncated { section: "header" });
    };
    let found = u32::from_le_bytes(*version);
    if found != CHECKPOINT_VERSION {
        return Err(CheckpointError::UnsupportedVersion {
            found,
            supported: CHECKPOINT_VERSION,
        });
    }
    let mut payloads: [&[u8]; ORDER.len()] = [&[]; ORDER.len()];
    for (s, payload) in ORDER.iter().zip(&mut payloads) {
        (*payload, rest) = next_section(rest, *s)?;
    }
    let (digest, rest) = next_section(rest, DIGEST)?;
    let Ok(stored) = <[u8; 4]>::try_from(digest) else {
        return Err(CheckpointError::Length {
            section: DIGEST.name,
            length: digest.len() as u64,
            expected: 4,
        });
    };
    if !rest.is_empty() {
        return Err(CheckpointError::TrailingBytes { count: rest.len() });
    }
    let stored = u32::from_le_bytes(stored);
    let covered = bytes.len() - rest.len() - 4;
    let computed = crc32fast::hash(&bytes[..covered]);
    if stored != computed {
        return Err(CheckpointError::Corrupt { stored, computed });
    }
    Ok(payloads)
}

/// Splits section `s` off the front of `rest`: (its payload, what follows).
fn next_section(rest: &[u8], s: Section) -> Result<(&[u8], &[u8]), CheckpointError> {
    let truncated = CheckpointError::Truncated { section: s.name };
    if rest.len() < SECTION_HEADER {
        return Err(truncated);
    }
    let (head, rest) = rest.split_at(SECTION_HEADER);
    let (tag, len) = head.split_at(4);
    if tag != s.tag {
        let mut found = [0; 4];
        found.copy_from_slice(tag);
        return Err(CheckpointError::UnexpectedSection {
            expected: s.name,
            found,
        });
    }
    let mut l = [0; 8];
    l.copy_from_slice(len);
    // A length past what is left is a cut file, whatever its value.
    match usize::try_from(u64::from_le_bytes(l)) {
        Ok(len) if len <= rest.len() => Ok(rest.split_at(len)),
        _ => Err(truncated),
    }
}

/// Reads little-endian fields off one section's payload. A read past the end yields
/// zeros and marks the cursor short; [`Cursor::finish`] then reports the section's length
/// against what was asked for, so no read can index out of bounds.
pub(super) struct Cursor<'a> {
    rest: &'a [u8],
    section: Section,
    length: usize,
    /// Bytes asked for so far (saturating).
    asked: u64,
    short: bool,
}

impl<'a> Cursor<'a> {
    /// A cursor at the start of section `section`'s `payload`.
    pub(super) fn new(payload: &'a [u8], section: Section) -> Self {
        Self {
            rest: payload,
            section,
            length: payload.len(),
            asked: 0,
            short: false,
        }
    }

    /// The next `n` bytes, or `None` (the cursor then short) when fewer are left.
    pub(super) fn bytes(&mut self, n: u64) -> Option<&'a [u8]> {
        self.asked = self.asked.saturating_add(n);
        match usize::try_from(n) {
            Ok(n) if n <= self.rest.len() && !self.short => {
                let (head, rest) = self.rest.split_at(n);
                self.rest = rest;
                Some(head)
            }
            _ => {
                self.short = true;
                None
            }
        }
    }

    fn array<const N: usize>(&mut self) -> [u8; N] {
        let mut out = [0; N];
        if let Some(b) = self.bytes(N as u64) {
            out.copy_from_slice(b);
        }
        out
    }

    /// The next u8.
    pub(super) fn u8(&mut self) -> u8 {
        self.array::<1>()[0]
    }

    /// The next u64.
    pub(super) fn u64(&mut self) -> u64 {
        u64::from_le_bytes(self.array())
    }

    /// The next f32.
    pub(super) fn f32(&mut self) -> f32 {
        f32::from_le_bytes(self.array())
    }

    /// The next f64.
    pub(super) fn f64(&mut self) -> f64 {
        f64::from_le_bytes(self.array())
    }

    /// The next `n` f32s (empty, the cursor short, when fewer are left).
    pub(super) fn f32s(&mut self, n: u64) -> Vec<f32> {
        match n.checked_mul(4).and_then(|len| self.bytes(len)) {
            Some(b) => f32s(b).unwrap_or_default(),
            None => {
                self.short = true;
                Vec::new()
            }
        }
    }

    /// Ok when every byte was read and no read ran short; otherwise the length error.
    pub(super) fn finish(self) -> Result<(), CheckpointError> {
        if self.short || !self.rest.is_empty() {
            return Err(CheckpointError::Length {
                section: self.section.name,
                length: self.length as u64,
                expected: self.asked,
            });
        }
        Ok(())
    }
}

/// `b` as `N`-byte items; `None` unless it is a whole number of them.
fn items<const N: usize>(b: &[u8]) -> Option<impl Iterator<Item = [u8; N]> + '_> {
    if !b.len().is_multiple_of(N) {
        return None;
    }
    Some(b.chunks_exact(N).map(|c| {
        let mut item = [0; N];
        item.copy_from_slice(c);
        item
    }))
}

/// Vectors from x, y, z f32 triples; `None` unless `b` is a whole number of them.
pub(super) fn vec3s(b: &[u8]) -> Option<Vec<Vec3>> {
    let f = |c: &[u8; 12], k: usize| f32::from_le_bytes([c[k], c[k + 1], c[k + 2], c[k + 3]]);
    Some(
        items::<12>(b)?
            .map(|c| Vec3::new(f(&c, 0), f(&c, 4), f(&c, 8)))
            .collect(),
    )
}

/// f32s from a whole number of 4-byte items, else `None`.
pub(super) fn f32s(b: &[u8]) -> Option<Vec<f32>> {
    Some(items::<4>(b)?.map(f32::from_le_bytes).collect())
}

/// u32s from a whole number of 4-byte items, else `None`.
pub(super) fn u32s(b: &[u8]) -> Option<Vec<u32>> {
    Some(items::<4>(b)?.map(u32::from_le_bytes).collect())
}
