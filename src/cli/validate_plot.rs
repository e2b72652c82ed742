//! The `validate spheric2` plot: eight panels (H1–H4, then P1, P3, P5, P7), each the
//! simulated series (blue) over the experiment's (grey), against time. Drawn with the
//! `tradeoff` plot's canvas and axes.

use super::tradeoff_plot::{
    AXIS, Axes, BLACK, BLUE, Canvas, OTHER, Rect, nice_step, text_w, x_ticks, y_ticks,
};
use image::RgbImage;
use toonwater_engine::probes::ProbeSeries;
use toonwater_engine::validation::spheric2::{Experiment, HEIGHT_PROBES, PLOTTED_SENSORS};

/// Image size, pixels: 4 × 2 panels.
const W: u32 = 1600;
const H: u32 = 760;

/// The panels: simulated against measured, per probe; see the module doc.
pub fn plot(title: &str, series: &ProbeSeries, exp: &Experiment) -> RgbImage {
    let mut c = Canvas::new(W, H);
    c.text(W as i64 / 2 - text_w(title, 2) / 2, 8, title, 2, BLACK);
    let t_end = series.time.last().copied().unwrap_or(1.0).max(0.1);
    for (k, name) in HEIGHT_PROBES.iter().chain(&PLOTTED_SENSORS).enumerate() {
        let (col, row) = (k as i64 % 4, k as i64 / 4);
        let area = Rect::new(70 + col * 400, 50 + row * 360, 310, 270);
        let sim: Vec<(f64, f64)> = match series.column(name) {
            Some(v) => series
                .time
                .iter()
                .zip(v)
                .map(|(&t, v)| (t, v as f64))
                .collect(),
            None => continue,
        };
        let measured: Vec<(f64, f64)> = exp
            .column(name)
            .map(|v| exp.time.iter().copied().zip(v.iter().copied()).collect())
            .unwrap_or_default();
        let pressure = name.starts_with('P');
        let scale = if pressure { 1e-3 } else { 1.0 };
        let in_time = |p: &&(f64, f64)| p.0 <= t_end && p.1.is_finite();
        let (lo, hi) = sim
            .iter()
            .chain(&measured)
            .filter(in_time)
            .fold((0.0f64, 0.0f64), |(a, b), p| {
                (a.min(p.1 * scale), b.max(p.1 * scale))
            });
        let hi = if hi > lo { hi } else { lo + 1.0 };
        let ystep = nice_step(hi - lo, 6.0);
        let ax = Axes {
            area,
            x: (0.0, t_end),
            y: ((lo / ystep).floor() * ystep, (hi / ystep).ceil() * ystep),
            log_x: false,
        };
        y_ticks(&mut c, &ax, ystep);
        x_ticks(&mut c, &ax, nice_step(t_end, 6.0));
        c.frame(area, AXIS);
        let unit = if pressure { "kPa" } else { "m" };
        let label = format!("{name} ({unit})");
        c.text(area.x0 + 6, area.y0 + 6, &label, 1, BLACK);
        c.text(
            area.x1 - text_w("t (s)", 1),
            area.y1 + 24,
            "t (s)",
            1,
            BLACK,
        );
        c.clip = area.inset();
        let px = |pts: &[(f64, f64)]| -> Vec<(f64, f64)> {
            pts.iter()
                .filter(|p| p.0 <= t_end)
                .map(|&(t, v)| (ax.px(t), ax.py(v * scale)))
                .collect()
        };
        c.polyline(&px(&measured), OTHER, 1, None);
        c.polyline(&px(&sim), BLUE, 2, None);
        c.clip = Rect::new(0, 0, W as i64, H as i64);
    }
    let key_y = H as i64 - 22;
    c.fill(Rect::new(70, key_y + 3, 24, 2), BLUE);
    c.text(100, key_y, "simulated", 1, BLACK);
    c.fill(Rect::new(200, key_y + 3, 24, 1), OTHER);
    c.text(
        230,
        key_y,
        "MARIN experiment (Kleefsman et al. 2005)",
        1,
        BLACK,
    );
    c.img
}
