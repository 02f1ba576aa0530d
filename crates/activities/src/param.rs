//! Parameters: the table every activity declares, and the values a user sets.
//!
//! One [`ParamSpec`] per parameter (name, symbol, dimension, default, allowed range, one
//! line of meaning) drives `dynlab show`, the `--set` flags and the web form alike. Values
//! arrive as text with optional units (`3000rpm`, `12 in`) or as SI numbers, are converted
//! by [`crate::units`], and are checked against the range before any physics runs.

use crate::units::{Dimension, parse_number, parse_quantity};
use std::borrow::Cow;
use std::fmt;

/// What kind of value a parameter takes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Kind {
    /// A physical quantity of this dimension (SI inside).
    Quantity(Dimension),
    /// A whole number (a count).
    Integer,
    /// A comma-separated list of quantities of this dimension (`0.6,0.06,0.02`).
    List(Dimension),
    /// One of a set of words.
    Choice(&'static [&'static str]),
}

/// A parameter's default.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Default {
    /// A number, in SI units.
    Number(f64),
    /// A list of numbers, in SI units.
    List(&'static [f64]),
    /// A word, for [`Kind::Choice`].
    Choice(&'static str),
    /// Optional: absent unless the user sets it.
    Unset,
    /// Computed from other parameters when not set; the text says how.
    Derived(&'static str),
}

/// One end of an allowed range.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Bound {
    /// No limit.
    None,
    /// The value may equal it.
    Inclusive(f64),
    /// The value must differ from it.
    Exclusive(f64),
}

/// A row of an activity's parameter table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParamSpec<'a> {
    /// The name users type (`--set NAME=...`, JSON keys, URL query).
    pub name: &'a str,
    /// The paper's symbol.
    pub symbol: &'a str,
    /// The kind of value.
    pub kind: Kind,
    /// The default.
    pub default: Default,
    /// Smallest allowed value (each element, for lists).
    pub min: Bound,
    /// Largest allowed value.
    pub max: Bound,
    /// One line of meaning.
    pub meaning: &'a str,
}

impl ParamSpec<'_> {
    /// The SI unit values are given in ("" for pure numbers).
    pub fn unit(&self) -> Cow<'static, str> {
        match self.kind {
            Kind::Quantity(d) | Kind::List(d) => d.si_unit(),
            Kind::Integer | Kind::Choice(_) => Cow::Borrowed(""),
        }
    }

    /// The allowed range in words, with units: "> 0 kg", "0 … 3.1416 rad", "any".
    pub fn range_text(&self) -> String {
        let u = self.unit();
        let with_unit = |v: f64| {
            if u.is_empty() {
                fmt_num(v)
            } else {
                format!("{} {u}", fmt_num(v))
            }
        };
        if let Kind::Choice(words) = self.kind {
            return words.join(" | ");
        }
        match (self.min, self.max) {
            (Bound::None, Bound::None) => "any".into(),
            (Bound::Exclusive(a), Bound::None) => format!("> {}", with_unit(a)),
            (Bound::Inclusive(a), Bound::None) => format!("≥ {}", with_unit(a)),
            (Bound::None, Bound::Exclusive(b)) => format!("< {}", with_unit(b)),
            (Bound::None, Bound::Inclusive(b)) => format!("≤ {}", with_unit(b)),
            (lo, hi) => {
                let side = |b: Bound, lower: bool| match (b, lower) {
                    (Bound::Inclusive(v), true) => format!("≥ {}", fmt_num(v)),
                    (Bound::Exclusive(v), true) => format!("> {}", fmt_num(v)),
                    (Bound::Inclusive(v), false) => format!("≤ {}", with_unit(v)),
                    (Bound::Exclusive(v), false) => format!("< {}", with_unit(v)),
                    (Bound::None, _) => String::new(),
                };
                format!("{} and {}", side(lo, true), side(hi, false))
            }
        }
    }

    /// The default in words, with units.
    pub fn default_text(&self) -> String {
        let u = self.unit();
        let join = |v: f64| {
            if u.is_empty() {
                fmt_num(v)
            } else {
                format!("{} {u}", fmt_num(v))
            }
        };
        match self.default {
            Default::Number(v) => join(v),
            Default::List(vs) => {
                let items: Vec<String> = vs.iter().map(|v| fmt_num(*v)).collect();
                if u.is_empty() {
                    items.join(", ")
                } else {
                    format!("{} {u}", items.join(", "))
                }
            }
            Default::Choice(w) => w.to_string(),
            Default::Unset => "(none)".into(),
            Default::Derived(how) => how.to_string(),
        }
    }

    fn check_range(&self, v: f64) -> Result<(), String> {
        let ok_lo = match self.min {
            Bound::None => true,
            Bound::Inclusive(a) => v >= a,
            Bound::Exclusive(a) => v > a,
        };
        let ok_hi = match self.max {
            Bound::None => true,
            Bound::Inclusive(b) => v <= b,
            Bound::Exclusive(b) => v < b,
        };
        if ok_lo && ok_hi {
            Ok(())
        } else {
            let u = self.unit();
            let got = if u.is_empty() {
                fmt_num(v)
            } else {
                format!("{} {u}", fmt_num(v))
            };
            Err(format!("must be {}, got {got}", self.range_text()))
        }
    }
}

