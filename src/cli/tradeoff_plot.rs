//! The `tradeoff` plot: two panels in one PNG. Left, front error against cost, one marker
//! per configuration; right, the simulated surge fronts against Martin & Moyce (1952).
//!
//! Text comes from the `font8x8` bitmap glyphs (no font files: CI's machine has none).
//! Every point that is not finite is skipped, never plotted at an edge, so a failed run
//! cannot hide among good ones and cannot panic the plot.

use font8x8::legacy::{BASIC_LEGACY, LATIN_LEGACY};
use image::{Rgb, RgbImage};
use toonwater_engine::scene::Quality;
use toonwater_engine::validation::{T_END, T_HELD_OUT, T_WINDOW};

/// One configuration's figures, as the plot needs them.
pub struct PlotPoint {
    /// Solver name (`muller2003`, `dfsph`).
    pub solver: &'static str,
    /// Quality preset.
    pub quality: Quality,
    /// Wall-clock seconds per simulated second.
    pub wall_per_sim: f64,
    /// Mean relative front error over the scored window, dimensionless.
    pub front_error: f64,
    /// The simulated front (T, Z) after every frame.
    pub front: Vec<(f64, f64)>,
}

/// Image size, pixels: two panels of `W / 2` side by side.
const W: u32 = 1280;
const H: u32 = 520;
/// The error target drawn on the left panel, percent.
const TARGET_PCT: f64 = 3.0;

const WHITE: Rgb<u8> = Rgb([255, 255, 255]);
pub(super) const BLACK: Rgb<u8> = Rgb([0, 0, 0]);
const GRID: Rgb<u8> = Rgb([226, 226, 226]);
pub(super) const AXIS: Rgb<u8> = Rgb([60, 60, 60]);
const TARGET: Rgb<u8> = Rgb([90, 90, 90]);
const SHADE: Rgb<u8> = Rgb([255, 243, 205]);
const HELD_OUT: Rgb<u8> = Rgb([222, 236, 248]);
pub(super) const RED: Rgb<u8> = Rgb([205, 40, 35]);
pub(super) const BLUE: Rgb<u8> = Rgb([30, 90, 190]);
pub(super) const OTHER: Rgb<u8> = Rgb([110, 110, 110]);

/// Front error (%) against cost (left) and the fronts Z(T) against the experiment
/// (right); see the module doc. `experiment` is Martin & Moyce's (T, Z) points.
pub fn plot(rows: &[PlotPoint], experiment: &[(f64, f64)]) -> RgbImage {
    let mut c = Canvas::new(W, H);
    cost_panel(&mut c, rows);
    front_panel(&mut c, rows, experiment);
    c.img
}

/// A pixel rectangle, `x0..x1` by `y0..y1` (ends excluded).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Rect {
    pub(super) x0: i64,
    pub(super) y0: i64,
    pub(super) x1: i64,
    pub(super) y1: i64,
}

impl Rect {
    pub(super) fn new(x: i64, y: i64, w: i64, h: i64) -> Rect {
        Rect {
            x0: x,
            y0: y,
            x1: x + w,
            y1: y + h,
        }
    }
    fn contains(&self, x: i64, y: i64) -> bool {
        x >= self.x0 && x < self.x1 && y >= self.y0 && y < self.y1
    }
    fn inside(&self, outer: &Rect) -> bool {
        self.x0 >= outer.x0 && self.y0 >= outer.y0 && self.x1 <= outer.x1 && self.y1 <= outer.y1
    }
    /// The rectangle one pixel in on every side (a plot area inside its frame line).
    pub(super) fn inset(&self) -> Rect {
        Rect {
            x0: self.x0 + 1,
            y0: self.y0 + 1,
            x1: self.x1 - 1,
            y1: self.y1 - 1,
        }
    }
}

/// An image with a clip rectangle: what is drawn outside the clip is dropped, so data
/// marks stay inside their plot area.
pub(super) struct Canvas {
    pub(super) img: RgbImage,
    pub(super) clip: Rect,
}

