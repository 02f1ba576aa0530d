//! Ground truth for the video page: motions known exactly (a pendulum integrated to 1e-10,
//! a falling ball) are drawn here, anti-aliased at sub-pixel positions, encoded by the
//! `ffmpeg` command line to real video files, and analysed by the page in headless
//! Chromium the way a student would: open the clip, type the rate, click the stick's ends
//! and type its length, click the origin, the pivot and the ball, step back with ←,
//! auto-track, read the table. The tracked positions are compared with the positions the
//! frames were drawn from; g comes back through the page's period and its pendulum-g link
//! (run by the library), and through a fit of the exported CSV (`dynlab-analysis`).
//!
//! Skips (and says why) without `ffmpeg`; `.ci/run` installs it. Needs chromium and
//! chromium-driver like tests/browser.rs.

mod common;
use common::*;

use dynlab_activities::units::Dimension;
use dynlab_activities::{find, params_from_text};
use dynlab_analysis::fit::{Model, fit};
use dynlab_analysis::project::VideoProject;
use dynlab_analysis::table::Table;
use serde_json::{Value, json};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};
use thirtyfour::prelude::*;
use tiny_skia::{Color, FillRule, Paint, PathBuilder, Pixmap, Stroke, Transform};

const W: u32 = 640;
const H: u32 = 480;
/// The scale the frames are drawn at: the stick is 400 px long and stands for 2 m.
const PX_PER_M: f64 = 200.0;
const G: f64 = 9.81;
const STICK: [(f64, f64); 2] = [(120.0, 450.0), (520.0, 450.0)];
const BALL_RADIUS: f32 = 10.0;

/// A clip to draw: the ball's centre in every frame (image pixels, y down).
struct Clip {
    name: &'static str,
    fps: f64,
    ball: Vec<(f64, f64)>,
    pivot: Option<(f64, f64)>,
    origin: (f64, f64),
    stick_text: &'static str,
    /// A post drawn in front of the ball (x0, y0, x1, y1), hiding it for a few frames.
    post: Option<(f64, f64, f64, f64)>,
}

impl Clip {
    /// The frames whose template patch (the page's default half-size, 10 px, around the
    /// ball's centre) overlaps the post: the ones the tracker may fail on.
    fn hidden(&self) -> Vec<usize> {
        let Some((x0, y0, x1, y1)) = self.post else {
            return Vec::new();
        };
        let r = 10.0;
        (0..self.ball.len())
            .filter(|&k| {
                let (x, y) = self.ball[k];
                x + r >= x0 && x - r <= x1 && y + r >= y0 && y - r <= y1
            })
            .collect()
    }
}

/// Where the frames come from: a video file or a selection of image files.
enum Source {
    Video(PathBuf),
    Frames(Vec<PathBuf>),
}

impl Source {
    fn label(&self) -> String {
        match self {
            Source::Video(p) => p.display().to_string(),
            Source::Frames(f) => format!("{} PNG frames", f.len()),
        }
    }
    fn stem(&self) -> String {
        match self {
            Source::Video(p) => p
                .file_stem()
                .and_then(|s| s.to_str())
                .unwrap_or("")
                .to_string(),
            // The page names a frame sequence after its first file, digits dropped.
            Source::Frames(f) => f[0]
                .file_name()
                .and_then(|s| s.to_str())
                .unwrap_or("")
                .trim_end_matches(".png")
                .trim_end_matches(|c: char| c.is_ascii_digit() || "-_ .".contains(c))
                .to_string(),
        }
    }
}

/// θ'' = −(g/L) sin θ by classical RK4 at h = 1e-4 s (error ~1e-14 rad over seconds),
/// sampled at k/fps: at rest at θ0 until t_hit, then moving from θ0 with ω0 (a released
/// pendulum: t_hit = 0, ω0 = 0; a ballistic pendulum: hit at t_hit).
fn swing(l: f64, theta0: f64, omega0: f64, t_hit: f64, fps: f64, n: usize) -> Vec<f64> {
    let f = |th: f64, om: f64| (om, -(G / l) * th.sin());
    let h: f64 = 1e-4;
    let (mut th, mut om, mut t) = (theta0, omega0, t_hit);
    let mut out = Vec::with_capacity(n);
    for k in 0..n {
        let tk = k as f64 / fps;
        if tk < t_hit {
            out.push(theta0);
            continue;
        }
        while t < tk - 1e-12 {
            let step = h.min(tk - t);
            let (a1, b1) = f(th, om);
            let (a2, b2) = f(th + 0.5 * step * a1, om + 0.5 * step * b1);
            let (a3, b3) = f(th + 0.5 * step * a2, om + 0.5 * step * b2);
            let (a4, b4) = f(th + step * a3, om + step * b3);
            th += step / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4);
            om += step / 6.0 * (b1 + 2.0 * b2 + 2.0 * b3 + b4);
            t += step;
        }
        out.push(th);
    }
    out
}

/// A pendulum of L = 156 px = 0.78 m released at the 5-12-13 angle (22.62°), so its first
/// position is a whole pixel (the student's click lands on it exactly), 30 fps, 4 s.
fn pendulum_clip() -> Clip {
    let pivot = (320.0, 40.0);
    let (dx, dy) = (60.0, 144.0);
    let l_px: f64 = 156.0;
    let theta0 = f64::atan2(dx, dy);
    let fps = 30.0;
    let ball = swing(l_px / PX_PER_M, theta0, 0.0, 0.0, fps, 120)
        .into_iter()
        .map(|th| (pivot.0 + l_px * th.sin(), pivot.1 + l_px * th.cos()))
        .collect();
    Clip {
        name: "pendulum",
        fps,
        ball,
        pivot: Some(pivot),
        origin: pivot,
        stick_text: "200 cm",
        post: None,
    }
}

/// A ball dropped from rest at (320, 40), 60 fps, 0.6 s (353 px of fall).
fn fall_clip() -> Clip {
    let fps = 60.0;
    let ball = (0..37)
        .map(|k| {
            let t = k as f64 / fps;
            (320.0, 40.0 + 0.5 * G * t * t * PX_PER_M)
        })
        .collect();
    Clip {
        name: "fall",
        fps,
        ball,
        pivot: None,
        origin: (320.0, 40.0),
        stick_text: "2 m",
        post: None,
    }
}

/// The ballistic pendulum: the bob hangs at rest for 9.5 frames, then is hit and swings
/// from θ = 0 with ω0 = 1.2 rad/s (L = 0.78 m, so φ_max = 19.45°), 30 fps, 50 frames.
const OMEGA0: f64 = 1.2;
fn ballistic_clip() -> Clip {
    let pivot = (320.0, 40.0);
    let l_px: f64 = 156.0;
    let fps = 30.0;
    let ball = swing(l_px / PX_PER_M, 0.0, OMEGA0, 9.5 / fps, fps, 50)
        .into_iter()
        .map(|th| (pivot.0 + l_px * th.sin(), pivot.1 + l_px * th.cos()))
        .collect();
    Clip {
        name: "ballistic",
        fps,
        ball,
        pivot: Some(pivot),
        origin: pivot,
        stick_text: "78.74 in",
        post: None,
    }
}

