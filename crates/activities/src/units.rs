//! Values typed with units, e.g. `--set omega0=3000rpm`, converted to SI.
//!
//! # Design
//!
//! The conversion factors come from [`uom`]; this module is only a thin
//! normaliser in front of it. uom's `FromStr` for a quantity reads exactly
//! `"<number> <unit>"`: one space, one unit spelled as uom spells it (`"rad/s"`,
//! `"°"`, `"kg · m²"`), and the unit must already be of that quantity. Students
//! type `3000rpm`, `14deg`, `0.3 N*s/m` or `5 lbf/in`, so a value goes through
//! three steps:
//!
//! 1. **Number.** The leading number is read by hand, because uom's number
//!    parsing is `f64::from_str`, which accepts `inf` and `NaN` and knows no
//!    fractions (`1/3 s`). No unit at all means SI units of the expected
//!    dimension (radians for angles).
//! 2. **Unit expression.** The rest is split into factors (`*`, `·`, `⋅` or a
//!    space multiply; everything after a single `/` divides; `^n`, `²`, `³`
//!    raise). Each factor goes through [`ALIASES`] to uom's own spelling and is
//!    looked up by asking uom to parse `"1 <unit>"` as each quantity it could
//!    be. Composing factors ourselves is what lets `N·s/m` or `lbf/in` work
//!    although uom has no quantity or unit of those names.
//! 3. **Dimension.** The exponents of m, kg, s and rad of the factors must add
//!    up to the expected [`Dimension`]; otherwise the refusal names what the
//!    value is instead ("expects an angular speed; '3 ft' is a length").
//!
//! The radian is kept as a dimension of its own (SI calls it dimensionless) so
//! that an angle is not accepted as a ratio and `Hz` is not silently taken as
//! `rad/s`. The one place uom's numbers are not used is `EXACT`: uom 0.38
//! stores a few US customary units rounded to 7 digits.

use serde::Serialize;

/// The physical dimension a parameter is measured in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
pub enum Dimension {
    Dimensionless,
    Length,
    Mass,
    Time,
    Angle,
    AngularSpeed,
    Speed,
    Acceleration,
    Force,
    /// N/m
    Stiffness,
    /// N·s/m
    Damping,
    /// N·m
    Torque,
    /// kg·m²
    MomentOfInertia,
    Energy,
    Power,
}

/// Exponents of metre, kilogram, second and radian.
type Dims = [i64; 4];

impl Dimension {
    /// Every dimension, in declaration order.
    pub const ALL: [Dimension; 15] = [
        Dimension::Dimensionless,
        Dimension::Length,
        Dimension::Mass,
        Dimension::Time,
        Dimension::Angle,
        Dimension::AngularSpeed,
        Dimension::Speed,
        Dimension::Acceleration,
        Dimension::Force,
        Dimension::Stiffness,
        Dimension::Damping,
        Dimension::Torque,
        Dimension::MomentOfInertia,
        Dimension::Energy,
        Dimension::Power,
    ];

    /// The SI unit values of this dimension are stored in (`""` when dimensionless).
    pub fn si_unit(self) -> &'static str {
        match self {
            Dimension::Dimensionless => "",
            Dimension::Length => "m",
            Dimension::Mass => "kg",
            Dimension::Time => "s",
            Dimension::Angle => "rad",
            Dimension::AngularSpeed => "rad/s",
            Dimension::Speed => "m/s",
            Dimension::Acceleration => "m/s²",
            Dimension::Force => "N",
            Dimension::Stiffness => "N/m",
            Dimension::Damping => "N·s/m",
            Dimension::Torque => "N·m",
            Dimension::MomentOfInertia => "kg·m²",
            Dimension::Energy => "J",
            Dimension::Power => "W",
        }
    }

    /// The dimension in words, with its article, to fit "expects ...".
    pub fn describe(self) -> &'static str {
        match self {
            Dimension::Dimensionless => "a dimensionless number",
            Dimension::Length => "a length",
            Dimension::Mass => "a mass",
            Dimension::Time => "a time",
            Dimension::Angle => "an angle",
            Dimension::AngularSpeed => "an angular speed",
            Dimension::Speed => "a speed",
            Dimension::Acceleration => "an acceleration",
            Dimension::Force => "a force",
            Dimension::Stiffness => "a stiffness",
            Dimension::Damping => "a damping coefficient",
            Dimension::Torque => "a torque",
            Dimension::MomentOfInertia => "a moment of inertia",
            Dimension::Energy => "an energy",
            Dimension::Power => "a power",
        }
    }

    fn dims(self) -> Dims {
        match self {
            Dimension::Dimensionless => [0, 0, 0, 0],
            Dimension::Length => [1, 0, 0, 0],
            Dimension::Mass => [0, 1, 0, 0],
            Dimension::Time => [0, 0, 1, 0],
            Dimension::Angle => [0, 0, 0, 1],
            Dimension::AngularSpeed => [0, 0, -1, 1],
            Dimension::Speed => [1, 0, -1, 0],
            Dimension::Acceleration => [1, 0, -2, 0],
            Dimension::Force => [1, 1, -2, 0],
            Dimension::Stiffness => [0, 1, -2, 0],
            Dimension::Damping => [0, 1, -1, 0],
            Dimension::Torque | Dimension::Energy => [2, 1, -2, 0],
            Dimension::MomentOfInertia => [2, 1, 0, 0],
            Dimension::Power => [2, 1, -3, 0],
        }
    }
}