impl Canvas {
    pub(super) fn new(w: u32, h: u32) -> Canvas {
        Canvas {
            img: RgbImage::from_pixel(w, h, WHITE),
            clip: Rect::new(0, 0, w as i64, h as i64),
        }
    }
    fn full(&self) -> Rect {
        Rect::new(0, 0, self.img.width() as i64, self.img.height() as i64)
    }
    fn put(&mut self, x: i64, y: i64, c: Rgb<u8>) {
        if self.clip.contains(x, y) && self.full().contains(x, y) {
            self.img.put_pixel(x as u32, y as u32, c);
        }
    }
    pub(super) fn fill(&mut self, r: Rect, c: Rgb<u8>) {
        for y in r.y0..r.y1 {
            for x in r.x0..r.x1 {
                self.put(x, y, c);
            }
        }
    }
    pub(super) fn frame(&mut self, r: Rect, c: Rgb<u8>) {
        self.fill(Rect { y1: r.y0 + 1, ..r }, c);
        self.fill(Rect { y0: r.y1 - 1, ..r }, c);
        self.fill(Rect { x1: r.x0 + 1, ..r }, c);
        self.fill(Rect { x0: r.x1 - 1, ..r }, c);
    }
    /// A filled disc of radius `r` px with a one-pixel rim (so overlapping discs part).
    fn disc(&mut self, cx: i64, cy: i64, r: i64, fill: Rgb<u8>, rim: Rgb<u8>) {
        for dy in -r..=r {
            for dx in -r..=r {
                let d2 = dx * dx + dy * dy;
                if d2 <= r * r {
                    let edge = d2 > (r - 1) * (r - 1);
                    self.put(cx + dx, cy + dy, if edge { rim } else { fill });
                }
            }
        }
    }
    /// A polyline through pixel points, `width` px thick; `dash` = (on, off) lengths in
    /// px, the pattern running on along the whole line. A non-finite point breaks it.
    pub(super) fn polyline(
        &mut self,
        pts: &[(f64, f64)],
        c: Rgb<u8>,
        width: i64,
        dash: Option<(f64, f64)>,
    ) {
        let mut run = 0.0;
        for seg in pts.windows(2) {
            let ((ax, ay), (bx, by)) = (seg[0], seg[1]);
            if ![ax, ay, bx, by].iter().all(|v| v.is_finite()) {
                continue;
            }
            let len = ((bx - ax).powi(2) + (by - ay).powi(2)).sqrt();
            // Pixel steps, capped: the axes hold every finite point, so this only bites on
            // absurd inputs, where a coarse line beats a frozen plot.
            let n = (len.ceil() as i64).clamp(1, 20_000);
            for k in 0..n {
                let f = k as f64 / n as f64;
                let on = dash.is_none_or(|(on, off)| (run + f * len) % (on + off) < on);
                if on {
                    let (x, y) = ((ax + f * (bx - ax)).round(), (ay + f * (by - ay)).round());
                    for d in 0..width * width {
                        self.put(x as i64 + d % width, y as i64 + d / width, c);
                    }
                }
            }
            run += len;
        }
    }
    /// Text with its top-left corner at (x, y); each glyph is 8 px square times `scale`.
    pub(super) fn text(&mut self, x: i64, y: i64, s: &str, scale: i64, c: Rgb<u8>) {
        self.glyphs(s, scale, |gx, gy| (x + gx, y + gy), c);
    }
    /// Text turned a quarter left (read bottom to top), starting at (x, y_bottom).
    pub(super) fn text_up(&mut self, x: i64, y_bottom: i64, s: &str, scale: i64, c: Rgb<u8>) {
        self.glyphs(s, scale, |gx, gy| (x + gy, y_bottom - gx), c);
    }
    fn glyphs(&mut self, s: &str, scale: i64, at: impl Fn(i64, i64) -> (i64, i64), c: Rgb<u8>) {
        for (i, ch) in s.chars().enumerate() {
            let rows = glyph(ch);
            for (gy, bits) in rows.iter().enumerate() {
                for gx in 0..8 {
                    // font8x8 stores the leftmost pixel in the lowest bit.
                    if bits >> gx & 1 == 1 {
                        for d in 0..scale * scale {
                            let px = (i as i64 * 8 + gx) * scale + d % scale;
                            let py = gy as i64 * scale + d / scale;
                            let (x, y) = at(px, py);
                            self.put(x, y, c);
                        }
                    }
                }
            }
        }
    }
    /// How many pixels of `r` are marks (not background, grid or shading): the measure
    /// labels and legends use to find a free place.
    fn ink(&self, r: Rect) -> usize {
        let mut n = 0;
        for y in r.y0..r.y1 {
            for x in r.x0..r.x1 {
                if !self.full().contains(x, y) {
                    n += 1;
                    continue;
                }
                let p = *self.img.get_pixel(x as u32, y as u32);
                n += usize::from(p != WHITE && p != GRID && p != SHADE);
            }
        }
        n
    }
}

/// The 8×8 glyph of `ch`: ASCII and Latin-1 (for `·`); anything else shows as `?`.
fn glyph(ch: char) -> [u8; 8] {
    let u = ch as usize;
    match u {
        0..=0x7f => BASIC_LEGACY[u],
        0xa0..=0xff => LATIN_LEGACY[u - 0xa0],
        _ => BASIC_LEGACY['?' as usize],
    }
}