/// The falling ball passing behind a post: the tracker must stop there and say so, and
/// go on from a later frame once the student has skipped the hidden ones.
fn hidden_fall_clip() -> Clip {
    Clip {
        name: "fall-behind-post",
        post: Some((290.0, 200.0, 350.0, 240.0)),
        ..fall_clip()
    }
}

fn paint(r: u8, g: u8, b: u8) -> Paint<'static> {
    let mut p = Paint::default();
    p.set_color(Color::from_rgba8(r, g, b, 255));
    p.anti_alias = true;
    p
}

/// Every frame as RGBA bytes: a light background, the stick with end ticks, the pivot and
/// string (pendulum), the dark ball at its exact sub-pixel centre.
fn render(clip: &Clip) -> Vec<u8> {
    let mut out = Vec::new();
    for &(bx, by) in &clip.ball {
        let mut pm = Pixmap::new(W, H).expect("pixmap");
        pm.fill(Color::from_rgba8(236, 234, 228, 255));
        let stroke = |w: f32| Stroke {
            width: w,
            ..Stroke::default()
        };
        let mut pb = PathBuilder::new();
        pb.move_to(STICK[0].0 as f32, STICK[0].1 as f32);
        pb.line_to(STICK[1].0 as f32, STICK[1].1 as f32);
        for (x, y) in STICK {
            pb.move_to(x as f32, y as f32 - 10.0);
            pb.line_to(x as f32, y as f32 + 10.0);
        }
        let stick = pb.finish().expect("stick");
        pm.stroke_path(
            &stick,
            &paint(120, 70, 30),
            &stroke(3.0),
            Transform::identity(),
            None,
        );
        if let Some((px, py)) = clip.pivot {
            let mut pb = PathBuilder::new();
            pb.move_to(px as f32, py as f32);
            pb.line_to(bx as f32, by as f32);
            let string = pb.finish().expect("string");
            pm.stroke_path(
                &string,
                &paint(150, 150, 150),
                &stroke(1.0),
                Transform::identity(),
                None,
            );
            let pivot = PathBuilder::from_circle(px as f32, py as f32, 3.0).expect("pivot");
            pm.fill_path(
                &pivot,
                &paint(60, 60, 60),
                FillRule::Winding,
                Transform::identity(),
                None,
            );
        }
        let ball = PathBuilder::from_circle(bx as f32, by as f32, BALL_RADIUS).expect("ball");
        pm.fill_path(
            &ball,
            &paint(35, 40, 60),
            FillRule::Winding,
            Transform::identity(),
            None,
        );
        if let Some((x0, y0, x1, y1)) = clip.post {
            let rect = tiny_skia::Rect::from_ltrb(x0 as f32, y0 as f32, x1 as f32, y1 as f32)
                .expect("post");
            pm.fill_rect(rect, &paint(160, 165, 172), Transform::identity(), None);
        }
        out.extend_from_slice(pm.data());
    }
    out
}

/// Encodes the frames with ffmpeg; Err(reason) when ffmpeg or the encoder is missing.
fn encode(clip: &Clip, frames: &[u8], dir: &Path, ext: &str) -> Result<PathBuf, String> {
    let out = dir.join(format!("{}.{ext}", clip.name));
    let codec: &[&str] = match ext {
        "webm" => &[
            "-c:v",
            "libvpx-vp9",
            "-crf",
            "12",
            "-b:v",
            "0",
            "-deadline",
            "good",
            "-cpu-used",
            "5",
        ],
        _ => &["-c:v", "libx264", "-crf", "12", "-preset", "fast"],
    };
    let mut child = Command::new("ffmpeg")
        .args([
            "-y",
            "-loglevel",
            "error",
            "-f",
            "rawvideo",
            "-pix_fmt",
            "rgba",
        ])
        .args([
            "-s",
            &format!("{W}x{H}"),
            "-r",
            &clip.fps.to_string(),
            "-i",
            "-",
        ])
        .args(codec)
        .args(["-pix_fmt", "yuv420p"])
        .arg(&out)
        .stdin(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| format!("ffmpeg cannot run ({e})"))?;
    child
        .stdin
        .take()
        .expect("stdin")
        .write_all(frames)
        .map_err(|e| format!("ffmpeg stopped reading: {e}"))?;
    let done = child.wait_with_output().map_err(|e| e.to_string())?;
    if !done.status.success() {
        return Err(format!(
            "ffmpeg failed: {}",
            String::from_utf8_lossy(&done.stderr)
        ));
    }
    Ok(out)
}

/// The frames as PNG files, named so that a plain sort would misorder them (frame-2
/// after frame-10): the page sorts them numerically.
fn write_pngs(clip: &Clip, frames: &[u8], dir: &Path) -> Vec<PathBuf> {
    let size = (W * H * 4) as usize;
    frames
        .chunks(size)
        .enumerate()
        .map(|(k, rgba)| {
            let path = dir.join(format!("{}-{k}.png", clip.name));
            let file = std::fs::File::create(&path).expect("png file");
            let mut enc = png::Encoder::new(std::io::BufWriter::new(file), W, H);
            enc.set_color(png::ColorType::Rgba);
            enc.set_depth(png::BitDepth::Eight);
            enc.write_header()
                .and_then(|mut w| w.write_image_data(rgba))
                .expect("png");
            path
        })
        .collect()
}

