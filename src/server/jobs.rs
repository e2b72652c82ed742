//! Render jobs: simulate a scene for N frames and write its meshes (and frames) into the
//! data directory, one file per output frame, each written to a temporary name and then
//! renamed, so a file that exists is complete.
//!
//! Each job lives in `DATA/jobs/{id}/`: `job.json` (its record, rewritten the same way after
//! every frame), the frame files, and `archive.tar` once it is done. On start the server
//! reads every record back: finished jobs stay listed and downloadable, and a job that was
//! queued or running when the server stopped is marked `interrupted`. `POST …/resume` runs
//! an interrupted or cancelled job on: the simulation is deterministic, so it re-simulates
//! the frames already written without writing them again and goes on from there, and the
//! files are the same bytes an uninterrupted run writes.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Instant, SystemTime};

use serde::{Deserialize, Serialize};
use serde_json::Value;

use super::AppState;
use super::compute::Priority;
use super::config::{Limit, ServerLimits};
use super::error::ApiError;
use super::outputs::MeshQuery;
use super::render::{FrameParams, FrameQuery, from_pipeline};
use super::scene_input::resolve_scene;
use super::sessions::lock;
use toonwater_engine::pipeline::{FramePipeline, Outputs};
use toonwater_engine::scene::validate;

/// What a job writes per output frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum JobOutput {
    /// The surface mesh, `frame_NNNNNN.glb`.
    Glb,
    /// The cartoon frame, `frame_NNNNNN.png`.
    Png,
}

/// Body of `POST /v1/jobs`.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JobSpec {
    /// A preset name (as for sessions).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub preset: Option<String>,
    /// A full scene.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scene: Option<Value>,
    /// Merged into the preset or scene.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub overrides: Option<Value>,
    /// Frames to simulate, 1..=max_frames_per_job.
    pub frames: u64,
    /// Write outputs every this many frames (default 1).
    #[serde(default = "one")]
    pub every: u64,
    /// Outputs per written frame (default `["glb"]`).
    #[serde(default = "glb_only")]
    pub outputs: Vec<JobOutput>,
    /// Surface parameters, as the `mesh.glb` query.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub surface: Option<MeshQuery>,
    /// Named camera for png outputs.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub camera: Option<String>,
    /// Style for png outputs (the renderer's `Style` fields; missing ones default).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub style: Option<Value>,
    /// Image width for png outputs, pixels.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub width: Option<u32>,
    /// Image height for png outputs, pixels.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub height: Option<u32>,
}

fn one() -> u64 {
    1
}

impl JobSpec {
    /// The checked frame parameters, when the job writes png frames.
    fn frame_params(&self, max_pixels: u64) -> Result<Option<FrameParams>, ApiError> {
        if !self.outputs.contains(&JobOutput::Png) {
            return Ok(None);
        }
        FrameQuery {
            width: self.width,
            height: self.height,
            camera: self.camera.clone(),
            style: self.style.as_ref().map(Value::to_string),
        }
        .check(max_pixels)
        .map(Some)
    }
}

fn glb_only() -> Vec<JobOutput> {
    vec![JobOutput::Glb]
}

/// Where a job is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum JobState {
    /// Accepted, not started.
    Queued,
    /// Simulating and writing.
    Running,
    /// Every frame written and the archive built.
    Done,
    /// Stopped by an error (see `error`).
    Failed,
    /// Cancelled by `DELETE`.
    Cancelled,
    /// The server stopped while the job was queued or running; its finished frames remain.
    Interrupted,
}

impl JobState {
    fn active(self) -> bool {
        matches!(self, JobState::Queued | JobState::Running)
    }
}

/// A job's record: what `GET /v1/jobs/{id}` answers and `job.json` holds.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct JobRecord {
    /// Job id.
    pub id: String,
    /// Where it is.
    pub state: JobState,
    /// Frames simulated so far.
    pub frames_done: u64,
    /// Frames to simulate.
    pub frames_total: u64,
    /// Estimated seconds to completion while running.
    pub eta_s: Option<f64>,
    /// Output files written so far, in frame order (download from `files/{name}`).
    pub files: Vec<String>,
    /// Whether `archive.tar` can be downloaded.
    pub archive: bool,
    /// Why it failed.
    pub error: Option<String>,
    /// Creation time, seconds since the Unix epoch.
    pub created_unix_s: u64,
    /// How many times it was resumed.
    #[serde(default)]
    pub resumes: u32,
    /// The request that made it.
    pub spec: JobSpec,
}

/// One job: its record and its cancel flag.
pub struct Job {
    record: Mutex<JobRecord>,
    cancel: AtomicBool,
    /// Set while a [`run`] task drives the job, so a resume cannot start a second one
    /// while a cancelled run is still finishing its frame.
    busy: AtomicBool,
    dir: PathBuf,
}

