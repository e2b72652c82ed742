//! The cost curve: each solver's scaled dam break at growing particle counts, with the
//! surface and the 1280×720 frame of each size, and the fitted power of N.
//!
//! `cargo run --release --example cost_curve -- [SIZES] [STEPS] [SVG]`: SIZES is a comma
//! list of particle counts with `k`/`M` suffixes (default `10k,100k,1M`), STEPS the timed
//! 1 ms frames per size after 2 untimed ones (default 3), SVG where the log-log plot goes
//! (default none). Prints a markdown table per solver: per substep the time,
//! particle-steps/s, neighbour pairs/s (directed, i.e. list entries) and state bytes per
//! particle; per frame the surface extraction and the render (after one warm-up render)
//! in seconds; then each series' exponent b of time ≈ a N^b, least squares in log-log.

use std::time::Instant;

use toonwater_engine::render::{Camera, NamedView, RenderScene, Renderer, Style};
use toonwater_engine::scene::{Limits, SolverMethod, scaled_dam_break};
use toonwater_engine::sim::Simulation;
use toonwater_engine::surface::{SurfaceParams, extract};

type Failure = Box<dyn std::error::Error>;

/// Untimed frames before the timed ones.
const WARM_UP: usize = 2;

/// One size's figures.
#[derive(Clone, Copy, Debug)]
struct Point {
    particles: usize,
    step_s: f64,
    neighbours: f64,
    bytes_per_particle: f64,
    surface_s: f64,
    render_s: f64,
}

fn main() -> Result<(), Failure> {
    let args: Vec<String> = std::env::args().collect();
    let sizes = parse_sizes(args.get(1).map_or("10k,100k,1M", String::as_str))?;
    let steps: usize = args.get(2).map_or(Ok(3), |s| s.parse())?;
    let svg = args.get(3);
    let mut curves = Vec::new();
    for (name, method) in [
        ("muller2003", SolverMethod::Muller2003),
        ("dfsph", SolverMethod::Dfsph),
    ] {
        println!("\n### {name}\n");
        println!(
            "| particles | step (s) | M particle-steps/s | M neighbour pairs/s | state bytes/particle | surface (s/frame) | render 1280×720 (s/frame) |"
        );
        println!("|---|---|---|---|---|---|---|");
        let mut points = Vec::new();
        for &n in &sizes {
            let p = measure(method, n, steps)?;
            println!(
                "| {} | {:.4} | {:.2} | {:.1} | {:.0} | {:.3} | {:.3} |",
                p.particles,
                p.step_s,
                p.particles as f64 / p.step_s * 1e-6,
                p.particles as f64 * p.neighbours / p.step_s * 1e-6,
                p.bytes_per_particle,
                p.surface_s,
                p.render_s
            );
            points.push(p);
        }
        let fit = |f: fn(&Point) -> f64| exponent(&points, f);
        println!(
            "\nfitted exponent b (time ∝ N^b): step {:.3}, surface {:.3}, render {:.3}",
            fit(|p| p.step_s),
            fit(|p| p.surface_s),
            fit(|p| p.render_s)
        );
        curves.push((name, points));
    }
    if let Some(path) = svg {
        std::fs::write(path, plot(&curves))?;
        println!("\nplot: {path}");
    }
    Ok(())
}

/// `10k,100k,1M` → [10_000, 100_000, 1_000_000].
fn parse_sizes(list: &str) -> Result<Vec<usize>, Failure> {
    list.split(',')
        .map(|s| {
            let (num, mul) = match s.strip_suffix('M') {
                Some(n) => (n, 1_000_000.0),
                None => s.strip_suffix('k').map_or((s, 1.0), |n| (n, 1_000.0)),
            };
            Ok((num.parse::<f64>()? * mul) as usize)
        })
        .collect()
}

/// One solver at one size: the timed frames, then the surface and frame of the last one.
fn measure(method: SolverMethod, n: usize, steps: usize) -> Result<Point, Failure> {
    let mut scene = scaled_dam_break(n);
    scene.solver.method = method;
    scene.solver.frame_dt = 0.001;
    // The service's particle and grid caps do not bound a bench.
    let limits = Limits {
        max_particles: usize::MAX,
        max_grid_cells: usize::MAX,
    };
    let mut sim = Simulation::from_scene(&scene, &limits)?;
    for _ in 0..WARM_UP {
        sim.step_frame()?;
    }
    let (mut substeps, mut neighbours) = (0u32, 0.0);
    let start = Instant::now();
    for _ in 0..steps {
        let r = sim.step_frame()?;
        substeps += r.substeps;
        neighbours = f64::from(r.health.mean_neighbours);
    }
    let step_s = start.elapsed().as_secs_f64() / f64::from(substeps.max(1));
    let particles = sim.particles().len();
    let bytes_per_particle = sim.heap_bytes() as f64 / particles as f64;
    let p = sim.particles();
    let start = Instant::now();
    let params = SurfaceParams::for_spacing(sim.fluid().spacing);
    let mesh = extract(&p.position, Some(&p.velocity), &params)?;
    let surface_s = start.elapsed().as_secs_f64();
    let view = RenderScene::from_scene(sim.scene(), sim.fluid(), sim.time());
    let camera = Camera::named(
        NamedView::ThreeQuarter,
        view.domain_min,
        view.domain_max,
        1280,
        720,
    );
    let (style, rho0) = (Style::default(), sim.fluid().rest_density);
    let mut renderer = Renderer::new();
    // The first render sizes the renderer's buffers and scenery; a session's frames reuse them.
    renderer.render(&mesh, p, &view, &camera, &style, rho0)?;
    let start = Instant::now();
    renderer.render(&mesh, p, &view, &camera, &style, rho0)?;
    let render_s = start.elapsed().as_secs_f64();
    eprintln!(
        "{method:?} {particles}: {substeps} substeps, {} triangles",
        mesh.triangle_count()
    );
    Ok(Point {
        particles,
        step_s,
        neighbours,
        bytes_per_particle,
        surface_s,
        render_s,
    })
}

