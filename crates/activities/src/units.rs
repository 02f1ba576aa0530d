//! Values typed with units, e.g. `--set omega0=3000rpm`, converted to SI.
//!
//! # Design
//!
//! The conversion factors come from [`uom`]; this module is only a thin
//! normaliser in front of it. uom's `FromStr` for a quantity reads exactly
//! `"<number> <unit>"`: one space, one unit spelled as uom spells it (`"rad/s"`,
//! `"°"`, `"kg · m²"`), and the unit must already be of that quantity. Students
//! type `3000rpm`, `14deg`, `0.3 N*s/m`, `0.4 kg/m` or `5 lbf/in`, so a value goes
//! through three steps:
//!
//! 1. **Number.** The leading number is read by hand, because uom's number
//!    parsing is `f64::from_str`, which accepts `inf` and `NaN` and knows no
//!    fractions (`1/3 s`). No unit at all means SI units of the expected
//!    dimension (radians for angles).
//! 2. **Unit expression.** The rest is split into factors (`*`, `·`, `⋅` or a
//!    space multiply; everything after a single `/` divides; `^n`, `²`, `³`
//!    raise). Each factor goes through [`ALIASES`] to uom's own spelling and is
//!    looked up by asking uom to parse `"1 <unit>"` as each quantity it could
//!    be. Composing factors ourselves is what lets `N·s/m`, `kg/m` or
//!    `N·m·s/rad` work although uom has no quantity or unit of those names.
//! 3. **Dimension.** A [`Dimension`] is any product of powers of the metre, the
//!    kilogram, the second and the radian, so every unit expression has one.
//!    The exponents of the factors must add up to the expected dimension;
//!    otherwise the refusal names what the value is instead ("expects an
//!    angular speed; '3 ft' is a length"). [`parse_any`] reads a value of
//!    whatever dimension its unit has (a model file's `c = "0.4 kg/m"`).
//!
//! The radian is kept as a dimension of its own (SI calls it dimensionless) so
//! that an angle is not accepted as a ratio and `Hz` is not silently taken as
//! `rad/s`. Torque and energy share their dimension (N·m = J), so they are one
//! [`Dimension`]. The one place uom's numbers are not used is `EXACT`: uom 0.38
//! stores a few US customary units rounded to 7 digits.

use std::borrow::Cow;
use std::fmt;

/// A physical dimension: the exponents of the metre, kilogram, second and radian.
///
/// The dimensions the activities use have names (`Dimension::SPEED`); any other
/// product of powers is a dimension too.
///
/// ```
/// use dynlab_activities::units::Dimension;
///
/// let drag = Dimension::FORCE / Dimension::SPEED.powi(2); // c in c·v²
/// assert_eq!(drag, Dimension::new(-1, 1, 0, 0));
/// assert_eq!(drag.si_unit(), "kg/m");
/// assert_eq!(Dimension::STIFFNESS.si_unit(), "N/m");
/// assert_eq!(Dimension::new(2, 1, -1, -1).si_unit(), "N·m·s/rad");
/// ```
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
pub struct Dimension([i8; 4]);

/// The named dimensions: value, SI unit, and the words that fit "expects ...".
const NAMED: &[(Dimension, &str, &str)] = &[
    (Dimension::DIMENSIONLESS, "", "a dimensionless number"),
    (Dimension::LENGTH, "m", "a length"),
    (Dimension::MASS, "kg", "a mass"),
    (Dimension::TIME, "s", "a time"),
    (Dimension::ANGLE, "rad", "an angle"),
    (Dimension::ANGULAR_SPEED, "rad/s", "an angular speed"),
    (Dimension::SPEED, "m/s", "a speed"),
    (Dimension::ACCELERATION, "m/s²", "an acceleration"),
    (Dimension::FORCE, "N", "a force"),
    (Dimension::STIFFNESS, "N/m", "a stiffness"),
    (Dimension::DAMPING, "N·s/m", "a damping coefficient"),
    (Dimension::ENERGY, "J", "a torque or an energy"),
    (Dimension::MOMENT_OF_INERTIA, "kg·m²", "a moment of inertia"),
    (Dimension::POWER, "W", "a power"),
    (
        Dimension::ANGULAR_ACCELERATION,
        "rad/s²",
        "an angular acceleration",
    ),
    (Dimension::FREQUENCY, "1/s", "a frequency"),
    (Dimension::AREA, "m²", "an area"),
    (Dimension::VOLUME, "m³", "a volume"),
];

