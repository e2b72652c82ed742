//! A job as tasks: the simulation is sequential, so it is a chain of segments, each from
//! the checkpoint at its first frame − 1 to its last frame; every written frame is a
//! render task that reads that frame's checkpoint; one archive task packs the outputs.
//!
//! Pure functions of the spec, so the API node and every worker agree on keys and frames.

use crate::server::jobs::{JobOutput, JobSpec};

/// What a task does.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// Simulate frames `first..=last`, writing the checkpoint of every written frame and
    /// of `last`.
    Segment,
    /// Draw frame `first` (= `last`) from its checkpoint and write its outputs.
    Render,
    /// Pack every output and the manifest into `archive.tar`.
    Archive,
    /// Does nothing: the queue-overhead bench's task.
    Noop,
}

impl Kind {
    /// The name stored in the database.
    pub fn name(self) -> &'static str {
        match self {
            Kind::Segment => "segment",
            Kind::Render => "render",
            Kind::Archive => "archive",
            Kind::Noop => "noop",
        }
    }

    /// The kind of a stored name.
    pub fn parse(name: &str) -> Option<Kind> {
        [Kind::Segment, Kind::Render, Kind::Archive, Kind::Noop]
            .into_iter()
            .find(|k| k.name() == name)
    }

    /// Claim order: the chain first (it is the critical path), then renders, then the
    /// archive.
    pub fn rank(self) -> i32 {
        match self {
            Kind::Segment => 0,
            Kind::Render | Kind::Noop => 1,
            Kind::Archive => 2,
        }
    }
}

/// One planned task.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Planned {
    /// What it does.
    pub kind: Kind,
    /// Segment index, frame number, or 0 for the archive.
    pub seq: i64,
    /// First frame it covers.
    pub first: i64,
    /// Last frame it covers.
    pub last: i64,
    /// Whether it can run at once (the first segment) or waits for another task.
    pub ready: bool,
}

/// The frames a job writes outputs for: every `every`-th of `1..=frames`.
pub fn written_frames(spec: &JobSpec) -> impl Iterator<Item = u64> + '_ {
    (1..=spec.frames).filter(move |f| f.is_multiple_of(spec.every))
}

/// The output files of frame `frame`, in the order the local backend lists them.
pub fn frame_files(spec: &JobSpec, frame: u64) -> Vec<String> {
    let mut files = Vec::new();
    if spec.outputs.contains(&JobOutput::Glb) {
        files.push(format!("frame_{frame:06}.glb"));
    }
    if spec.outputs.contains(&JobOutput::Png) {
        files.push(format!("frame_{frame:06}.png"));
    }
    files
}

/// Every task of a job simulated in segments of `segment_frames` frames.
pub fn plan(spec: &JobSpec, segment_frames: u64) -> Vec<Planned> {
    let seg = segment_frames.max(1);
    let mut tasks = Vec::new();
    let mut first = 1;
    let mut k = 0;
    while first <= spec.frames {
        let last = (first + seg - 1).min(spec.frames);
        tasks.push(Planned {
            kind: Kind::Segment,
            seq: k,
            first: first as i64,
            last: last as i64,
            ready: k == 0,
        });
        first = last + 1;
        k += 1;
    }
    for f in written_frames(spec) {
        tasks.push(Planned {
            kind: Kind::Render,
            seq: f as i64,
            first: f as i64,
            last: f as i64,
            ready: false,
        });
    }
    tasks.push(Planned {
        kind: Kind::Archive,
        seq: 0,
        first: 1,
        last: spec.frames as i64,
        ready: false,
    });
    tasks
}

/// Whether a segment ending at `last` writes the checkpoint of `frame` (in it).
pub fn checkpointed(spec: &JobSpec, frame: u64, last: u64) -> bool {
    frame.is_multiple_of(spec.every) || frame == last
}

/// Store key of a job's checkpoint after `frame` frames.
pub fn checkpoint_key(job: &str, frame: u64) -> String {
    format!("jobs/{job}/state/{frame:06}.ckpt")
}

/// Store key of a job's output file.
pub fn file_key(job: &str, name: &str) -> String {
    format!("jobs/{job}/files/{name}")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(frames: u64, every: u64) -> JobSpec {
        serde_json::from_value(serde_json::json!({
            "preset": "drop", "frames": frames, "every": every, "outputs": ["glb", "png"]
        }))
        .unwrap()
    }

    #[test]
    fn segments_cover_every_frame_once_and_only_the_first_is_ready() {
        let s = spec(23, 2);
        let tasks = plan(&s, 10);
        let segs: Vec<_> = tasks.iter().filter(|t| t.kind == Kind::Segment).collect();
        assert_eq!(
            segs.iter().map(|t| (t.first, t.last)).collect::<Vec<_>>(),
            [(1, 10), (11, 20), (21, 23)]
        );
        assert!(segs[0].ready && !segs[1].ready && !segs[2].ready);
        let renders: Vec<_> = tasks
            .iter()
            .filter(|t| t.kind == Kind::Render)
            .map(|t| t.first)
            .collect();
        assert_eq!(renders, (1..=11).map(|i| i * 2).collect::<Vec<_>>());
        assert_eq!(tasks.iter().filter(|t| t.kind == Kind::Archive).count(), 1);
    }

    #[test]
    fn each_render_has_its_checkpoint_and_each_segment_its_start() {
        let s = spec(23, 3);
        let tasks = plan(&s, 4);
        for t in &tasks {
            let seg_of = |f: i64| {
                tasks
                    .iter()
                    .find(|g| g.kind == Kind::Segment && g.first <= f && f <= g.last)
                    .unwrap()
            };
            match t.kind {
                Kind::Render => {
                    let g = seg_of(t.first);
                    assert!(checkpointed(&s, t.first as u64, g.last as u64));
                }
                Kind::Segment if t.first > 1 => {
                    let g = seg_of(t.first - 1);
                    assert!(checkpointed(&s, g.last as u64, g.last as u64));
                }
                _ => {}
            }
        }
    }

    #[test]
    fn kind_names_round_trip() {
        for k in [Kind::Segment, Kind::Render, Kind::Archive, Kind::Noop] {
            assert_eq!(Kind::parse(k.name()), Some(k));
        }
        assert_eq!(Kind::parse("nope"), None);
    }
}
