//! The model file as TOML: the raw sections, exactly as written, with the byte range of
//! every value so errors can point at line and column. [`crate::model`] checks them.

use indexmap::IndexMap;
use serde::Deserialize;
use toml::Spanned;

/// A number or a text (`0.25`, `"0.25 kg"`, `"L0 + 0.25"`).
#[derive(Debug, Clone, Deserialize)]
#[serde(untagged)]
pub enum NumOrText {
    /// A bare TOML number.
    Num(f64),
    /// A string.
    Text(String),
}

impl NumOrText {
    /// As the text a user would have typed.
    pub fn text(&self) -> String {
        match self {
            NumOrText::Num(v) => format!("{v}"),
            NumOrText::Text(s) => s.clone(),
        }
    }
}

/// The whole file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawFile {
    pub model: Spanned<RawModel>,
    #[serde(default)]
    pub params: IndexMap<String, Spanned<RawParam>>,
    #[serde(default)]
    pub state: IndexMap<String, Spanned<RawState>>,
    #[serde(default)]
    pub equations: IndexMap<Spanned<String>, Spanned<String>>,
    #[serde(default)]
    pub lagrangian: Option<Spanned<RawLagrangian>>,
    #[serde(default)]
    pub outputs: IndexMap<String, Spanned<RawOutput>>,
    #[serde(default)]
    pub events: Vec<Spanned<RawEvent>>,
    #[serde(default)]
    pub results: Option<Spanned<RawResults>>,
    #[serde(default)]
    pub plots: Vec<Spanned<RawPlot>>,
    #[serde(default)]
    pub scene: Vec<Spanned<RawShape>>,
}

/// `[model]`
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawModel {
    pub id: String,
    pub title: Option<String>,
    pub summary: Option<String>,
    pub statement: Option<String>,
    pub t_end: Option<Spanned<NumOrText>>,
    /// The start time (default 0 s); becomes the parameter t0.
    pub t0: Option<Spanned<NumOrText>>,
}

/// A row of `[params]`: `m = "0.25 kg"` or `m = { value = "0.25 kg", meaning = "mass",
/// range = [0, 10] }`.
#[derive(Debug, Deserialize)]
#[serde(untagged)]
pub enum RawParam {
    Short(NumOrText),
    Full(RawParamFull),
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawParamFull {
    pub value: NumOrText,
    pub unit: Option<String>,
    pub meaning: Option<String>,
    pub range: Option<[f64; 2]>,
}

/// `[lagrangian]`: the equations of motion derived from energies instead of typed.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawLagrangian {
    /// The generalized coordinates q (each with its velocity `<q>dot`).
    pub coordinates: Spanned<Vec<String>>,
    /// Kinetic energy T(q, q̇, t).
    #[serde(rename = "T")]
    pub kinetic: Spanned<String>,
    /// Potential energy V(q, t) (none: zero).
    #[serde(rename = "V")]
    pub potential: Option<Spanned<String>>,
    /// Generalized forces Q_q not in V (dampers, applied moments), by coordinate.
    #[serde(default)]
    pub forces: IndexMap<Spanned<String>, Spanned<String>>,
    /// Rayleigh's dissipation function D(q, q̇, t), entering as −∂D/∂q̇.
    #[serde(rename = "D")]
    pub dissipation: Option<Spanned<String>>,
    /// Forces applied at points given by their positions in terms of q and t.
    #[serde(default)]
    pub point_forces: Vec<Spanned<RawPointForce>>,
    /// Holonomic constraints g(q, t) = 0, by the name of their multiplier.
    #[serde(default)]
    pub constraints: IndexMap<Spanned<String>, Spanned<String>>,
    /// The rate (1/s) at which a drift from the constraints is damped (Baumgarte).
    pub baumgarte: Option<Spanned<NumOrText>>,
}

/// A row of `[[lagrangian.point_forces]]`: a force `F` applied at the point `r`, both
/// given by components (`r = ["l*sin(theta)", "-l*cos(theta)"]`, `F = ["P", "0"]`).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawPointForce {
    /// A name for messages and the statement (default: its place in the list).
    pub name: Option<String>,
    /// The point's position, as expressions of the coordinates and t.
    pub r: Spanned<Vec<Spanned<String>>>,
    /// The force's components (may use velocities too).
    #[serde(rename = "F")]
    pub force: Spanned<Vec<Spanned<String>>>,
}

