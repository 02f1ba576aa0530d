//! Video projects: the `.dynlab-video.json` files the video page (`/video`) saves, read
//! back on the command line so a tracked clip goes straight into `dynlab fit`.
//!
//! A project holds the clip's frame rates, the calibration (a stick of known length
//! between two pixel points, an origin and an axis angle), an optional pivot and the
//! tracks: for each, the marked frames with their pixel positions. [`VideoProject::table`]
//! turns one track into the table the page shows and exports as CSV: `frame`, `t [s]`,
//! `x [m]`, `y [m]` (pixels when there is no calibration) and, with a pivot, `theta [rad]`
//! measured from the downward vertical. The conversions are the page's own (`toWorld`
//! and `angles` in `tracker.js`): image y points down, world y up, the axis angle turns
//! the world axes counter-clockwise as seen on screen.
//!
//! Every refusal names the field at fault, the way the page does: `tracks[1].points[4]:
//! [frame, x, y, score] expected`.
//!
//! ```
//! use dynlab_analysis::project::VideoProject;
//! let text = r#"{"dynlab_video_project": 1, "fps": 50, "height": 100,
//!   "calibration": {"stick": [{"x": 0, "y": 0}, {"x": 200, "y": 0}], "length": "1 m"},
//!   "tracks": [{"name": "ball", "points": [[0, 10, 100], [5, 30, 60]]}]}"#;
//! let table = VideoProject::parse(text).unwrap().table(None).unwrap();
//! let y = table.quantity("y", dynlab_activities::units::Dimension::LENGTH).unwrap().unwrap();
//! assert_eq!(y, vec![0.0, 0.2]); // 40 px up at 200 px/m
//! ```

use crate::AnalysisError;
use crate::table::{Column, Table};
use dynlab_activities::units::{Dimension, parse_quantity};
use serde_json::{Map, Value};

/// A point on the image, in pixels (x to the right, y down).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pixel {
    /// Pixels from the left edge.
    pub x: f64,
    /// Pixels from the top edge.
    pub y: f64,
}

/// One tracked object: its marked frames, in frame order.
#[derive(Debug, Clone, PartialEq)]
pub struct Track {
    /// The name given on the page.
    pub name: String,
    /// (frame index from 0, position).
    pub points: Vec<(u64, Pixel)>,
}

/// Pixel → world: scale, origin and axis angle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Calibration {
    /// Metres per pixel, or None when the stick or its length is missing (positions stay
    /// in pixels, as on the page).
    pub metres_per_pixel: Option<f64>,
    /// The world origin on the image (the bottom-left corner by default).
    pub origin: Pixel,
    /// The world x axis, counter-clockwise from the image's x axis as seen on screen, rad.
    pub angle: f64,
}

impl Calibration {
    /// The world position of a pixel, in metres (or pixels without a scale), y up.
    pub fn to_world(&self, p: Pixel) -> (f64, f64) {
        let dx = p.x - self.origin.x;
        let dy = self.origin.y - p.y;
        let (s, c) = self.angle.sin_cos();
        let k = self.metres_per_pixel.unwrap_or(1.0);
        ((dx * c + dy * s) * k, (-dx * s + dy * c) * k)
    }
}

/// A video project as saved by the video page.
#[derive(Debug, Clone, PartialEq)]
pub struct VideoProject {
    /// The clip's file name, if the page knew it.
    pub file: Option<String>,
    /// Frames per second of real time: the rate the clip was recorded at (slow motion)
    /// if given, else its playback rate.
    pub fps: f64,
    /// Pixel → world.
    pub calibration: Calibration,
    /// The pivot, for angles.
    pub pivot: Option<Pixel>,
    /// The tracks, at least one.
    pub tracks: Vec<Track>,
    /// The track the page was showing when the project was saved.
    pub current: usize,
}

fn err(field: impl Into<String>, message: impl Into<String>) -> AnalysisError {
    AnalysisError::new(field, message)
}

/// A finite number, or None when absent or null.
fn number(obj: &Map<String, Value>, key: &str, field: &str) -> Result<Option<f64>, AnalysisError> {
    match obj.get(key) {
        None | Some(Value::Null) => Ok(None),
        Some(v) => match v.as_f64() {
            Some(x) if x.is_finite() => Ok(Some(x)),
            _ => Err(err(field, format!("{v} is not a number"))),
        },
    }
}

