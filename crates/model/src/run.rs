//! A model run as an activity: compiled for the run's parameters, integrated by the core,
//! summarised into results, plots and a scene exactly as the built-in activities are.
//!
//! A `ModelActivity` owns its tables (parameters, results, plots, trails, columns): they
//! borrow the model's own names and live and die with it. A server builds one per request
//! and drops it with the request, so nothing a client sends outlives its request.

use crate::compile::{CompileError, Leaf, Program, Scope};
use crate::expr::Expr;
use crate::limits::{MAX_DERIVATION_WORK, Stop, Work, grouped};
use crate::model::{Model, ShapeKind, Summary, Sym};
use dynlab_activities::activity::{Column, Numerics, Outcome, ResultSpec, maximum};
use dynlab_activities::param::{Bound, Default as ParamDefault, Kind, ParamSpec};
use dynlab_activities::view::{PlotSpec, Row, Shape, Source, Style, TrailSpec};
use dynlab_activities::{Activity, ActivityError, ParamError, Params, ResultValue, Table};
use dynlab_core::budget::Exhausted;
use dynlab_core::{Direction, Event, SecondOrder, SolveError, System, solve};
use std::cell::RefCell;
use std::collections::HashMap;

/// A model's right-hand side compiled for one set of parameter values: a
/// [`dynlab_core::System`].
pub struct CompiledSystem {
    program: Program,
    regs: RefCell<Vec<f64>>,
    n: usize,
    second_order: bool,
    /// Watch for non-finite derivatives (off for speed; a failed run is replayed with it
    /// on to find where).
    watch: bool,
    /// The last state at which the right-hand side was not finite: what the diagnosis
    /// replays when the core reports a non-finite solution.
    fault: RefCell<Option<(f64, Vec<f64>)>>,
}

impl CompiledSystem {
    /// Number of bytecode instructions of the right-hand side.
    pub fn n_ops(&self) -> usize {
        self.program.n_ops()
    }
}

impl System for CompiledSystem {
    fn dim(&self) -> usize {
        self.n
    }

    #[inline]
    fn rhs(&self, t: f64, y: &[f64], dy: &mut [f64]) {
        self.program.eval(t, y, &mut self.regs.borrow_mut(), dy);
        if self.watch && dy.iter().any(|v| !v.is_finite()) {
            *self.fault.borrow_mut() = Some((t, y.to_vec()));
        }
    }

    fn second_order(&self) -> Option<SecondOrder> {
        self.second_order.then_some(SecondOrder {
            velocity_dependent: true,
        })
    }
}

impl Model {
    /// What each name means for a run with parameter values `values` (one per
    /// [`Model::params`], SI).
    fn leaf<'a>(&'a self, values: &'a [f64]) -> impl Fn(&str) -> Option<Leaf> + 'a {
        move |name| match self.sym(name)? {
            Sym::T => Some(Leaf::Input(0)),
            Sym::State(i) => Some(Leaf::Input(1 + i)),
            Sym::Param(i) => Some(Leaf::Const(values[i])),
            Sym::Accel(i) => Some(Leaf::Accel(i)),
            Sym::Multiplier(k) => Some(Leaf::Accel(self.n_accelerations().unwrap_or(0) + k)),
            Sym::Output(_) => None,
        }
    }

    /// Compiles expressions of this model for parameter values `values` (folded in as
    /// constants). Fails only when the request's budget runs out.
    pub fn program(&self, exprs: &[Expr], values: &[f64]) -> Result<Program, Exhausted> {
        self.compile(exprs, self.states.len(), &self.leaf(values))
    }

    /// Compiles expressions of this model with the parameters as inputs after the
    /// state: evaluated at `(t, [y, p])`, one program for any parameter values (what
    /// the check needs at each of its random points).
    pub(crate) fn program_of_parameters(&self, exprs: &[Expr]) -> Result<Program, Exhausted> {
        let n = self.states.len();
        let leaf = |name: &str| match self.sym(name)? {
            Sym::T => Some(Leaf::Input(0)),
            Sym::State(i) => Some(Leaf::Input(1 + i)),
            Sym::Param(i) => Some(Leaf::Input(1 + n + i)),
            Sym::Accel(i) => Some(Leaf::Accel(i)),
            Sym::Multiplier(k) => Some(Leaf::Accel(self.n_accelerations().unwrap_or(0) + k)),
            Sym::Output(_) => None,
        };
        self.compile(exprs, n + self.params.len(), &leaf)
    }