/// b of y ≈ a N^b by least squares on (ln N, ln y).
fn exponent(points: &[Point], y: fn(&Point) -> f64) -> f64 {
    let xy: Vec<(f64, f64)> = points
        .iter()
        .map(|p| ((p.particles as f64).ln(), y(p).ln()))
        .collect();
    let k = xy.len() as f64;
    let (mx, my) = (
        xy.iter().map(|p| p.0).sum::<f64>() / k,
        xy.iter().map(|p| p.1).sum::<f64>() / k,
    );
    let sxy: f64 = xy.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = xy.iter().map(|p| (p.0 - mx).powi(2)).sum();
    sxy / sxx
}

/// A log-log SVG of seconds against particles: each solver's step (solid), surface
/// (dashed) and render (dotted) per frame, decades gridded.
fn plot(curves: &[(&str, Vec<Point>)]) -> String {
    let all: Vec<&Point> = curves.iter().flat_map(|c| &c.1).collect();
    let ys = |p: &Point| [p.step_s, p.surface_s, p.render_s];
    let (x0, x1) = decades(all.iter().map(|p| p.particles as f64));
    let (y0, y1) = decades(all.iter().flat_map(|p| ys(p)));
    let (w, h, m) = (720.0, 480.0, 70.0);
    let px = |x: f64| m + (x.log10() - x0) / (x1 - x0) * (w - 2.0 * m);
    let py = |y: f64| h - m - (y.log10() - y0) / (y1 - y0) * (h - 2.0 * m);
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n"
    );
    for d in x0 as i32..=x1 as i32 {
        let x = px(10f64.powi(d));
        s += &format!(
            "<line x1=\"{x}\" y1=\"{m}\" x2=\"{x}\" y2=\"{}\" stroke=\"#ddd\"/><text x=\"{x}\" y=\"{}\" text-anchor=\"middle\">1e{d}</text>\n",
            h - m,
            h - m + 18.0
        );
    }
    for d in y0 as i32..=y1 as i32 {
        let y = py(10f64.powi(d));
        s += &format!(
            "<line x1=\"{m}\" y1=\"{y}\" x2=\"{}\" y2=\"{y}\" stroke=\"#ddd\"/><text x=\"{}\" y=\"{}\" text-anchor=\"end\">1e{d} s</text>\n",
            w - m,
            m - 6.0,
            y + 4.0
        );
    }
    s += &format!(
        "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">particles</text>\n",
        w / 2.0,
        h - 20.0
    );
    let colours = ["#1f77b4", "#d62728"];
    let dashes = ["", "6,4", "2,3"];
    let what = ["step", "surface", "render"];
    let mut legend = 0;
    for ((name, points), colour) in curves.iter().zip(colours) {
        for (k, dash) in dashes.iter().enumerate() {
            // The surface and frame do not depend on the solver: drawn once.
            if k > 0 && legend >= 3 {
                continue;
            }
            let path: Vec<String> = points
                .iter()
                .map(|p| format!("{:.1},{:.1}", px(p.particles as f64), py(ys(p)[k])))
                .collect();
            s += &format!(
                "<polyline points=\"{}\" fill=\"none\" stroke=\"{colour}\" stroke-width=\"2\" stroke-dasharray=\"{dash}\"/>\n",
                path.join(" ")
            );
            let label = if k == 0 {
                format!("{name} step")
            } else {
                format!("{} per frame ({name} run)", what[k])
            };
            let ly = m + 16.0 * legend as f64;
            s += &format!(
                "<line x1=\"{}\" y1=\"{ly}\" x2=\"{}\" y2=\"{ly}\" stroke=\"{colour}\" stroke-width=\"2\" stroke-dasharray=\"{dash}\"/><text x=\"{}\" y=\"{}\">{label}</text>\n",
                m + 10.0,
                m + 40.0,
                m + 46.0,
                ly + 4.0
            );
            legend += 1;
        }
    }
    s + "</svg>\n"
}

/// The whole decades (log10) around `values`.
fn decades(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values.fold((f64::MAX, f64::MIN), |(lo, hi), v| {
        (lo.min(v.log10()), hi.max(v.log10()))
    });
    (lo.floor(), hi.ceil().max(lo.floor() + 1.0))
}