impl Job {
    /// The record now.
    pub fn record(&self) -> JobRecord {
        lock(&self.record).clone()
    }

    /// Path of a listed file, or 404.
    pub fn file(&self, name: &str) -> Result<PathBuf, ApiError> {
        let r = lock(&self.record);
        let listed = r.files.iter().any(|f| f == name) || (name == "archive.tar" && r.archive);
        if listed {
            Ok(self.dir.join(name))
        } else {
            Err(ApiError::NotFound(format!(
                "job `{}` has no file `{name}`",
                r.id
            )))
        }
    }

    fn update(&self, f: impl FnOnce(&mut JobRecord)) -> Result<(), ApiError> {
        let record = {
            let mut r = lock(&self.record);
            f(&mut r);
            r.clone()
        };
        let bytes =
            serde_json::to_vec_pretty(&record).map_err(|e| ApiError::Internal(e.to_string()))?;
        write_atomic(&self.dir.join("job.json"), &bytes)
    }
}

/// Writes `bytes` to `path` through a temporary file and a rename, so readers (and a
/// restarted server) see either the old file or the whole new one.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), ApiError> {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, bytes)
        .and_then(|_| std::fs::rename(&tmp, path))
        .map_err(|e| ApiError::Internal(format!("cannot write {}: {e}", path.display())))
}

/// All jobs, live and reloaded.
pub struct Jobs {
    map: Mutex<HashMap<String, Arc<Job>>>,
    root: PathBuf,
    next: AtomicU64,
}

impl Jobs {
    /// Reads every job record under `data_dir/jobs`, marking unfinished ones interrupted.
    pub fn load(data_dir: &Path) -> std::io::Result<Self> {
        let root = data_dir.join("jobs");
        std::fs::create_dir_all(&root)?;
        let mut map = HashMap::new();
        for entry in std::fs::read_dir(&root)? {
            let dir = entry?.path();
            let Ok(text) = std::fs::read(dir.join("job.json")) else {
                continue;
            };
            let Ok(mut record) = serde_json::from_slice::<JobRecord>(&text) else {
                tracing::warn!(dir = %dir.display(), "unreadable job record, skipped");
                continue;
            };
            let job_dir = root.join(&record.id);
            if job_dir != dir {
                continue;
            }
            let interrupted = record.state.active();
            if interrupted {
                record.state = JobState::Interrupted;
                record.eta_s = None;
            }
            let job = Arc::new(Job {
                record: Mutex::new(record.clone()),
                cancel: AtomicBool::new(false),
                busy: AtomicBool::new(false),
                dir: job_dir,
            });
            if interrupted {
                job.update(|_| {})
                    .map_err(|e| std::io::Error::other(e.detail()))?;
            }
            map.insert(record.id.clone(), job);
        }
        Ok(Self {
            map: Mutex::new(map),
            root,
            next: AtomicU64::new(0),
        })
    }

    /// Every job, oldest first.
    pub fn list(&self) -> Vec<JobRecord> {
        let mut all: Vec<_> = lock(&self.map).values().map(|j| j.record()).collect();
        all.sort_by(|a, b| (a.created_unix_s, &a.id).cmp(&(b.created_unix_s, &b.id)));
        all
    }

    /// The job with that id.
    pub fn get(&self, id: &str) -> Result<Arc<Job>, ApiError> {
        lock(&self.map)
            .get(id)
            .cloned()
            .ok_or_else(|| ApiError::NotFound(format!("no job `{id}`")))
    }

