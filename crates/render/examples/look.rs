//! Writes every activity's plots (SVG and PNG), its animation (GIF) and one frame of it
//! (PNG) to a folder, to look at them:
//! `cargo run --release -p dynlab-render --example look -- /tmp/render-look`.

use dynlab_activities::{Numerics, all, view};
use dynlab_render::anim::{self, GifOptions};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "render-look".into());
    std::fs::create_dir_all(&dir)?;
    for a in all() {
        let p = a.defaults();
        let outcome = a.run(&p, &Numerics::default())?;
        for plot in view::plots(*a, &p, &outcome) {
            let base = format!("{dir}/{}-{}", a.id(), plot.id);
            std::fs::write(
                format!("{base}.svg"),
                dynlab_render::plot::svg(&plot, 800, 560)?,
            )?;
            std::fs::write(
                format!("{base}.png"),
                dynlab_render::plot::png(&plot, 800, 560)?,
            )?;
        }
        // The animation at the frame rate: as many samples as frames.
        let first = view::animate(*a, &p, &outcome);
        let opts = GifOptions {
            speed: first.speed,
            ..GifOptions::default()
        };
        let n = anim::timeline(&[first], &opts)?.len();
        let outcome = a.run(
            &p,
            &Numerics {
                samples: Some(4 * n.max(2) - 3),
                ..Numerics::default()
            },
        )?;
        let scene = view::animate(*a, &p, &outcome);
        let t_mid = scene.frames[scene.frames.len() / 2].t;
        std::fs::write(
            format!("{dir}/{}-frame.png", a.id()),
            anim::frame_png(std::slice::from_ref(&scene), &[], &opts, t_mid)?,
        )?;
        let start = std::time::Instant::now();
        let mut bytes = Vec::new();
        let frames = anim::gif(&[scene], &opts, &mut bytes)?;
        std::fs::write(format!("{dir}/{}.gif", a.id()), &bytes)?;
        println!(
            "{}: {frames} frames, {} kB, {:.1} s",
            a.id(),
            bytes.len() / 1024,
            start.elapsed().as_secs_f64()
        );
    }
    Ok(())
}