/// Waits up to `secs` until the JS expression is true.
async fn wait_long(driver: &WebDriver, expr: &str, what: &str, secs: u64) {
    let t0 = Instant::now();
    loop {
        if js(driver, &format!("return Boolean({expr});"), vec![]).await == json!(true) {
            return;
        }
        if t0.elapsed() > Duration::from_secs(secs) {
            let state = js(
                driver,
                "return [document.body.dataset.state, document.body.dataset.frame, document.getElementById('status').textContent, window.__errors];",
                vec![],
            )
            .await;
            panic!("timed out waiting for {what} ({expr}); page state {state}");
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
}

/// Clicks the frame at image pixel p (whole pixels) with the real (WebDriver) mouse.
async fn click_frame(driver: &WebDriver, p: (f64, f64)) {
    js(
        driver,
        "document.getElementById('frame').scrollIntoView({block: 'center'});",
        vec![],
    )
    .await;
    // The page puts the canvas back on whole pixels after a scroll (next frame).
    tokio::time::sleep(Duration::from_millis(120)).await;
    let r = js(
        driver,
        "const c = document.getElementById('frame');
         const r = c.getBoundingClientRect(); return [r.left, r.top, r.width, c.width];",
        vec![],
    )
    .await;
    let r: Vec<f64> = serde_json::from_value(r).expect("rect");
    assert_eq!(r[2], r[3], "the frame is shown at 1 CSS px per image px");
    assert!(
        (r[0] - r[0].round()).abs() < 0.01 && (r[1] - r[1].round()).abs() < 0.01,
        "the frame sits on whole pixels: {r:?}"
    );
    let (x, y) = ((r[0] + p.0).round() as i64, (r[1] + p.1).round() as i64);
    driver
        .action_chain()
        .move_to(x, y)
        .click()
        .perform()
        .await
        .expect("click");
}

fn point(v: &Value) -> (f64, f64) {
    (v["x"].as_f64().expect("x"), v["y"].as_f64().expect("y"))
}

/// The table as the page shows it: (frame index, x, y, θ) from the cells' values.
async fn table(driver: &WebDriver) -> Vec<(usize, f64, f64, Option<f64>)> {
    let v = js(
        driver,
        "return [...document.querySelectorAll('#table tbody tr')].map(r => {
           const c = (k) => { const td = r.querySelector(`td[data-col=${k}]`); return td && td.dataset.value !== '' ? Number(td.dataset.value) : null; };
           return [Number(r.dataset.frame), c('x'), c('y'), c('theta')]; });",
        vec![],
    )
    .await;
    serde_json::from_value(v).expect("rows")
}

async fn result(driver: &WebDriver, key: &str) -> f64 {
    js(
        driver,
        "const r = document.querySelector(`#results tr[data-key=${arguments[0]}] td.value`); return r ? Number(r.dataset.value) : null;",
        vec![json!(key)],
    )
    .await
    .as_f64()
    .unwrap_or_else(|| panic!("no result '{key}'"))
}

/// Replaces the page's download by a recorder of the files' text.
async fn capture_downloads(driver: &WebDriver) {
    js(
        driver,
        "window.__downloads = {};
         dyn.download = (blob, name) => blob.text().then(t => { window.__downloads[name] = t; });",
        vec![],
    )
    .await;
}

async fn downloaded(driver: &WebDriver, name: &str) -> String {
    wait_long(
        driver,
        &format!("window.__downloads && window.__downloads[{name:?}] !== undefined"),
        name,
        10,
    )
    .await;
    js(
        driver,
        "return window.__downloads[arguments[0]];",
        vec![json!(name)],
    )
    .await
    .as_str()
    .expect("text")
    .to_string()
}

/// A fresh video page, waiting until it is ready for a file.
async fn fresh_page(driver: &WebDriver, base: &str) {
    driver.goto(format!("{base}/video")).await.expect("page");
    wait_long(
        driver,
        "document.body.dataset.state === 'empty'",
        "the page",
        10,
    )
    .await;
}

/// Picks files in the file input `id` (several for a `multiple` input: one path per
/// line, WebDriver's convention).
async fn pick_files(driver: &WebDriver, id: &str, paths: &[PathBuf]) {
    let list: Vec<&str> = paths
        .iter()
        .map(|p| p.to_str().expect("utf-8 path"))
        .collect();
    driver
        .find(By::Id(id))
        .await
        .expect("file input")
        .send_keys(list.join("\n"))
        .await
        .expect("pick file");
}

/// Opens a clip on a fresh page and waits for its first frame.
async fn open(driver: &WebDriver, base: &str, source: &Source) {
    fresh_page(driver, base).await;
    match source {
        Source::Video(p) => pick_files(driver, "in-video", std::slice::from_ref(p)).await,
        Source::Frames(f) => pick_files(driver, "in-frames", f).await,
    }
    wait_long(
        driver,
        "document.body.dataset.state === 'ready' && document.body.dataset.frame === '0'",
        "the first frame",
        20,
    )
    .await;
}

/// Broken files as a student might pick them: noise named like a clip, a clip cut short
/// mid-download, a project file cut short, a project with a bad point. Each gets a
/// message naming the file or the field, never a hang or an uncaught error, and the page
/// opens a good clip afterwards. `good` is a clip that opens; `dir` is scratch space.
async fn check_broken_files(driver: &WebDriver, base: &str, dir: &Path, good: &Path) {
    let noise: Vec<u8> = (0..20_000u32)
        .map(|i| (i.wrapping_mul(2_654_435_761) >> 13) as u8)
        .collect();
    let noise_path = dir.join("noise.mp4");
    std::fs::write(&noise_path, &noise).expect("write noise");
    let clip = std::fs::read(good).expect("read clip");
    let stub_path = dir.join("stub.webm");
    std::fs::write(&stub_path, &clip[..clip.len().min(600)]).expect("write stub");
    let half_path = dir.join("half.webm");
    std::fs::write(&half_path, &clip[..clip.len() / 2]).expect("write half clip");
    for (path, name) in [
        (&noise_path, "noise.mp4"),
        (&stub_path, "stub.webm"),
        (&half_path, "half.webm"),
    ] {
        fresh_page(driver, base).await;
        pick_files(driver, "in-video", std::slice::from_ref(path)).await;
        wait_long(
            driver,
            "['error', 'ready'].includes(document.body.dataset.state)",
            &format!("{name} to open or be refused"),
            20,
        )
        .await;
        let state = js(driver, "return document.body.dataset.state;", vec![]).await;
        if state == "error" {
            let says = status_text(driver).await;
            assert!(
                says.contains(&format!("cannot decode '{name}'")),
                "{name}: {says}"
            );
            println!("broken clip {name}: refused: \"{says}\"");
            continue;
        }
        // Opened with what the browser could read of it: type a rate, go to the last
        // frame. It is shown, or its frame is named as undecodable; the page never hangs.
        set_field(driver, "in-fps", "30").await;
        set_field(driver, "in-goto", "1000").await;
        let last = js(driver, "return window.__video.state.frame;", vec![]).await;
        wait_long(
            driver,
            &format!(
                "document.body.dataset.frame === '{last}' || document.getElementById('status').textContent.includes('Could not decode frame')"
            ),
            &format!("{name}: frame {last} or its refusal"),
            15,
        )
        .await;
        println!(
            "broken clip {name}: opened; frame {last} (the last of {}): \"{}\"",
            js(driver, "return window.__video.state.frames;", vec![]).await,
            status_text(driver).await
        );
    }
    let errors = js(driver, "return window.__errors;", vec![]).await;
    assert_eq!(errors, json!([]), "uncaught errors on broken clips");

    // The page recovers: a good clip opens, then broken projects leave it as it was.
    open(driver, base, &Source::Video(good.to_path_buf())).await;
    let projects = [
        (
            "cut.dynlab-video.json",
            "{\"dynlab_video_project\": 1, \"tracks\": [",
            "is not JSON",
        ),
        (
            "bad-point.dynlab-video.json",
            "{\"dynlab_video_project\": 1, \"fps\": 30, \"tracks\": [{\"name\": \"ball\", \"points\": [[0, 1, 2, 1], [1, \"x\", 2]]}]}",
            "tracks[0].points",
        ),
        (
            "other.dynlab-video.json",
            "[1, 2, 3]",
            "not a dynlab video project",
        ),
    ];
    for (name, text, says) in projects {
        let path = dir.join(name);
        std::fs::write(&path, text).expect("write project");
        js(
            driver,
            "document.body.dataset.state = 'ready'; document.getElementById('in-project').value = '';",
            vec![],
        )
        .await;
        pick_files(driver, "in-project", std::slice::from_ref(&path)).await;
        wait_long(
            driver,
            "document.body.dataset.state === 'error'",
            &format!("the refusal of {name}"),
            10,
        )
        .await;
        let status = js(
            driver,
            "return [document.getElementById('status').textContent, window.__video.state.source !== null, window.__errors];",
            vec![],
        )
        .await;
        assert!(
            status[0].as_str().expect("text").contains(says),
            "{name}: {status}"
        );
        assert_eq!(status[1], json!(true), "{name}: the clip stays open");
        assert_eq!(status[2], json!([]), "{name}: uncaught errors");
        println!("broken project {name}: {}", status[0]);
    }
}