/// Why a typed value was refused. The messages are sentences meant to follow
/// the parameter's name: "omega0 expects an angular speed; '3 ft' is a length".
/// `expected: None` is a plain number ([`parse_number`]).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum UnitError {
    #[error("expects {}, but the value is empty", what(.expected))]
    Empty { expected: Option<Dimension> },
    #[error("expects {}; '{text}' is not {}", what(.expected), number_kind(.expected))]
    NotANumber {
        expected: Option<Dimension>,
        text: String,
    },
    #[error("expects {}; '{text}' is not a finite number", what(.expected))]
    NotFinite {
        expected: Option<Dimension>,
        text: String,
    },
    /// Finite as typed, but not once converted to SI (`1e308 mi`).
    #[error("expects {}; '{text}' is too large to convert to SI units", .expected.describe())]
    TooLarge { expected: Dimension, text: String },
    #[error("expects a plain number; '{text}' has text after the number")]
    TextAfterNumber { text: String },
    #[error("expects {}; unknown unit '{unit}' in '{text}'", .expected.describe())]
    UnknownUnit {
        expected: Dimension,
        unit: String,
        text: String,
    },
    /// `found` is what the value is ("a length"), when it has a name; `hint`
    /// says how to write what the student probably meant.
    #[error(
        "expects {}; '{text}' is {}{}",
        .expected.describe(),
        found_phrase(.found, .expected),
        hint_phrase(.hint)
    )]
    WrongDimension {
        expected: Dimension,
        text: String,
        found: Option<&'static str>,
        hint: Option<&'static str>,
    },
    /// Hz counts cycles; an angular speed could mean cycles or radians per second.
    #[error(
        "expects an angular speed; '{text}' is a frequency, which is ambiguous for a \
         rotation (revolutions or radians per second?): write it in rpm, rev/s or rad/s"
    )]
    AmbiguousFrequency { text: String },
}

fn what(expected: &Option<Dimension>) -> &'static str {
    expected.map_or("a number", Dimension::describe)
}

fn number_kind(expected: &Option<Dimension>) -> &'static str {
    if expected.is_some() {
        "a number with a unit"
    } else {
        "a number"
    }
}

fn found_phrase(found: &Option<&'static str>, expected: &Dimension) -> String {
    found.map_or_else(|| format!("not {}", expected.describe()), str::to_string)
}

fn hint_phrase(hint: &Option<&'static str>) -> String {
    hint.map_or_else(String::new, |h| format!(" ({h})"))
}

/// Spellings students type, mapped to the abbreviation uom knows the unit by.
/// uom matches only its own abbreviation, singular and plural name, case-sensitively
/// (case matters: `mm` is not `Mm`), so only these few exact spellings are added.
pub const ALIASES: &[(&str, &str)] = &[
    // uom spells the degree "°" and the revolution "r".
    ("deg", "°"),
    ("degs", "°"),
    ("rev", "r"),
    ("revs", "r"),
    ("RPM", "rpm"),
    ("RPS", "rps"),
    // Speeds and torques written as one word; uom's spellings are compound.
    ("mph", "mi/h"),
    ("kph", "km/h"),
    ("kmh", "km/h"),
    ("Nm", "N · m"),
    // Everyday spellings of time.
    ("sec", "s"),
    ("secs", "s"),
    ("hr", "h"),
    ("hrs", "h"),
    ("mins", "min"),
    // Standard gravity: uom's symbol "g₀" is hard to type, and "g" is the gram.
    ("g0", "g₀"),
    // Names of the units in EXACT, so that they reach the exact factors too
    // instead of uom's rounded ones.
    ("lbs", "lb"),
    ("lbm", "lb"),
    ("pound", "lb"),
    ("pounds", "lb"),
    ("ounce", "oz"),
    ("ounces", "oz"),
    ("pound-force", "lbf"),
    ("pounds-force", "lbf"),
    ("slugs", "slug"),
    ("HP", "hp"),
    ("horsepower", "hp"),
];

/// The avoirdupois pound in kg, exact since 1959.
const LB: f64 = 0.453_592_37;
/// The pound-force in N: a pound under standard gravity (9.806 65 m/s², exact).
const LBF: f64 = LB * 9.806_65;
const FT: f64 = 0.3048;