/// Width of `s` in pixels at `scale`.
pub(super) fn text_w(s: &str, scale: i64) -> i64 {
    s.chars().count() as i64 * 8 * scale
}

/// Data ranges mapped onto a plot area; `x` is in log10 units when `log_x`.
pub(super) struct Axes {
    pub(super) area: Rect,
    pub(super) x: (f64, f64),
    pub(super) y: (f64, f64),
    pub(super) log_x: bool,
}

impl Axes {
    /// Pixel column of data value `v` (fractional).
    pub(super) fn px(&self, v: f64) -> f64 {
        let v = if self.log_x { v.log10() } else { v };
        let (a, b) = (self.area.x0 as f64, (self.area.x1 - 1) as f64);
        a + (v - self.x.0) / (self.x.1 - self.x.0) * (b - a)
    }
    /// Pixel row of data value `v` (fractional; rows grow downwards).
    pub(super) fn py(&self, v: f64) -> f64 {
        let (a, b) = (self.area.y0 as f64, (self.area.y1 - 1) as f64);
        b - (v - self.y.0) / (self.y.1 - self.y.0) * (b - a)
    }
}

/// The plot area of panel `p` (0 left, 1 right), px: room left for the y ticks and title,
/// above for the panel title, below for the x ticks and title.
fn area(p: i64) -> Rect {
    let ox = p * (W as i64 / 2);
    Rect {
        x0: ox + 78,
        y0: 46,
        x1: ox + 622,
        y1: 448,
    }
}

/// A round tick step (1, 2, 2.5 or 5 × 10^k) giving at most `max_ticks` steps over `span`.
pub(super) fn nice_step(span: f64, max_ticks: f64) -> f64 {
    let raw = (span / max_ticks).max(1e-12);
    let mag = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 2.5, 5.0, 10.0]
        .into_iter()
        .map(|m| m * mag)
        .find(|&s| s >= raw * (1.0 - 1e-9))
        .unwrap_or(10.0 * mag)
}

/// A tick label for value `v` on a grid of `step`: as many decimals as the step needs.
fn tick_label(v: f64, step: f64) -> String {
    let decimals = (-step.log10().floor()).clamp(0.0, 6.0) as usize;
    let decimals = if (step * 10f64.powi(decimals as i32)).fract().abs() > 1e-6 {
        decimals + 1
    } else {
        decimals
    };
    let s = format!("{v:.decimals$}");
    if s.trim_start_matches(['-', '0', '.']).is_empty() {
        "0".into()
    } else {
        s
    }
}

/// The label of the decade 10^k on a log axis.
fn decade_label(k: i32) -> String {
    match k {
        0..=5 => format!("{}", 10i64.pow(k as u32)),
        -4..=-1 => format!("{:.*}", (-k) as usize, 10f64.powi(k)),
        _ => format!("1e{k}"),
    }
}

/// Linear y ticks every `step` from `y.0` to `y.1`: grid lines and labels.
pub(super) fn y_ticks(c: &mut Canvas, ax: &Axes, step: f64) {
    let n = ((ax.y.1 - ax.y.0) / step + 1e-9).floor() as i64;
    for k in 0..=n {
        let v = ax.y.0 + k as f64 * step;
        let y = ax.py(v).round() as i64;
        c.fill(
            Rect {
                y0: y,
                y1: y + 1,
                ..ax.area
            },
            GRID,
        );
        c.fill(Rect::new(ax.area.x0 - 4, y, 4, 1), AXIS);
        let s = tick_label(v, step);
        c.text(ax.area.x0 - 8 - text_w(&s, 1), y - 4, &s, 1, BLACK);
    }
}

/// Linear x ticks every `step`, as [`y_ticks`].
pub(super) fn x_ticks(c: &mut Canvas, ax: &Axes, step: f64) {
    let n = ((ax.x.1 - ax.x.0) / step + 1e-9).floor() as i64;
    for k in 0..=n {
        let v = ax.x.0 + k as f64 * step;
        let s = tick_label(v, step);
        x_tick(c, ax, ax.px(v).round() as i64, &s, true);
    }
}

/// One x tick at column `x`: a grid line (when `grid`), a tick mark and a centred label.
fn x_tick(c: &mut Canvas, ax: &Axes, x: i64, label: &str, grid: bool) {
    if grid {
        c.fill(
            Rect {
                x0: x,
                x1: x + 1,
                ..ax.area
            },
            GRID,
        );
    }
    let len = if label.is_empty() { 3 } else { 5 };
    c.fill(Rect::new(x, ax.area.y1, 1, len), AXIS);
    c.text(x - text_w(label, 1) / 2, ax.area.y1 + 9, label, 1, BLACK);
}