/// `dynlab fit`'s reader of the saved project (dynlab-analysis, Rust) gives the page's own
/// CSV (JavaScript): the same frames, times, positions and angles.
fn check_project_reader(m: &Measured) {
    let ours = VideoProject::parse(&m.project)
        .and_then(|p| p.table(None))
        .expect("the project reads");
    let page = Table::parse(&m.csv).expect("the CSV parses");
    for (name, dim) in [
        ("frame", Dimension::DIMENSIONLESS),
        ("t", Dimension::TIME),
        ("x", Dimension::LENGTH),
        ("y", Dimension::LENGTH),
        ("theta", Dimension::ANGLE),
    ] {
        let a = ours.quantity(name, dim).expect("SI").expect(name);
        let b = page.quantity(name, dim).expect("SI").expect(name);
        assert_eq!(a.len(), b.len(), "{name}: rows");
        let scale = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for (i, (x, y)) in a.iter().zip(&b).enumerate() {
            assert!(
                (x - y).abs() <= 1e-12 * scale.max(1.0),
                "{name} row {i}: reader {x} vs page {y}"
            );
        }
    }
    println!("project reader: frame, t, x, y, theta equal the page's CSV");
}

/// What the page measured from one clip.
struct Measured {
    rows: Vec<(usize, f64, f64, Option<f64>)>,
    csv: String,
    project: String,
    track_fps: f64,
}

/// The whole student workflow on one clip; asserts the positions against the truth.
async fn analyse(driver: &WebDriver, base: &str, source: &Source, clip: &Clip) -> Measured {
    open(driver, base, source).await;
    let label = format!("{} ({})", clip.name, source.label());
    if let Source::Video(_) = source {
        check_measured_fps(driver, clip, &label).await;
    }
    analyse_opened(driver, source, clip, &label).await
}

async fn check_measured_fps(driver: &WebDriver, clip: &Clip, label: &str) {
    let measured: f64 = js(
        driver,
        "return document.getElementById('in-fps').value;",
        vec![],
    )
    .await
    .as_str()
    .and_then(|s| s.parse().ok())
    .unwrap_or(f64::NAN);
    println!(
        "{label}: frame rate measured by the page {measured} fps (drawn at {})",
        clip.fps
    );
    assert!(
        (measured - clip.fps).abs() < 0.01 * clip.fps,
        "{label}: measured {measured} fps"
    );
}

async fn analyse_opened(driver: &WebDriver, source: &Source, clip: &Clip, label: &str) -> Measured {
    // Typed anyway, as the brief's student does for a slow-motion clip.
    set_field(driver, "in-fps", &clip.fps.to_string()).await;
    let frames = js(driver, "return window.__video.state.frames;", vec![]).await;
    assert_eq!(frames, json!(clip.ball.len()), "{label}: frame count");

    // Calibration: the stick's two ends, its length with a unit, the origin.
    click(driver, "mode-stick").await;
    click_frame(driver, STICK[0]).await;
    click_frame(driver, STICK[1]).await;
    set_field(driver, "in-length", clip.stick_text).await;
    let stick = js(driver, "return window.__video.state.stick;", vec![]).await;
    for (i, end) in STICK.iter().enumerate() {
        let got = point(&stick[i]);
        assert!(
            (got.0 - end.0).abs() < 0.01 && (got.1 - end.1).abs() < 0.01,
            "{label}: stick end {i} landed at {got:?}, clicked {end:?}"
        );
    }
    let scale = result(driver, "scale").await;
    assert!(
        (scale / PX_PER_M - 1.0).abs() < 0.005,
        "{label}: scale {scale} px/m"
    );
    click(driver, "mode-origin").await;
    click_frame(driver, clip.origin).await;
    if let Some(p) = clip.pivot {
        click(driver, "mode-pivot").await;
        click_frame(driver, p).await;
    }
    // Mark the ball (auto-advance goes to frame 2), step back with ←, auto-track.
    click_frame(driver, clip.ball[0]).await;
    wait_long(
        driver,
        "document.body.dataset.frame === '1'",
        "auto-advance",
        10,
    )
    .await;
    driver
        .action_chain()
        .send_keys(Key::Left)
        .perform()
        .await
        .expect("←");
    wait_long(driver, "document.body.dataset.frame === '0'", "←", 10).await;
    let t0 = Instant::now();
    let hidden = clip.hidden();
    let mut skipped = Vec::new();
    let mut status = String::new();
    for _attempt in 0..3 {
        click(driver, "auto").await;
        wait_long(
            driver,
            "document.body.dataset.state !== 'tracking' && document.getElementById('status').textContent.includes('frames tracked')",
            "auto-tracking",
            120,
        )
        .await;
        status = status_text(driver).await;
        if !status.starts_with("Lost") {
            break;
        }
        // The page stops on the frame it lost, names it, and shows it.
        let lost: usize = js(
            driver,
            "return Number(document.body.dataset.frame);",
            vec![],
        )
        .await
        .as_u64()
        .expect("frame") as usize;
        println!("{label}: {status}");
        assert!(
            hidden.contains(&lost),
            "{label}: lost at frame {lost}, the post hides {hidden:?}"
        );
        assert!(
            status.contains(&format!("frame {}", lost + 1)),
            "{label}: {status}"
        );
        // Skip the hidden frames, then auto-track on from the first clear one.
        let clear = hidden.last().expect("hidden frames") + 1;
        for k in lost..clear {
            click(driver, "skip").await;
            wait_long(
                driver,
                &format!("document.body.dataset.frame === '{}'", k + 1),
                "skip",
                10,
            )
            .await;
            skipped.push(k);
        }
    }
    let secs = t0.elapsed().as_secs_f64();
    let track_fps = (clip.ball.len() - 1 - skipped.len()) as f64 / secs;
    println!(
        "{label}: {status} ({secs:.1} s from the click, {track_fps:.0} frames/s with seeking)"
    );
    assert!(
        status.starts_with("Tracked to the last frame"),
        "{label}: {status}"
    );
    assert_eq!(
        skipped.is_empty(),
        hidden.is_empty(),
        "{label}: skipped {skipped:?}"
    );

    // The table against the truth, in pixels through the true scale.
    let rows = table(driver).await;
    assert_eq!(
        rows.len(),
        clip.ball.len() - skipped.len(),
        "{label}: one row per frame not skipped"
    );
    let (mut worst, mut sum2) = (0.0f64, 0.0);
    for &(f, x, y, _) in &rows {
        let px = clip.origin.0 + x * PX_PER_M;
        let py = clip.origin.1 - y * PX_PER_M;
        let (tx, ty) = clip.ball[f];
        let e = (px - tx).hypot(py - ty);
        worst = worst.max(e);
        sum2 += e * e;
        assert!(
            e < 1.0,
            "{label}: frame {f}: tracked ({px:.2}, {py:.2}), drawn at ({tx:.2}, {ty:.2})"
        );
    }
    println!(
        "{label}: tracking error max {worst:.3} px, rms {:.3} px over {} frames",
        (sum2 / rows.len() as f64).sqrt(),
        rows.len()
    );
    capture_downloads(driver).await;
    click(driver, "dl-csv").await;
    click(driver, "dl-project").await;
    let stem = source.stem();
    let csv = downloaded(driver, &format!("{stem}-A.csv")).await;
    let project = downloaded(driver, &format!("{stem}.dynlab-video.json")).await;
    // Kept beside the screenshots, to look at (and to try `dynlab fit` on).
    let _ = std::fs::write(screenshots().join(format!("video-{stem}-A.csv")), &csv);
    no_errors(driver, label).await;
    Measured {
        rows,
        csv,
        project,
        track_fps,
    }
}