/// Units whose SI value uom 0.38 rounds to 7 significant digits (its pound is
/// 0.453 592 4 kg, its pound-force 4.448 222 N, its horsepower 745.699 9 W),
/// about 1e-7 off. These exact definitions are used instead.
const EXACT: &[(&str, Kind, f64)] = &[
    ("lb", Kind::Mass, LB),
    ("oz", Kind::Mass, LB / 16.0),
    ("slug", Kind::Mass, LBF / FT),
    ("lbf", Kind::Force, LBF),
    ("ozf", Kind::Force, LBF / 16.0),
    ("kip", Kind::Force, 1000.0 * LBF),
    // Mechanical horsepower: 550 ft·lbf/s.
    ("hp", Kind::Power, 550.0 * FT * LBF),
];

/// Right units of the wrong quantity, what the student probably meant by them,
/// and how to write that.
const MISREADINGS: &[(&str, Kind, &str)] = &[
    ("lb", Kind::Force, "for pound-force write 'lbf'"),
    ("g", Kind::Acceleration, "for standard gravity write 'g0'"),
];

/// The uom quantities a single unit (a factor of a unit expression) is looked up in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Length,
    Mass,
    Time,
    Angle,
    Velocity,
    AngularVelocity,
    Acceleration,
    Force,
    Torque,
    MomentOfInertia,
    Energy,
    Power,
    Frequency,
    Ratio,
}

impl Kind {
    /// Lookup order. It matters only where uom gives two quantities the same
    /// name: "second" and "minute" are time before they are angle.
    const ALL: [Kind; 14] = [
        Kind::Length,
        Kind::Mass,
        Kind::Time,
        Kind::Angle,
        Kind::Velocity,
        Kind::AngularVelocity,
        Kind::Acceleration,
        Kind::Force,
        Kind::Torque,
        Kind::MomentOfInertia,
        Kind::Energy,
        Kind::Power,
        Kind::Frequency,
        Kind::Ratio,
    ];

    fn dims(self) -> Dims {
        match self {
            Kind::Length => Dimension::Length.dims(),
            Kind::Mass => Dimension::Mass.dims(),
            Kind::Time => Dimension::Time.dims(),
            Kind::Angle => Dimension::Angle.dims(),
            Kind::Velocity => Dimension::Speed.dims(),
            Kind::AngularVelocity => Dimension::AngularSpeed.dims(),
            Kind::Acceleration => Dimension::Acceleration.dims(),
            Kind::Force => Dimension::Force.dims(),
            Kind::Torque => Dimension::Torque.dims(),
            Kind::MomentOfInertia => Dimension::MomentOfInertia.dims(),
            Kind::Energy => Dimension::Energy.dims(),
            Kind::Power => Dimension::Power.dims(),
            Kind::Frequency => FREQUENCY,
            Kind::Ratio => Dimension::Dimensionless.dims(),
        }
    }

    /// The SI value of one `unit`, if uom knows `unit` as a unit of this quantity.
    fn si_value_of_one(self, unit: &str) -> Option<f64> {
        use uom::si::f64 as q;
        let one = format!("1 {unit}");
        macro_rules! parse_as {
            ($quantity:ty) => {
                one.parse::<$quantity>().ok().map(|x| x.value)
            };
        }
        match self {
            Kind::Length => parse_as!(q::Length),
            Kind::Mass => parse_as!(q::Mass),
            Kind::Time => parse_as!(q::Time),
            Kind::Angle => parse_as!(q::Angle),
            Kind::Velocity => parse_as!(q::Velocity),
            Kind::AngularVelocity => parse_as!(q::AngularVelocity),
            Kind::Acceleration => parse_as!(q::Acceleration),
            Kind::Force => parse_as!(q::Force),
            Kind::Torque => parse_as!(q::Torque),
            Kind::MomentOfInertia => parse_as!(q::MomentOfInertia),
            Kind::Energy => parse_as!(q::Energy),
            Kind::Power => parse_as!(q::Power),
            Kind::Frequency => parse_as!(q::Frequency),
            Kind::Ratio => parse_as!(q::Ratio),
        }
    }
}

const FREQUENCY: Dims = [0, 0, -1, 0];

/// One factor of a unit expression: `s` in `N·s/m` is `{ "s", Time, 1.0, 1 }`.
#[derive(Debug)]
struct Factor {
    /// uom's abbreviation, after [`ALIASES`].
    unit: String,
    kind: Kind,
    si_value: f64,
    power: i32,
}

/// Why a unit expression could not be read.
enum UnitProblem {
    /// Not shaped like units at all (`m//s`, `m^`, `3,5 m`).
    Malformed,
    /// Shaped like a unit, but neither an alias nor known to uom.
    Unknown(String),
}

