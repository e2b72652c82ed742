//! What a worker does with a claimed task: simulate a segment from its checkpoint, draw a
//! frame from its checkpoint, or pack the archive. Engine work runs on a blocking thread;
//! store writes are create-if-absent, so a redone task writes nothing new.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use serde::{Deserialize, Serialize};
use tokio::runtime::Handle;
use toonwater_engine::pipeline::FramePipeline;
use toonwater_engine::scene::Limits;
use toonwater_engine::sim::Simulation;

use super::plan::{Kind, checkpoint_key, checkpointed, file_key, frame_files, written_frames};
use super::queue::Claimed;
use super::state;
use super::store::Store;
use crate::server::archive::Archive;
use crate::server::jobs::{JobSpec, configure};
use crate::server::render::from_pipeline;
use crate::server::scene_input::resolve_scene;

/// The limits a job was admitted under, stored with it so every worker applies the API
/// node's, not its own.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub struct JobLimits {
    /// Most particles its scene may hold.
    pub max_particles: usize,
    /// Most neighbour-grid cells.
    pub max_grid_cells: usize,
    /// Most pixels per image.
    pub max_image_pixels: u64,
}

impl JobLimits {
    fn scene(&self) -> Limits {
        Limits {
            max_particles: self.max_particles,
            max_grid_cells: self.max_grid_cells,
        }
    }
}

/// A job as a worker reads it.
#[derive(Clone, Debug)]
pub struct JobInput {
    /// Job id.
    pub id: String,
    /// Its spec.
    pub spec: JobSpec,
    /// Its limits.
    pub limits: JobLimits,
}

/// Runs `task` of `job`; returns the bytes it wrote to the store. `lost` becomes true
/// when the lease is gone: a segment stops at its next frame.
pub async fn run(
    store: &Store,
    job: &JobInput,
    task: &Claimed,
    lost: Arc<AtomicBool>,
) -> Result<u64, String> {
    match task.kind {
        Kind::Segment => segment(store, job, task.first, task.last, lost).await,
        Kind::Render => render(store, job, task.first).await,
        Kind::Archive => archive(store, job).await,
        Kind::Noop => Ok(0),
    }
}

async fn segment(
    store: &Store,
    job: &JobInput,
    first: u64,
    last: u64,
    lost: Arc<AtomicBool>,
) -> Result<u64, String> {
    // Its last checkpoint is written last: if it is there, an earlier attempt finished.
    if store
        .size(&checkpoint_key(&job.id, last))
        .await
        .map_err(|e| e.to_string())?
        .is_some()
    {
        return Ok(0);
    }
    let start = if first > 1 {
        Some(
            store
                .get(&checkpoint_key(&job.id, first - 1))
                .await
                .map_err(|e| e.to_string())?,
        )
    } else {
        None
    };
    let (job, store, handle) = (job.clone(), store.clone(), Handle::current());
    tokio::task::spawn_blocking(move || {
        let limits = job.limits.scene();
        let mut sim = match start {
            Some(bytes) => state::load(&bytes, &limits)?,
            None => {
                let spec = &job.spec;
                let (scene, _) = resolve_scene(
                    spec.preset.as_deref(),
                    spec.scene.as_ref(),
                    spec.overrides.as_ref(),
                )
                .map_err(|e| e.to_string())?;
                Simulation::from_scene(&scene, &limits).map_err(|e| e.to_string())?
            }
        };
        if sim.frame() != first - 1 {
            return Err(format!(
                "the checkpoint is at frame {}, the segment starts after frame {}",
                sim.frame(),
                first - 1
            ));
        }
        let mut written = 0;
        for frame in first..=last {
            if lost.load(Ordering::Relaxed) {
                return Err("the lease was lost".into());
            }
            sim.step_frame().map_err(|e| e.to_string())?;
            if checkpointed(&job.spec, frame, last) {
                let bytes = state::save(&sim)?;
                let n = bytes.len() as u64;
                if handle
                    .block_on(store.put_new(&checkpoint_key(&job.id, frame), bytes))
                    .map_err(|e| e.to_string())?
                {
                    written += n;
                }
            }
        }
        Ok(written)
    })
    .await
    .map_err(|e| format!("the segment's thread stopped: {e}"))?
}

async fn render(store: &Store, job: &JobInput, frame: u64) -> Result<u64, String> {
    let names = frame_files(&job.spec, frame);
    let mut all_there = true;
    for name in &names {
        let size = store
            .size(&file_key(&job.id, name))
            .await
            .map_err(|e| e.to_string())?;
        all_there &= size.is_some();
    }
    if all_there {
        return Ok(0);
    }
    let bytes = store
        .get(&checkpoint_key(&job.id, frame))
        .await
        .map_err(|e| e.to_string())?;
    let job2 = job.clone();
    let drawn = tokio::task::spawn_blocking(move || {
        let sim = state::load(&bytes, &job2.limits.scene())?;
        let mut pipeline = FramePipeline::new(sim);
        let want = configure(&mut pipeline, &job2.spec, job2.limits.max_image_pixels)
            .map_err(|e| e.to_string())?;
        let drawn = pipeline
            .draw(want)
            .map_err(|e| from_pipeline(e).to_string())?;
        Ok::<_, String>([drawn.glb, drawn.png])
    })
    .await
    .map_err(|e| format!("the render's thread stopped: {e}"))??;
    let mut written = 0;
    let mut names = names.into_iter();
    for bytes in drawn.into_iter().flatten() {
        let name = names.next().ok_or("more outputs than files")?;
        let n = bytes.len() as u64;
        if store
            .put_new(&file_key(&job.id, &name), bytes)
            .await
            .map_err(|e| e.to_string())?
        {
            written += n;
        }
    }
    Ok(written)
}

async fn archive(store: &Store, job: &JobInput) -> Result<u64, String> {
    let key = file_key(&job.id, "archive.tar");
    let tmp = std::env::temp_dir().join(format!(
        "toonwater-archive-{}-{}.tar",
        job.id,
        std::process::id()
    ));
    let file =
        std::fs::File::create(&tmp).map_err(|e| format!("cannot create a temp file: {e}"))?;
    let mut tar = Archive::new(std::io::BufWriter::new(file));
    let frames: Vec<u64> = written_frames(&job.spec).collect();
    let result = async {
        for frame in frames {
            for name in frame_files(&job.spec, frame) {
                let bytes = store
                    .get(&file_key(&job.id, &name))
                    .await
                    .map_err(|e| e.to_string())?;
                tar.add(&name, &bytes).map_err(|e| e.to_string())?;
            }
        }
        let mut w = tar.finish(&job.spec).map_err(|e| e.to_string())?;
        std::io::Write::flush(&mut w).map_err(|e| e.to_string())?;
        drop(w);
        let read = std::fs::File::open(&tmp).map_err(|e| e.to_string())?;
        let size = store
            .put_large(&key, read)
            .await
            .map_err(|e| e.to_string())?;
        // The frames' states are not needed once every frame is drawn.
        store
            .delete_prefix(&format!("jobs/{}/state", job.id))
            .await
            .map_err(|e| e.to_string())?;
        Ok::<_, String>(size)
    }
    .await;
    let _ = std::fs::remove_file(&tmp);
    result
}