/// g from the pendulum: the page's period, L and amplitude, through its own g and through
/// its pendulum-g link run by the library.
async fn check_pendulum(driver: &WebDriver, base: &str, m: &Measured) {
    let l = result(driver, "L").await;
    println!("pendulum: L = {l} m (drawn 0.78 m)");
    assert!((l / 0.78 - 1.0).abs() < 0.005, "calibrated L = {l} m");
    let no_hit = js(
        driver,
        "return document.querySelector('#results tr[data-key=omega_after]') === null;",
        vec![],
    )
    .await;
    assert_eq!(no_hit, json!(true), "a released pendulum has no impact");
    let t = result(driver, "period").await;
    let g = result(driver, "g").await;
    let amp = result(driver, "amplitude").await;
    println!("pendulum: T = {t} s, amplitude {amp}°, g = {g} m/s² (page)");
    assert!((g / G - 1.0).abs() < 0.01, "g from the page {g}");
    assert!(
        (amp - 60f64.atan2(144.0).to_degrees()).abs() < 0.2,
        "amplitude {amp}°"
    );
    // θ in the table against the drawn angle (degrees by default).
    let clip = pendulum_clip();
    for &(f, _, _, th) in &m.rows {
        let th = th.expect("θ column");
        let (bx, by) = clip.ball[f];
        let truth = (bx - 320.0).atan2(by - 40.0).to_degrees();
        // 1 px at 156 px from the pivot is 0.37°.
        assert!((th - truth).abs() < 0.37, "frame {f}: θ {th}° vs {truth}°");
    }
    let href = js(
        driver,
        "return document.getElementById('to-pendulum-g').getAttribute('href');",
        vec![],
    )
    .await;
    let href = href.as_str().expect("link").to_string();
    let query = href.split_once('?').map(|(_, q)| q).expect("a query");
    let set: Vec<String> = query
        .split('&')
        .map(|kv| {
            kv.replace('+', " ")
                .replace("%C2%B0", "°")
                .replace("%2F", "/")
        })
        .collect();
    let act = find("pendulum-g").expect("pendulum-g");
    let params =
        params_from_text(act, set.iter().map(String::as_str)).expect("the link's parameters");
    let outcome = act
        .run(&params, &dynlab_activities::Numerics::default())
        .expect("run");
    let g_lib = outcome.number("g_corrected").expect("g_corrected");
    println!("pendulum: g_corrected = {g_lib} m/s² (pendulum-g run with {set:?})");
    assert!((g_lib / G - 1.0).abs() < 0.01, "g_corrected {g_lib}");
    // The link opens the activity page with those values.
    driver
        .goto(format!("{base}{href}"))
        .await
        .expect("pendulum-g page");
    wait_long(
        driver,
        "document.body.dataset.state === 'ready'",
        "pendulum-g",
        20,
    )
    .await;
    let shown = js(
        driver,
        "const r = document.querySelector('#results tr[data-key=g_corrected] td.value'); return r && r.textContent;",
        vec![],
    )
    .await;
    let shown: f64 = shown
        .as_str()
        .and_then(|s| s.parse().ok())
        .expect("g_corrected on the page");
    assert!(
        (shown / g_lib - 1.0).abs() < 1e-6,
        "page {shown} vs {g_lib}"
    );
    let back = js(
        driver,
        "const a = document.getElementById('video-link'); return a && a.getAttribute('href');",
        vec![],
    )
    .await;
    assert_eq!(back, json!("/video"), "pendulum-g links to the video page");
    full_screenshot(driver, "video-pendulum-g-link").await;
}