/// Converts `text`, a number optionally followed by a unit, to the SI value of
/// a quantity of dimension `dim`. A bare number is taken as already in SI
/// units of `dim` (radians for angles).
///
/// ```
/// use dynlab_activities::units::{Dimension, parse_quantity};
///
/// let omega0 = parse_quantity("3000rpm", Dimension::AngularSpeed).unwrap();
/// assert!((omega0 - 100.0 * std::f64::consts::PI).abs() < 1e-9);
/// let length = parse_quantity("15 ft", Dimension::Length).unwrap();
/// assert!((length - 4.572).abs() < 1e-12);
/// assert_eq!(parse_quantity("1/4", Dimension::Time), Ok(0.25));
///
/// let err = parse_quantity("3 ft", Dimension::AngularSpeed).unwrap_err();
/// assert_eq!(err.to_string(), "expects an angular speed; '3 ft' is a length");
/// ```
pub fn parse_quantity(text: &str, dim: Dimension) -> Result<f64, UnitError> {
    let text = text.trim();
    let (number, unit) = split_number(text, Some(dim))?;
    if unit.is_empty() {
        return Ok(number);
    }
    let factors = parse_unit(unit).map_err(|problem| match problem {
        UnitProblem::Malformed => UnitError::NotANumber {
            expected: Some(dim),
            text: text.to_string(),
        },
        UnitProblem::Unknown(unit) => UnitError::UnknownUnit {
            expected: dim,
            unit,
            text: text.to_string(),
        },
    })?;
    check_dimension(&factors, dim, text)?;
    let si = factors
        .iter()
        .fold(number, |acc, f| acc * f.si_value.powi(f.power));
    if si.is_finite() {
        Ok(si)
    } else {
        Err(UnitError::TooLarge {
            expected: dim,
            text: text.to_string(),
        })
    }
}

/// Reads a bare number: `2`, `-2.5e-1`, `1/3`, `1 / 3`. Refuses NaN, infinities,
/// anything overflowing to them (`1e999`, `1/0`) and anything after the number.
pub fn parse_number(text: &str) -> Result<f64, UnitError> {
    let (number, rest) = split_number(text, None)?;
    if rest.is_empty() {
        Ok(number)
    } else {
        Err(UnitError::TextAfterNumber {
            text: text.trim().to_string(),
        })
    }
}

/// Splits `text` into its leading finite number and the (trimmed) rest.
fn split_number(text: &str, expected: Option<Dimension>) -> Result<(f64, &str), UnitError> {
    let text = text.trim();
    if text.is_empty() {
        return Err(UnitError::Empty { expected });
    }
    let not_finite = || UnitError::NotFinite {
        expected,
        text: text.to_string(),
    };
    // Say "not finite" rather than "not a number" to someone who typed inf or NaN.
    let start = text.trim_start_matches(['+', '-']).get(..3).unwrap_or("");
    if start.eq_ignore_ascii_case("nan") || start.eq_ignore_ascii_case("inf") {
        return Err(not_finite());
    }
    let (mut number, mut rest) = lex_decimal(text).ok_or_else(|| UnitError::NotANumber {
        expected,
        text: text.to_string(),
    })?;
    // A fraction, "1/3" or "1 / 3". A '/' not followed by a number is left to
    // the unit, which will refuse it: "3 /s" is not read as "3 s⁻¹".
    let denominator = rest
        .trim_start()
        .strip_prefix('/')
        .and_then(|after_slash| lex_decimal(after_slash.trim_start()));
    if let Some((denominator, after)) = denominator {
        number /= denominator;
        rest = after;
    }
    if !number.is_finite() {
        return Err(not_finite());
    }
    Ok((number, rest.trim()))
}

/// Reads the longest decimal number at the start of `s`: optional sign,
/// digits with an optional point, optional exponent. The exponent is taken only
/// when digits follow the `e`, so `3eV` is 3 electronvolts, not a bad exponent.
fn lex_decimal(s: &str) -> Option<(f64, &str)> {
    let b = s.as_bytes();
    let digits_from = |mut i: usize| {
        while b.get(i).is_some_and(u8::is_ascii_digit) {
            i += 1;
        }
        i
    };
    let mut end = usize::from(matches!(b.first(), Some(b'+' | b'-')));
    let int_end = digits_from(end);
    let mut digits = int_end - end;
    end = int_end;
    if b.get(end) == Some(&b'.') {
        let frac_end = digits_from(end + 1);
        digits += frac_end - (end + 1);
        end = frac_end;
    }
    if digits == 0 {
        return None;
    }
    if matches!(b.get(end), Some(b'e' | b'E')) {
        let sign = usize::from(matches!(b.get(end + 1), Some(b'+' | b'-')));
        let exp_end = digits_from(end + 1 + sign);
        if exp_end > end + 1 + sign {
            end = exp_end;
        }
    }
    // Everything up to `end` is ASCII, so `end` is a char boundary.
    let number = s[..end].parse::<f64>().ok()?;
    Some((number, &s[end..]))
}

/// Reads a unit expression such as `N·s/m`, `kg*m^2`, `m/s²` or `N m`.
/// Everything after the `/` is the denominator, as physicists write `N·s/m`;
/// a second `/` (`m/s/s`) is refused as ambiguous rather than guessed.
fn parse_unit(unit: &str) -> Result<Vec<Factor>, UnitProblem> {
    let (numerator, denominator) = match unit.split_once('/') {
        Some((_, d)) if d.contains('/') => return Err(UnitProblem::Malformed),
        Some((n, d)) => (n, Some(d)),
        None => (unit, None),
    };
    let mut factors = parse_product(numerator, 1)?;
    if let Some(denominator) = denominator {
        factors.extend(parse_product(denominator, -1)?);
    }
    Ok(factors)
}