/// A number with up to 6 significant digits, trailing zeros dropped (`0.25`, `9.81`,
/// `3.14159`, `1e-7`): for tables and messages, not for results that need all digits.
pub fn fmt_num(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let a = v.abs();
    if (1e-4..1e6).contains(&a) {
        let decimals = (5 - a.log10().floor() as i32).max(0) as usize;
        let s = format!("{v:.decimals$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        let s = format!("{v:.5e}");
        let (m, e) = s.split_once('e').unwrap_or((&s, "0"));
        let m = if m.contains('.') {
            m.trim_end_matches('0').trim_end_matches('.')
        } else {
            m
        };
        format!("{m}e{e}")
    }
}

/// A parameter value.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// A number in SI units.
    Number(f64),
    /// A list in SI units.
    List(Vec<f64>),
    /// A word.
    Choice(String),
    /// Not set (optional parameters).
    Unset,
}

/// A refused parameter value: which parameter, and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{field}: {message}")]
pub struct ParamError {
    /// The parameter (or option) at fault.
    pub field: String,
    /// What is wrong, in a sentence.
    pub message: String,
}

impl ParamError {
    /// A new error.
    pub fn new(field: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            field: field.into(),
            message: message.into(),
        }
    }
}

/// The values of an activity's parameters, all in SI units, defaults filled in.
#[derive(Debug, Clone, PartialEq)]
pub struct Params<'a> {
    specs: &'a [ParamSpec<'a>],
    values: Vec<Value>,
    set_by_user: Vec<bool>,
}

