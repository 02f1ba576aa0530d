//! Video projects read into tables: positions against geometry worked out by hand, times
//! from the recorded rate, angles about the pivot, and every refusal naming its field.

use dynlab_activities::units::Dimension;
use dynlab_analysis::project::VideoProject;
use dynlab_analysis::table::Table;
use serde_json::{Value, json};

fn table(project: &Value) -> Table {
    VideoProject::parse(&project.to_string())
        .and_then(|p| p.table(None))
        .expect("the project reads")
}

fn column(t: &Table, name: &str, dim: Dimension) -> Vec<f64> {
    t.quantity(name, dim).expect("SI").expect(name)
}

fn close(a: &[f64], b: &[f64], tol: f64) {
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(b) {
        assert!((x - y).abs() <= tol, "{a:?} vs {b:?}");
    }
}

/// A 480-pixel-high image, a 1.5 ft stick 300 px long (0.001524 m/px), origin at the
/// pixel (100, 400).
fn base() -> Value {
    json!({
        "dynlab_video_project": 1,
        "file": "drop.mp4",
        "width": 640, "height": 480, "fps": 30,
        "calibration": {
            "stick": [{"x": 50, "y": 20}, {"x": 350, "y": 20}],
            "length": "1.5 ft",
            "origin": {"x": 100, "y": 400},
            "angle_deg": 0
        },
        "tracks": [{"name": "ball", "points": [[3, 100, 400, 0.99], [0, 400, 100, null], [6, 250, 250, 0.9]]}]
    })
}

const M_PER_PX: f64 = 1.5 * 0.3048 / 300.0;

#[test]
fn positions_are_metres_from_the_origin_with_y_up_and_frames_in_order() {
    let t = table(&base());
    close(
        &column(&t, "frame", Dimension::DIMENSIONLESS),
        &[1.0, 4.0, 7.0],
        0.0,
    );
    close(&column(&t, "t", Dimension::TIME), &[0.0, 0.1, 0.2], 1e-15);
    close(
        &column(&t, "x", Dimension::LENGTH),
        &[300.0 * M_PER_PX, 0.0, 150.0 * M_PER_PX],
        1e-15,
    );
    close(
        &column(&t, "y", Dimension::LENGTH),
        &[300.0 * M_PER_PX, 0.0, 150.0 * M_PER_PX],
        1e-15,
    );
    assert!(t.column("theta").is_none(), "no pivot, no angle");
    assert_eq!(t.column("x").map(|c| c.unit.as_str()), Some("m"));
}

#[test]
fn a_rotated_axis_and_a_slow_motion_rate() {
    // Axes turned 90° counter-clockwise: world x points up the image, world y to its left.
    let mut p = base();
    p["calibration"]["angle_deg"] = json!(90);
    p["recorded_fps"] = json!(240);
    let t = table(&p);
    close(
        &column(&t, "t", Dimension::TIME),
        &[0.0, 3.0 / 240.0, 6.0 / 240.0],
        1e-15,
    );
    // (400, 100): 300 px right of the origin and 300 px above it.
    let x = column(&t, "x", Dimension::LENGTH);
    let y = column(&t, "y", Dimension::LENGTH);
    close(&[x[0], y[0]], &[300.0 * M_PER_PX, -300.0 * M_PER_PX], 1e-15);
}

#[test]
fn without_a_stick_positions_stay_in_pixels_from_the_bottom_left() {
    let mut p = base();
    p["calibration"] = json!({"stick": [{"x": 1, "y": 2}], "length": "1 m"});
    let t = table(&p);
    assert_eq!(t.column("y").map(|c| c.unit.as_str()), Some("px"));
    let pixels = |name: &str| -> Vec<f64> {
        let c = t.column(name).expect(name);
        c.cells
            .iter()
            .map(|v| v.parse().expect("a number"))
            .collect()
    };
    close(&pixels("x"), &[400.0, 100.0, 250.0], 0.0);
    close(&pixels("y"), &[380.0, 80.0, 230.0], 0.0);
}

#[test]
fn angles_about_the_pivot_from_the_downward_vertical_are_continuous() {
    // A point going round the pivot (320, 240) anticlockwise on screen, past straight up:
    // atan2 jumps from +π to −π there; the table must not.
    let mut p = base();
    p["pivot"] = json!({"x": 320, "y": 240});
    let r = 100.0;
    let angles: Vec<f64> = (0..12).map(|k| 0.3 * k as f64).collect();
    let points: Vec<Value> = angles
        .iter()
        .enumerate()
        .map(|(k, th)| json!([k, 320.0 + r * th.sin(), 240.0 + r * th.cos()]))
        .collect();
    p["tracks"] = json!([{"name": "bob", "points": points}]);
    let t = table(&p);
    close(&column(&t, "theta", Dimension::ANGLE), &angles, 1e-12);
    // The distance to the pivot is the same in every frame.
    let (x, y) = (
        column(&t, "x", Dimension::LENGTH),
        column(&t, "y", Dimension::LENGTH),
    );
    let (px, py) = ((320.0 - 100.0) * M_PER_PX, (400.0 - 240.0) * M_PER_PX);
    for (x, y) in x.iter().zip(&y) {
        assert!(((x - px).hypot(y - py) / (r * M_PER_PX) - 1.0).abs() < 1e-12);
    }
}

