//! `toonwater render SCENE --frames A..B --out DIR`: simulate and write numbered cartoon PNG
//! frames, with a progress bar and a final timing table.

use anyhow::Context as _;
use image::RgbImage;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use toonwater_engine::pipeline::{CameraSpec, DEFAULT_IMAGE_SIZE, FramePipeline, Outputs};
use toonwater_engine::render::{Camera, NamedView, RenderError, Style, encode_png};
use toonwater_engine::scene::Limits;
use toonwater_engine::surface::SurfaceKernel;

/// Arguments of `render`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// A preset name (see `toonwater presets`) or a scene JSON file.
    scene: String,
    /// Frames to write, `A..B` (B excluded) or `A..=B`; frame 0 is the initial state.
    #[arg(long, default_value = "0..60")]
    frames: String,
    /// Output folder (created if missing); frames are `frame_00042.png`.
    #[arg(long)]
    out: PathBuf,
    /// Image width, pixels (16..=4096).
    #[arg(long, default_value_t = DEFAULT_IMAGE_SIZE.0)]
    width: u32,
    /// Image height, pixels (16..=4096).
    #[arg(long, default_value_t = DEFAULT_IMAGE_SIZE.1)]
    height: u32,
    /// `front`, `three_quarter`, `top`, or a camera JSON file
    /// (`{"eye", "target", "up", "fov_y_deg", "width", "height"}`). Default: the scene's own
    /// shot (its `camera`; three_quarter where it has none).
    #[arg(long)]
    camera: Option<String>,
    /// A style JSON file (palette, bands, outline width, ripple density, crest threshold,
    /// foam, seed); absent fields keep their defaults.
    #[arg(long)]
    style: Option<PathBuf>,
    /// The surface's kernel: `anisotropic` (default; flat water meshes flat) or
    /// `isotropic` (round kernels, the reference).
    #[arg(long, value_parser = clap::builder::PossibleValuesParser::new(SurfaceKernel::NAMES))]
    surface_kernel: Option<String>,
    /// No progress bar (for logs and scripts).
    #[arg(long)]
    quiet: bool,
}

/// Encodes and writes each received frame as `frame_00042.png` under `out` (write, then
/// rename: a frame on disk is never half-written) and hands the image back on `spare`;
/// returns the encoding time and bytes, or the first error (then stops, so the sender
/// sees a closed channel).
fn write_frames(
    frames: std::sync::mpsc::Receiver<(u64, RgbImage)>,
    spare: &std::sync::mpsc::Sender<RgbImage>,
    out: &Path,
    bar: &indicatif::ProgressBar,
) -> anyhow::Result<(Duration, usize)> {
    let (mut t_png, mut bytes) = (Duration::ZERO, 0usize);
    for (frame, image) in frames {
        let t = Instant::now();
        let png = encode_png(&image).with_context(|| format!("frame {frame}"))?;
        t_png += t.elapsed();
        bytes += png.len();
        // The renderer may have finished; then nobody wants the buffer back.
        let _ = spare.send(image);
        let path = out.join(format!("frame_{frame:05}.png"));
        let tmp = path.with_extension("png.tmp");
        std::fs::write(&tmp, &png)
            .and_then(|_| std::fs::rename(&tmp, &path))
            .with_context(|| format!("cannot write {} under --out", path.display()))?;
        bar.inc(1);
    }
    Ok((t_png, bytes))
}

/// Parses `A..B` or `A..=B` into a half-open range.
fn parse_frames(text: &str) -> Result<std::ops::Range<u64>, String> {
    let bad = || format!("--frames: expected A..B or A..=B, got `{text}`");
    let (a, b, inclusive) = match text.split_once("..=") {
        Some((a, b)) => (a, b, true),
        None => {
            let (a, b) = text.split_once("..").ok_or_else(bad)?;
            (a, b, false)
        }
    };
    let a: u64 = a.trim().parse().map_err(|_| bad())?;
    let b: u64 = b.trim().parse().map_err(|_| bad())?;
    let end = if inclusive { b + 1 } else { b };
    if end <= a {
        return Err(format!("--frames: `{text}` is empty"));
    }
    Ok(a..end)
}

/// The camera `--camera` names: a named view at `--width × --height`, or a camera JSON
/// file (with its own size).
fn camera(args: &Args) -> anyhow::Result<CameraSpec> {
    let Some(name) = &args.camera else {
        return Ok(CameraSpec::Scene {
            width: args.width,
            height: args.height,
        });
    };
    if let Some(view) = NamedView::parse(name) {
        return Ok(CameraSpec::Named {
            view,
            width: args.width,
            height: args.height,
        });
    }
    let text = std::fs::read_to_string(name).with_context(|| {
        format!("--camera: `{name}` is not front, three_quarter, top or a readable file")
    })?;
    let camera: Camera = serde_json::from_str(&text).with_context(|| format!("--camera {name}"))?;
    Ok(CameraSpec::Fixed(camera))
}

/// Checks the camera, blaming the flag that set what is wrong: `--width` or `--height`
/// for a named view's size, `--camera` for the rest.
fn check_camera(args: &Args, spec: &CameraSpec, camera: &Camera) -> anyhow::Result<()> {
    camera.validate().map_err(|e| {
        let context = match (&e, spec) {
            (
                RenderError::ImageSize { field, value, .. },
                CameraSpec::Named { .. } | CameraSpec::Scene { .. },
            ) => format!("--{field} {value}"),
            _ => format!(
                "--camera {}",
                args.camera.as_deref().unwrap_or("(the scene's)")
            ),
        };
        anyhow::Error::new(e).context(context)
    })
}