/// Reads factors multiplied by `*`, `·`, `⋅` or spaces, each raised to `sign`.
fn parse_product(product: &str, sign: i32) -> Result<Vec<Factor>, UnitProblem> {
    let is_times = |c: char| c.is_whitespace() || matches!(c, '*' | '·' | '⋅');
    let words: Vec<&str> = product.split(is_times).filter(|w| !w.is_empty()).collect();
    if words.is_empty() {
        return Err(UnitProblem::Malformed);
    }
    words
        .into_iter()
        .map(|word| {
            let (unit, power) = split_power(word)?;
            let looks_like_unit = !unit.is_empty()
                && !unit.starts_with(|c: char| c.is_ascii_digit() || ".,+-".contains(c))
                && !unit.contains(['^', '²', '³']);
            if !looks_like_unit {
                return Err(UnitProblem::Malformed);
            }
            let unit = ALIASES
                .iter()
                .find(|(alias, _)| *alias == unit)
                .map_or(unit, |(_, uom_name)| uom_name);
            let (kind, si_value) =
                look_up(unit).ok_or_else(|| UnitProblem::Unknown(word_base(word).to_string()))?;
            Ok(Factor {
                unit: unit.to_string(),
                kind,
                si_value,
                power: power * sign,
            })
        })
        .collect()
}

/// `m^2` → (`m`, 2), `s²` → (`s`, 2), `N` → (`N`, 1). Powers are kept small
/// (|n| ≤ 12): nothing physical needs more, and it keeps the sums tiny.
fn split_power(word: &str) -> Result<(&str, i32), UnitProblem> {
    if let Some(unit) = word.strip_suffix('²') {
        return Ok((unit, 2));
    }
    if let Some(unit) = word.strip_suffix('³') {
        return Ok((unit, 3));
    }
    match word.split_once('^') {
        None => Ok((word, 1)),
        Some((unit, power)) => match power.parse::<i32>() {
            Ok(power) if power.abs() <= 12 => Ok((unit, power)),
            _ => Err(UnitProblem::Malformed),
        },
    }
}

/// The unit as the student typed it, without its power, for "unknown unit 'kgg'".
fn word_base(word: &str) -> &str {
    split_power(word).map_or(word, |(unit, _)| unit)
}

/// The quantity and SI value of one unit spelled as uom spells it.
fn look_up(unit: &str) -> Option<(Kind, f64)> {
    if let Some(&(_, kind, si_value)) = EXACT.iter().find(|(name, ..)| *name == unit) {
        return Some((kind, si_value));
    }
    Kind::ALL
        .iter()
        .find_map(|&kind| kind.si_value_of_one(unit).map(|v| (kind, v)))
}

fn dims_of(factors: &[Factor]) -> Dims {
    factors.iter().fold([0; 4], |mut dims, f| {
        for (d, k) in dims.iter_mut().zip(f.kind.dims()) {
            *d += k * i64::from(f.power);
        }
        dims
    })
}

fn check_dimension(factors: &[Factor], expected: Dimension, text: &str) -> Result<(), UnitError> {
    let dims = dims_of(factors);
    // N·m is both a torque and an energy, but a torque typed in joules or
    // watt-hours is a mix-up worth pointing out.
    let energy_named = factors
        .iter()
        .any(|f| matches!(f.kind, Kind::Energy | Kind::Power));
    if dims == expected.dims() && !(expected == Dimension::Torque && energy_named) {
        return Ok(());
    }
    if expected == Dimension::AngularSpeed && dims == FREQUENCY {
        return Err(UnitError::AmbiguousFrequency {
            text: text.to_string(),
        });
    }
    Err(UnitError::WrongDimension {
        expected,
        text: text.to_string(),
        found: describe_dims(dims, energy_named),
        hint: misreading_hint(factors, dims, expected),
    })
}

/// What a value of these dimensions is, in words, if it has a common name.
fn describe_dims(dims: Dims, energy_named: bool) -> Option<&'static str> {
    if dims == Dimension::Torque.dims() {
        return Some(if energy_named {
            "an energy"
        } else {
            "a torque or an energy"
        });
    }
    if let Some(dim) = Dimension::ALL.iter().find(|d| d.dims() == dims) {
        return Some(dim.describe());
    }
    match dims {
        FREQUENCY => Some("a frequency"),
        [2, 0, 0, 0] => Some("an area"),
        [3, 0, 0, 0] => Some("a volume"),
        _ => None,
    }
}