    /// Outputs are compiled once each and shared, not substituted (a chain of outputs
    /// each using the previous twice would double at every link); so are the right sides
    /// of the equations, by their left sides (`x'`, `R''`), for the rates of results.
    fn compile(
        &self,
        exprs: &[Expr],
        n_inputs: usize,
        leaf: &dyn Fn(&str) -> Option<Leaf>,
    ) -> Result<Program, Exhausted> {
        let refs: Vec<&Expr> = exprs.iter().collect();
        // Names are looked up once each: a derived mass matrix names its states
        // thousands of times.
        let cache: RefCell<HashMap<String, Option<Leaf>>> = RefCell::new(HashMap::new());
        let cached = |name: &str| {
            if let Some(v) = cache.borrow().get(name) {
                return *v;
            }
            let v = leaf(name);
            cache.borrow_mut().insert(name.to_string(), v);
            v
        };
        let shared = |name: &str| match self.sym(name) {
            Some(Sym::Output(i)) => Some(&self.outputs[i].expr.expr),
            None => self
                .equations
                .iter()
                .find(|e| e.lhs == name)
                .map(|e| &e.rhs.expr),
            _ => None,
        };
        let scope = Scope {
            leaf: &cached,
            shared: &shared,
            accelerations: self.accelerations(),
        };
        match Program::compile_in(&refs, n_inputs, &scope) {
            Ok(p) => Ok(p),
            Err(CompileError::Exhausted(e)) => Err(e),
            // Every name was resolved when the file was loaded.
            Err(e) => panic!("model {}: {e} after checking", self.id),
        }
    }

    /// The right-hand side compiled for parameter values `values` (one per
    /// [`Model::params`], SI).
    /// Fails only when the request's budget runs out while compiling.
    pub fn system(&self, values: &[f64]) -> Result<CompiledSystem, Exhausted> {
        let rhs: Vec<Expr> = self.equations.iter().map(|e| e.rhs.expr.clone()).collect();
        let program = self.program(&rhs, values)?;
        Ok(CompiledSystem {
            regs: RefCell::new(program.registers()),
            program,
            n: self.states.len(),
            second_order: self.second_order,
            watch: false,
            fault: RefCell::new(None),
        })
    }

    /// [`Model::system`] that also records the last state where the right-hand side
    /// was not finite (slower: for replaying a failed run).
    fn watched_system(&self, values: &[f64]) -> Result<CompiledSystem, Exhausted> {
        Ok(CompiledSystem {
            watch: true,
            ..self.system(values)?
        })
    }

    /// Whether the start state for parameter values `values` satisfies a constrained
    /// model's constraints, g = 0 and ġ = 0 (to 10⁻⁹ of the size of their terms), and
    /// the system for q̈ and λ is solvable there. Ok for a model without constraints.
    pub(crate) fn constraints_hold(&self, values: &[f64]) -> Result<(), ConstraintFault> {
        use crate::expr::{Func, add, call, mul};
        let Some(lag) = self.lagrange.as_ref().filter(|l| !l.constraints.is_empty()) else {
            return Ok(());
        };
        let Ok(y) = self.initial_state(values) else {
            // The run says why.
            return Ok(());
        };
        let t = self.start_time(values);
        let abs = |e: Expr| call(Func::Abs, vec![e]);
        let n = lag.n();
        let mut exprs = Vec::new();
        for c in &lag.constraints {
            let scale = magnitude(&c.value);
            let mut rate_scale = magnitude(&c.partial_t);
            for (d, v) in c.gradient.iter().zip(&self.states[n..2 * n]) {
                let v = Expr::parse(&v.name).unwrap_or_else(|_| Expr::num(f64::NAN));
                rate_scale = add(rate_scale, mul(magnitude(d), abs(v)));
            }
            exprs.extend([c.value.clone(), scale, c.rate.clone(), rate_scale]);
        }
        let exhausted = |e: Exhausted| ConstraintFault {
            constraint: None,
            message: crate::limits::exhausted_message(&e, "checking the start state"),
        };
        let program = self.program(&exprs, values).map_err(exhausted)?;
        let mut out = vec![0.0; exprs.len()];
        program.eval(t, &y, &mut program.registers(), &mut out);
        let state = || {
            self.states
                .iter()
                .zip(&y)
                .map(|(s, v)| format!("{} = {v}", s.name))
                .collect::<Vec<_>>()
                .join(", ")
        };
        for (k, (c, v)) in lag.constraints.iter().zip(out.chunks(4)).enumerate() {
            let holds = |value: f64, scale: f64| value.abs() <= 1e-9 * scale;
            if !holds(v[0], v[1]) {
                return Err(ConstraintFault {
                    constraint: Some(k),
                    message: format!(
                        "the start state does not satisfy the constraint: {} = {} there, not 0 ({}); write the start values so that it holds, as expressions of the parameters if need be (y = \"-sqrt(l^2 - x0^2)\")",
                        c.g.text.trim(),
                        v[0],
                        state()
                    ),
                });
            }
            if !holds(v[2], v[3]) {
                return Err(ConstraintFault {
                    constraint: Some(k),
                    message: format!(
                        "the start velocities do not keep to the constraint: its rate dg/dt = {} there, not 0 ({}); start from velocities along the constraint (at rest, for a constraint that does not depend on t)",
                        v[2],
                        state()
                    ),
                });
            }
        }
        // The system for q̈ and λ at the start.
        let first = self.states[0].name.clone();
        let acc = Expr {
            kind: crate::expr::ExprKind::Var(crate::model::acceleration_name(&first)),
            span: crate::expr::Span::default(),
        };
        let program = self.program(&[acc], values).map_err(exhausted)?;
        let mut out = [0.0];
        program.eval(t, &y, &mut program.registers(), &mut out);
        if !out[0].is_finite()
            && let Some(f) = program.diagnose(t, &y)
            && f.what.contains("singular")
        {
            return Err(ConstraintFault {
                constraint: None,
                message: format!(
                    "at the start state ({}) the constraints and the mass matrix make a singular system, so the accelerations and the constraint forces are not determined: are two constraints the same, or does a constraint's gradient vanish there (x^2 + y^2 - l^2 at x = y = 0)?",
                    state()
                ),
            });
        }
        Ok(())
    }