impl Dimension {
    pub const DIMENSIONLESS: Self = Self::new(0, 0, 0, 0);
    pub const LENGTH: Self = Self::new(1, 0, 0, 0);
    pub const MASS: Self = Self::new(0, 1, 0, 0);
    pub const TIME: Self = Self::new(0, 0, 1, 0);
    pub const ANGLE: Self = Self::new(0, 0, 0, 1);
    pub const ANGULAR_SPEED: Self = Self::new(0, 0, -1, 1);
    pub const ANGULAR_ACCELERATION: Self = Self::new(0, 0, -2, 1);
    pub const SPEED: Self = Self::new(1, 0, -1, 0);
    pub const ACCELERATION: Self = Self::new(1, 0, -2, 0);
    pub const FORCE: Self = Self::new(1, 1, -2, 0);
    /// N/m
    pub const STIFFNESS: Self = Self::new(0, 1, -2, 0);
    /// N·s/m
    pub const DAMPING: Self = Self::new(0, 1, -1, 0);
    /// N·m, the same dimension as [`Dimension::ENERGY`].
    pub const TORQUE: Self = Self::new(2, 1, -2, 0);
    /// kg·m²
    pub const MOMENT_OF_INERTIA: Self = Self::new(2, 1, 0, 0);
    pub const ENERGY: Self = Self::new(2, 1, -2, 0);
    pub const POWER: Self = Self::new(2, 1, -3, 0);
    /// Cycles (or anything counted) per second: not an angular speed.
    pub const FREQUENCY: Self = Self::new(0, 0, -1, 0);
    pub const AREA: Self = Self::new(2, 0, 0, 0);
    pub const VOLUME: Self = Self::new(3, 0, 0, 0);

    /// The named dimensions, each once (torque is energy's dimension).
    pub const ALL: [Dimension; 18] = {
        let mut all = [Dimension::DIMENSIONLESS; 18];
        let mut i = 0;
        while i < NAMED.len() {
            all[i] = NAMED[i].0;
            i += 1;
        }
        all
    };

    /// The dimension m^`m` · kg^`kg` · s^`s` · rad^`rad`.
    pub const fn new(m: i8, kg: i8, s: i8, rad: i8) -> Self {
        Self([m, kg, s, rad])
    }

    /// The exponents of m, kg, s and rad.
    pub fn exponents(self) -> [i8; 4] {
        self.0
    }

    /// The dimension of a power.
    #[must_use]
    pub fn powi(self, n: i32) -> Self {
        let n = n.clamp(-127, 127) as i8;
        Self(self.0.map(|e| e.saturating_mul(n)))
    }

    /// The square root, where every exponent is even (`m²/s²` → `m/s`).
    pub fn sqrt(self) -> Option<Self> {
        self.0
            .iter()
            .all(|e| e % 2 == 0)
            .then(|| Self(self.0.map(|e| e / 2)))
    }

    /// The dimension of a unit expression (`"kg/m"`, `"N·s/m"`, `""` for plain
    /// numbers), if it can be read.
    pub fn of_unit(unit: &str) -> Option<Self> {
        if unit.trim().is_empty() {
            return Some(Self::DIMENSIONLESS);
        }
        parse_any(&format!("1 {unit}")).ok().map(|(_, d)| d)
    }

    /// True for plain numbers (and not for angles).
    pub fn is_dimensionless(self) -> bool {
        self == Self::DIMENSIONLESS
    }