/// The style `--style` names, or the default.
fn style(args: &Args) -> anyhow::Result<Style> {
    let Some(path) = &args.style else {
        return Ok(Style::default());
    };
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("--style {}: cannot read", path.display()))?;
    Style::from_json(&text).with_context(|| format!("--style {}", path.display()))
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let frames = parse_frames(&args.frames).map_err(anyhow::Error::msg)?;
    let scene = super::load_scene(&args.scene)?;
    let mut pipeline = FramePipeline::from_scene(&scene, &Limits::default())
        .with_context(|| format!("scene {}", args.scene))?;
    let camera_spec = camera(&args)?;
    pipeline.spec_mut().camera = camera_spec.clone();
    let camera = pipeline.camera();
    check_camera(&args, &camera_spec, &camera)?;
    pipeline.spec_mut().style = style(&args)?;
    if let Some(name) = &args.surface_kernel {
        // The value parser admits only the known names.
        pipeline.spec_mut().surface.kernel =
            SurfaceKernel::from_name(name).with_context(|| format!("--surface-kernel {name}"))?;
    }
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create --out {}", args.out.display()))?;

    let bar = if args.quiet {
        indicatif::ProgressBar::hidden()
    } else {
        indicatif::ProgressBar::new(frames.end - frames.start)
    };
    bar.set_style(indicatif::ProgressStyle::with_template(
        "{bar:40} {pos}/{len} frames  {per_sec}  eta {eta}",
    )?);
    let (mut t_sim, mut t_mesh, mut t_render) = (Duration::ZERO, Duration::ZERO, Duration::ZERO);
    let wall = Instant::now();
    // PNG encoding and writing run on their own thread, so frame N is compressed while
    // frame N+1 is simulated, meshed and rendered; two frames in flight bound the memory.
    let (frames_tx, frames_rx) = std::sync::mpsc::sync_channel::<(u64, RgbImage)>(2);
    // Encoded frames come back, so the renderer paints into memory already paged in.
    let (spare_tx, spare_rx) = std::sync::mpsc::channel::<RgbImage>();
    let writer = {
        let (out, bar) = (args.out.clone(), bar.clone());
        std::thread::spawn(move || write_frames(frames_rx, &spare_tx, &out, &bar))
    };
    let context = |frame: u64| format!("scene {} at frame {frame}", args.scene);
    let produced = (|| -> anyhow::Result<()> {
        while pipeline.frame() < frames.end {
            let frame = pipeline.frame();
            let more = frame + 1 < frames.end;
            if frame < frames.start {
                let t = Instant::now();
                pipeline.advance().with_context(|| context(frame))?;
                t_sim += t.elapsed();
                continue;
            }
            if let Ok(spare) = spare_rx.try_recv() {
                pipeline.recycle(spare);
            }
            // Frame N is meshed and rendered while frame N+1 simulates: the stages'
            // serial parts overlap the other's parallel loops, and the bytes are the same.
            let (drawn, stepped) = pipeline
                .draw_and_advance(Outputs::IMAGE, more)
                .with_context(|| context(frame))?;
            t_sim += stepped;
            t_mesh += drawn.times.surface;
            t_render += drawn.times.render;
            let image = drawn.image.context("the pipeline made no image")?;
            if frames_tx.send((frame, image)).is_err() {
                // The writer stopped on an error; joining it below reports that error.
                return Ok(());
            }
            if !more {
                break;
            }
        }
        Ok(())
    })();
    drop(frames_tx);
    let written = writer
        .join()
        .map_err(|_| anyhow::anyhow!("the PNG writer thread panicked"))?;
    produced?;
    let (t_png, bytes) = written?;
    let wall = wall.elapsed();
    bar.finish_and_clear();
    let n = (frames.end - frames.start) as f64;
    let ms = |d: Duration| d.as_secs_f64() * 1e3 / n;
    println!("{:<24} {}", "frames", n as u64);
    println!("{:<24} {}x{}", "size", camera.width, camera.height);
    println!("{:<24} {}", "particles (last)", pipeline.particles().len());
    // Simulation overlaps meshing and rendering, so each stage's wall time includes time
    // it shared the cores with the other.
    println!("{:<24} {:.1}", "simulate ms/frame (overlap)", ms(t_sim));
    println!("{:<24} {:.1}", "surface ms/frame", ms(t_mesh));
    println!("{:<24} {:.1}", "render ms/frame", ms(t_render));
    println!("{:<24} {:.1}", "png ms/frame (overlap)", ms(t_png));
    println!("{:<24} {:.1}", "kB per frame", bytes as f64 / n / 1e3);
    // Wall clock over all frames, writer included: stages overlap, so this is not
    // 1000 / (sum of the stage times).
    println!("{:<24} {:.2}", "frames per wall s", n / wall.as_secs_f64());
    println!("wrote {}", args.out.display());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::parse_frames;

    #[test]
    fn frame_ranges_parse_and_refuse_clearly() {
        assert_eq!(parse_frames("0..60").unwrap(), 0..60);
        assert_eq!(parse_frames("10..=12").unwrap(), 10..13);
        assert!(parse_frames("5..5").unwrap_err().contains("empty"));
        assert!(parse_frames("x").unwrap_err().contains("A..B"));
    }
}