    /// The start time of a run with parameter values `values` (0 unless the model sets
    /// `t0`).
    pub fn start_time(&self, values: &[f64]) -> f64 {
        self.start_index().map_or(0.0, |i| values[i])
    }

    /// The index of the parameter t0 among [`Model::params`], when the model sets a
    /// start time (`[model] t0`).
    pub fn start_index(&self) -> Option<usize> {
        if !self.has_start_time {
            return None;
        }
        self.params.iter().position(|p| p.name == "t0")
    }

    /// The default parameter values.
    pub fn default_values(&self) -> Vec<f64> {
        self.params.iter().map(|p| p.value).collect()
    }

    /// The initial state for parameter values `values`.
    pub fn initial_state(&self, values: &[f64]) -> Result<Vec<f64>, ParamError> {
        self.states
            .iter()
            .map(|s| {
                let lookup = |n: &str| match self.sym(n) {
                    Some(Sym::Param(i)) => Some(values[i]),
                    _ => None,
                };
                match crate::compile::eval_once(&s.initial.expr, &lookup) {
                    Some(v) if v.is_finite() => Ok(v),
                    _ => Err(ParamError::new(
                        format!("state.{}", s.name),
                        format!(
                            "the initial value {} is not a finite number for these parameters",
                            s.initial.text
                        ),
                    )),
                }
            })
            .collect()
    }

    /// dq/dt along the motion: ∂q/∂t + Σ ∂q/∂y_i f_i(t, y), the event function whose
    /// falling zeros are the maxima of q. Each f_i is its equation's left side (`x'`), a
    /// name the compiler shares ([`Model::program`]), so the rate is no bigger than the
    /// derivatives of q; those are counted against [`MAX_DERIVATION_WORK`].
    fn rate_of(&self, name: &str) -> Result<Expr, ActivityError> {
        let q = self.inline(&self.column_expr(name));
        if crate::model::uses_multiplier(&q) {
            // The rate of a constraint force is the rate of a solution of the augmented
            // system, not a derivative of an expression: its extremes are taken at the
            // step points (an event function that never crosses zero).
            return Ok(Expr::num(1.0));
        }
        let mut w = Work::new(MAX_DERIVATION_WORK);
        let stopped = |s: Stop| match s {
            Stop::Time(e) => exhausted_error(e),
            Stop::Limit(limit) => ActivityError::Param(ParamError::new(
                "results",
                format!(
                    "results: the maximum or minimum of {name} is located where its rate d{name}/dt is zero, and differentiating {name} takes more than {} operations, dynlab's limit; report a simpler quantity, or its final value",
                    grouped(limit)
                ),
            )),
        };
        let mut rate = q.derivative_within("t", &mut w).map_err(stopped)?;
        for (s, eq) in self.states.iter().zip(&self.equations) {
            let dq = q.derivative_within(&s.name, &mut w).map_err(stopped)?;
            if dq.kind != crate::expr::ExprKind::Num(0.0) {
                let f = Expr {
                    kind: crate::expr::ExprKind::Var(eq.lhs.clone()),
                    span: crate::expr::Span::default(),
                };
                rate = crate::expr::add(rate, crate::expr::mul(dq, f));
            }
        }
        Ok(rate)
    }