    /// Checks a spec against the limits and the scene validator, and queues it.
    pub fn create(&self, spec: JobSpec, limits: &ServerLimits) -> Result<Arc<Job>, ApiError> {
        if spec.frames == 0 {
            return Err(ApiError::field("frames", "must be at least 1"));
        }
        if spec.frames > limits.max_frames_per_job {
            return Err(ApiError::limit(
                Limit::MaxFramesPerJob,
                Some(spec.frames),
                limits.max_frames_per_job,
                format!(
                    "frames: {} is more than the limit of {} per job",
                    spec.frames, limits.max_frames_per_job
                ),
            ));
        }
        if spec.every == 0 || spec.every > spec.frames {
            return Err(ApiError::field("every", "must be between 1 and `frames`"));
        }
        if spec.outputs.is_empty() {
            return Err(ApiError::field("outputs", "must name at least one output"));
        }
        let (scene, prefix) = resolve_scene(
            spec.preset.as_deref(),
            spec.scene.as_ref(),
            spec.overrides.as_ref(),
        )?;
        let valid = validate(&scene, &limits.scene_limits())
            .map_err(|e| ApiError::from_scene(prefix, e))?;
        spec.surface
            .clone()
            .unwrap_or_default()
            .params(valid.fluid.spacing)
            .map_err(|e| match e {
                ApiError::InvalidField { field, message } => {
                    ApiError::field(format!("surface.{field}"), message)
                }
                other => other,
            })?;
        spec.frame_params(limits.max_image_pixels)?;
        let mut map = lock(&self.map);
        let active = map.values().filter(|j| j.record().state.active()).count();
        if active >= limits.max_active_jobs {
            return Err(too_many_jobs(active, limits));
        }
        let now = SystemTime::now()
            .duration_since(SystemTime::UNIX_EPOCH)
            .unwrap_or_default();
        let id = format!(
            "j{:x}{:02x}",
            now.as_millis(),
            self.next.fetch_add(1, Ordering::Relaxed) % 256
        );
        let dir = self.root.join(&id);
        std::fs::create_dir_all(&dir)
            .map_err(|e| ApiError::Internal(format!("cannot create {}: {e}", dir.display())))?;
        let job = Arc::new(Job {
            record: Mutex::new(JobRecord {
                id: id.clone(),
                state: JobState::Queued,
                frames_done: 0,
                frames_total: spec.frames,
                eta_s: None,
                files: vec![],
                archive: false,
                error: None,
                created_unix_s: now.as_secs(),
                resumes: 0,
                spec,
            }),
            cancel: AtomicBool::new(false),
            busy: AtomicBool::new(false),
            dir,
        });
        job.update(|_| {})?;
        map.insert(id, job.clone());
        Ok(job)
    }

    /// Queues an interrupted or cancelled job again, to go on from its last written
    /// frame; the caller spawns [`run`]. 409 for a job in any other state, 429 past
    /// `max_active_jobs`.
    pub fn resume(&self, id: &str, limits: &ServerLimits) -> Result<Arc<Job>, ApiError> {
        let map = lock(&self.map);
        let job = map
            .get(id)
            .cloned()
            .ok_or_else(|| ApiError::NotFound(format!("no job `{id}`")))?;
        let state = job.record().state;
        if !matches!(state, JobState::Interrupted | JobState::Cancelled) {
            return Err(ApiError::Conflict(format!(
                "job `{id}` is {}; only an interrupted or cancelled job can be resumed",
                serde_json::to_value(state).map_or_else(|_| "?".into(), |v| v.to_string())
            )));
        }
        let active = map.values().filter(|j| j.record().state.active()).count();
        if active >= limits.max_active_jobs {
            return Err(too_many_jobs(active, limits));
        }
        if job.busy.load(Ordering::Acquire) {
            return Err(ApiError::Conflict(format!(
                "job `{id}` is still stopping; try again in a moment"
            )));
        }
        job.cancel.store(false, Ordering::Relaxed);
        job.update(|r| {
            r.state = JobState::Queued;
            r.error = None;
            r.resumes += 1;
        })?;
        Ok(job)
    }

    /// Cancels an active job (it stops after its current frame) or removes a finished one
    /// with its files. Returns whether it was cancelled (true) or removed (false).
    pub fn remove(&self, id: &str) -> Result<bool, ApiError> {
        let job = self.get(id)?;
        if job.record().state.active() {
            job.cancel.store(true, Ordering::Relaxed);
            job.update(|r| {
                r.state = JobState::Cancelled;
                r.eta_s = None;
            })?;
            return Ok(true);
        }
        lock(&self.map).remove(id);
        let _ = std::fs::remove_dir_all(&job.dir);
        Ok(false)
    }
}

/// `active` jobs are queued or running, as many as `max_active_jobs` allows.
fn too_many_jobs(active: usize, limits: &ServerLimits) -> ApiError {
    ApiError::limit(
        Limit::MaxActiveJobs,
        Some(active as u64 + 1),
        limits.max_active_jobs as u64,
        format!("{active} jobs are queued or running, the limit"),
    )
}

/// Runs a queued job to its end. Each frame is one task on the compute pool, so jobs share
/// the CPU with sessions frame by frame.
pub async fn run(state: AppState, job: Arc<Job>) {
    job.busy.store(true, Ordering::Release);
    let outcome = run_frames(&state, &job).await;
    let stopped = job.cancel.load(Ordering::Relaxed) || *state.shutdown.borrow();
    let result = job.update(|r| {
        r.eta_s = None;
        match &outcome {
            Ok(true) => r.state = JobState::Done,
            Ok(false) if *state.shutdown.borrow() && r.state.active() => {
                r.state = JobState::Interrupted
            }
            Ok(false) => {}
            Err(e) => {
                r.state = if stopped {
                    JobState::Interrupted
                } else {
                    JobState::Failed
                };
                // Clients read the record: a server error's detail (it may name paths in
                // the data directory) goes to the log, the record says "internal error".
                if e.status_code().0.is_server_error() {
                    tracing::error!(job = %r.id, error = %e.detail(), "job failed");
                }
                r.error = Some(e.to_string());
            }
        }
    });
    if let Err(e) = result {
        tracing::error!(job = %job.record().id, error = %e.detail(), "cannot save job record");
    }
    job.busy.store(false, Ordering::Release);
}