/// A pixel point `{"x": …, "y": …}`, or None when absent or null.
fn pixel(v: Option<&Value>, field: &str) -> Result<Option<Pixel>, AnalysisError> {
    let Some(v) = v.filter(|v| !v.is_null()) else {
        return Ok(None);
    };
    let coord = |key: &str| {
        v.get(key)
            .and_then(Value::as_f64)
            .filter(|x| x.is_finite())
            .ok_or_else(|| {
                err(
                    field,
                    format!("a point {{\"x\": …, \"y\": …}} in pixels expected, not {v}"),
                )
            })
    };
    Ok(Some(Pixel {
        x: coord("x")?,
        y: coord("y")?,
    }))
}

fn track(i: usize, v: &Value) -> Result<Track, AnalysisError> {
    let field = format!("tracks[{i}]");
    let name = match v.get("name") {
        Some(Value::String(s)) if !s.trim().is_empty() => s.trim().to_string(),
        _ => format!("track {}", i + 1),
    };
    let Some(list) = v.get("points").and_then(Value::as_array) else {
        return Err(err(format!("{field}.points"), "not a list"));
    };
    if list.len() > crate::table::MAX_ROWS {
        return Err(err(
            format!("{field}.points"),
            format!(
                "{} marked frames; a track has at most {} (a table's rows)",
                list.len(),
                crate::table::MAX_ROWS
            ),
        ));
    }
    let mut points = Vec::with_capacity(list.len());
    for (j, q) in list.iter().enumerate() {
        let bad = || {
            err(
                format!("{field}.points[{j}]"),
                format!("[frame, x, y, score] expected, not {q}"),
            )
        };
        let q = q.as_array().filter(|q| q.len() >= 3).ok_or_else(bad)?;
        let frame = q[0].as_u64().ok_or_else(bad)?;
        let (x, y) = (q[1].as_f64(), q[2].as_f64());
        let (Some(x), Some(y)) = (x, y) else {
            return Err(bad());
        };
        if !x.is_finite() || !y.is_finite() {
            return Err(bad());
        }
        points.push((frame, Pixel { x, y }));
    }
    points.sort_by_key(|p| p.0);
    if let Some(w) = points.windows(2).find(|w| w[0].0 == w[1].0) {
        return Err(err(
            format!("{field}.points"),
            format!("frame {} is marked twice", w[0].0.saturating_add(1)),
        ));
    }
    Ok(Track { name, points })
}

impl VideoProject {
    /// Reads a project file's text.
    pub fn parse(text: &str) -> Result<VideoProject, AnalysisError> {
        let root: Value =
            serde_json::from_str(text).map_err(|e| err("project", format!("not JSON: {e}")))?;
        let Some(obj) = root.as_object() else {
            return Err(err("project", "not a JSON object"));
        };
        if obj.get("dynlab_video_project").and_then(Value::as_i64) != Some(1) {
            return Err(err(
                "dynlab_video_project",
                "not a dynlab video project (no \"dynlab_video_project\": 1)",
            ));
        }
        let positive = |key: &str| -> Result<Option<f64>, AnalysisError> {
            match number(obj, key, key)? {
                Some(v) if v <= 0.0 => {
                    Err(err(key, format!("{v} frames per second is not positive")))
                }
                v => Ok(v),
            }
        };
        let fps = match (positive("recorded_fps")?, positive("fps")?) {
            (Some(rec), _) => rec,
            (None, Some(fps)) => fps,
            (None, None) => {
                return Err(err(
                    "fps",
                    "the project has no frame rate: times cannot be computed",
                ));
            }
        };
        let empty = Map::new();
        let cal = match obj.get("calibration") {
            Some(Value::Object(c)) => c,
            None | Some(Value::Null) => &empty,
            Some(v) => return Err(err("calibration", format!("an object expected, not {v}"))),
        };
        let stick: Vec<Pixel> = match cal.get("stick") {
            Some(Value::Array(ends)) => ends
                .iter()
                .enumerate()
                .map(|(i, p)| pixel(Some(p), &format!("calibration.stick[{i}]")))
                .filter_map(Result::transpose)
                .collect::<Result<_, _>>()?,
            None | Some(Value::Null) => Vec::new(),
            Some(v) => {
                return Err(err(
                    "calibration.stick",
                    format!("a list of two points expected, not {v}"),
                ));
            }
        };
        let metres_per_pixel = match stick.as_slice() {
            [a, b] => {
                let length = match cal.get("length") {
                    Some(Value::String(s)) => parse_quantity(s, Dimension::LENGTH)
                        .map_err(|e| err("calibration.length", format!("'{s}' {e}")))?,
                    Some(Value::Number(n)) => n.as_f64().unwrap_or(f64::NAN),
                    _ => 1.0,
                };
                if !(length > 0.0 && length.is_finite()) {
                    return Err(err(
                        "calibration.length",
                        "the stick's length must be positive",
                    ));
                }
                let px = (b.x - a.x).hypot(b.y - a.y);
                if px == 0.0 {
                    return Err(err(
                        "calibration.stick",
                        "the stick's two ends are the same pixel",
                    ));
                }
                Some(length / px)
            }
            [] | [_] => None,
            _ => return Err(err("calibration.stick", "a stick has two ends")),
        };
        let height = number(obj, "height", "height")?.unwrap_or(0.0);
        let origin =
            pixel(cal.get("origin"), "calibration.origin")?.unwrap_or(Pixel { x: 0.0, y: height });
        let angle_deg = number(cal, "angle_deg", "calibration.angle_deg")?.unwrap_or(0.0);
        let pivot = pixel(obj.get("pivot"), "pivot")?;
        let tracks = match obj.get("tracks") {
            Some(Value::Array(list)) if !list.is_empty() => list
                .iter()
                .enumerate()
                .map(|(i, t)| track(i, t))
                .collect::<Result<Vec<_>, _>>()?,
            _ => return Err(err("tracks", "the project has none")),
        };
        Ok(VideoProject {
            file: obj.get("file").and_then(Value::as_str).map(str::to_string),
            fps,
            calibration: Calibration {
                metres_per_pixel,
                origin,
                angle: angle_deg.to_radians(),
            },
            pivot,
            current: obj
                .get("current")
                .and_then(Value::as_u64)
                .map_or(0, |c| (c as usize).min(tracks.len() - 1)),
            tracks,
        })
    }