    fn named(self) -> Option<&'static (Dimension, &'static str, &'static str)> {
        NAMED.iter().find(|(d, ..)| *d == self)
    }

    /// The SI unit values of this dimension are stored in (`""` when
    /// dimensionless): the usual name where there is one (`N/m`), otherwise
    /// the shortest product of N, m, kg, s and rad (`kg/m`, `N·m·s/rad`).
    /// Everything after the `/` divides, as [`parse_quantity`] reads it.
    pub fn si_unit(self) -> Cow<'static, str> {
        match self.named() {
            Some((_, unit, _)) => Cow::Borrowed(unit),
            None => Cow::Owned(self.composed_unit()),
        }
    }

    /// The dimension in words, with its article, to fit "expects ...".
    pub fn describe(self) -> Cow<'static, str> {
        match self.named() {
            Some((_, _, words)) => Cow::Borrowed(words),
            None => Cow::Owned(format!("a quantity in {}", self.composed_unit())),
        }
    }

    /// `kg/m`, or `N·m·s/rad` when writing newtons makes it shorter.
    fn composed_unit(self) -> String {
        let [m, kg, s, rad] = self.0.map(i32::from);
        let base = [("N", 0), ("kg", kg), ("m", m), ("s", s), ("rad", rad)];
        let with_newtons = [
            ("N", kg),
            ("kg", 0),
            ("m", m - kg),
            ("s", s + 2 * kg),
            ("rad", rad),
        ];
        let size = |u: &[(&str, i32)]| u.iter().map(|(_, e)| e.abs()).sum::<i32>();
        let units = if kg > 0 && size(&with_newtons) < size(&base) {
            with_newtons
        } else {
            base
        };
        let power = |unit: &str, e: i32| match e {
            1 => unit.to_string(),
            2 => format!("{unit}²"),
            3 => format!("{unit}³"),
            _ => format!("{unit}^{e}"),
        };
        let part = |sign: i32| {
            units
                .iter()
                .filter(|(_, e)| e * sign > 0)
                .map(|&(u, e)| power(u, e * sign))
                .collect::<Vec<_>>()
                .join("·")
        };
        match (part(1), part(-1)) {
            (n, d) if d.is_empty() => n,
            (n, d) if n.is_empty() => format!("1/{d}"),
            (n, d) => format!("{n}/{d}"),
        }
    }
}

/// The dimension of a product. Exponents saturate far beyond anything physical
/// (±127) rather than wrap.
impl std::ops::Mul for Dimension {
    type Output = Self;
    fn mul(self, other: Self) -> Self {
        Self(std::array::from_fn(|i| {
            self.0[i].saturating_add(other.0[i])
        }))
    }
}

/// The dimension of a quotient.
impl std::ops::Div for Dimension {
    type Output = Self;
    fn div(self, other: Self) -> Self {
        Self(std::array::from_fn(|i| {
            self.0[i].saturating_sub(other.0[i])
        }))
    }
}

impl fmt::Debug for Dimension {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.si_unit() {
            unit if unit.is_empty() => f.write_str("Dimension(1)"),
            unit => write!(f, "Dimension({unit})"),
        }
    }
}

impl fmt::Display for Dimension {
    /// The SI unit (`kg/m`), `1` when dimensionless.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.si_unit() {
            unit if unit.is_empty() => f.write_str("1"),
            unit => f.write_str(&unit),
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
    #[error("expects {}; '{text}' is too large to convert to SI units", what(.expected))]
    TooLarge {
        expected: Option<Dimension>,
        text: String,
    },
    #[error("expects a plain number; '{text}' has text after the number")]
    TextAfterNumber { text: String },
    #[error("expects {}; unknown unit '{unit}' in '{text}'", what(.expected))]
    UnknownUnit {
        expected: Option<Dimension>,
        unit: String,
        text: String,
    },
    /// `found` is what the value is ("a length"); `hint` says how to write
    /// what the student probably meant.
    #[error(
        "expects {}; '{text}' is {found}{}",
        .expected.describe(),
        hint_phrase(.hint)
    )]
    WrongDimension {
        expected: Dimension,
        text: String,
        found: Cow<'static, str>,
        hint: Option<&'static str>,
    },
    /// Hz counts cycles; an angular speed could mean cycles or radians per second.
    #[error(
        "expects an angular speed; '{text}' is a frequency, which is ambiguous for a \
         rotation (revolutions or radians per second?): write it in rpm, rev/s or rad/s"
    )]
    AmbiguousFrequency { text: String },
}

fn what(expected: &Option<Dimension>) -> Cow<'static, str> {
    expected.map_or(Cow::Borrowed("a number"), Dimension::describe)
}