/// The ballistic pendulum: ω just after the hit and φ_max against the drawn motion, and
/// the link into the activity (its bullet speed computed from the measured φ_max).
async fn check_ballistic(driver: &WebDriver, base: &str) {
    let w = result(driver, "omega_after").await;
    let phi = result(driver, "phi_max").await;
    // The ideal pendulum's energy: 1 − cos φ_max = ω0² L / (2 g).
    let truth = (1.0 - OMEGA0 * OMEGA0 * 0.78 / (2.0 * G))
        .acos()
        .to_degrees();
    println!(
        "ballistic: ω after the hit {w} rad/s (drawn {OMEGA0}), φ_max {phi}° (drawn {truth}°)"
    );
    // One frame's difference of θ: 0.1 px of tracking noise at 156 px and 30 fps is
    // 0.013 rad/s (1 %) in ω, so the tolerance is 2 %.
    assert!((w / OMEGA0 - 1.0).abs() < 0.02, "ω after {w}");
    assert!((phi - truth).abs() < 0.1, "φ_max {phi}° vs {truth}°");
    let href = js(
        driver,
        "return document.getElementById('to-ballistic').getAttribute('href');",
        vec![],
    )
    .await;
    let href = href.as_str().expect("link").to_string();
    driver
        .goto(format!("{base}{href}"))
        .await
        .expect("ballistic page");
    wait_long(
        driver,
        "document.body.dataset.state === 'ready'",
        "ballistic-pendulum",
        20,
    )
    .await;
    let field = js(
        driver,
        "return document.getElementById('in-phi_max').value;",
        vec![],
    )
    .await;
    let field = field.as_str().expect("phi_max field").to_string();
    assert!(field.ends_with(" deg"), "{field}");
    let act = find("ballistic-pendulum").expect("activity");
    let p = params_from_text(act, [format!("phi_max={field}").as_str()]).expect("phi_max");
    let v = act
        .run(&p, &dynlab_activities::Numerics::default())
        .expect("run")
        .number("v_bullet_rigid")
        .expect("v_bullet_rigid");
    let shown = js(
        driver,
        "const r = document.querySelector('#results tr[data-key=v_bullet_rigid] td.value'); return r && r.textContent;",
        vec![],
    )
    .await;
    let shown: f64 = shown
        .as_str()
        .and_then(|s| s.parse().ok())
        .expect("v_bullet_rigid on the page");
    println!("ballistic: φ_max = {field} gives v_bullet_rigid = {shown} m/s");
    let back = js(
        driver,
        "const a = document.getElementById('video-link'); return a && a.getAttribute('href');",
        vec![],
    )
    .await;
    assert_eq!(
        back,
        json!("/video"),
        "ballistic-pendulum links to the video page"
    );
    assert!(
        (shown / v - 1.0).abs() < 1e-6,
        "page {shown} vs library {v}"
    );
}

/// The tracker's numerics against answers known exactly, run in the page itself.
async fn check_numerics(driver: &WebDriver) {
    let v = js(
        driver,
        "const T = dyn.track;
         const t = [...Array(21).keys()].map((k) => k * 0.1);
         const y = t.map((t) => 3 + 2 * t - 4.9 * t * t);
         const d = T.derivatives(t, y);
         const s = T.smooth(y, 7);
         const tt = [...Array(200).keys()].map((k) => k / 30);
         const P = T.period(tt, tt.map((t) => 0.3 * Math.sin(2 * Math.PI * t / 1.7 + 0.4) + 0.05));
         const blob = (cx, cy) => {
           const w = 64, h = 48, g = new Float32Array(w * h);
           for (let j = 0; j < h; j++) for (let i = 0; i < w; i++)
             g[j * w + i] = 200 - 150 * Math.exp(-((i + 0.5 - cx) ** 2 + (j + 0.5 - cy) ** 2) / 18);
           return { g, width: w, height: h };
         };
         const tpl = T.template(blob(30.3, 20.7), { x: 30.3, y: 20.7 }, 6);
         const m = T.match(blob(33.9, 18.1), tpl, { x: 33, y: 19 }, 4);
         // The cost of one match on a 640×480 frame with the default settings (a 21×21
         // template, ±12 px): the grayscale conversion of the frame included.
         const W = 640, H = 480, data = new Uint8ClampedArray(W * H * 4);
         for (let i = 0; i < data.length; i++) data[i] = (i * 2654435761) >>> 24;
         const frame = new ImageData(data, W, H);
         const t0 = performance.now();
         const reps = 30;
         for (let k = 0; k < reps; k++) {
           const g = T.gray(frame);
           T.match(g, T.template(g, { x: 300, y: 200 }, 10), { x: 301 + (k % 3), y: 200 }, 12);
         }
         const match_ms = (performance.now() - t0) / reps;
         let bad = null;
         try { T.parseLength('1 furlong'); } catch (e) { bad = e.message; }
         return {
           v_err: Math.max(...d.v.slice(1, -1).map((v, i) => Math.abs(v - (2 - 9.8 * t[i + 1])))),
           a_err: Math.max(...d.a.slice(1, -1).map((a) => Math.abs(a + 9.8))),
           ends: [d.v[0], d.v[20]],
           s_err: Math.max(...s.slice(3, -3).map((v, i) => Math.abs(v - y[i + 3]))),
           period: P.T,
           match: [m.x, m.y, m.score],
           match_ms,
           lengths: [T.parseLength('12 in'), T.parseLength('30cm'), T.parseLength('2 ft'), T.parseLength('1.5')],
           bad,
         };",
        vec![],
    )
    .await;
    let f = |k: &str| v[k].as_f64().unwrap_or(f64::NAN);
    println!(
        "tracker: {:.2} ms per frame (grayscale 640×480 + 21×21 template over ±12 px)",
        f("match_ms")
    );
    // Tens of frames per second leaves 20 ms or more per frame for everything.
    assert!(f("match_ms") < 20.0, "{v}");
    // Central differences and a quadratic Savitzky–Golay filter are exact on a parabola.
    assert!(f("v_err") < 1e-9 && f("a_err") < 1e-9, "{v}");
    assert_eq!(
        v["ends"],
        json!([null, null]),
        "no central difference at the ends"
    );
    assert!(f("s_err") < 1e-9, "{v}");
    assert!((f("period") - 1.7).abs() < 2e-3, "{v}");
    let m = &v["match"];
    let (mx, my) = (m[0].as_f64().expect("x"), m[1].as_f64().expect("y"));
    assert!(
        (mx - 33.9).abs() < 0.05 && (my - 18.1).abs() < 0.05,
        "sub-pixel match {m}"
    );
    // The best whole-pixel offset leaves a 0.4 px misalignment: a high score, not 1.
    assert!(m[2].as_f64().expect("score") > 0.95, "{m}");
    let l: Vec<f64> = serde_json::from_value(v["lengths"].clone()).expect("lengths");
    for (got, want) in l.iter().zip([0.3048, 0.3, 0.6096, 1.5]) {
        assert!((got - want).abs() < 1e-12, "{l:?}");
    }
    assert!(
        v["bad"].as_str().is_some_and(|m| m.contains("furlong")),
        "{v}"
    );
}