/// A row of `[state]`: `R = "0.75 m"`, `R = "L0 + 0.25"` or `R = { initial = "L0 + 0.25",
/// unit = "m", meaning = "rod length" }`.
#[derive(Debug, Deserialize)]
#[serde(untagged)]
pub enum RawState {
    Short(NumOrText),
    Full(RawStateFull),
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawStateFull {
    pub initial: NumOrText,
    pub unit: Option<String>,
    pub meaning: Option<String>,
}

/// A row of `[outputs]`: `speed = "sqrt(...)"` or `speed = { expr = "...", unit = "m/s" }`.
#[derive(Debug, Deserialize)]
#[serde(untagged)]
pub enum RawOutput {
    Short(String),
    Full(RawOutputFull),
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawOutputFull {
    pub expr: String,
    pub unit: Option<String>,
    pub meaning: Option<String>,
}

/// `[[events]]`
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawEvent {
    pub name: Spanned<String>,
    pub when: Spanned<String>,
    pub action: Option<Spanned<String>>,
    #[serde(default)]
    pub report: Vec<Spanned<String>>,
}

/// `[results]`
#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct RawResults {
    #[serde(default)]
    pub max: Vec<Spanned<String>>,
    #[serde(default)]
    pub min: Vec<Spanned<String>>,
    #[serde(default, rename = "final")]
    pub last: Vec<Spanned<String>>,
}

/// One name or several.
#[derive(Debug, Deserialize)]
#[serde(untagged)]
pub enum OneOrMany {
    One(String),
    Many(Vec<String>),
}

/// `[[plots]]`
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawPlot {
    pub id: Option<String>,
    pub title: Option<String>,
    pub x: Spanned<OneOrMany>,
    pub y: Spanned<OneOrMany>,
    /// Legend entries, one per curve (default: the y column's name).
    #[serde(default)]
    pub labels: Vec<String>,
    #[serde(default)]
    pub equal_aspect: bool,
}

/// `[[scene]]`: one shape; which fields it needs depends on `kind`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawShape {
    pub kind: Spanned<String>,
    pub at: Option<[Spanned<NumOrText>; 2]>,
    pub from: Option<[Spanned<NumOrText>; 2]>,
    pub to: Option<[Spanned<NumOrText>; 2]>,
    pub r: Option<Spanned<NumOrText>>,
    pub size: Option<Spanned<NumOrText>>,
    pub width: Option<Spanned<NumOrText>>,
    pub radius: Option<Spanned<NumOrText>>,
    pub coils: Option<u32>,
    pub y: Option<Spanned<NumOrText>>,
    pub x0: Option<Spanned<NumOrText>>,
    pub x1: Option<Spanned<NumOrText>>,
    pub label: Option<String>,
    #[serde(default)]
    pub trail: bool,
}

/// Where a TOML string's text starts in the file, so that byte `k` of the string is byte
/// `start + k` of the file. None for strings with escapes (the mapping is not a shift);
/// errors then point at the string as a whole.
pub fn content_start(source: &str, value: std::ops::Range<usize>) -> Option<usize> {
    let raw = source.get(value.clone())?;
    for quote in ["\"\"\"", "'''"] {
        if let Some(rest) = raw.strip_prefix(quote) {
            if quote == "\"\"\"" && rest.contains('\\') {
                return None;
            }
            // A newline right after the opening quotes is not part of the string.
            let skip = if rest.starts_with("\r\n") {
                2
            } else {
                usize::from(rest.starts_with('\n'))
            };
            return Some(value.start + 3 + skip);
        }
    }
    match raw.as_bytes().first() {
        Some(b'"') if !raw.contains('\\') => Some(value.start + 1),
        Some(b'\'') => Some(value.start + 1),
        // A bare number: its text is the value itself.
        Some(_) if !raw.starts_with(['"', '\'']) => Some(value.start),
        _ => None,
    }
}

/// Where the string literal `text` appears inside `within` (fields of inline tables,
/// whose own spans are lost to TOML's untagged forms).
pub fn find_inside(source: &str, within: std::ops::Range<usize>, text: &str) -> Option<usize> {
    let raw = source.get(within.clone())?;
    for q in ['"', '\''] {
        let lit = format!("{q}{text}{q}");
        if let Some(i) = raw.find(&lit) {
            return Some(within.start + i + 1);
        }
    }
    None
}