/// The axis lines, the panel title above, and the axis titles below and to the left.
fn frame_and_titles(c: &mut Canvas, ax: &Axes, title: &str, x_title: &str, y_title: &str) {
    let a = ax.area;
    c.frame(a, AXIS);
    let mid = (a.x0 + a.x1) / 2;
    c.text(mid - text_w(title, 2) / 2, 14, title, 2, BLACK);
    c.text(mid - text_w(x_title, 1) / 2, a.y1 + 30, x_title, 1, BLACK);
    let y_mid = (a.y0 + a.y1) / 2;
    c.text_up(a.x0 - 62, y_mid + text_w(y_title, 1) / 2, y_title, 1, BLACK);
}

/// A legend entry: a small drawing and its text.
enum Key {
    Disc(Rgb<u8>, i64),
    Line(Rgb<u8>, i64, Option<(f64, f64)>),
    Swatch(Rgb<u8>),
}

/// Draws the legend in whichever inside corner of the plot area has the fewest marks.
fn legend(c: &mut Canvas, area: Rect, entries: &[(Key, String)]) {
    let (line_h, pad, key_w) = (14, 6, 26);
    let text_max = entries.iter().map(|(_, s)| text_w(s, 1)).max().unwrap_or(0);
    let (w, h) = (
        key_w + text_max + 2 * pad,
        entries.len() as i64 * line_h + 2 * pad - 4,
    );
    let m = 8;
    let corners = [
        (area.x0 + m, area.y0 + m),
        (area.x1 - m - w, area.y0 + m),
        (area.x1 - m - w, area.y1 - m - h),
        (area.x0 + m, area.y1 - m - h),
    ];
    let (x, y) = corners
        .into_iter()
        .min_by_key(|&(x, y)| c.ink(Rect::new(x, y, w, h)))
        .unwrap_or(corners[0]);
    let b = Rect::new(x, y, w, h);
    c.fill(b, WHITE);
    c.frame(b, Rgb([150, 150, 150]));
    for (i, (key, s)) in entries.iter().enumerate() {
        let (ky, kx) = (y + pad + i as i64 * line_h, x + pad);
        match *key {
            Key::Disc(col, r) => c.disc(kx + 9, ky + 4, r, col, darker(col)),
            Key::Line(col, wd, dash) => c.polyline(
                &[
                    (kx as f64, (ky + 3) as f64),
                    ((kx + 19) as f64, (ky + 3) as f64),
                ],
                col,
                wd,
                dash,
            ),
            Key::Swatch(col) => {
                c.fill(Rect::new(kx + 2, ky - 1, 15, 10), col);
                c.frame(Rect::new(kx + 2, ky - 1, 15, 10), Rgb([200, 180, 120]));
            }
        }
        c.text(x + pad + key_w, ky, s, 1, BLACK);
    }
}

/// The solver's colour: red `muller2003`, blue `dfsph`, grey for any other.
fn solver_colour(solver: &str) -> Rgb<u8> {
    match solver {
        "muller2003" => RED,
        "dfsph" => BLUE,
        _ => OTHER,
    }
}

/// `c` darkened, for rims that keep a marker visible on a neighbour of its colour.
fn darker(c: Rgb<u8>) -> Rgb<u8> {
    Rgb(c.0.map(|v| (v as f64 * 0.6) as u8))
}

/// `c` mixed with white by `f` (0 keeps `c`).
fn lighter(c: Rgb<u8>, f: f64) -> Rgb<u8> {
    Rgb(c.0.map(|v| (v as f64 + (255.0 - v as f64) * f) as u8))
}

/// 0, 1, 2 for draft, preview, final.
fn rank(q: Quality) -> i64 {
    Quality::ALL.iter().position(|&x| x == q).unwrap_or(0) as i64
}

/// Marker radius on the cost panel, px: grows from draft to final.
fn marker_radius(q: Quality) -> i64 {
    4 + 2 * rank(q)
}

/// The rows the cost panel can place: finite, positive cost and finite error, as
/// (row index, cost s/s, error %).
fn cost_points(rows: &[PlotPoint]) -> Vec<(usize, f64, f64)> {
    rows.iter()
        .enumerate()
        .filter(|(_, r)| r.wall_per_sim.is_finite() && r.wall_per_sim > 0.0)
        .filter(|(_, r)| r.front_error.is_finite())
        .map(|(i, r)| (i, r.wall_per_sim, 100.0 * r.front_error))
        .collect()
}

