//! A team's variant: the drawn parameters for one seed, a pure function of (worksheet,
//! seed).

use crate::quantity::round_sig;
use crate::rng;
use crate::sheet::{DrawRule, Worksheet, assign};
use dynlab_activities::Params;
use dynlab_activities::param::{Value, fmt_num};
use serde::Serialize;

/// One drawn parameter's value.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Given {
    /// The parameter (`k`, `e_2`).
    pub param: String,
    /// Its value in SI units.
    pub si: f64,
    /// Its value in the shown unit.
    pub shown: f64,
    /// The shown unit.
    pub unit: String,
    /// As printed on the sheet (`11.5 N/m`).
    pub text: String,
}

/// The numbers one team gets.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Variant {
    /// The team's seed.
    pub seed: u64,
    /// The drawn parameters, in the worksheet's order.
    pub given: Vec<Given>,
}

impl Worksheet {
    /// The variant of team `seed`. It depends on the seed, the worksheet's id and each
    /// drawn parameter's name and rule, and on nothing else (not the order of the draws,
    /// not the questions, not the version of any dependency).
    ///
    /// ```
    /// let sheet = dynlab_worksheet::Worksheet::load(r#"
    /// [worksheet]
    /// id = "demo"
    /// activity = "pendulum-g"
    /// [variant.theta0]
    /// range = [5, 20]
    /// step = 1
    /// unit = "deg"
    /// "#).unwrap();
    /// let v = sheet.variant(17);
    /// assert_eq!(v, sheet.variant(17));
    /// assert!((5.0..=20.0).contains(&v.given[0].shown));
    /// assert_eq!(v.given[0].shown.fract(), 0.0);
    /// ```
    pub fn variant(&self, seed: u64) -> Variant {
        let given = self
            .draws
            .iter()
            .map(|d| {
                let w = rng::word(seed, &self.id, &d.param);
                let shown = match &d.rule {
                    DrawRule::Step { lo, hi, step } => {
                        // The count of grid points, with a hair of slack so that a range
                        // whose width is a whole number of steps keeps its top end.
                        let n = ((hi - lo) / step * (1.0 + 1e-12)).floor() as u64 + 1;
                        let k = rng::index(w, n);
                        // 12 figures: 0.2 + 7 × 0.01 is 0.27, not 0.27000000000000002.
                        round_sig(lo + k as f64 * step, 12).min(*hi)
                    }
                    DrawRule::Sig { lo, hi, sig } => {
                        let v = lo + rng::unit_interval(w) * (hi - lo);
                        round_sig(v, *sig).clamp(*lo, *hi)
                    }
                    DrawRule::Values(vs) => vs[rng::index(w, vs.len() as u64) as usize],
                };
                let si = d.unit.to_si(shown);
                Given {
                    param: d.param.clone(),
                    si,
                    shown,
                    unit: d.unit.text.clone(),
                    text: d.unit.with(&fmt_num(shown)),
                }
            })
            .collect();
        Variant { seed, given }
    }

    /// The parameters of a run of this variant: the activity's defaults, then the
    /// worksheet's `[set]`, then the drawn values, then a question's own `set`.
    pub fn params(
        &self,
        variant: &Variant,
        question_set: &[(String, String)],
    ) -> Result<Params<'_>, String> {
        let mut p = self.activity.defaults();
        for (name, text) in &self.set {
            assign(&mut p, name, text).map_err(|m| format!("set.{name}: {m}"))?;
        }
        for g in &variant.given {
            assign(&mut p, &g.param, &format!("{:?}", g.si))
                .map_err(|m| format!("variant.{}: {m}", g.param))?;
        }
        // A question's `set` may use the variant's values: `e = "{e_1}, {e_2}"`.
        let base = p.clone();
        for (name, text) in question_set {
            let text = exact_values(&base, text);
            assign(&mut p, name, &text).map_err(|m| format!("set.{name}: {m}"))?;
        }
        self.activity.check(&p).map_err(|e| e.to_string())?;
        Ok(p)
    }

    /// `text` with every `{name}` replaced by that parameter's value for this variant
    /// (`{L}` → `5.5 m`): the drawn text for a drawn parameter, else the SI value.
    pub fn fill(&self, variant: &Variant, text: &str) -> String {
        let params = self.params(variant, &[]).ok();
        let mut out = String::new();
        let mut rest = text;
        while let Some(open) = rest.find('{') {
            out.push_str(&rest[..open]);
            let after = &rest[open + 1..];
            let Some(close) = after.find('}') else {
                out.push_str(&rest[open..]);
                return out;
            };
            let name = after[..close].trim();
            out.push_str(&value_text(variant, params.as_ref(), name));
            rest = &after[close + 1..];
        }
        out.push_str(rest);
        out
    }
}

/// `text` with every `{name}` replaced by that parameter's SI value, every digit kept.
pub(crate) fn exact_values(p: &Params, text: &str) -> String {
    let mut out = String::new();
    let mut rest = text;
    while let Some(open) = rest.find('{') {
        out.push_str(&rest[..open]);
        let after = &rest[open + 1..];
        let Some(close) = after.find('}') else {
            out.push_str(&rest[open..]);
            return out;
        };
        let name = after[..close].trim();
        let v = match p
            .specs()
            .iter()
            .find(|s| s.name == name)
            .map(|_| p.get(name))
        {
            Some(Value::Number(v)) => Some(*v),
            _ => name.rsplit_once('_').and_then(|(base, i)| {
                let i = i.parse::<usize>().ok()?.checked_sub(1)?;
                p.specs().iter().find(|s| s.name == base)?;
                match p.get(base) {
                    Value::List(xs) => xs.get(i).copied(),
                    _ => None,
                }
            }),
        };
        match v {
            Some(v) => out.push_str(&format!("{v:?}")),
            None => out.push_str(&format!("{{{name}}}")),
        }
        rest = &after[close + 1..];
    }
    out.push_str(rest);
    out
}

fn value_text(variant: &Variant, params: Option<&Params>, name: &str) -> String {
    if let Some(g) = variant.given.iter().find(|g| g.param == name) {
        return g.text.clone();
    }
    let Some(p) = params else {
        return format!("{{{name}}}");
    };
    let with_unit = |v: f64, unit: &str| {
        if unit.is_empty() {
            fmt_num(v)
        } else {
            format!("{} {unit}", fmt_num(v))
        }
    };
    if let Some(spec) = p.specs().iter().find(|s| s.name == name) {
        return match p.get(name) {
            Value::Number(v) => with_unit(*v, &spec.unit()),
            other => other.to_string(),
        };
    }
    // An element of a list parameter, `e_2`.
    if let Some((base, i)) = name.rsplit_once('_')
        && let Ok(i) = i.parse::<usize>()
        && let Some(spec) = p.specs().iter().find(|s| s.name == base)
        && let Value::List(xs) = p.get(base)
        && let Some(v) = i.checked_sub(1).and_then(|i| xs.get(i))
    {
        return with_unit(*v, &spec.unit());
    }
    format!("{{{name}}}")
}
