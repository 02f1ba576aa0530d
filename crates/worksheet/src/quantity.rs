//! Display units and typed answers: the one place this crate touches
//! [`dynlab_activities::units`].
//!
//! A question shows its answer in a unit the course uses (`deg`, `rpm`, `N·m`); the team
//! may answer in any unit of the same dimension, or with a bare number, which is read in
//! the shown unit (not in SI, as `--set` reads it: on a worksheet that says "in degrees",
//! `30` means 30°). Every conversion goes through the activities' own parser, so a
//! worksheet accepts exactly the units the command line and the web form accept.
//!
//! The dimension of a unit is [`Dimension::of_unit`]: any product of powers of units
//! the parser knows (`rad/s²`, `kg·m²/s`) has one.

use dynlab_activities::units::{Dimension, parse_any, parse_number, parse_quantity};
use serde::Serialize;

/// A unit values are shown in: its text as the worksheet spells it, and its size in SI.
#[derive(Debug, Clone, PartialEq)]
pub struct Unit {
    /// The unit as written (`deg`, `m/s`, `""` for a pure number).
    pub text: String,
    dim: Dimension,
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

impl Unit {
    /// The unit spelled `text` (`deg`, `ft/s`, `N*m`, `""`).
    pub fn parse(text: &str) -> Result<Unit, String> {
        let text = text.trim();
        let (si, dim) = if text.is_empty() {
            (1.0, Dimension::DIMENSIONLESS)
        } else {
            parse_any(&format!("1 {text}")).map_err(|_| {
                format!("'{text}' is not a unit dynlab knows (try 'm/s', 'deg', 'rpm', 'N*m')")
            })?
        };
        if !(si.is_finite() && si > 0.0) {
            return Err(format!("'{text}' is not a usable unit"));
        }
        Ok(Unit {
            text: text.to_string(),
            dim,
            si,
        })
    }

    /// True when values of `other` can be given in this unit (`ft/s` and `m/s`).
    pub fn same_dimension(&self, other: &Unit) -> bool {
        self.dim == other.dim
    }

    /// What kind of quantity it measures.
    pub fn family(&self) -> Family {
        match self.dim {
            Dimension::ANGLE => Family::Angle,
            Dimension::ANGULAR_SPEED => Family::AngularSpeed,
            Dimension::MASS => Family::Mass,
            _ => Family::Other,
        }
    }

    /// The quantity in words, with its article ("an angle").
    pub fn describe(&self) -> String {
        self.dim.describe().into_owned()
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
        parse_quantity(text, self.dim).map_err(|e| e.to_string())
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
        // Units of dimensions without a name are units all the same.
        let alpha = Unit::parse("rad/s^2").unwrap();
        assert!(alpha.same_dimension(&Unit::parse("deg/s²").unwrap()));
        assert!((alpha.read("180 deg/s^2").unwrap() - std::f64::consts::PI).abs() < 1e-15);
        let spin = Unit::parse("kg*m^2/s").unwrap();
        assert!((spin.read("2 g*m^2/s").unwrap() - 0.002).abs() < 1e-15);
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