/// The cost panel's axes: whole decades around the costs, 0 to a multiple of 5 % above
/// the largest error (at least 5 %, so the 3 % target always shows).
fn cost_axes(rows: &[PlotPoint]) -> Axes {
    let pts = cost_points(rows);
    let lc = pts.iter().map(|p| p.1.log10());
    let lo = lc.clone().fold(f64::INFINITY, f64::min);
    let hi = lc.fold(f64::NEG_INFINITY, f64::max);
    // A tenth of a decade of margin keeps a marker off the frame.
    let (mut x0, mut x1) = if lo.is_finite() {
        ((lo - 0.1).floor(), (hi + 0.1).ceil())
    } else {
        (0.0, 1.0)
    };
    if x1 <= x0 {
        x1 = x0 + 1.0;
    }
    x0 = x0.max(x1 - 12.0);
    let emax = pts.iter().map(|p| p.2).fold(TARGET_PCT, f64::max);
    let emin = pts.iter().map(|p| p.2).fold(0.0, f64::min);
    let y1 = (emax * 1.08 / 5.0).ceil().max(1.0) * 5.0;
    let y0 = (emin * 1.08 / 5.0).floor() * 5.0;
    Axes {
        area: area(0),
        x: (x0, x1),
        y: (y0, y1),
        log_x: true,
    }
}

/// Left panel: see [`plot`].
fn cost_panel(c: &mut Canvas, rows: &[PlotPoint]) {
    let ax = cost_axes(rows);
    let a = ax.area;
    let step = if ax.y.1 - ax.y.0 <= 60.0 {
        5.0
    } else {
        nice_step(ax.y.1 - ax.y.0, 12.0)
    };
    y_ticks(c, &ax, step);
    for k in ax.x.0 as i32..=ax.x.1 as i32 {
        let d = 10f64.powi(k);
        x_tick(c, &ax, ax.px(d).round() as i64, &decade_label(k), true);
        for m in 2..10 {
            let x = ax.px(d * m as f64).round() as i64;
            if k < ax.x.1 as i32 {
                x_tick(c, &ax, x, "", false);
            }
        }
    }
    frame_and_titles(
        c,
        &ax,
        "Front error against cost",
        "cost: wall seconds per simulated second (log scale)",
        "front error over T in [0.8, 3.3] (%)",
    );
    c.clip = a.inset();
    let ty = ax.py(TARGET_PCT);
    c.polyline(
        &[(a.x0 as f64, ty), (a.x1 as f64, ty)],
        TARGET,
        1,
        Some((6.0, 4.0)),
    );
    let pts = cost_points(rows);
    let centre = |&(_, cost, err): &(usize, f64, f64)| {
        (ax.px(cost).round() as i64, ax.py(err).round() as i64)
    };
    // Large markers first, so a small one on top of a large one stays visible.
    let mut order: Vec<_> = pts.iter().collect();
    order.sort_by_key(|p| -rank(rows[p.0].quality));
    for p in &order {
        let (x, y) = centre(p);
        let col = solver_colour(rows[p.0].solver);
        c.disc(x, y, marker_radius(rows[p.0].quality), col, darker(col));
    }
    let target = "target 3 %";
    let (tw, ty) = (text_w(target, 1), ty.round() as i64);
    let tx = [a.x1 - 6 - tw, a.x0 + 6]
        .into_iter()
        .min_by_key(|&x| c.ink(Rect::new(x, ty - 11, tw, 9)))
        .unwrap_or(a.x0 + 6);
    c.text(tx, ty - 11, target, 1, TARGET);
    for p in &pts {
        let r = &rows[p.0];
        let s = format!("{} {}", r.solver, r.quality.name());
        let (x, y) = centre(p);
        let rad = marker_radius(r.quality);
        let (w, h) = (text_w(&s, 1), 8);
        let spots = [
            (x + rad + 4, y - 4),
            (x - rad - 4 - w, y - 4),
            (x - w / 2, y - rad - 4 - h),
            (x - w / 2, y + rad + 4),
        ];
        // The free-est spot wholly inside the plot; a spot outside counts its missing part.
        let (lx, ly) = spots
            .into_iter()
            .min_by_key(|&(lx, ly)| {
                let b = Rect::new(lx - 1, ly - 1, w + 2, h + 2);
                c.ink(b) + if b.inside(&c.clip) { 0 } else { 10_000 }
            })
            .unwrap_or(spots[0]);
        c.text(lx, ly, &s, 1, darker(solver_colour(r.solver)));
    }
    c.clip = c.full();
    let mut keys: Vec<(Key, String)> = vec![
        (Key::Disc(RED, 5), "muller2003".into()),
        (Key::Disc(BLUE, 5), "dfsph".into()),
    ];
    for q in Quality::ALL {
        keys.push((
            Key::Disc(OTHER, marker_radius(q)),
            format!("{} (size)", q.name()),
        ));
    }
    legend(c, a.inset(), &keys);
    let skipped = rows.len() - pts.len();
    if skipped > 0 {
        let s = format!("{skipped} configuration(s) not shown: cost or error not finite");
        c.text(a.x0, a.y1 + 44, &s, 1, RED);
    }
}