    /// The track called `name` (case-insensitive), or the one the page was showing.
    pub fn track(&self, name: Option<&str>) -> Result<&Track, AnalysisError> {
        match name {
            None => Ok(&self.tracks[self.current]),
            Some(n) => self
                .tracks
                .iter()
                .find(|t| t.name.eq_ignore_ascii_case(n))
                .ok_or_else(|| {
                    let have: Vec<&str> = self.tracks.iter().map(|t| t.name.as_str()).collect();
                    err(
                        "track",
                        format!("no track '{n}'; the project has {}", have.join(", ")),
                    )
                }),
        }
    }

    /// One track as a measurement table: frame (counted from 1, as on the page), t \[s\],
    /// x and y \[m\] (or \[px\] without calibration) and, with a pivot, theta \[rad\] from the
    /// downward vertical, unwrapped so that it is continuous.
    pub fn table(&self, name: Option<&str>) -> Result<Table, AnalysisError> {
        let tr = self.track(name)?;
        if tr.points.is_empty() {
            return Err(err("track", format!("'{}' has no marked frames", tr.name)));
        }
        let cal = &self.calibration;
        let unit = if cal.metres_per_pixel.is_some() {
            "m"
        } else {
            "px"
        };
        let world: Vec<(f64, f64)> = tr.points.iter().map(|&(_, p)| cal.to_world(p)).collect();
        let mut columns = vec![
            (
                "frame",
                "",
                tr.points
                    .iter()
                    .map(|p| p.0 as f64 + 1.0)
                    .collect::<Vec<_>>(),
            ),
            (
                "t",
                "s",
                tr.points.iter().map(|p| p.0 as f64 / self.fps).collect(),
            ),
            ("x", unit, world.iter().map(|w| w.0).collect()),
            ("y", unit, world.iter().map(|w| w.1).collect()),
        ];
        if let Some(pivot) = self.pivot {
            let (px, py) = cal.to_world(pivot);
            let mut prev: Option<f64> = None;
            let theta = world
                .iter()
                .map(|&(x, y)| {
                    let mut th = (x - px).atan2(-(y - py));
                    if let Some(p) = prev {
                        // The nearest turn to the previous angle.
                        th -= std::f64::consts::TAU * ((th - p) / std::f64::consts::TAU).round();
                    }
                    prev = Some(th);
                    th
                })
                .collect();
            columns.push(("theta", "rad", theta));
        }
        for (name, _, values) in &columns {
            if let Some(i) = values.iter().position(|v| !v.is_finite()) {
                return Err(err(
                    *name,
                    format!(
                        "frame {}: the position is too large to compute",
                        tr.points[i].0.saturating_add(1)
                    ),
                ));
            }
        }
        Ok(Table {
            columns: columns
                .into_iter()
                .map(|(name, unit, values)| Column {
                    name: name.to_string(),
                    unit: unit.to_string(),
                    cells: values.iter().map(|v| v.to_string()).collect(),
                })
                .collect(),
        })
    }
}