/// Simulates and writes every frame; Ok(true) when all are done and archived, Ok(false)
/// when cancelled or shut down first.
async fn run_frames(state: &AppState, job: &Arc<Job>) -> Result<bool, ApiError> {
    let spec = job.record().spec;
    let (scene, _) = resolve_scene(
        spec.preset.as_deref(),
        spec.scene.as_ref(),
        spec.overrides.as_ref(),
    )?;
    let limits = state.config.limits.scene_limits();
    let mut pipeline = state
        .compute
        .run_as(Priority::Background, move || {
            FramePipeline::from_scene(&scene, &limits).map_err(|e| ApiError::from_scene("scene", e))
        })
        .await?;
    let params = spec
        .surface
        .clone()
        .unwrap_or_default()
        .params(pipeline.simulation().fluid().spacing)?;
    let speed = spec.surface.as_ref().and_then(|s| s.speed).unwrap_or(true);
    let frame_params = spec.frame_params(state.config.limits.max_image_pixels)?;
    let frame_spec = pipeline.spec_mut();
    frame_spec.surface = params;
    frame_spec.speeds = speed;
    if let Some(fp) = &frame_params {
        frame_spec.camera = fp.camera();
        frame_spec.style = fp.style.clone();
    }
    let want = Outputs {
        glb: spec.outputs.contains(&JobOutput::Glb),
        png: frame_params.is_some(),
        ..Outputs::NONE
    };
    // Frames up to here were written before an interruption: simulate them again (the
    // simulation is deterministic) without writing.
    let written = job.record().frames_done;
    job.update(|r| r.state = JobState::Running)?;
    let started = Instant::now();
    for frame in 1..=spec.frames {
        if job.cancel.load(Ordering::Relaxed) || *state.shutdown.borrow() {
            return Ok(false);
        }
        let write = frame > written && frame % spec.every == 0;
        let dir = job.dir.clone();
        // The pipeline (simulation and render buffers) moves to the compute thread and
        // back each frame, so its buffers serve every frame of the job.
        let (next, files) = state
            .compute
            .run_as(Priority::Background, move || {
                pipeline.advance()?;
                let mut files = Vec::new();
                if !write {
                    return Ok((pipeline, files));
                }
                let drawn = pipeline.draw(want).map_err(from_pipeline)?;
                for (bytes, ext) in [(drawn.glb, "glb"), (drawn.png, "png")] {
                    if let Some(bytes) = bytes {
                        let name = format!("frame_{frame:06}.{ext}");
                        write_atomic(&dir.join(&name), &bytes)?;
                        files.push(name);
                    }
                }
                Ok((pipeline, files))
            })
            .await?;
        pipeline = next;
        if !files.is_empty() {
            state.metrics.job_frames.inc();
        }
        let elapsed = started.elapsed().as_secs_f64();
        if frame <= written {
            continue;
        }
        job.update(|r| {
            if r.state == JobState::Running {
                r.frames_done = frame;
                r.files.extend(files.iter().cloned());
                r.eta_s = Some(elapsed / frame as f64 * (spec.frames - frame) as f64);
            }
        })?;
    }
    let (dir, files) = (job.dir.clone(), job.record().files);
    state
        .compute
        .run_as(Priority::Background, move || write_archive(&dir, &files))
        .await?;
    job.update(|r| r.archive = true)?;
    Ok(true)
}

/// Packs the frame files and `job.json` into `archive.tar` (write, then rename).
fn write_archive(dir: &Path, files: &[String]) -> Result<(), ApiError> {
    let io = |e: std::io::Error| ApiError::Internal(format!("cannot write the archive: {e}"));
    let tmp = dir.join("archive.tar.tmp");
    let mut tar = tar::Builder::new(std::fs::File::create(&tmp).map_err(io)?);
    for name in files.iter().map(String::as_str).chain(["job.json"]) {
        tar.append_path_with_name(dir.join(name), name)
            .map_err(io)?;
    }
    tar.into_inner().and_then(|f| f.sync_all()).map_err(io)?;
    std::fs::rename(&tmp, dir.join("archive.tar")).map_err(io)
}