/// Line style per quality on the front panel: (mix with white, width px, dash).
fn front_style(q: Quality) -> (f64, i64, Option<(f64, f64)>) {
    match rank(q) {
        0 => (0.35, 2, Some((2.0, 4.0))),
        1 => (0.15, 2, Some((7.0, 4.0))),
        _ => (0.0, 2, None),
    }
}

/// The finite points of a (T, Z) series.
fn finite(pts: &[(f64, f64)]) -> impl Iterator<Item = &(f64, f64)> {
    pts.iter().filter(|(t, z)| t.is_finite() && z.is_finite())
}

/// The experiment's points the runs reach: they stop at T_END (the front nears the far
/// wall), and later points compare with nothing.
fn compared(experiment: &[(f64, f64)]) -> Vec<(f64, f64)> {
    experiment
        .iter()
        .copied()
        .filter(|&(t, _)| t <= T_END)
        .collect()
}

/// The front panel's axes: T from 0 (or below) to past the scored window and the data,
/// Z from 1 (the column's width, where every front starts) to past the data.
fn front_axes(rows: &[PlotPoint], experiment: &[(f64, f64)]) -> Axes {
    let experiment = &compared(experiment)[..];
    let all = rows
        .iter()
        .flat_map(|r| finite(&r.front))
        .chain(finite(experiment));
    let (mut t0, mut t1, mut z0, mut z1) = (0.0f64, T_WINDOW.1, 1.0f64, 2.0f64);
    for &(t, z) in all {
        (t0, t1, z0, z1) = (t0.min(t), t1.max(t), z0.min(z), z1.max(z));
    }
    let (ts, zs) = (nice_step(t1 - t0, 10.0), nice_step(z1 - z0, 10.0));
    let (t0, t1) = ((t0 / ts).floor() * ts, (t1 / ts).ceil() * ts);
    let (z0, z1) = ((z0 / zs).floor() * zs, (z1 / zs).ceil() * zs);
    Axes {
        area: area(1),
        x: (t0, t1),
        y: (z0, z1),
        log_x: false,
    }
}