    fn column_expr(&self, name: &str) -> Expr {
        Expr::parse(name).unwrap_or_else(|_| Expr::num(f64::NAN))
    }

    /// The error for a non-finite value at `(t, y)` of `program`, whose outputs are the
    /// expressions `labels[k]` written at `srcs[k]`.
    fn fault_error(
        &self,
        program: &Program,
        t: f64,
        y: &[f64],
        labels: &[(String, &crate::model::Src)],
    ) -> Option<ActivityError> {
        let f = program.diagnose(t, y)?;
        let (label, src) = labels.get(f.output)?;
        let state: Vec<String> = self
            .states
            .iter()
            .zip(y)
            .map(|(s, v)| format!("{} = {v:.6}", s.name))
            .collect();
        let (at, piece) = if src.exact && f.span.end > f.span.start {
            (
                format!(" ({})", self.where_is(src, f.span)),
                format!(
                    " in '{}'",
                    src.text.get(f.span.start..f.span.end).unwrap_or(&src.text)
                ),
            )
        } else {
            (String::new(), String::new())
        };
        Some(ActivityError::Param(ParamError::new(
            label.clone(),
            format!(
                "not finite at t = {t:.6} s: {}{piece}{at}; the state there: {}",
                f.what,
                state.join(", ")
            ),
        )))
    }
}

/// The size against which the rounding of `e` is judged: `e` with every term of every
/// sum counted by its magnitude (|a| + |b| for a − b, |a||b| for ab, |a|/|b| for a/b),
/// so that g = (l² − x² − y²)/(2l) on its constraint is zero to a few ε of l/2, not of
/// its own value. The expression is a constraint's (at most a thousand operations), so
/// the recursion is shallow.
fn magnitude(e: &Expr) -> Expr {
    use crate::expr::{BinOp, ExprKind, Func, add, call, div, mul};
    let abs = |e: Expr| call(Func::Abs, vec![e]);
    match &e.kind {
        ExprKind::Neg(a) => magnitude(a),
        ExprKind::Bin(BinOp::Add | BinOp::Sub, a, b) => add(magnitude(a), magnitude(b)),
        ExprKind::Bin(BinOp::Mul, a, b) => mul(magnitude(a), magnitude(b)),
        ExprKind::Bin(BinOp::Div, a, b) => div(magnitude(a), abs((**b).clone())),
        _ => abs(e.clone()),
    }
}

/// Why a constrained model's start state does not fit its constraints
/// ([`Model::constraints_hold`]).
#[derive(Debug, Clone)]
pub(crate) struct ConstraintFault {
    /// Which constraint (None: the system as a whole).
    pub constraint: Option<usize>,
    /// What is wrong there.
    pub message: String,
}

/// A model that runs as an [`Activity`]: `dynlab solve FILE` runs it like `dynlab run`.
pub struct ModelActivity {
    tables: Tables,
    /// It holds the equations, so it is different for every edit.
    statement: String,
}

/// What a model's tables borrow: the model, and the few texts made from it.
struct Owned {
    model: Model,
    /// (key, unit, meaning) of every result.
    results: Vec<(String, String, String)>,
    /// Per plot, the x and y axis names of a plot of several curves ("T, V, E"), else
    /// empty.
    axes: Vec<(String, String)>,
}

/// Per plot, its curves: (x column, y column, label).
struct Curves<'a>(Vec<Vec<(&'a str, &'a str, &'a str)>>);

self_cell::self_cell!(
    /// The model's texts, and the curves of its plots, which borrow them.
    struct WithCurves {
        owner: Owned,
        #[covariant]
        dependent: Curves,
    }
);

/// The tables the [`Activity`] trait hands out, borrowing the model's texts.
struct Specs<'a> {
    params: Vec<ParamSpec<'a>>,
    results: Vec<ResultSpec<'a>>,
    plots: Vec<PlotSpec<'a>>,
    trails: Vec<TrailSpec<'a>>,
    /// (name, unit) of every table column: t, the states, the outputs.
    columns: Vec<(&'a str, &'a str)>,
}

self_cell::self_cell!(
    /// The model with its tables.
    struct Tables {
        owner: WithCurves,
        #[covariant]
        dependent: Specs,
    }
);

/// The curves of every plot of `owned`'s model.
fn curves(owned: &Owned) -> Curves<'_> {
    Curves(
        owned
            .model
            .plots
            .iter()
            .map(|p| {
                p.y.iter()
                    .enumerate()
                    .map(|(i, y)| {
                        let x = p.x.get(i).unwrap_or(&p.x[0]);
                        let label = p.labels.get(i).map_or("", String::as_str);
                        (x.as_str(), y.as_str(), label)
                    })
                    .collect()
            })
            .collect(),
    )
}

