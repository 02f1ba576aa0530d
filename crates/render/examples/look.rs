//! Writes every activity's plots (SVG and PNG) to a folder, to look at them:
//! `cargo run --release -p dynlab-render --example look -- /tmp/render-look`.

use dynlab_activities::{Numerics, all, view};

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
            println!("{base}.png");
        }
    }
    Ok(())
}