/// Right panel: see [`plot`].
fn front_panel(c: &mut Canvas, rows: &[PlotPoint], experiment: &[(f64, f64)]) {
    let experiment = &compared(experiment)[..];
    let ax = front_axes(rows, experiment);
    let a = ax.area;
    let (h0, h1) = (
        ax.px(T_HELD_OUT.0).round() as i64,
        ax.px(T_HELD_OUT.1).round() as i64,
    );
    c.fill(
        Rect {
            x0: h0,
            x1: h1 + 1,
            ..a
        },
        HELD_OUT,
    );
    let (w0, w1) = (
        ax.px(T_WINDOW.0).round() as i64,
        ax.px(T_WINDOW.1).round() as i64,
    );
    c.fill(
        Rect {
            x0: w0,
            x1: w1 + 1,
            ..a
        },
        SHADE,
    );
    y_ticks(c, &ax, nice_step(ax.y.1 - ax.y.0, 10.0));
    x_ticks(c, &ax, nice_step(ax.x.1 - ax.x.0, 10.0));
    frame_and_titles(
        c,
        &ax,
        "Surge front against experiment",
        "T = t·sqrt(2g/a)",
        "Z = x/a (front position / column width)",
    );
    c.clip = a.inset();
    let mut keys = Vec::new();
    // Drafts first and finals last, so the best-resolved line is the one on top.
    let mut order: Vec<_> = rows.iter().collect();
    order.sort_by_key(|r| rank(r.quality));
    for r in order {
        let (mix, width, dash) = front_style(r.quality);
        let col = lighter(solver_colour(r.solver), mix);
        let pts: Vec<_> = r.front.iter().map(|&(t, z)| (ax.px(t), ax.py(z))).collect();
        c.polyline(&pts, col, width, dash);
        keys.push((
            Key::Line(col, width, dash),
            format!("{} {}", r.solver, r.quality.name()),
        ));
    }
    for &(t, z) in finite(experiment) {
        c.disc(
            ax.px(t).round() as i64,
            ax.py(z).round() as i64,
            3,
            BLACK,
            BLACK,
        );
    }
    c.clip = c.full();
    keys.push((Key::Disc(BLACK, 3), "Martin & Moyce 1952".into()));
    keys.push((Key::Swatch(SHADE), "scored window".into()));
    keys.push((Key::Swatch(HELD_OUT), "held-out window".into()));
    legend(c, a.inset(), &keys);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(solver: &'static str, quality: Quality, cost: f64, err: f64) -> PlotPoint {
        let front = (0..60)
            .map(|k| (0.1 * k as f64, 1.0 + 0.2 * (0.1 * k as f64).powi(2)))
            .collect();
        PlotPoint {
            solver,
            quality,
            wall_per_sim: cost,
            front_error: err,
            front,
        }
    }

    fn six() -> Vec<PlotPoint> {
        vec![
            row("muller2003", Quality::Draft, 1.8, 0.026),
            row("muller2003", Quality::Preview, 11.0, 0.08),
            row("muller2003", Quality::Final, 41.0, 0.123),
            row("dfsph", Quality::Draft, 1.9, 0.12),
            row("dfsph", Quality::Preview, 9.2, 0.144),
            row("dfsph", Quality::Final, 30.0, 0.155),
        ]
    }

    fn experiment() -> Vec<(f64, f64)> {
        vec![(0.8, 1.2), (1.5, 1.7), (2.5, 2.6), (3.3, 3.4), (5.0, 6.0)]
    }

    /// Pixels of colour `col` within `r` px of (x, y).
    fn near(img: &RgbImage, x: f64, y: f64, r: i64, col: Rgb<u8>) -> usize {
        let (x, y) = (x.round() as i64, y.round() as i64);
        let mut n = 0;
        for dy in -r..=r {
            for dx in -r..=r {
                let (px, py) = (x + dx, y + dy);
                if px >= 0 && py >= 0 && px < img.width() as i64 && py < img.height() as i64 {
                    n += usize::from(*img.get_pixel(px as u32, py as u32) == col);
                }
            }
        }
        n
    }

    #[test]
    fn image_has_the_layout_size() {
        let img = plot(&six(), &experiment());
        assert_eq!(img.dimensions(), (W, H));
        assert_eq!((W, H), (1280, 520));
    }

    #[test]
    fn markers_sit_where_the_axes_put_them() {
        let rows = six();
        let img = plot(&rows, &experiment());
        let ax = cost_axes(&rows);
        // The blue final marker (cost 30, 15.5 %) and the red draft (1.8, 2.6 %).
        assert!(near(&img, ax.px(30.0), ax.py(15.5), 2, BLUE) >= 9);
        assert!(near(&img, ax.px(1.8), ax.py(2.6), 2, RED) >= 9);
        // And not where no configuration is: (cost 3, error 10 %).
        assert_eq!(near(&img, ax.px(3.0), ax.py(10.0), 6, BLUE), 0);
        assert_eq!(near(&img, ax.px(3.0), ax.py(10.0), 6, RED), 0);
    }

    #[test]
    fn experiment_points_are_black_on_the_front_panel() {
        let rows = six();
        let exp = experiment();
        let img = plot(&rows, &exp);
        let ax = front_axes(&rows, &exp);
        assert!(near(&img, ax.px(5.0), ax.py(6.0), 1, BLACK) >= 9);
        // The scored window is shaded halfway up, away from lines and labels.
        let z_mid = 0.5 * (ax.y.0 + ax.y.1);
        assert_eq!(
            *img.get_pixel(ax.px(3.0) as u32, ax.py(z_mid) as u32),
            SHADE
        );
        // The held-out window after it is shaded apart; before the scored window the
        // background is white.
        assert_eq!(
            *img.get_pixel(ax.px(4.0) as u32 + 3, ax.py(z_mid) as u32),
            HELD_OUT
        );
        assert_eq!(
            *img.get_pixel(ax.px(0.4) as u32, ax.py(z_mid) as u32),
            WHITE
        );
    }

    #[test]
    fn target_line_is_drawn_at_three_percent() {
        let rows = six();
        let img = plot(&rows, &experiment());
        let ax = cost_axes(&rows);
        let y = ax.py(TARGET_PCT).round() as u32;
        let on_row = (ax.area.x0..ax.area.x1)
            .filter(|&x| *img.get_pixel(x as u32, y) == TARGET)
            .count();
        // Dashes of 6 on, 4 off over ~540 px, less what markers and labels cover.
        assert!(on_row > 200, "{on_row} target pixels");
        let y_off = ax.py(TARGET_PCT + 2.5).round() as u32;
        let off_row = (ax.area.x0..ax.area.x1)
            .filter(|&x| *img.get_pixel(x as u32, y_off) == TARGET)
            .count();
        assert!(off_row < 20, "{off_row} target pixels off the line");
    }

    #[test]
    fn error_axis_grows_past_thirty_percent() {
        let mut rows = six();
        rows[0].front_error = 0.52;
        let ax = cost_axes(&rows);
        assert!(ax.y.1 >= 52.0, "{:?}", ax.y);
        let img = plot(&rows, &experiment());
        assert!(near(&img, ax.px(1.8), ax.py(52.0), 2, RED) >= 9);
    }

    #[test]
    fn one_row_empty_fronts_and_nan_do_not_panic() {
        let mut one = vec![row("dfsph", Quality::Final, 5.0, 0.04)];
        one[0].front.clear();
        assert_eq!(plot(&one, &[]).dimensions(), (W, H));
        let mut rows = six();
        rows[0].wall_per_sim = f64::NAN;
        rows[1].front_error = f64::INFINITY;
        rows[2].wall_per_sim = 0.0;
        rows[3].front = vec![(f64::NAN, 1.0), (1.0, f64::INFINITY), (2.0, 2.0)];
        rows[3].front_error = f64::NEG_INFINITY;
        rows[4].front_error = f64::NAN;
        rows[5].wall_per_sim = f64::INFINITY;
        let img = plot(&rows, &[(f64::NAN, f64::NAN)]);
        assert_eq!(img.dimensions(), (W, H));
        // Nothing finite on the cost panel: its red and blue pixels are the legend's alone,
        // as in a plot of no rows at all.
        let coloured = |img: &RgbImage| {
            let a = area(0);
            (a.x0..a.x1)
                .flat_map(|x| (a.y0..a.y1).map(move |y| (x, y)))
                .filter(|&(x, y)| {
                    let p = *img.get_pixel(x as u32, y as u32);
                    p == RED || p == BLUE
                })
                .count()
        };
        let none = plot(&[], &[]);
        assert_eq!(none.dimensions(), (W, H));
        assert!(coloured(&none) > 0);
        assert_eq!(coloured(&img), coloured(&none));
        assert!(coloured(&plot(&six(), &[])) > coloured(&none) + 100);
    }

    #[test]
    fn text_puts_ink_where_drawn_and_nowhere_else() {
        let mut c = Canvas::new(200, 60);
        c.text(10, 10, "Z = x/a", 1, BLACK);
        c.text_up(150, 50, "T·", 2, BLACK);
        let dark = |r: Rect| c.ink(r);
        assert!(dark(Rect::new(10, 10, text_w("Z = x/a", 1), 8)) > 20);
        // Rotated text lies in a 16 px column left-to-right, 32 px tall above y = 50.
        assert!(dark(Rect::new(150, 19, 16, 32)) > 20);
        // The rest of the canvas is untouched.
        let total = dark(c.full());
        let inside =
            dark(Rect::new(10, 10, text_w("Z = x/a", 1), 8)) + dark(Rect::new(150, 19, 16, 32));
        assert_eq!(total, inside);
        assert_eq!(dark(Rect::new(80, 30, 60, 30)), 0);
        // The middle dot comes from the Latin-1 table, not the `?` fallback.
        assert_ne!(glyph('·'), glyph('?'));
        assert_ne!(glyph('·'), [0; 8]);
    }

    #[test]
    fn labels_name_each_configuration() {
        // A label is dark text next to its marker: some pixel of the darker solver colour
        // lies within a label's reach of the marker.
        let rows = six();
        let img = plot(&rows, &experiment());
        let ax = cost_axes(&rows);
        for r in &rows {
            let (x, y) = (ax.px(r.wall_per_sim), ax.py(100.0 * r.front_error));
            let reach = marker_radius(r.quality) + 4 + text_w("muller2003 preview", 1);
            let dark = darker(solver_colour(r.solver));
            assert!(
                near(&img, x, y, reach, dark) > 30,
                "{} {}",
                r.solver,
                r.quality.name()
            );
        }
    }

    #[test]
    fn tick_labels_read_as_numbers() {
        assert_eq!(tick_label(0.0, 5.0), "0");
        assert_eq!(tick_label(15.0, 5.0), "15");
        assert_eq!(tick_label(1.5, 0.5), "1.5");
        assert_eq!(tick_label(2.5, 2.5), "2.5");
        assert_eq!(decade_label(-1), "0.1");
        assert_eq!(decade_label(2), "100");
        assert_eq!(nice_step(14.0, 10.0), 2.0);
        assert_eq!(nice_step(6.5, 10.0), 1.0);
    }
}