/// Dragging the x axis's arrow tip round the origin sets the axis angle, and the table
/// turns with it: a point's distance from the origin stays, its angle shifts.
async fn check_axis_drag(driver: &WebDriver, origin: (f64, f64)) {
    let before = table(driver).await;
    let r = js(
        driver,
        "const c = document.getElementById('frame'); c.scrollIntoView({block: 'center'}); return 0;",
        vec![],
    )
    .await;
    assert_eq!(r, json!(0));
    tokio::time::sleep(Duration::from_millis(120)).await;
    let rect: Vec<f64> = serde_json::from_value(
        js(
            driver,
            "const r = document.getElementById('frame').getBoundingClientRect(); return [r.left, r.top];",
            vec![],
        )
        .await,
    )
    .expect("rect");
    // The arrow is 12 % of the smaller side long (57.6 px here); drag its tip to 30°.
    let len = 0.12 * H as f64;
    let at = |x: f64, y: f64| ((rect[0] + x).round() as i64, (rect[1] + y).round() as i64);
    let tip = at(origin.0 + len, origin.1);
    let a = 30f64.to_radians();
    let to = at(origin.0 + 100.0 * a.cos(), origin.1 - 100.0 * a.sin());
    driver
        .action_chain()
        .move_to(tip.0, tip.1)
        .click_and_hold()
        .move_to(to.0, to.1)
        .release()
        .perform()
        .await
        .expect("drag");
    let angle: f64 = js(
        driver,
        "return document.getElementById('in-angle').value;",
        vec![],
    )
    .await
    .as_str()
    .and_then(|s| s.parse().ok())
    .expect("angle");
    // Whole-pixel ends 100 px away: within 0.5°.
    assert!((angle - 30.0).abs() < 0.5, "dragged to {angle}°");
    let after = table(driver).await;
    assert_eq!(after.len(), before.len(), "the drag marked nothing");
    let (b, c) = (before[5], after[5]);
    let turn = c.2.atan2(c.1) - b.2.atan2(b.1);
    assert!(
        ((b.1.hypot(b.2) - c.1.hypot(c.2)).abs() < 1e-9)
            && ((turn.to_degrees() + angle).abs() < 1e-6),
        "axes turned by {angle}°: {b:?} → {c:?}"
    );
    set_field(driver, "in-angle", "0").await;
    assert_eq!(table(driver).await, before, "typing 0° turns them back");
}

/// A second, hand-marked track; jumping to a time; a slow-motion rate.
async fn check_tracks_and_rates(driver: &WebDriver, clip: &Clip) {
    set_field(driver, "in-goto", "0.25 s").await;
    wait_long(
        driver,
        "document.body.dataset.frame === '15'",
        "go to 0.25 s",
        10,
    )
    .await;
    click(driver, "add-track").await;
    set_field(driver, "in-name", "B").await;
    for k in [15, 16] {
        let (x, y) = clip.ball[k];
        click_frame(driver, (x.round(), y.round())).await;
        wait_long(
            driver,
            &format!("document.body.dataset.frame === '{}'", k + 1),
            "auto-advance",
            10,
        )
        .await;
    }
    let rows = table(driver).await;
    assert_eq!(
        rows.iter().map(|r| r.0).collect::<Vec<_>>(),
        [15, 16],
        "track B"
    );
    for &(f, x, y, _) in &rows {
        let (tx, ty) = clip.ball[f];
        let e = (clip.origin.0 + x * PX_PER_M - tx).hypot(clip.origin.1 - y * PX_PER_M - ty);
        assert!(e < 0.75, "hand mark at frame {f}: {e} px from the truth");
    }
    let names = js(
        driver,
        "return [...document.getElementById('in-track').options].map(o => o.textContent);",
        vec![],
    )
    .await;
    assert_eq!(names, json!(["A (37)", "B (2)"]));
    set_field(driver, "in-track", "0").await;
    assert_eq!(table(driver).await.len(), 37, "track A again");
    // Filmed at 120 fps, played at 60: every time halves.
    set_field(driver, "in-rec", "120").await;
    let t10 = js(
        driver,
        "return Number(document.querySelector('#table tr[data-frame=\"10\"] td[data-col=t]').dataset.value);",
        vec![],
    )
    .await;
    assert_eq!(t10.as_f64(), Some(10.0 / 120.0), "t at frame 11");
}