impl<'a> Params<'a> {
    /// The defaults of a parameter table.
    pub fn defaults(specs: &'a [ParamSpec<'a>]) -> Self {
        let values = specs
            .iter()
            .map(|s| match s.default {
                Default::Number(v) => Value::Number(v),
                Default::List(vs) => Value::List(vs.to_vec()),
                Default::Choice(w) => Value::Choice(w.to_string()),
                Default::Unset | Default::Derived(_) => Value::Unset,
            })
            .collect();
        Self {
            specs,
            values,
            set_by_user: vec![false; specs.len()],
        }
    }

    /// The parameter table.
    pub fn specs(&self) -> &'a [ParamSpec<'a>] {
        self.specs
    }

    fn index(&self, name: &str) -> Result<usize, ParamError> {
        self.specs
            .iter()
            .position(|s| s.name == name)
            .ok_or_else(|| {
                let names: Vec<&str> = self.specs.iter().map(|s| s.name).collect();
                let hint = closest(name, &names)
                    .map(|c| format!("did you mean '{c}'? "))
                    .unwrap_or_default();
                ParamError::new(
                    name,
                    format!(
                        "unknown parameter; {hint}the parameters are {}",
                        names.join(", ")
                    ),
                )
            })
    }

    /// Sets a parameter from text as a user types it: `"3000 rpm"`, `"0.6,0.06,0.02"`,
    /// `"piecewise"`. Units are converted to SI; the range is checked.
    pub fn set_text(&mut self, name: &str, text: &str) -> Result<(), ParamError> {
        let i = self.index(name)?;
        let spec = self.specs[i];
        let err = |m: String| ParamError::new(name, m);
        let value = match spec.kind {
            Kind::Quantity(d) => {
                Value::Number(parse_quantity(text, d).map_err(|e| err(e.to_string()))?)
            }
            Kind::Integer => {
                let v = parse_number(text).map_err(|e| err(e.to_string()))?;
                if v.fract() != 0.0 {
                    return Err(err(format!(
                        "must be a whole number, got '{}'",
                        text.trim()
                    )));
                }
                Value::Number(v)
            }
            Kind::List(d) => {
                let items = text
                    .split(',')
                    .enumerate()
                    .map(|(k, t)| {
                        parse_quantity(t, d).map_err(|e| err(format!("item {}: {e}", k + 1)))
                    })
                    .collect::<Result<Vec<f64>, _>>()?;
                Value::List(items)
            }
            Kind::Choice(words) => {
                let w = text.trim().to_ascii_lowercase();
                if !words.contains(&w.as_str()) {
                    return Err(err(format!(
                        "must be one of {}, got '{}'",
                        words.join(", "),
                        text.trim()
                    )));
                }
                Value::Choice(w)
            }
        };
        self.store(i, value)
    }

    /// Sets a numeric parameter from an SI number (JSON), checking the range.
    pub fn set_number(&mut self, name: &str, v: f64) -> Result<(), ParamError> {
        let i = self.index(name)?;
        if !v.is_finite() {
            return Err(ParamError::new(
                name,
                format!("must be a finite number, got {v}"),
            ));
        }
        let value = match self.specs[i].kind {
            Kind::Quantity(_) => Value::Number(v),
            Kind::Integer if v.fract() == 0.0 => Value::Number(v),
            Kind::Integer => {
                return Err(ParamError::new(
                    name,
                    format!("must be a whole number, got {v}"),
                ));
            }
            Kind::List(_) => Value::List(vec![v]),
            Kind::Choice(words) => {
                return Err(ParamError::new(
                    name,
                    format!("must be one of {}", words.join(", ")),
                ));
            }
        };
        self.store(i, value)
    }

    fn store(&mut self, i: usize, value: Value) -> Result<(), ParamError> {
        let spec = self.specs[i];
        let check = |v: f64| {
            spec.check_range(v)
                .map_err(|m| ParamError::new(spec.name, m))
        };
        match &value {
            Value::Number(v) => check(*v)?,
            Value::List(vs) => {
                for (k, v) in vs.iter().enumerate() {
                    spec.check_range(*v)
                        .map_err(|m| ParamError::new(spec.name, format!("item {}: {m}", k + 1)))?;
                }
            }
            _ => {}
        }
        self.values[i] = value;
        self.set_by_user[i] = true;
        Ok(())
    }

    /// A numeric parameter's SI value. Names come from the activity's own table, so a
    /// wrong name is a bug in dynlab, caught by each activity's tests.
    pub fn num(&self, name: &str) -> f64 {
        match self.get(name) {
            Value::Number(v) => *v,
            other => panic!("parameter {name} is not a number: {other:?}"),
        }
    }

    /// An optional numeric parameter.
    pub fn opt(&self, name: &str) -> Option<f64> {
        match self.get(name) {
            Value::Number(v) => Some(*v),
            _ => None,
        }
    }

    /// A list parameter.
    pub fn list(&self, name: &str) -> &[f64] {
        match self.get(name) {
            Value::List(v) => v,
            other => panic!("parameter {name} is not a list: {other:?}"),
        }
    }

    /// A choice parameter.
    pub fn choice(&self, name: &str) -> &str {
        match self.get(name) {
            Value::Choice(w) => w,
            other => panic!("parameter {name} is not a choice: {other:?}"),
        }
    }

    /// Any parameter's value.
    pub fn get(&self, name: &str) -> &Value {
        let i = self.specs.iter().position(|s| s.name == name);
        &self.values[i.unwrap_or_else(|| panic!("no parameter {name}"))]
    }

    /// Fills a derived parameter that the user did not set.
    pub fn derive(&mut self, name: &str, v: f64) {
        if let Ok(i) = self.index(name)
            && !self.set_by_user[i]
        {
            self.values[i] = Value::Number(v);
        }
    }

    /// True when the user set this parameter.
    pub fn is_set(&self, name: &str) -> bool {
        self.index(name).is_ok_and(|i| self.set_by_user[i])
    }

    /// `(name, value)` for every parameter, in table order.
    pub fn iter(&self) -> impl Iterator<Item = (&'a ParamSpec<'a>, &Value)> + '_ {
        self.specs.iter().zip(&self.values)
    }
}

/// The candidate closest to `name` by edit distance, if it is close enough to be a typo.
pub fn closest<'a>(name: &str, candidates: &[&'a str]) -> Option<&'a str> {
    fn dist(a: &str, b: &str) -> usize {
        let (a, b): (Vec<char>, Vec<char>) = (a.chars().collect(), b.chars().collect());
        let mut prev: Vec<usize> = (0..=b.len()).collect();
        for (i, ca) in a.iter().enumerate() {
            let mut cur = vec![i + 1];
            for (j, cb) in b.iter().enumerate() {
                let sub = prev[j] + usize::from(!ca.eq_ignore_ascii_case(cb));
                cur.push(sub.min(prev[j + 1] + 1).min(cur[j] + 1));
            }
            prev = cur;
        }
        prev[b.len()]
    }
    candidates
        .iter()
        .map(|c| (dist(name, c), *c))
        .filter(|(d, c)| *d <= 2.max(c.len() / 3))
        .min_by_key(|(d, _)| *d)
        .map(|(_, c)| c)
}

impl fmt::Display for Value {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Value::Number(v) => write!(f, "{}", fmt_num(*v)),
            Value::List(vs) => {
                let items: Vec<String> = vs.iter().map(|v| fmt_num(*v)).collect();
                write!(f, "{}", items.join(", "))
            }
            Value::Choice(w) => write!(f, "{w}"),
            Value::Unset => write!(f, "(none)"),
        }
    }
}
