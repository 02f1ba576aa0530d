//! Display units and typed answers: the one place this crate touches
//! [`dynlab_activities::units`].
//!
//! A question shows its answer in a unit the course uses (`deg`, `rpm`, `N·m`); the team
//! may answer in any unit of the same dimension, or with a bare number, which is read in
//! the shown unit (not in SI, as `--set` reads it: on a worksheet that says "in degrees",
//! `30` means 30°). Every conversion goes through the activities' own parser, so a
//! worksheet accepts exactly the units the command line and the web form accept.
//!
//! The dimension of a unit is found by asking the parser which dimension `1 <unit>`
//! parses as. That is the only use of [`Dimension`]'s variants in this crate, so the
//! coming change of `Dimension` (named variants becoming constants of a general product
//! of powers) touches [`dimension_of`] and nothing else.

use dynlab_activities::units::{Dimension, parse_number, parse_quantity};
use serde::Serialize;

/// A unit values are shown in: its text as the worksheet spells it, and its size in SI.
#[derive(Debug, Clone, PartialEq)]
pub struct Unit {
    /// The unit as written (`deg`, `m/s`, `""` for a pure number).
    pub text: String,
    /// None for the units the parser has no dimension for yet (rad/s², kg·m²/s): read
    /// only as written, see [`FALLBACK`].
    dim: Option<Dimension>,
    /// The SI value of one of this unit (π/180 for `deg`).
    pub si: f64,
}

/// What kind of quantity a unit measures, as far as the diagnoses care.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Family {
    /// An angle (rad, deg, rev).
    Angle,
    /// An angular speed (rad/s, rpm).
    AngularSpeed,
    /// A mass (kg, g).
    Mass,
    /// Anything else.
    Other,
}

// TODO(units): replace with units::Dimension::of_unit
/// The dimension `1 <unit>` parses as (a pure number for an empty unit).
fn dimension_of(unit: &str) -> Option<Dimension> {
    let unit = unit.trim();
    if unit.is_empty() {
        return Some(Dimension::Dimensionless);
    }
    let one = format!("1 {unit}");
    Dimension::ALL
        .into_iter()
        .find(|d| parse_quantity(&one, *d).is_ok())
}

/// True for a pure number.
fn is_pure(dim: Dimension) -> bool {
    dimension_of("") == Some(dim)
}

// TODO(units): drop once Dimension is a general product of powers (units.rs knows
// angular accelerations and angular momenta then).
/// SI units of results that [`Dimension`] has no variant for. They are accepted as
/// written (spaces, `*`, `^2` and `²` aside), with a bare number read in them.
const FALLBACK: &[&str] = &["rad/s²", "kg·m²/s"];

/// A unit's spelling with spaces dropped and `*`, `.`, `^2`, `^3` written `·`, `²`, `³`.
fn normalise(unit: &str) -> String {
    unit.replace(' ', "")
        .replace("**", "^")
        .replace(['*', '.', '⋅'], "·")
        .replace("^2", "²")
        .replace("^3", "³")
}

impl Unit {
    /// The unit spelled `text` (`deg`, `ft/s`, `N*m`, `""`).
    pub fn parse(text: &str) -> Result<Unit, String> {
        let text = text.trim();
        let Some(dim) = dimension_of(text) else {
            if let Some(f) = FALLBACK.iter().find(|f| normalise(text) == normalise(f)) {
                return Ok(Unit {
                    text: (*f).to_string(),
                    dim: None,
                    si: 1.0,
                });
            }
            return Err(format!(
                "'{text}' is not a unit dynlab knows (try 'm/s', 'deg', 'rpm', 'N*m')"
            ));
        };
        let si = if text.is_empty() {
            1.0
        } else {
            parse_quantity(&format!("1 {text}"), dim).map_err(|e| e.to_string())?
        };
        if !(si.is_finite() && si > 0.0) {
            return Err(format!("'{text}' is not a usable unit"));
        }
        Ok(Unit {
            text: text.to_string(),
            dim: Some(dim),
            si,
        })
    }

    /// True when values of `other` can be given in this unit (`ft/s` and `m/s`).
    pub fn same_dimension(&self, other: &Unit) -> bool {
        match (self.dim, other.dim) {
            (Some(d), Some(_)) if other.text.is_empty() => is_pure(d),
            (Some(d), Some(_)) => parse_quantity(&format!("1 {}", other.text), d).is_ok(),
            _ => normalise(&self.text) == normalise(&other.text),
        }
    }

    /// What kind of quantity it measures.
    pub fn family(&self) -> Family {
        let Some(dim) = self.dim else {
            return Family::Other;
        };
        let is = |u: &str| parse_quantity(u, dim).is_ok();
        if is_pure(dim) {
            Family::Other
        } else if is("1 rad") {
            Family::Angle
        } else if is("1 rad/s") {
            Family::AngularSpeed
        } else if is("1 kg") {
            Family::Mass
        } else {
            Family::Other
        }
    }