/// Every control labelled; nothing wider than a phone.
async fn check_accessible_and_narrow(driver: &WebDriver) {
    let unlabelled = js(
        driver,
        "return [...document.querySelectorAll('input, select, button')].filter(e => !e.hidden && e.offsetParent !== null)
           .filter(e => !(e.labels && e.labels.length) && !e.getAttribute('aria-label') && !e.textContent.trim())
           .map(e => e.id || e.outerHTML.slice(0, 60));",
        vec![],
    )
    .await;
    assert_eq!(unlabelled, json!([]), "unlabelled controls on /video");
    driver.set_window_rect(0, 0, 390, 844).await.expect("phone");
    // The page redraws its charts 200 ms after a change of width.
    tokio::time::sleep(Duration::from_millis(800)).await;
    let overflow = js(
        driver,
        "return document.documentElement.scrollWidth - window.innerWidth;",
        vec![],
    )
    .await;
    driver
        .screenshot(&screenshots().join("video-phone.png"))
        .await
        .expect("screenshot");
    let wide = js(
        driver,
        "return [...document.querySelectorAll('body *')].filter(e => e.getBoundingClientRect().right > window.innerWidth + 1)
           .slice(0, 8).map(e => e.tagName + '#' + e.id + '.' + e.className + ' ' + Math.round(e.getBoundingClientRect().width));",
        vec![],
    )
    .await;
    assert!(
        overflow.as_i64().unwrap_or(1) <= 0,
        "/video is wider than a phone by {overflow} px: {wide}"
    );
    driver
        .set_window_rect(0, 0, 1280, 800)
        .await
        .expect("resize");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn video_page_recovers_drawn_motion() {
    if Command::new("ffmpeg").arg("-version").output().is_err() {
        println!(
            "SKIPPED: ffmpeg is not on PATH (apt-get install -y --no-install-recommends ffmpeg; .ci/run does it)"
        );
        return;
    }
    let dir = std::env::temp_dir().join(format!("dynlab-video-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let pendulum = pendulum_clip();
    let fall = fall_clip();
    let t0 = Instant::now();
    let pendulum_webm = encode(&pendulum, &render(&pendulum), &dir, "webm").expect("VP9 encode");
    let fall_frames = render(&fall);
    let fall_webm = encode(&fall, &fall_frames, &dir, "webm").expect("VP9 encode");
    let fall_mp4 = encode(&fall, &fall_frames, &dir, "mp4");
    let hidden = hidden_fall_clip();
    let hidden_webm = encode(&hidden, &render(&hidden), &dir, "webm").expect("VP9 encode");
    let pngs = write_pngs(&fall, &fall_frames, &dir);
    let ballistic = ballistic_clip();
    let ballistic_webm = encode(&ballistic, &render(&ballistic), &dir, "webm").expect("VP9 encode");
    println!(
        "frames drawn and encoded in {:.1} s",
        t0.elapsed().as_secs_f64()
    );

    let listener = tokio::net::TcpListener::bind("127.0.0.1:0")
        .await
        .expect("bind");
    let base = format!("http://{}", listener.local_addr().expect("addr"));
    tokio::spawn(dynlab_web::serve_on(listener));
    let (_guard, driver) = start_driver().await;

    driver.goto(format!("{base}/video")).await.expect("page");
    check_numerics(&driver).await;
    check_broken_files(&driver, &base, &dir, &fall_webm).await;

    // The pendulum (VP9): positions, θ, L, the period, g.
    let pendulum_webm = Source::Video(pendulum_webm);
    let m = analyse(&driver, &base, &pendulum_webm, &pendulum).await;
    full_screenshot(&driver, "video-pendulum").await;
    // Project round trip: reopen the clip, open the saved project, the same table.
    let project_path = dir.join("pendulum.dynlab-video.json");
    std::fs::write(&project_path, &m.project).expect("write project");
    let pj: Value = serde_json::from_str(&m.project).expect("the project is JSON");
    assert_eq!(pj["file"], "pendulum.webm");
    assert_eq!(pj["calibration"]["length"], "200 cm");
    assert_eq!(
        pj["tracks"][0]["points"].as_array().map(Vec::len),
        Some(120)
    );
    open(&driver, &base, &pendulum_webm).await;
    pick_files(&driver, "in-project", std::slice::from_ref(&project_path)).await;
    wait_long(
        &driver,
        "document.querySelectorAll('#table tbody tr').length === 120",
        "the reopened project",
        10,
    )
    .await;
    assert_eq!(
        table(&driver).await,
        m.rows,
        "the project reopens to the same table"
    );
    check_project_reader(&m);
    check_axis_drag(&driver, pendulum.origin).await;
    check_pendulum(&driver, &base, &m).await;

    // The falling ball (VP9): positions, and g from a quadratic fit.
    let m = analyse(&driver, &base, &Source::Video(fall_webm), &fall).await;
    // The page's fit (POST /api/fit) of y(t).
    js(
        &driver,
        "document.getElementById('fit-col').value = 'y'; document.getElementById('fit-model').value = 'poly2';",
        vec![],
    )
    .await;
    click(&driver, "fit").await;
    wait_long(&driver, "document.body.dataset.fit === '1'", "the fit", 10).await;
    let c2 = js(
        &driver,
        "const r = document.querySelector('#fit-params tr[data-key=c2]'); return [Number(r.querySelector('.value').dataset.value), Number(r.querySelector('.sigma').dataset.value)];",
        vec![],
    )
    .await;
    let (c2, sigma) = (c2[0].as_f64().expect("c2"), c2[1].as_f64().expect("σ"));
    let g_fit = -2.0 * c2;
    println!(
        "fall: g = {g_fit} ± {} m/s² (page's fit of y(t))",
        2.0 * sigma
    );
    assert!((g_fit / G - 1.0).abs() < 0.01, "g from the fit {g_fit}");
    // The exported CSV read by dynlab-analysis, as `dynlab fit` reads it: the same fit.
    let t = Table::parse(&m.csv).expect("the CSV parses");
    let col = |n: &str| -> Vec<f64> {
        t.column(n)
            .unwrap_or_else(|| panic!("column {n}"))
            .cells
            .iter()
            .map(|c| c.parse().expect("a number"))
            .collect()
    };
    assert_eq!(t.column("y").map(|c| c.unit.as_str()), Some("m"));
    let f = fit(Model::Poly(2), &col("t"), &col("y")).expect("fit");
    let c2_csv = f.value("c2").expect("c2");
    assert!(
        (c2_csv / c2 - 1.0).abs() < 1e-6,
        "CSV fit {c2_csv} vs page fit {c2}"
    );
    // The drop measured with the calibration: first to last frame.
    let drop = m.rows[0].2 - m.rows[m.rows.len() - 1].2;
    let truth = 0.5 * G * 0.6f64.powi(2);
    println!("fall: drop {drop} m (drawn {truth} m)");
    assert!((drop / truth - 1.0).abs() < 0.005, "drop {drop}");
    full_screenshot(&driver, "video-fall").await;
    assert!(m.track_fps > 5.0, "tracking at {} frames/s", m.track_fps);

    // Behind a post: the tracker stops where the ball is hidden, says at which frame,
    // and goes on after the skipped frames.
    let m = analyse(&driver, &base, &Source::Video(hidden_webm), &hidden).await;
    assert_eq!(
        m.rows.len() + hidden.hidden().len(),
        hidden.ball.len()
            + m.rows
                .iter()
                .filter(|r| hidden.hidden().contains(&r.0))
                .count()
    );
    let t: Vec<f64> = m.rows.iter().map(|r| r.0 as f64 / hidden.fps).collect();
    let y: Vec<f64> = m.rows.iter().map(|r| r.2).collect();
    let g_gap = -2.0
        * fit(Model::Poly(2), &t, &y)
            .expect("fit")
            .value("c2")
            .expect("c2");
    println!(
        "fall behind a post: g = {g_gap} m/s² from the {} frames tracked",
        m.rows.len()
    );
    assert!((g_gap / G - 1.0).abs() < 0.01, "g {g_gap}");
    full_screenshot(&driver, "video-lost").await;

    // The same fall as a selection of PNG frames (no rate in the files: typed).
    let m = analyse(&driver, &base, &Source::Frames(pngs), &fall).await;
    assert_eq!(m.rows.len(), fall.ball.len());
    check_tracks_and_rates(&driver, &fall).await;

    // The ballistic pendulum: at rest, hit, swinging; ω after the hit, φ_max, the link.
    analyse(&driver, &base, &Source::Video(ballistic_webm), &ballistic).await;
    full_screenshot(&driver, "video-ballistic").await;
    check_accessible_and_narrow(&driver).await;
    check_ballistic(&driver, &base).await;

    // H.264: tried when ffmpeg has libx264, tracked when this Chromium decodes it.
    let h264 = js(
        &driver,
        "return document.createElement('video').canPlayType('video/mp4; codecs=\"avc1.640028\"');",
        vec![],
    )
    .await;
    match (&fall_mp4, h264.as_str()) {
        (Ok(mp4), Some("probably" | "maybe")) => {
            let m = analyse(&driver, &base, &Source::Video(mp4.clone()), &fall).await;
            println!("H.264 mp4 decoded and tracked ({} rows)", m.rows.len());
        }
        (Ok(_), other) => println!("H.264: this Chromium cannot play it (canPlayType {other:?})"),
        (Err(e), _) => println!("H.264 not tried: {e}"),
    }
    driver.quit().await.expect("quit");
    let _ = std::fs::remove_dir_all(&dir);
}