#[test]
fn tracks_are_chosen_by_name_or_by_the_page() {
    let mut p = base();
    p["tracks"] = json!([
        {"name": "ball", "points": [[0, 1, 2]]},
        {"name": "Cart", "points": [[0, 5, 6], [1, 7, 8]]}
    ]);
    p["current"] = json!(1);
    let project = VideoProject::parse(&p.to_string()).expect("reads");
    assert_eq!(project.table(None).expect("current").rows(), 2);
    assert_eq!(project.table(Some("BALL")).expect("by name").rows(), 1);
    let e = project.table(Some("sled")).unwrap_err();
    assert_eq!(e.field, "track");
    assert!(e.message.contains("ball, Cart"), "{e}");
}

#[test]
fn bad_projects_are_refused_naming_the_field() {
    let cases: Vec<(Value, &str, &str)> = vec![
        (json!([1, 2]), "project", "not a JSON object"),
        (
            json!({"tracks": []}),
            "dynlab_video_project",
            "not a dynlab video project",
        ),
        (
            json!({"dynlab_video_project": 1, "fps": 30}),
            "tracks",
            "none",
        ),
        (
            json!({"dynlab_video_project": 1, "fps": 30, "tracks": [{"points": 3}]}),
            "tracks[0].points",
            "not a list",
        ),
        (
            json!({"dynlab_video_project": 1, "fps": 30, "tracks": [{"points": [[0, 1, 2], [1, "a", 2]]}]}),
            "tracks[0].points[1]",
            "[frame, x, y, score] expected",
        ),
        (
            json!({"dynlab_video_project": 1, "fps": 30, "tracks": [{"points": [[-1, 1, 2]]}]}),
            "tracks[0].points[0]",
            "[frame, x, y, score] expected",
        ),
        (
            json!({"dynlab_video_project": 1, "fps": 30, "tracks": [{"points": [[4, 1, 2], [4, 3, 4]]}]}),
            "tracks[0].points",
            "frame 5 is marked twice",
        ),
        (
            json!({"dynlab_video_project": 1, "tracks": [{"points": [[0, 1, 2]]}]}),
            "fps",
            "no frame rate",
        ),
        (
            json!({"dynlab_video_project": 1, "fps": -30, "tracks": [{"points": [[0, 1, 2]]}]}),
            "fps",
            "not positive",
        ),
        (
            json!({"dynlab_video_project": 1, "fps": 30, "calibration": {"stick": [{"x": 0, "y": 0}, {"x": 10, "y": 0}], "length": "2 kg"}, "tracks": [{"points": [[0, 1, 2]]}]}),
            "calibration.length",
            "'2 kg'",
        ),
        (
            json!({"dynlab_video_project": 1, "fps": 30, "calibration": {"stick": [{"x": 5, "y": 5}, {"x": 5, "y": 5}]}, "tracks": [{"points": [[0, 1, 2]]}]}),
            "calibration.stick",
            "same pixel",
        ),
        (
            json!({"dynlab_video_project": 1, "fps": 30, "calibration": {"stick": [{"x": 5}, {"x": 6, "y": 5}]}, "tracks": [{"points": [[0, 1, 2]]}]}),
            "calibration.stick[0]",
            "a point",
        ),
        (
            json!({"dynlab_video_project": 1, "fps": 30, "pivot": "centre", "tracks": [{"points": [[0, 1, 2]]}]}),
            "pivot",
            "a point",
        ),
    ];
    for (value, field, words) in cases {
        let e = VideoProject::parse(&value.to_string())
            .and_then(|p| p.table(None))
            .expect_err(&value.to_string());
        assert_eq!(e.field, field, "{value}: {e}");
        assert!(e.message.contains(words), "{value}: {e}");
    }
}

#[test]
fn broken_files_are_refused_not_panicked_on() {
    let deep = "[".repeat(100_000);
    for text in [
        "",
        "{",
        "{\"dynlab_video_project\": 1",
        deep.as_str(),
        "\u{feff}{}",
    ] {
        let e = VideoProject::parse(text).expect_err(text);
        assert!(
            e.field == "project" || e.field == "dynlab_video_project",
            "{e}"
        );
    }
    // A position so large that the world coordinate overflows.
    let p = json!({"dynlab_video_project": 1, "fps": 30,
        "calibration": {"stick": [{"x": 0, "y": 0}, {"x": 1e-300, "y": 0}], "length": "1 m"},
        "tracks": [{"points": [[0, 1e300, 2]]}]});
    let e = VideoProject::parse(&p.to_string())
        .and_then(|p| p.table(None))
        .unwrap_err();
    assert_eq!(e.field, "x", "{e}");
}

#[test]
fn a_track_longer_than_a_table_is_refused_naming_it() {
    use dynlab_analysis::table::MAX_ROWS;
    let points: Vec<Value> = (0..=MAX_ROWS).map(|i| json!([i, 1.0, 2.0])).collect();
    let mut p = base();
    p["tracks"] = json!([{"name": "ball", "points": points}]);
    let e = VideoProject::parse(&p.to_string()).unwrap_err();
    assert_eq!(e.field, "tracks[0].points", "{e}");
    assert!(e.message.contains(&format!("at most {MAX_ROWS}")), "{e}");
}