    /// The quantity in words, with its article ("an angle").
    pub fn describe(&self) -> String {
        match self.dim {
            Some(d) => d.describe().to_string(),
            None => format!("a quantity in {}", self.text),
        }
    }

    /// A value in this unit, converted to SI.
    pub fn to_si(&self, shown: f64) -> f64 {
        shown * self.si
    }

    /// An SI value, in this unit.
    pub fn from_si(&self, si: f64) -> f64 {
        si / self.si
    }

    /// `12.5 deg`, or `12.5` for a pure number.
    pub fn with(&self, number: &str) -> String {
        if self.text.is_empty() {
            number.to_string()
        } else {
            format!("{number} {}", self.text)
        }
    }

    /// Reads a typed value: a bare number is in this unit; with a unit, any unit of this
    /// dimension. Returns the SI value, or a sentence saying why the text was refused
    /// ("expects a speed; '3 ft' is a length").
    pub fn read(&self, text: &str) -> Result<f64, String> {
        if let Ok(v) = parse_number(text) {
            let si = self.to_si(v);
            return if si.is_finite() {
                Ok(si)
            } else {
                Err(format!("'{}' is too large", text.trim()))
            };
        }
        match self.dim {
            Some(d) => parse_quantity(text, d).map_err(|e| e.to_string()),
            None => {
                // The number, then exactly this unit.
                let t = text.trim();
                let split = t
                    .char_indices()
                    .find(|(_, c)| !(c.is_ascii_digit() || "+-.eE".contains(*c)))
                    .map_or(t.len(), |(i, _)| i);
                let (number, unit) = t.split_at(split);
                match (
                    parse_number(number),
                    normalise(unit) == normalise(&self.text),
                ) {
                    (Ok(v), true) => Ok(self.to_si(v)),
                    _ => Err(format!(
                        "expects a number in {}; '{t}' is not (this quantity is read only in {})",
                        self.text, self.text
                    )),
                }
            }
        }
    }
}

/// `v` rounded to `sig` significant figures, written without an exponent where that is
/// short (`0.002350`, `12.0`, `3.14e+08` style beyond).
pub fn fmt_sig(v: f64, sig: u32) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let sig = sig.clamp(1, 17) as usize;
    let rounded: f64 = format!("{:.*e}", sig - 1, v).parse().unwrap_or(v);
    let exp = rounded.abs().log10().floor() as i32;
    if (-4..7).contains(&exp) {
        let decimals = (sig as i32 - 1 - exp).max(0) as usize;
        format!("{rounded:.decimals$}")
    } else {
        format!("{:.*e}", sig - 1, rounded)
    }
}

/// `v` rounded to `sig` significant figures, as a number.
pub fn round_sig(v: f64, sig: u32) -> f64 {
    if v == 0.0 || !v.is_finite() {
        return v;
    }
    let sig = sig.clamp(1, 17) as usize;
    format!("{:.*e}", sig - 1, v).parse().unwrap_or(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn units_know_their_size_and_kind() {
        let deg = Unit::parse("deg").unwrap();
        assert!((deg.si - std::f64::consts::PI / 180.0).abs() < 1e-15);
        assert_eq!(deg.family(), Family::Angle);
        assert_eq!(Unit::parse("rpm").unwrap().family(), Family::AngularSpeed);
        assert_eq!(Unit::parse("g").unwrap().family(), Family::Mass);
        assert_eq!(Unit::parse("m/s").unwrap().family(), Family::Other);
        assert!(
            Unit::parse("m/s")
                .unwrap()
                .same_dimension(&Unit::parse("ft/s").unwrap())
        );
        assert!(
            !Unit::parse("m/s")
                .unwrap()
                .same_dimension(&Unit::parse("m").unwrap())
        );
        assert!(
            Unit::parse("")
                .unwrap()
                .same_dimension(&Unit::parse("").unwrap())
        );
        assert!(Unit::parse("furlongs").is_err());
    }

    #[test]
    fn bare_numbers_are_in_the_shown_unit() {
        let deg = Unit::parse("deg").unwrap();
        assert!((deg.read("30").unwrap() - 30f64.to_radians()).abs() < 1e-15);
        assert!((deg.read("0.5 rad").unwrap() - 0.5).abs() < 1e-15);
        assert!(deg.read("3 m").unwrap_err().contains("expects an angle"));
    }

    #[test]
    fn significant_figures() {
        assert_eq!(fmt_sig(0.0023456, 3), "0.00235");
        assert_eq!(fmt_sig(9.996, 3), "10.0");
        assert_eq!(fmt_sig(123456.0, 2), "120000");
        assert_eq!(round_sig(2.345, 2), 2.3);
    }
}