/// The tables of a model, from its texts and its plots' curves.
fn specs(with: &WithCurves) -> Specs<'_> {
    let owned = with.borrow_owner();
    let curves = &with.borrow_dependent().0;
    let model = &owned.model;
    let params = model
        .params
        .iter()
        .map(|p| ParamSpec {
            name: &p.name,
            symbol: &p.name,
            kind: Kind::Quantity(p.dimension),
            default: ParamDefault::Number(p.value),
            // t_end must be positive: say so, rather than "≥ 2.2e-308 s".
            min: match p.range {
                _ if p.name == "t_end" => Bound::Exclusive(0.0),
                Some(r) if r[0].is_finite() => Bound::Inclusive(r[0]),
                _ => Bound::None,
            },
            max: p
                .range
                .filter(|r| r[1].is_finite())
                .map_or(Bound::None, |r| Bound::Inclusive(r[1])),
            meaning: &p.meaning,
        })
        .collect();
    let results = owned
        .results
        .iter()
        .map(|(key, unit, meaning)| ResultSpec { key, unit, meaning })
        .collect();
    let plots = model
        .plots
        .iter()
        .zip(curves)
        .zip(&owned.axes)
        .map(|((p, series), (x_name, y_name))| PlotSpec {
            id: &p.id,
            title: &p.title,
            source: Source::Table,
            series,
            x_name,
            y_name,
            equal_aspect: p.equal_aspect,
            style: Style::Line,
        })
        .collect();
    let mut tone = 0;
    let mut trails = Vec::new();
    for s in &model.scene {
        if s.kind == ShapeKind::Mass {
            if s.trail {
                trails.push(TrailSpec {
                    label: if s.label.is_empty() { "mass" } else { &s.label },
                    x: &s.exprs[0].text,
                    y: &s.exprs[1].text,
                    tone,
                });
            }
            tone += 1;
        }
    }
    let mut columns = vec![("t", "s")];
    columns.extend(
        model
            .states
            .iter()
            .map(|s| (s.name.as_str(), s.unit.as_str()))
            .chain(
                model
                    .outputs
                    .iter()
                    .map(|o| (o.name.as_str(), o.unit.as_str())),
            ),
    );
    Specs {
        params,
        results,
        plots,
        trails,
        columns,
    }
}

impl ModelActivity {
    /// Wraps a checked model; its tables borrow the model's names.
    pub fn new(model: Model) -> Self {
        let statement = if model.statement.trim().is_empty() {
            format!("Equations of motion:\n{model}")
        } else {
            format!(
                "{}\nEquations of motion:\n{model}",
                model.statement.trim_end()
            )
        };
        // Several curves: the axes name them all ("T, V, E [J]").
        let axes = model
            .plots
            .iter()
            .map(|p| {
                let several = |names: &[String]| {
                    if names.len() > 1 {
                        names.join(", ")
                    } else {
                        String::new()
                    }
                };
                (several(&p.x), several(&p.y))
            })
            .collect();
        let owned = Owned {
            results: model.result_keys(),
            axes,
            model,
        };
        Self {
            tables: Tables::new(WithCurves::new(owned, curves), specs),
            statement: statement.trim_end().to_string(),
        }
    }