fn number_kind(expected: &Option<Dimension>) -> &'static str {
    if expected.is_some() {
        "a number with a unit"
    } else {
        "a number"
    }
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

    fn dimension(self) -> Dimension {
        match self {
            Kind::Length => Dimension::LENGTH,
            Kind::Mass => Dimension::MASS,
            Kind::Time => Dimension::TIME,
            Kind::Angle => Dimension::ANGLE,
            Kind::Velocity => Dimension::SPEED,
            Kind::AngularVelocity => Dimension::ANGULAR_SPEED,
            Kind::Acceleration => Dimension::ACCELERATION,
            Kind::Force => Dimension::FORCE,
            Kind::Torque => Dimension::TORQUE,
            Kind::MomentOfInertia => Dimension::MOMENT_OF_INERTIA,
            Kind::Energy => Dimension::ENERGY,
            Kind::Power => Dimension::POWER,
            Kind::Frequency => Dimension::FREQUENCY,
            Kind::Ratio => Dimension::DIMENSIONLESS,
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
/// let omega0 = parse_quantity("3000rpm", Dimension::ANGULAR_SPEED).unwrap();
/// assert!((omega0 - 100.0 * std::f64::consts::PI).abs() < 1e-9);
/// let length = parse_quantity("15 ft", Dimension::LENGTH).unwrap();
/// assert!((length - 4.572).abs() < 1e-12);
/// assert_eq!(parse_quantity("1/4", Dimension::TIME), Ok(0.25));
///
/// let err = parse_quantity("3 ft", Dimension::ANGULAR_SPEED).unwrap_err();
/// assert_eq!(err.to_string(), "expects an angular speed; '3 ft' is a length");
/// ```
pub fn parse_quantity(text: &str, dim: Dimension) -> Result<f64, UnitError> {
    let text = text.trim();
    let (number, unit) = split_number(text, Some(dim))?;
    if unit.is_empty() {
        return Ok(number);
    }
    let factors = read_unit(unit, text, Some(dim))?;
    check_dimension(&factors, dim, text)?;
    in_si(number, &factors, text, Some(dim))
}

/// Converts `text`, a number optionally followed by a unit of any dimension,
/// to its SI value and the dimension its unit has. A bare number is
/// dimensionless.
///
/// ```
/// use dynlab_activities::units::{Dimension, parse_any};
///
/// let (c, dim) = parse_any("0.4 kg/m").unwrap();
/// assert_eq!((c, dim), (0.4, Dimension::new(-1, 1, 0, 0)));
/// let (k, dim) = parse_any("5 lbf/in").unwrap();
/// assert!((k - 875.634).abs() < 1e-3 && dim == Dimension::STIFFNESS);
/// assert_eq!(parse_any("2.5"), Ok((2.5, Dimension::DIMENSIONLESS)));
/// ```
pub fn parse_any(text: &str) -> Result<(f64, Dimension), UnitError> {
    let text = text.trim();
    let (number, unit) = split_number(text, None)?;
    if unit.is_empty() {
        return Ok((number, Dimension::DIMENSIONLESS));
    }
    let factors = read_unit(unit, text, None)?;
    Ok((in_si(number, &factors, text, None)?, dimension_of(&factors)))
}

/// The factors of the unit part of `text`, or why they cannot be read.
fn read_unit(
    unit: &str,
    text: &str,
    expected: Option<Dimension>,
) -> Result<Vec<Factor>, UnitError> {
    parse_unit(unit).map_err(|problem| match problem {
        UnitProblem::Malformed => UnitError::NotANumber {
            expected,
            text: text.to_string(),
        },
        UnitProblem::Unknown(unit) => UnitError::UnknownUnit {
            expected,
            unit,
            text: text.to_string(),
        },
    })
}

/// `number` of the unit `factors`, in SI; refused if that overflows.
fn in_si(
    number: f64,
    factors: &[Factor],
    text: &str,
    expected: Option<Dimension>,
) -> Result<f64, UnitError> {
    let si = factors
        .iter()
        .fold(number, |acc, f| acc * f.si_value.powi(f.power));
    if si.is_finite() {
        Ok(si)
    } else {
        Err(UnitError::TooLarge {
            expected,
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
    // "1/s": a numerator of just 1 has no factors.
    let mut factors = match (numerator.trim(), denominator) {
        ("1", Some(_)) => Vec::new(),
        _ => parse_product(numerator, 1)?,
    };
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

fn dimension_of(factors: &[Factor]) -> Dimension {
    factors.iter().fold(Dimension::DIMENSIONLESS, |d, f| {
        d * f.kind.dimension().powi(f.power)
    })
}

fn check_dimension(factors: &[Factor], expected: Dimension, text: &str) -> Result<(), UnitError> {
    let found = dimension_of(factors);
    if found == expected {
        return Ok(());
    }
    if expected == Dimension::ANGULAR_SPEED && found == Dimension::FREQUENCY {
        return Err(UnitError::AmbiguousFrequency {
            text: text.to_string(),
        });
    }
    // Torque and energy are one dimension; a value typed in joules or watt-hours
    // is an energy, one typed as N·m could be either.
    let energy_named = factors
        .iter()
        .any(|f| matches!(f.kind, Kind::Energy | Kind::Power));
    let words = if found == Dimension::ENERGY && energy_named {
        Cow::Borrowed("an energy")
    } else {
        found.describe()
    };
    Err(UnitError::WrongDimension {
        expected,
        text: text.to_string(),
        found: words,
        hint: misreading_hint(factors, found, expected),
    })
}

/// A hint from [`MISREADINGS`] if reading that unit as what was probably meant
/// gives the expected dimension (`100 lb` for a force).
fn misreading_hint(
    factors: &[Factor],
    found: Dimension,
    expected: Dimension,
) -> Option<&'static str> {
    MISREADINGS.iter().find_map(|&(unit, meant, hint)| {
        let factor = factors.iter().find(|f| f.unit == unit)?;
        let power: i32 = factors
            .iter()
            .filter(|f| f.unit == unit)
            .map(|f| f.power)
            .sum();
        let reread = found * meant.dimension().powi(power) / factor.kind.dimension().powi(power);
        (power != 0 && reread == expected).then_some(hint)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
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
            ("3000rpm", Dimension::ANGULAR_SPEED, 3000.0 * RPM),
            ("3000 rpm", Dimension::ANGULAR_SPEED, 3000.0 * RPM),
            ("3000 RPM", Dimension::ANGULAR_SPEED, 3000.0 * RPM),
            ("3000 r/min", Dimension::ANGULAR_SPEED, 3000.0 * RPM),
            ("3000 rev/min", Dimension::ANGULAR_SPEED, 3000.0 * RPM),
            ("1 rev/s", Dimension::ANGULAR_SPEED, 2.0 * PI),
            ("1 rps", Dimension::ANGULAR_SPEED, 2.0 * PI),
            ("2 rad/s", Dimension::ANGULAR_SPEED, 2.0),
            ("30 deg/s", Dimension::ANGULAR_SPEED, 30.0 * DEG),
            ("30 °/s", Dimension::ANGULAR_SPEED, 30.0 * DEG),
            ("2", Dimension::ANGULAR_SPEED, 2.0),
            // Length.
            ("15ft", Dimension::LENGTH, 15.0 * FOOT),
            ("15 ft", Dimension::LENGTH, 15.0 * FOOT),
            ("15 feet", Dimension::LENGTH, 15.0 * FOOT),
            ("12 in", Dimension::LENGTH, 12.0 * IN),
            ("12in", Dimension::LENGTH, 12.0 * IN),
            ("2 cm", Dimension::LENGTH, 0.02),
            ("5 mm", Dimension::LENGTH, 0.005),
            ("1.5 mi", Dimension::LENGTH, 1.5 * MILE),
            ("-2.5e-1 m", Dimension::LENGTH, -0.25),
            ("  0.5  ", Dimension::LENGTH, 0.5),
            // Mass.
            ("250 g", Dimension::MASS, 0.25),
            ("1.2 kg", Dimension::MASS, 1.2),
            ("2 lb", Dimension::MASS, 2.0 * POUND),
            ("2 lbs", Dimension::MASS, 2.0 * POUND),
            ("2 pounds", Dimension::MASS, 2.0 * POUND),
            ("8 oz", Dimension::MASS, 8.0 * POUND / 16.0),
            ("1 slug", Dimension::MASS, POUND_FORCE / FOOT),
            // Time.
            ("1/3 s", Dimension::TIME, 1.0 / 3.0),
            ("1 / 3 s", Dimension::TIME, 1.0 / 3.0),
            ("1/3", Dimension::TIME, 1.0 / 3.0),
            ("1/3s", Dimension::TIME, 1.0 / 3.0),
            ("500 ms", Dimension::TIME, 0.5),
            ("2 min", Dimension::TIME, 120.0),
            ("1 h", Dimension::TIME, 3600.0),
            ("3 sec", Dimension::TIME, 3.0),
            // Angle.
            ("14deg", Dimension::ANGLE, 14.0 * DEG),
            ("14°", Dimension::ANGLE, 14.0 * DEG),
            ("14 °", Dimension::ANGLE, 14.0 * DEG),
            ("14 degrees", Dimension::ANGLE, 14.0 * DEG),
            ("0.5 rev", Dimension::ANGLE, PI),
            ("1", Dimension::ANGLE, 1.0),
            // Speed.
            ("3 m/s", Dimension::SPEED, 3.0),
            ("60 mph", Dimension::SPEED, 60.0 * MILE / 3600.0),
            ("100 km/h", Dimension::SPEED, 100_000.0 / 3600.0),
            ("10 ft/s", Dimension::SPEED, 10.0 * FOOT),
            // Acceleration.
            ("9.81 m/s^2", Dimension::ACCELERATION, 9.81),
            ("9.81 m/s²", Dimension::ACCELERATION, 9.81),
            ("9.81 m s^-2", Dimension::ACCELERATION, 9.81),
            ("32.2 ft/s^2", Dimension::ACCELERATION, 32.2 * FOOT),
            ("1 g0", Dimension::ACCELERATION, G0),
            // Force.
            ("100 lbf", Dimension::FORCE, 100.0 * POUND_FORCE),
            ("5 N", Dimension::FORCE, 5.0),
            ("2 kN", Dimension::FORCE, 2000.0),
            ("1 kg*m/s^2", Dimension::FORCE, 1.0),
            // Stiffness and damping.
            ("10 N/m", Dimension::STIFFNESS, 10.0),
            ("5 lbf/in", Dimension::STIFFNESS, 5.0 * POUND_FORCE / IN),
            ("0.3 N*s/m", Dimension::DAMPING, 0.3),
            ("0.3 N·s/m", Dimension::DAMPING, 0.3),
            ("0.3 N⋅s/m", Dimension::DAMPING, 0.3),
            ("0.3 N s/m", Dimension::DAMPING, 0.3),
            ("2 lbf*s/ft", Dimension::DAMPING, 2.0 * POUND_FORCE / FOOT),
            // Torque.
            ("5 N*m", Dimension::TORQUE, 5.0),
            ("5 N m", Dimension::TORQUE, 5.0),
            ("5 N·m", Dimension::TORQUE, 5.0),
            ("5 Nm", Dimension::TORQUE, 5.0),
            ("3 lbf*ft", Dimension::TORQUE, 3.0 * POUND_FORCE * FOOT),
            ("3 ft*lbf", Dimension::TORQUE, 3.0 * POUND_FORCE * FOOT),
            // Moment of inertia.
            ("0.001 kg*m^2", Dimension::MOMENT_OF_INERTIA, 0.001),
            ("0.001 kg·m²", Dimension::MOMENT_OF_INERTIA, 0.001),
            (
                "10 g*cm^2",
                Dimension::MOMENT_OF_INERTIA,
                10.0 * 1e-3 * 1e-4,
            ),
            (
                "2 lb*ft^2",
                Dimension::MOMENT_OF_INERTIA,
                2.0 * POUND * FOOT * FOOT,
            ),
            // Energy and power.
            ("1 kJ", Dimension::ENERGY, 1000.0),
            ("5 J", Dimension::ENERGY, 5.0),
            ("5 N*m", Dimension::ENERGY, 5.0),
            ("2 ft*lbf", Dimension::ENERGY, 2.0 * FOOT * POUND_FORCE),
            ("3 hp", Dimension::POWER, 3.0 * HORSEPOWER),
            ("746 W", Dimension::POWER, 746.0),
            ("2 kW", Dimension::POWER, 2000.0),
            // Dimensionless.
            ("0.25", Dimension::DIMENSIONLESS, 0.25),
            ("5 %", Dimension::DIMENSIONLESS, 0.05),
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
                Dimension::ANGULAR_SPEED,
                "expects an angular speed; '3 ft' is a length",
            ),
            (
                "3 m/s",
                Dimension::ANGULAR_SPEED,
                "expects an angular speed; '3 m/s' is a speed",
            ),
            (
                "3000 rpm",
                Dimension::SPEED,
                "expects a speed; '3000 rpm' is an angular speed",
            ),
            (
                "2 rad",
                Dimension::DIMENSIONLESS,
                "expects a dimensionless number; '2 rad' is an angle",
            ),
            (
                "5 %",
                Dimension::LENGTH,
                "expects a length; '5 %' is a dimensionless number",
            ),
            (
                "5 N*m",
                Dimension::FORCE,
                "expects a force; '5 N*m' is a torque or an energy",
            ),
            (
                "50 Hz",
                Dimension::TIME,
                "expects a time; '50 Hz' is a frequency",
            ),
            (
                "3 m^2",
                Dimension::LENGTH,
                "expects a length; '3 m^2' is an area",
            ),
            (
                "3 kg*m",
                Dimension::LENGTH,
                "expects a length; '3 kg*m' is a quantity in kg·m",
            ),
            (
                "100 lb",
                Dimension::FORCE,
                "expects a force; '100 lb' is a mass (for pound-force write 'lbf')",
            ),
            (
                "5 lb/in",
                Dimension::STIFFNESS,
                "expects a stiffness; '5 lb/in' is a quantity in kg/m (for pound-force write 'lbf')",
            ),
            (
                "2 g",
                Dimension::ACCELERATION,
                "expects an acceleration; '2 g' is a mass (for standard gravity write 'g0')",
            ),
            (
                "50 Hz",
                Dimension::ANGULAR_SPEED,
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
                Dimension::LENGTH,
                "expects a length; 'abc' is not a number with a unit",
            ),
            (
                "m",
                Dimension::LENGTH,
                "expects a length; 'm' is not a number with a unit",
            ),
            (
                "- 3 m",
                Dimension::LENGTH,
                "expects a length; '- 3 m' is not a number with a unit",
            ),
            (
                "3 m//s",
                Dimension::SPEED,
                "expects a speed; '3 m//s' is not a number with a unit",
            ),
            (
                "3 m/s/s",
                Dimension::ACCELERATION,
                "expects an acceleration; '3 m/s/s' is not a number with a unit",
            ),
            (
                "3 m^",
                Dimension::LENGTH,
                "expects a length; '3 m^' is not a number with a unit",
            ),
            (
                "3 m^99",
                Dimension::LENGTH,
                "expects a length; '3 m^99' is not a number with a unit",
            ),
            (
                "3,5 m",
                Dimension::LENGTH,
                "expects a length; '3,5 m' is not a number with a unit",
            ),
            (
                "3 /s",
                Dimension::ANGULAR_SPEED,
                "expects an angular speed; '3 /s' is not a number with a unit",
            ),
            (
                "3 kgg",
                Dimension::MASS,
                "expects a mass; unknown unit 'kgg' in '3 kgg'",
            ),
            (
                "3 furlongs",
                Dimension::LENGTH,
                "expects a length; unknown unit 'furlongs' in '3 furlongs'",
            ),
            (
                "3 kgg^2",
                Dimension::MASS,
                "expects a mass; unknown unit 'kgg' in '3 kgg^2'",
            ),
            (
                "1/0 m",
                Dimension::LENGTH,
                "expects a length; '1/0 m' is not a finite number",
            ),
            (
                "0/0",
                Dimension::LENGTH,
                "expects a length; '0/0' is not a finite number",
            ),
            (
                "nan",
                Dimension::LENGTH,
                "expects a length; 'nan' is not a finite number",
            ),
            (
                "NaN m",
                Dimension::LENGTH,
                "expects a length; 'NaN m' is not a finite number",
            ),
            (
                "inf",
                Dimension::MASS,
                "expects a mass; 'inf' is not a finite number",
            ),
            (
                "-infinity rpm",
                Dimension::ANGULAR_SPEED,
                "expects an angular speed; '-infinity rpm' is not a finite number",
            ),
            (
                "1e999 m",
                Dimension::LENGTH,
                "expects a length; '1e999 m' is not a finite number",
            ),
            (
                "1e308 mi",
                Dimension::LENGTH,
                "expects a length; '1e308 mi' is too large to convert to SI units",
            ),
            (
                "",
                Dimension::LENGTH,
                "expects a length, but the value is empty",
            ),
            (
                "   ",
                Dimension::TORQUE,
                "expects a torque or an energy, but the value is empty",
            ),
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

    #[test]
    fn units_any_product_of_powers_is_a_dimension() {
        // Quadratic drag's c (F = c·v²), a rotational damper, an impulse.
        let cases: &[(&str, [i8; 4], f64, &str)] = &[
            ("0.4 kg/m", [-1, 1, 0, 0], 0.4, "kg/m"),
            ("0.05 N*m*s/rad", [2, 1, -1, -1], 0.05, "N·m·s/rad"),
            ("3 N*s", [1, 1, -1, 0], 3.0, "N·s"),
            (
                "2 lbf*s^2/ft^2",
                [-1, 1, 0, 0],
                2.0 * POUND_FORCE / FOOT / FOOT,
                "kg/m",
            ),
            ("4 1/s", [0, 0, -1, 0], 4.0, "1/s"),
            ("4 Hz", [0, 0, -1, 0], 4.0, "1/s"),
            ("1 rad/s^2", [0, 0, -2, 1], 1.0, "rad/s²"),
            ("2 m^2/s", [2, 0, -1, 0], 2.0, "m²/s"),
            ("5 kg/m^3", [-3, 1, 0, 0], 5.0, "kg/m³"),
            ("1 1/m^4", [-4, 0, 0, 0], 1.0, "1/m^4"),
        ];
        for &(text, exponents, want, unit) in cases {
            let [m, kg, s, rad] = exponents;
            let dim = Dimension::new(m, kg, s, rad);
            let (value, found) = parse_any(text).unwrap();
            assert_eq!(found, dim, "{text}");
            assert!((value - want).abs() <= 1e-12 * want, "{text}: {value}");
            assert_close(text, dim, want);
            assert_eq!(dim.si_unit(), unit, "{text}");
            assert_eq!(Dimension::of_unit(unit), Some(dim), "{unit}");
        }
        assert_eq!(
            message("0.4 kg/m", Dimension::DAMPING),
            "expects a damping coefficient; '0.4 kg/m' is a quantity in kg/m"
        );
        assert_eq!(
            message("0.4 N*s/m", Dimension::new(-1, 1, 0, 0)),
            "expects a quantity in kg/m; '0.4 N*s/m' is a damping coefficient"
        );
        assert_eq!(
            parse_any("3 kgg").unwrap_err().to_string(),
            "expects a number; unknown unit 'kgg' in '3 kgg'"
        );
    }

    #[test]
    fn units_dimension_arithmetic_matches_the_units() {
        let d = Dimension::FORCE / Dimension::SPEED.powi(2);
        assert_eq!(d, Dimension::of_unit("kg/m").unwrap());
        assert_eq!(Dimension::SPEED * Dimension::TIME, Dimension::LENGTH);
        assert_eq!(Dimension::AREA.sqrt(), Some(Dimension::LENGTH));
        assert_eq!(Dimension::LENGTH.sqrt(), None);
        assert_eq!(Dimension::ENERGY, Dimension::TORQUE);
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
        fn units_every_dimension_round_trips_through_its_si_unit(
            e in proptest::array::uniform4(-4i8..=4),
            x in -1e6f64..1e6,
        ) {
            let dim = Dimension::new(e[0], e[1], e[2], e[3]);
            let text = format!("{x} {}", dim.si_unit());
            let got = parse_quantity(&text, dim);
            prop_assert!(got.is_ok(), "{text}: {got:?}");
            let got = got.unwrap_or(f64::NAN);
            prop_assert!((got - x).abs() <= 1e-12 * x.abs(), "{text}: {got}");
            prop_assert_eq!(parse_any(&text).map(|(_, d)| d), Ok(dim));
        }

        #[test]
        fn units_metres_round_trip(x in any::<f64>().prop_filter("finite", |x| x.is_finite())) {
            prop_assert_eq!(parse_quantity(&format!("{x} m"), Dimension::LENGTH), Ok(x));
            prop_assert_eq!(parse_quantity(&format!("{x:e}m"), Dimension::LENGTH), Ok(x));
            prop_assert_eq!(parse_number(&format!("{x}")), Ok(x));
        }
    }
}