/// A hint from [`MISREADINGS`] if reading that unit as what was probably meant
/// gives the expected dimension (`100 lb` for a force).
fn misreading_hint(factors: &[Factor], dims: Dims, expected: Dimension) -> Option<&'static str> {
    MISREADINGS.iter().find_map(|&(unit, meant, hint)| {
        let factor = factors.iter().find(|f| f.unit == unit)?;
        let power: i64 = factors
            .iter()
            .filter(|f| f.unit == unit)
            .map(|f| i64::from(f.power))
            .sum();
        let mut reread = dims;
        for ((d, m), k) in reread.iter_mut().zip(meant.dims()).zip(factor.kind.dims()) {
            *d += power * (m - k);
        }
        (power != 0 && reread == expected.dims()).then_some(hint)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use Dimension::*;
    use proptest::prelude::*;
    use std::f64::consts::PI;

    // Exact definitions, written out independently of the module's constants.
    const IN: f64 = 0.0254;
    const FOOT: f64 = 0.3048;
    const MILE: f64 = 1609.344;
    const POUND: f64 = 0.45359237;
    const POUND_FORCE: f64 = 4.4482216152605;
    const HORSEPOWER: f64 = 745.699_871_582_270_2; // 745.69987158227022
    const RPM: f64 = 2.0 * PI / 60.0;
    const DEG: f64 = PI / 180.0;
    const G0: f64 = 9.80665;

    fn assert_close(text: &str, dim: Dimension, want: f64) {
        let got = parse_quantity(text, dim)
            .unwrap_or_else(|e| panic!("{text:?} as {dim:?} was refused: {e}"));
        let tolerance = 1e-12 * want.abs().max(f64::MIN_POSITIVE);
        assert!(
            (got - want).abs() <= tolerance,
            "{text:?} as {dim:?}: got {got:e}, want {want:e}"
        );
    }

    #[test]
    fn units_every_spelling_matches_its_si_twin() {
        let cases: &[(&str, Dimension, f64)] = &[
            // Angular speed.
            ("3000rpm", AngularSpeed, 3000.0 * RPM),
            ("3000 rpm", AngularSpeed, 3000.0 * RPM),
            ("3000 RPM", AngularSpeed, 3000.0 * RPM),
            ("3000 r/min", AngularSpeed, 3000.0 * RPM),
            ("3000 rev/min", AngularSpeed, 3000.0 * RPM),
            ("1 rev/s", AngularSpeed, 2.0 * PI),
            ("1 rps", AngularSpeed, 2.0 * PI),
            ("2 rad/s", AngularSpeed, 2.0),
            ("30 deg/s", AngularSpeed, 30.0 * DEG),
            ("30 °/s", AngularSpeed, 30.0 * DEG),
            ("2", AngularSpeed, 2.0),
            // Length.
            ("15ft", Length, 15.0 * FOOT),
            ("15 ft", Length, 15.0 * FOOT),
            ("15 feet", Length, 15.0 * FOOT),
            ("12 in", Length, 12.0 * IN),
            ("12in", Length, 12.0 * IN),
            ("2 cm", Length, 0.02),
            ("5 mm", Length, 0.005),
            ("1.5 mi", Length, 1.5 * MILE),
            ("-2.5e-1 m", Length, -0.25),
            ("  0.5  ", Length, 0.5),
            // Mass.
            ("250 g", Mass, 0.25),
            ("1.2 kg", Mass, 1.2),
            ("2 lb", Mass, 2.0 * POUND),
            ("2 lbs", Mass, 2.0 * POUND),
            ("2 pounds", Mass, 2.0 * POUND),
            ("8 oz", Mass, 8.0 * POUND / 16.0),
            ("1 slug", Mass, POUND_FORCE / FOOT),
            // Time.
            ("1/3 s", Time, 1.0 / 3.0),
            ("1 / 3 s", Time, 1.0 / 3.0),
            ("1/3", Time, 1.0 / 3.0),
            ("1/3s", Time, 1.0 / 3.0),
            ("500 ms", Time, 0.5),
            ("2 min", Time, 120.0),
            ("1 h", Time, 3600.0),
            ("3 sec", Time, 3.0),
            // Angle.
            ("14deg", Angle, 14.0 * DEG),
            ("14°", Angle, 14.0 * DEG),
            ("14 °", Angle, 14.0 * DEG),
            ("14 degrees", Angle, 14.0 * DEG),
            ("0.5 rev", Angle, PI),
            ("1", Angle, 1.0),
            // Speed.
            ("3 m/s", Speed, 3.0),
            ("60 mph", Speed, 60.0 * MILE / 3600.0),
            ("100 km/h", Speed, 100_000.0 / 3600.0),
            ("10 ft/s", Speed, 10.0 * FOOT),
            // Acceleration.
            ("9.81 m/s^2", Acceleration, 9.81),
            ("9.81 m/s²", Acceleration, 9.81),
            ("9.81 m s^-2", Acceleration, 9.81),
            ("32.2 ft/s^2", Acceleration, 32.2 * FOOT),
            ("1 g0", Acceleration, G0),
            // Force.
            ("100 lbf", Force, 100.0 * POUND_FORCE),
            ("5 N", Force, 5.0),
            ("2 kN", Force, 2000.0),
            ("1 kg*m/s^2", Force, 1.0),
            // Stiffness and damping.
            ("10 N/m", Stiffness, 10.0),
            ("5 lbf/in", Stiffness, 5.0 * POUND_FORCE / IN),
            ("0.3 N*s/m", Damping, 0.3),
            ("0.3 N·s/m", Damping, 0.3),
            ("0.3 N⋅s/m", Damping, 0.3),
            ("0.3 N s/m", Damping, 0.3),
            ("2 lbf*s/ft", Damping, 2.0 * POUND_FORCE / FOOT),
            // Torque.
            ("5 N*m", Torque, 5.0),
            ("5 N m", Torque, 5.0),
            ("5 N·m", Torque, 5.0),
            ("5 Nm", Torque, 5.0),
            ("3 lbf*ft", Torque, 3.0 * POUND_FORCE * FOOT),
            ("3 ft*lbf", Torque, 3.0 * POUND_FORCE * FOOT),
            // Moment of inertia.
            ("0.001 kg*m^2", MomentOfInertia, 0.001),
            ("0.001 kg·m²", MomentOfInertia, 0.001),
            ("10 g*cm^2", MomentOfInertia, 10.0 * 1e-3 * 1e-4),
            ("2 lb*ft^2", MomentOfInertia, 2.0 * POUND * FOOT * FOOT),
            // Energy and power.
            ("1 kJ", Energy, 1000.0),
            ("5 J", Energy, 5.0),
            ("5 N*m", Energy, 5.0),
            ("2 ft*lbf", Energy, 2.0 * FOOT * POUND_FORCE),
            ("3 hp", Power, 3.0 * HORSEPOWER),
            ("746 W", Power, 746.0),
            ("2 kW", Power, 2000.0),
            // Dimensionless.
            ("0.25", Dimensionless, 0.25),
            ("5 %", Dimensionless, 0.05),
        ];
        for &(text, dim, want) in cases {
            assert_close(text, dim, want);
        }
    }

    #[test]
    fn units_si_unit_round_trips() {
        for dim in Dimension::ALL {
            assert_close(&format!("2 {}", dim.si_unit()), dim, 2.0);
        }
    }

    #[test]
    fn units_uom_rounds_the_units_we_define_exactly() {
        // Why EXACT exists: if uom ever stores these exactly, EXACT can go.
        use uom::si::{f64 as q, force::pound_force, mass::pound, power::horsepower};
        for (uom_value, exact) in [
            (q::Mass::new::<pound>(1.0).value, POUND),
            (q::Force::new::<pound_force>(1.0).value, POUND_FORCE),
            (q::Power::new::<horsepower>(1.0).value, HORSEPOWER),
        ] {
            let relative = (uom_value - exact).abs() / exact;
            assert!(1e-9 < relative && relative < 1e-6, "{uom_value} vs {exact}");
        }
    }

    fn message(text: &str, dim: Dimension) -> String {
        match parse_quantity(text, dim) {
            Ok(v) => panic!("{text:?} as {dim:?} was accepted as {v}"),
            Err(e) => e.to_string(),
        }
    }

    #[test]
    fn units_refusals_name_both_dimensions() {
        let cases = [
            (
                "3 ft",
                AngularSpeed,
                "expects an angular speed; '3 ft' is a length",
            ),
            (
                "3 m/s",
                AngularSpeed,
                "expects an angular speed; '3 m/s' is a speed",
            ),
            (
                "3000 rpm",
                Speed,
                "expects a speed; '3000 rpm' is an angular speed",
            ),
            (
                "2 rad",
                Dimensionless,
                "expects a dimensionless number; '2 rad' is an angle",
            ),
            (
                "5 %",
                Length,
                "expects a length; '5 %' is a dimensionless number",
            ),
            ("5 J", Torque, "expects a torque; '5 J' is an energy"),
            (
                "5 N*m",
                Force,
                "expects a force; '5 N*m' is a torque or an energy",
            ),
            ("50 Hz", Time, "expects a time; '50 Hz' is a frequency"),
            ("3 m^2", Length, "expects a length; '3 m^2' is an area"),
            (
                "3 kg*m",
                Length,
                "expects a length; '3 kg*m' is not a length",
            ),
            (
                "100 lb",
                Force,
                "expects a force; '100 lb' is a mass (for pound-force write 'lbf')",
            ),
            (
                "5 lb/in",
                Stiffness,
                "expects a stiffness; '5 lb/in' is not a stiffness (for pound-force write 'lbf')",
            ),
            (
                "2 g",
                Acceleration,
                "expects an acceleration; '2 g' is a mass (for standard gravity write 'g0')",
            ),
            (
                "50 Hz",
                AngularSpeed,
                "expects an angular speed; '50 Hz' is a frequency, which is ambiguous for a \
                 rotation (revolutions or radians per second?): write it in rpm, rev/s or rad/s",
            ),
        ];
        for (text, dim, want) in cases {
            assert_eq!(message(text, dim), want, "{text:?} as {dim:?}");
        }
    }

    #[test]
    fn units_garbage_is_refused_clearly() {
        let cases = [
            (
                "abc",
                Length,
                "expects a length; 'abc' is not a number with a unit",
            ),
            (
                "m",
                Length,
                "expects a length; 'm' is not a number with a unit",
            ),
            (
                "- 3 m",
                Length,
                "expects a length; '- 3 m' is not a number with a unit",
            ),
            (
                "3 m//s",
                Speed,
                "expects a speed; '3 m//s' is not a number with a unit",
            ),
            (
                "3 m/s/s",
                Acceleration,
                "expects an acceleration; '3 m/s/s' is not a number with a unit",
            ),
            (
                "3 m^",
                Length,
                "expects a length; '3 m^' is not a number with a unit",
            ),
            (
                "3 m^99",
                Length,
                "expects a length; '3 m^99' is not a number with a unit",
            ),
            (
                "3,5 m",
                Length,
                "expects a length; '3,5 m' is not a number with a unit",
            ),
            (
                "3 /s",
                AngularSpeed,
                "expects an angular speed; '3 /s' is not a number with a unit",
            ),
            (
                "3 kgg",
                Mass,
                "expects a mass; unknown unit 'kgg' in '3 kgg'",
            ),
            (
                "3 furlongs",
                Length,
                "expects a length; unknown unit 'furlongs' in '3 furlongs'",
            ),
            (
                "3 kgg^2",
                Mass,
                "expects a mass; unknown unit 'kgg' in '3 kgg^2'",
            ),
            (
                "1/0 m",
                Length,
                "expects a length; '1/0 m' is not a finite number",
            ),
            (
                "0/0",
                Length,
                "expects a length; '0/0' is not a finite number",
            ),
            (
                "nan",
                Length,
                "expects a length; 'nan' is not a finite number",
            ),
            (
                "NaN m",
                Length,
                "expects a length; 'NaN m' is not a finite number",
            ),
            ("inf", Mass, "expects a mass; 'inf' is not a finite number"),
            (
                "-infinity rpm",
                AngularSpeed,
                "expects an angular speed; '-infinity rpm' is not a finite number",
            ),
            (
                "1e999 m",
                Length,
                "expects a length; '1e999 m' is not a finite number",
            ),
            (
                "1e308 mi",
                Length,
                "expects a length; '1e308 mi' is too large to convert to SI units",
            ),
            ("", Length, "expects a length, but the value is empty"),
            ("   ", Torque, "expects a torque, but the value is empty"),
        ];
        for (text, dim, want) in cases {
            assert_eq!(message(text, dim), want, "{text:?} as {dim:?}");
        }
    }

    #[test]
    fn units_parse_number_reads_plain_numbers_only() {
        assert_eq!(parse_number("1/3"), Ok(1.0 / 3.0));
        assert_eq!(parse_number(" 1e-3 "), Ok(1e-3));
        assert_eq!(parse_number("-2.5E2"), Ok(-250.0));
        assert_eq!(parse_number("+.5"), Ok(0.5));
        assert_eq!(parse_number("7."), Ok(7.0));
        let refused = |text: &str| parse_number(text).unwrap_err().to_string();
        assert_eq!(
            refused("nan"),
            "expects a number; 'nan' is not a finite number"
        );
        assert_eq!(
            refused("-inf"),
            "expects a number; '-inf' is not a finite number"
        );
        assert_eq!(
            refused("1e400"),
            "expects a number; '1e400' is not a finite number"
        );
        assert_eq!(
            refused("1/0"),
            "expects a number; '1/0' is not a finite number"
        );
        assert_eq!(refused("abc"), "expects a number; 'abc' is not a number");
        assert_eq!(refused(""), "expects a number, but the value is empty");
        assert_eq!(
            refused("3 m"),
            "expects a plain number; '3 m' has text after the number"
        );
    }

    proptest! {
        #[test]
        fn units_never_panic_on_any_text(text in any::<String>(), d in 0..Dimension::ALL.len()) {
            if let Ok(v) = parse_quantity(&text, Dimension::ALL[d]) {
                prop_assert!(v.is_finite());
            }
            if let Ok(v) = parse_number(&text) {
                prop_assert!(v.is_finite());
            }
        }

        #[test]
        fn units_never_panic_on_near_misses(
            text in "[-+ ]{0,2}[0-9.eE/ ]{0,8}[a-zA-Z°²³µ^*·⋅/ %0-9+-]{0,12}",
            d in 0..Dimension::ALL.len(),
        ) {
            if let Ok(v) = parse_quantity(&text, Dimension::ALL[d]) {
                prop_assert!(v.is_finite());
            }
        }

        #[test]
        fn units_metres_round_trip(x in any::<f64>().prop_filter("finite", |x| x.is_finite())) {
            prop_assert_eq!(parse_quantity(&format!("{x} m"), Length), Ok(x));
            prop_assert_eq!(parse_quantity(&format!("{x:e}m"), Length), Ok(x));
            prop_assert_eq!(parse_number(&format!("{x}")), Ok(x));
        }
    }
}