    fn specs(&self) -> &Specs<'_> {
        self.tables.borrow_dependent()
    }

    /// Reads a model file and wraps it for the life of the process, as the
    /// `&'static dyn Activity` the command line's run path takes.
    pub fn load(text: &str) -> Result<&'static ModelActivity, crate::ModelError> {
        let model = Model::parse(text)?;
        Ok(Box::leak(Box::new(ModelActivity::new(model))))
    }

    /// The model.
    pub fn model(&self) -> &Model {
        &self.tables.borrow_owner().borrow_owner().model
    }

    fn values(&self, p: &Params) -> Vec<f64> {
        self.model().params.iter().map(|q| p.num(&q.name)).collect()
    }

    /// The right side of every equation (each state's rate: `x' = v`, `v' = …`) at one
    /// state and time, for checking one's own algebra at a point: `at` is
    /// `"theta=0.3,thetadot=1,t=2"`, values with or without units (SI), every state not
    /// named at its initial value for parameters `p`, `t` at 0 when not named. Returns
    /// (left side, value in SI, SI unit) per equation, in state order.
    ///
    /// ```
    /// use dynlab_activities::Activity;
    /// let a = dynlab_model::ModelActivity::load(
    ///     "[model]\nid = \"p\"\n[params]\nm = \"1 kg\"\ng = \"9.81 m/s^2\"\nl = \"1 m\"\n\
    ///      [state]\ntheta = \"0 rad\"\n[lagrangian]\ncoordinates = [\"theta\"]\n\
    ///      T = \"m*l^2*thetadot^2/2\"\nV = \"-m*g*l*cos(theta)\"\n",
    /// )
    /// .unwrap();
    /// let rates = a.rates_at(&a.defaults(), "theta=30deg, thetadot=1").unwrap();
    /// assert_eq!(rates[1].0, "theta''");
    /// assert!((rates[1].1 + 9.81 * 0.5).abs() < 1e-12);
    /// ```
    pub fn rates_at(&self, p: &Params, at: &str) -> Result<Vec<(String, f64, String)>, String> {
        use dynlab_activities::units::{Dimension, parse_quantity};
        let m = self.model();
        let values = self.values(p);
        let mut y = m.initial_state(&values).map_err(|e| e.to_string())?;
        let mut t = m.start_time(&values);
        let names: Vec<&str> = m.states.iter().map(|s| s.name.as_str()).collect();
        for pair in at.split(',').map(str::trim).filter(|s| !s.is_empty()) {
            let Some((name, text)) = pair.split_once('=') else {
                return Err(format!("--at: '{pair}' is not NAME=VALUE (e.g. theta=0.3)"));
            };
            let name = name.trim();
            let (dim, slot) = if name == "t" {
                (Dimension::TIME, None)
            } else if let Some(i) = names.iter().position(|n| *n == name) {
                let dim = m.states[i].dimension().unwrap_or(Dimension::DIMENSIONLESS);
                (dim, Some(i))
            } else {
                let hint = dynlab_activities::param::closest(name, &names)
                    .map(|c| format!("did you mean {c}? "))
                    .unwrap_or_default();
                return Err(format!(
                    "--at: unknown state '{name}'; {hint}the states are {} (and t)",
                    names.join(", ")
                ));
            };
            // A state without a unit takes a plain number, as its equations do.
            let v = if dim.is_dimensionless() {
                dynlab_activities::units::parse_number(text)
            } else {
                parse_quantity(text, dim)
            }
            .map_err(|e| format!("--at {name}: {e}"))?;
            match slot {
                Some(i) => y[i] = v,
                None => t = v,
            }
        }
        let sys = m.system(&values).map_err(|e| e.to_string())?;
        let mut dy = vec![0.0; y.len()];
        sys.rhs(t, &y, &mut dy);
        let mut out = Vec::with_capacity(dy.len());
        for (e, rate) in m.equations.iter().zip(&dy) {
            let s = &m.states[e.state];
            if !rate.is_finite() {
                return Err(format!(
                    "{}: not a finite number at this state ({}): the right side divides by zero or leaves its domain there{}",
                    e.lhs,
                    names
                        .iter()
                        .zip(&y)
                        .map(|(n, v)| format!("{n} = {v}"))
                        .chain(std::iter::once(format!("t = {t} s")))
                        .collect::<Vec<_>>()
                        .join(", "),
                    if m.lagrange.is_some() || m.coupled.is_some() {
                        ", or the mass matrix is singular"
                    } else {
                        ""
                    }
                ));
            }
            let unit = match s.dimension() {
                Some(d) => (d / Dimension::TIME).si_unit().into_owned(),
                None => String::new(),
            };
            // The velocity's equation of a second-order coordinate is its acceleration.
            let lhs = match &m.lagrange {
                Some(lag) if e.state >= lag.n() && e.state < 2 * lag.n() => {
                    format!("{}''", m.states[e.state - lag.n()].name)
                }
                _ => e.lhs.clone(),
            };
            out.push((lhs, *rate, unit));
        }
        Ok(out)
    }
}

impl Activity for ModelActivity {
    fn id(&self) -> &str {
        &self.model().id
    }
    fn title(&self) -> &str {
        &self.model().title
    }
    fn summary(&self) -> &str {
        &self.model().summary
    }
    fn statement(&self) -> &str {
        &self.statement
    }
    fn params(&self) -> &[ParamSpec<'_>] {
        &self.specs().params
    }
    fn results(&self) -> &[ResultSpec<'_>] {
        &self.specs().results
    }
    fn plots(&self) -> &[PlotSpec<'_>] {
        &self.specs().plots
    }
    fn trails(&self) -> &[TrailSpec<'_>] {
        &self.specs().trails
    }

    fn run(&self, p: &Params, numerics: &Numerics) -> Result<Outcome<'_>, ActivityError> {
        let m = self.model();
        let values = self.values(p);
        let sys = m.system(&values).map_err(exhausted_error)?;
        let y0 = m.initial_state(&values)?;
        if let Err(fault) = m.constraints_hold(&values) {
            let field = match fault.constraint {
                Some(k) => m.lagrange.as_ref().map_or(String::new(), |l| {
                    format!("lagrangian.constraints.{}", l.constraints[k].name)
                }),
                None => "lagrangian.constraints".to_string(),
            };
            return Err(ActivityError::Param(ParamError::new(field, fault.message)));
        }

        // Event functions: the model's own, then one rate dq/dt per reported extremum.
        let mut event_exprs: Vec<Expr> = m.events.iter().map(|e| e.expr.expr.clone()).collect();
        let mut peak_index = Vec::new();
        for (kind, name) in &m.summaries {
            if *kind != Summary::Final {
                peak_index.push(event_exprs.len());
                event_exprs.push(m.rate_of(name)?);
            } else {
                peak_index.push(usize::MAX);
            }
        }
        let mut event_programs: Vec<(Program, RefCell<Vec<f64>>)> = Vec::new();
        for e in &event_exprs {
            let prog = m
                .program(std::slice::from_ref(e), &values)
                .map_err(exhausted_error)?;
            let regs = RefCell::new(prog.registers());
            event_programs.push((prog, regs));
        }
        let g = |k: usize| {
            let (prog, regs) = &event_programs[k];
            move |t: f64, y: &[f64]| {
                let mut out = [0.0];
                prog.eval(t, y, &mut regs.borrow_mut(), &mut out);
                out[0]
            }
        };
        let mut events = Vec::new();
        for (k, e) in m.events.iter().enumerate() {
            events.push(if e.stop {
                Event::stop(e.name.clone(), e.direction, g(k))
            } else {
                Event::record(e.name.clone(), e.direction, g(k))
            });
        }
        for (j, (kind, name)) in m.summaries.iter().enumerate() {
            let dir = match kind {
                Summary::Max => Direction::Falling,
                Summary::Min => Direction::Rising,
                Summary::Final => continue,
            };
            events.push(Event::record(format!("{name} peak"), dir, g(peak_index[j])));
        }

        let span = (m.start_time(&values), p.num("t_end"));
        if span.1 <= span.0 {
            return Err(ActivityError::Param(ParamError::new(
                "t_end",
                format!(
                    "t_end = {} s must be after the start time t0 = {} s",
                    span.1, span.0
                ),
            )));
        }
        let sol = match solve(&sys, span, y0.clone(), &numerics.options(), &events) {
            Ok(sol) => sol,
            Err(SolveError::NonFinite { t, component }) => {
                // Replay the same (deterministic) run watching every evaluation, to find
                // the state where the equations first stopped being finite.
                let sys = m.watched_system(&values).map_err(exhausted_error)?;
                let _ = solve(&sys, span, y0, &numerics.options(), &events);
                let labels: Vec<(String, &crate::model::Src)> = m
                    .equations
                    .iter()
                    .map(|e| (e.lhs.clone(), &e.rhs))
                    .collect();
                let fault = sys.fault.borrow().clone();
                if let Some((tf, yf)) = fault
                    && let Some(err) = m.fault_error(&sys.program, tf, &yf, &labels)
                {
                    return Err(err);
                }
                let eq = &m.equations[component.min(m.equations.len() - 1)];
                return Err(ActivityError::Param(ParamError::new(
                    eq.lhs.clone(),
                    format!(
                        "the solution is not finite at t = {t:.6} s (state {}): it diverges there, or dt is too large",
                        m.states[component.min(m.states.len() - 1)].name
                    ),
                )));
            }
            Err(e) => return Err(e.into()),
        };

        // The table: t, the states, the outputs.
        let out_exprs: Vec<Expr> = m.outputs.iter().map(|o| o.expr.expr.clone()).collect();
        let outputs = m.program(&out_exprs, &values).map_err(exhausted_error)?;
        let mut regs = outputs.registers();
        let mut table = Table {
            columns: self
                .specs()
                .columns
                .iter()
                .map(|&(name, unit)| Column {
                    name,
                    unit,
                    values: Vec::new(),
                })
                .collect(),
        };
        let mut row = vec![0.0; self.specs().columns.len()];
        let n = m.states.len();
        let mut bad: Option<(f64, Vec<f64>)> = None;
        dynlab_activities::activity::for_each_point(&sol, numerics.samples, |t, y| {
            row[0] = t;
            row[1..=n].copy_from_slice(y);
            outputs.eval(t, y, &mut regs, &mut row[1 + n..]);
            if bad.is_none() && row.iter().any(|v| !v.is_finite()) {
                bad = Some((t, y.to_vec()));
            }
            for (c, v) in table.columns.iter_mut().zip(&row) {
                c.values.push(*v);
            }
        })?;
        if let Some((t, y)) = bad {
            let labels: Vec<(String, &crate::model::Src)> = m
                .outputs
                .iter()
                .map(|o| (o.name.clone(), &o.expr))
                .collect();
            return Err(m.fault_error(&outputs, t, &y, &labels).unwrap_or_else(|| {
                ActivityError::Param(ParamError::new(
                    "outputs",
                    format!("an output is not finite at t = {t:.6} s"),
                ))
            }));
        }

        // Results.
        let quantity = |name: &str| -> Result<_, ActivityError> {
            let prog = m
                .program(&[m.column_expr(name)], &values)
                .map_err(exhausted_error)?;
            let regs = RefCell::new(prog.registers());
            Ok(move |t: f64, y: &[f64]| {
                let mut out = [0.0];
                prog.eval(t, y, &mut regs.borrow_mut(), &mut out);
                out[0]
            })
        };
        let keys = &self.specs().results;
        let mut results: Vec<(&str, ResultValue)> = Vec::new();
        let mut k = 0;
        let mut push = |v: ResultValue| {
            results.push((keys[k].key, v));
            k += 1;
        };
        let user_events = m.events.len();
        let mut peak = user_events;
        for (kind, name) in &m.summaries {
            let q = quantity(name)?;
            match kind {
                Summary::Max => {
                    let (t, v) = maximum(&sol, peak, &q);
                    peak += 1;
                    push(v.into());
                    push(t.into());
                }
                Summary::Min => {
                    let (t, v) = maximum(&sol, peak, |t, y| -q(t, y));
                    peak += 1;
                    push((-v).into());
                    push(t.into());
                }
                Summary::Final => push(q(sol.t_end(), sol.final_state()).into()),
            }
        }
        for (i, e) in m.events.iter().enumerate() {
            let hit = sol.events_of(i).next();
            push(hit.map(|h| h.t).into());
            for r in &e.report {
                let q = quantity(r)?;
                push(hit.map(|h| q(h.t, &h.y)).into());
            }
        }

        Ok(Outcome {
            results,
            stats: Some(sol.stats),
            table,
            motion: None,
            solution: Some(sol),
        })
    }

    fn scene(&self, p: &Params, row: Row) -> Vec<Shape> {
        let m = self.model();
        if m.scene.is_empty() {
            return Vec::new();
        }
        let values = self.values(p);
        let exprs: Vec<Expr> = m
            .scene
            .iter()
            .flat_map(|s| s.exprs.iter().map(|e| e.expr.clone()))
            .collect();
        // A frame is drawn from the run's table, after the run: if the request's budget
        // has run out since, there is no picture to give.
        let Ok(prog) = m.program(&exprs, &values) else {
            return Vec::new();
        };
        let y: Vec<f64> = m.states.iter().map(|s| row.get(&s.name)).collect();
        let mut out = vec![0.0; exprs.len()];
        prog.eval(row.get("t"), &y, &mut prog.registers(), &mut out);
        let mut k = 0;
        let mut next = || {
            k += 1;
            out[k - 1]
        };
        let mut tone = 0;
        m.scene
            .iter()
            .map(|s| match s.kind {
                ShapeKind::Pivot => Shape::Pivot {
                    c: [next(), next()],
                    size: next(),
                },
                ShapeKind::Rod => Shape::Rod {
                    a: [next(), next()],
                    b: [next(), next()],
                    width: next(),
                },
                ShapeKind::Spring => Shape::Spring {
                    a: [next(), next()],
                    b: [next(), next()],
                    coils: s.coils,
                    radius: next(),
                },
                ShapeKind::Wall => Shape::Wall {
                    a: [next(), next()],
                    b: [next(), next()],
                },
                ShapeKind::Mass => {
                    tone += 1;
                    Shape::Mass {
                        c: [next(), next()],
                        r: next(),
                        tone: tone - 1,
                        label: s.label.clone(),
                    }
                }
                ShapeKind::Ground => Shape::Ground {
                    y: next(),
                    x0: next(),
                    x1: next(),
                },
            })
            .collect()
    }
}

/// The error of a run that the request's budget stopped while compiling (the solver
/// reports the same two ways when it stops one).
fn exhausted_error(e: Exhausted) -> ActivityError {
    ActivityError::Solve(if e.cancelled {
        SolveError::Cancelled { t: 0.0 }
    } else {
        SolveError::TimeLimitExceeded {
            seconds: e.seconds,
            t: 0.0,
        }
    })
}
