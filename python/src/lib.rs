//! Python bindings of hclbf (`import hclbf`): load a scenario and solve the field of every
//! phase (once, at load), run the closed loop one control step at a time on measured
//! positions (the step of `hclbf simulate`, [`hclbf::sim::ClosedLoop`]), the filter alone, V,
//! and STL robustness.
//!
//! Every error reaches Python as `ValueError` carrying the Rust message (with its causes);
//! NaN or infinite inputs are refused before they reach the library, so no NaN comes back.

use std::rc::Rc;

use hclbf::compile::ConstraintKind;
use hclbf::filter::{BarrierField, FilterSettings};
use hclbf::io::attach_actor;
use hclbf::io::text_hash;
use hclbf::policy::ActorFormat;
use hclbf::scenario::{FilterKind, Level, PolicyConfig, PolicyKind};
use hclbf::sim::{ClosedLoop, Nominal, SimOptions, horizon};
use hclbf::{Problem, Scenario as RustScenario, SolvedScenario};
use numpy::{AllowTypeChange, PyArray1, PyArray2, PyArrayLike1, PyArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

/// `ValueError` with the error's message and its chain of causes (`a: b: c`).
fn value_error(e: &dyn std::error::Error) -> PyErr {
    let mut msg = e.to_string();
    let mut src = e.source();
    while let Some(s) = src {
        let m = s.to_string();
        if !msg.contains(&m) {
            msg.push_str(": ");
            msg.push_str(&m);
        }
        src = s.source();
    }
    PyValueError::new_err(msg)
}

fn finite_point(name: &str, a: &[f64]) -> PyResult<[f64; 2]> {
    match a {
        [x, y] if x.is_finite() && y.is_finite() => Ok([*x, *y]),
        [x, y] => Err(PyValueError::new_err(format!(
            "{name} = ({x}, {y}) is not a finite point"
        ))),
        _ => Err(PyValueError::new_err(format!(
            "{name} must have 2 components (x, y), got {}",
            a.len()
        ))),
    }
}

fn point_arg(name: &str, a: &PyArrayLike1<'_, f64, AllowTypeChange>) -> PyResult<[f64; 2]> {
    let s = a
        .as_slice()
        .map_err(|e| PyValueError::new_err(format!("{name}: {e}")))?;
    finite_point(name, s)
}

fn finite_time(t: f64) -> PyResult<f64> {
    if t.is_finite() && t >= 0.0 {
        Ok(t)
    } else {
        Err(PyValueError::new_err(format!(
            "t = {t} is not a finite time >= 0"
        )))
    }
}

fn robot_dict<'py>(
    py: Python<'py>,
    r: &hclbf::scenario::RobotModel,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("radius", r.radius)?;
    d.set_item("speed", r.speed)?;
    d.set_item("tracking", r.tracking)?;
    Ok(d)
}

/// The `hclbf.Status` member for a status text of the loop (`accepted`, `projected`,
/// `infeasible: ...`, `escaping, ...`, `unfiltered`).
fn status_member<'py>(py: Python<'py>, text: &str) -> PyResult<Bound<'py, PyAny>> {
    let kind = if text.starts_with("escaping") {
        "escaping"
    } else if text.starts_with("infeasible") {
        "infeasible"
    } else if text.starts_with("projected") {
        "projected"
    } else if text.starts_with("unfiltered") {
        "unfiltered"
    } else {
        "accepted"
    };
    py.import("hclbf._status")?
        .getattr("Status")?
        .call1((kind,))
}

/// The record of one filtered command, as `step` and `filter` return it.
#[allow(clippy::too_many_arguments)]
fn filtered_dict<'py>(
    py: Python<'py>,
    nominal: [f64; 2],
    f: &hclbf::sim::Filtered,
    v: f64,
    phase: usize,
    goal: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("nominal", PyArray1::from_slice(py, &nominal))?;
    d.set_item("command", PyArray1::from_slice(py, &f.command))?;
    d.set_item("next", PyArray1::from_slice(py, &f.next))?;
    d.set_item("status", status_member(py, &f.status)?)?;
    d.set_item("status_text", &f.status)?;
    d.set_item("intervened", f.intervened)?;
    d.set_item("halvings", f.halvings)?;
    d.set_item("saturated", f.saturated)?;
    d.set_item("v", v)?;
    d.set_item("phase", phase)?;
    d.set_item("goal", goal)?;
    Ok(d)
}

/// A loaded scenario: its problem (compiled schedule, grid) with the field of every phase,
/// solved once at load (every controller of the scenario reads these fields).
struct ScenarioData {
    solved: SolvedScenario,
    path: String,
    hash: String,
}

impl ScenarioData {
    fn problem(&self) -> &Problem {
        self.solved.problem()
    }
}

/// A scenario file: workspace grid, STL formula, starts, `[filter]` and `[policy]`.
#[pyclass(unsendable, module = "hclbf")]
struct Scenario {
    data: Rc<ScenarioData>,
}

/// The region record Python sees; boxes are clipped to the workspace (a half-plane such as
/// `x >= 0.2` has an infinite end).
fn region_dict<'py>(
    py: Python<'py>,
    kind: &str,
    region: &hclbf::compile::Region,
    interval: [f64; 2],
    lo: [f64; 2],
    hi: [f64; 2],
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("kind", kind)?;
    let clip = |axis: usize| {
        let r = &region.axes[axis];
        [
            r.lo.value.max(lo[axis]).min(hi[axis]),
            r.hi.value.min(hi[axis]).max(lo[axis]),
        ]
    };
    let (x, y) = (clip(0), clip(1));
    d.set_item("box", vec![x[0], x[1], y[0], y[1]])?;
    d.set_item("interval", vec![interval[0], interval[1]])?;
    Ok(d)
}

#[pymethods]
impl Scenario {
    /// Reads and compiles a scenario TOML file and solves the field of every phase
    /// (`ValueError` on any problem).
    #[staticmethod]
    fn load(path: std::path::PathBuf) -> PyResult<Scenario> {
        let place = path.display().to_string();
        let text = std::fs::read_to_string(&path)
            .map_err(|e| PyValueError::new_err(format!("{place}: cannot read the file: {e}")))?;
        let mut scenario = RustScenario::from_toml(&text, &place).map_err(|e| value_error(&e))?;
        // A learned `[policy] path` is relative to the scenario file (as `hclbf simulate`).
        if scenario.policy.kind == PolicyKind::Learned {
            let base = path.parent().unwrap_or(std::path::Path::new(""));
            attach_actor(&mut scenario.policy, base).map_err(|e| {
                PyValueError::new_err(format!("{place}: [policy] path cannot be loaded: {e}"))
            })?;
        }
        let problem = Problem::new(scenario, &place).map_err(|e| value_error(&e))?;
        let solved = SolvedScenario::solve(problem).map_err(|e| value_error(&e))?;
        Ok(Scenario {
            data: Rc::new(ScenarioData {
                solved,
                path: place,
                hash: text_hash(&text),
            }),
        })
    }

    /// Scenario name.
    #[getter]
    fn name(&self) -> String {
        self.data.problem().scenario.name.clone()
    }

    /// FNV-1a 64 hex of the file text (the `scenario_hash` of trajectory files).
    #[getter]
    fn hash(&self) -> String {
        self.data.hash.clone()
    }

    /// The path it was loaded from.
    #[getter]
    fn path(&self) -> String {
        self.data.path.clone()
    }

    /// `((x0, x1), (y0, y1))` in metres.
    #[getter]
    fn workspace(&self) -> ((f64, f64), (f64, f64)) {
        let w = &self.data.problem().scenario.workspace;
        let hi = w.upper();
        ((w.origin[0], hi[0]), (w.origin[1], hi[1]))
    }

    /// Cell side in metres.
    #[getter]
    fn cell(&self) -> f64 {
        self.data.problem().scenario.workspace.cell
    }

    /// The STL formula as written.
    #[getter]
    fn formula(&self) -> String {
        self.data.problem().scenario.spec.formula.clone()
    }

    /// The `[[start]]` points, shape (n, 2).
    #[getter]
    fn starts<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let flat: Vec<f64> = self
            .data
            .problem()
            .scenario
            .starts
            .iter()
            .flatten()
            .copied()
            .collect();
        let n = flat.len() / 2;
        PyArray1::from_vec(py, flat)
            .reshape([n, 2])
            .expect("n x 2 elements")
    }

    /// The robot model the fields were compiled for: `{"radius", "speed", "tracking"}` (m,
    /// m/s, m), the scenario's `[robot]` table or the defaults (docs/FILTERS.md, "The
    /// robot"); episodes record it as `robot`.
    #[getter]
    fn robot<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        robot_dict(py, &self.data.problem().scenario.robot)
    }

    /// The time by which the specification is decided (what `hclbf simulate` runs for).
    #[getter]
    fn horizon(&self) -> f64 {
        horizon(self.data.problem())
    }

    /// The compiled regions: `{"kind": "keep-out" | "keep-in" | "goal", "box": [x0, x1, y0,
    /// y1], "interval": [a, b], "goal": index (goals only), "source": STL}`; boxes clipped
    /// to the workspace. A later step of a sequence has `"relative": True` (its interval
    /// counts from the time the goal before it was reached); the left side of an until has
    /// `"released_by"`: the goal whose reaching releases it.
    fn regions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let w = &self.data.problem().scenario.workspace;
        let (lo, hi) = (w.origin, w.upper());
        let spec = &self.data.problem().schedule.spec;
        let out = PyList::empty(py);
        for c in &spec.constraints {
            let kind = match c.kind {
                ConstraintKind::KeepOut => "keep-out",
                ConstraintKind::KeepIn => "keep-in",
            };
            let d = region_dict(py, kind, &c.region, c.interval, lo, hi)?;
            d.set_item("source", &c.source)?;
            if let Some(g) = c.released_by {
                d.set_item("released_by", g)?;
            }
            out.append(d)?;
        }
        for (k, g) in spec.goals.iter().enumerate() {
            for r in &g.regions {
                let d = region_dict(py, "goal", r, g.interval, lo, hi)?;
                d.set_item("goal", k)?;
                d.set_item("source", &g.source)?;
                if g.relative {
                    d.set_item("relative", true)?;
                }
                out.append(d)?;
            }
        }
        Ok(out)
    }

    /// Up to `n` free points in the certified set of the first phase, seeded (the random
    /// starts of `hclbf certify`), shape (m, 2) with m <= n.
    fn random_starts<'py>(
        &self,
        py: Python<'py>,
        n: usize,
        seed: u64,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let pts = hclbf::certify::random_starts(&self.data.solved, n, seed);
        let m = pts.len();
        let flat: Vec<f64> = pts.into_iter().flatten().collect();
        Ok(PyArray1::from_vec(py, flat)
            .reshape([m, 2])
            .expect("m x 2 elements"))
    }

    /// A closed-loop controller: `filter` and `policy` default to the scenario's own
    /// (`policy="external"`: your own policy, whose nominal you pass to `step` at every
    /// step);
    /// `policy_path` is the learned policy's actor (`.safetensors` or `.onnx`, relative to
    /// the current directory, as `hclbf simulate --policy-path`; implies `policy="learned"`;
    /// default the scenario's `[policy] path`, else the shipped actor). Keyword overrides:
    /// filter `k_alpha`, `alpha`, `dt`, `u_max`, `level` (a number, or "auto"), `rho`;
    /// policy `k`, `d`, `f_max`, `admittance`, `seed`. Runs on the fields solved at load.
    #[pyo3(signature = (filter=None, policy=None, policy_path=None, **overrides))]
    fn controller(
        &self,
        filter: Option<&str>,
        policy: Option<&str>,
        policy_path: Option<std::path::PathBuf>,
        overrides: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Controller> {
        let sc = &self.data.problem().scenario;
        let kind = match filter {
            None => sc.filter.kind,
            Some(name) => name.parse::<FilterKind>().map_err(|e| value_error(&e))?,
        };
        let mut pcfg: PolicyConfig = sc.policy.clone();
        pcfg.kind = match policy {
            None => pcfg.kind,
            Some(name) => name.parse::<PolicyKind>().map_err(|e| value_error(&e))?,
        };
        if let Some(p) = &policy_path {
            if pcfg.kind != PolicyKind::Learned && policy.is_some() {
                return Err(PyValueError::new_err(format!(
                    "policy_path {} is the learned policy's actor, but policy is `{}`; drop one",
                    p.display(),
                    pcfg.kind.name()
                )));
            }
            if ActorFormat::from_name(&p.display().to_string()).is_none() {
                return Err(PyValueError::new_err(format!(
                    "policy_path {}: give an hclbf actor (`.safetensors`) or an ONNX actor (`.onnx`)",
                    p.display()
                )));
            }
            pcfg.kind = PolicyKind::Learned;
            pcfg.learned.path = Some(p.clone());
            pcfg.learned.actor = None;
        }
        let mut b = sc.filter.settings.to_builder();
        let mut level = sc.filter.level;
        if let Some(kw) = overrides {
            for (key, value) in kw.iter() {
                let key: String = key.extract()?;
                let num = |v: &Bound<'_, PyAny>| -> PyResult<f64> {
                    let x: f64 = v
                        .extract()
                        .map_err(|_| PyValueError::new_err(format!("{key} must be a number")))?;
                    if x.is_finite() {
                        Ok(x)
                    } else {
                        Err(PyValueError::new_err(format!("{key} = {x} is not finite")))
                    }
                };
                match key.as_str() {
                    "k_alpha" => b = b.k_alpha(num(&value)?),
                    "alpha" => b = b.alpha(num(&value)?),
                    "dt" => b = b.dt(num(&value)?),
                    "u_max" => b = b.u_max(num(&value)?),
                    "rho" => b = b.rho(num(&value)?),
                    "level" => {
                        level = match value.extract::<String>() {
                            Ok(s) if s == "auto" => Level::Auto,
                            _ => Level::Fixed(num(&value)?),
                        }
                    }
                    "k" => pcfg.k = num(&value)?,
                    "d" => pcfg.d = num(&value)?,
                    "f_max" => pcfg.f_max = num(&value)?,
                    "admittance" => {
                        // As `[policy] admittance`: the learned policy runs at it too.
                        pcfg.admittance = num(&value)?;
                        pcfg.learned.admittance = Some(pcfg.admittance);
                    }
                    "seed" => {
                        pcfg.seed = value.extract().map_err(|_| {
                            PyValueError::new_err("seed must be an integer in [0, 2^64)")
                        })?
                    }
                    other => {
                        return Err(PyValueError::new_err(format!(
                            "unknown setting `{other}`: filter k_alpha, alpha, dt, u_max, level, rho; policy k, d, f_max, admittance, seed, policy_path"
                        )));
                    }
                }
            }
        }
        if let Level::Fixed(c) = level {
            b = b.level(c);
        }
        let settings: FilterSettings = b.build().map_err(|e| value_error(&e))?;
        if pcfg.kind == PolicyKind::Learned {
            // `policy_path` relative to the current directory, the scenario's `[policy] path`
            // relative to the scenario file (as `hclbf simulate`); neither: the shipped actor.
            let scenario_dir = std::path::Path::new(&self.data.path)
                .parent()
                .map(std::path::Path::to_path_buf)
                .unwrap_or_default();
            let base = if policy_path.is_some() {
                std::path::PathBuf::new()
            } else {
                scenario_dir
            };
            attach_actor(&mut pcfg, &base).map_err(|e| value_error(&e))?;
        }
        // The learned policy runs at its training α unless `admittance` is given.
        let opts = SimOptions::stepper(kind, settings, level, pcfg.alpha(pcfg.kind));
        let nominal = Nominal::from_config(&pcfg).map_err(|e| value_error(&e))?;
        let cell = LoopCell::try_new(self.data.clone(), |d| {
            let mut lp = ClosedLoop::new(&d.solved, &opts, nominal)?;
            lp.build_filters()?;
            Ok::<_, hclbf::sim::SimError>(lp)
        })
        .map_err(|e| value_error(&e))?;
        Ok(Controller { cell, policy: pcfg })
    }

    fn __repr__(&self) -> String {
        format!(
            "Scenario(name={:?}, path={:?}, hash={:?})",
            self.data.problem().scenario.name,
            self.data.path,
            self.data.hash
        )
    }
}

type Loop<'a> = ClosedLoop<'a, Nominal>;

self_cell::self_cell!(
    /// The closed loop together with the scenario data it borrows.
    struct LoopCell {
        owner: Rc<ScenarioData>,
        #[covariant]
        dependent: Loop,
    }
);

/// The closed loop of a scenario, one control step at a time (the step of `hclbf simulate`).
#[pyclass(unsendable, module = "hclbf")]
struct Controller {
    cell: LoopCell,
    policy: PolicyConfig,
}

#[pymethods]
impl Controller {
    /// The control period (s).
    #[getter]
    fn dt(&self) -> f64 {
        self.cell.borrow_dependent().options().settings.dt()
    }

    /// The robot model the loop runs with (the scenario's): `{"radius", "speed",
    /// "tracking"}`.
    #[getter]
    fn robot<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        robot_dict(py, &self.cell.borrow_owner().problem().scenario.robot)
    }

    /// `{"kind", "k_alpha", "alpha", "dt", "u_max", "rho", "level", "levels"}`: `level` is
    /// the configured one ("auto" or a number), `levels` the number each phase's filter
    /// uses (`c* − gap` per phase for "auto"; empty for `paper` and `none`, which have no
    /// level).
    fn filter_settings<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let lp = self.cell.borrow_dependent();
        let o = lp.options();
        let s = &o.settings;
        let d = PyDict::new(py);
        d.set_item("kind", o.filter.name())?;
        d.set_item("k_alpha", s.k_alpha())?;
        d.set_item("alpha", s.alpha())?;
        d.set_item("dt", s.dt())?;
        d.set_item("u_max", s.u_max())?;
        d.set_item("rho", s.rho())?;
        match o.level {
            Level::Auto => d.set_item("level", "auto")?,
            Level::Fixed(c) => d.set_item("level", c)?,
        }
        let phases = self.cell.borrow_owner().solved.fields();
        let levels: Vec<f64> = if o.filter.uses_level() {
            (0..phases.len())
                .map(|i| {
                    o.level
                        .for_certified_level(lp.grid_field(i).certified_level())
                })
                .collect()
        } else {
            Vec::new()
        };
        d.set_item("levels", levels)?;
        Ok(d)
    }

    /// `{"kind", "k", "d", "f_max", "admittance", "seed"}`, plus for the learned policy
    /// `"learned": {"path", "pos_scale", "vel_scale", "admittance", "actor": {"source",
    /// "format", "hash", "spec"}}` as `hclbf simulate` records it, and `"alpha"`, the
    /// admittance the loop runs with (`admittance` for the hand-written policies).
    fn policy_settings<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let p = &self.policy;
        let d = PyDict::new(py);
        d.set_item("kind", p.kind.name())?;
        d.set_item("k", p.k)?;
        d.set_item("d", p.d)?;
        d.set_item("f_max", p.f_max)?;
        d.set_item("admittance", p.admittance)?;
        d.set_item("seed", p.seed)?;
        d.set_item("alpha", p.alpha(p.kind))?;
        if p.kind == PolicyKind::Learned {
            let text = serde_json::to_string(&p.learned)
                .map_err(|e| PyValueError::new_err(format!("learned policy record: {e}")))?;
            let learned = py.import("json")?.call_method1("loads", (text,))?;
            d.set_item("learned", learned)?;
        }
        Ok(d)
    }

    /// One closed-loop step at position `p` and time `t`: the position the filter runs on
    /// (on a robot, the reference loop of docs/FILTERS.md "The robot": `p` is the previous
    /// step's `next`, not the measured position). `v` is the velocity the scenario's policy
    /// sees (default: the command of the previous step, as `hclbf simulate`). `nominal` is
    /// the command of your own policy, required for a controller made with
    /// `policy="external"` and refused otherwise. Returns `{"nominal", "command", "next",
    /// "goal_point", "status", "status_text", "intervened", "halvings", "saturated", "v",
    /// "phase", "goal", "done"}`: `next` is the successor the filter checked (`p + command
    /// dt`: the position target to send), `status` a `hclbf.Status`, `status_text` the
    /// filter's words, `saturated` whether the command was scaled onto the robot's speed
    /// bound, `goal_point` the goal point the scenario's policies steer to.
    #[pyo3(signature = (p, t, v=None, nominal=None))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        p: PyArrayLike1<'py, f64, AllowTypeChange>,
        t: f64,
        v: Option<PyArrayLike1<'py, f64, AllowTypeChange>>,
        nominal: Option<PyArrayLike1<'py, f64, AllowTypeChange>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let p = point_arg("p", &p)?;
        let t = finite_time(t)?;
        let v = match &v {
            Some(v) => Some(point_arg("v", v)?),
            None => None,
        };
        let nominal = match &nominal {
            Some(u) => Some(point_arg("nominal", u)?),
            None => None,
        };
        let external = self.policy.kind == PolicyKind::External;
        match (external, nominal.is_some()) {
            (true, false) => {
                return Err(PyValueError::new_err(
                    "this controller's policy is `external`: pass your policy's command, step(p, t, nominal=u)",
                ));
            }
            (false, true) => {
                return Err(PyValueError::new_err(format!(
                    "this controller runs the scenario's `{}` policy; to filter your own nominal make the controller with policy=\"external\" (sc.controller(policy=\"external\")), so that episodes record it as such",
                    self.policy.kind.name()
                )));
            }
            _ => {}
        }
        let s = self
            .cell
            .with_dependent_mut(|_, lp| {
                let s = match nominal {
                    Some(u) => lp.step_external(p, u, t),
                    None => {
                        let v = v.unwrap_or_else(|| lp.last_command());
                        lp.step(p, v, t)
                    }
                };
                s.map(|s| (s, lp.done()))
            })
            .map_err(|e| value_error(&e))?;
        let (s, done) = s;
        let f = hclbf::sim::Filtered {
            command: s.step.u,
            next: s.next,
            intervened: s.step.intervened,
            status: s.step.status.clone(),
            halvings: s.step.halvings,
            saturated: s.saturated,
        };
        let d = filtered_dict(
            py,
            s.step.u_nominal,
            &f,
            s.step.v,
            s.step.phase,
            s.step.goal,
        )?;
        d.set_item("goal_point", PyArray1::from_slice(py, &s.target))?;
        d.set_item("done", done)?;
        Ok(d)
    }

    /// Records the measured position `p` at `t` without stepping (goal bookkeeping, as
    /// `step` does first); returns whether every goal is reached.
    fn observe(&mut self, p: PyArrayLike1<'_, f64, AllowTypeChange>, t: f64) -> PyResult<bool> {
        let p = point_arg("p", &p)?;
        let t = finite_time(t)?;
        Ok(self.cell.with_dependent_mut(|_, lp| {
            lp.observe(p, t);
            lp.done()
        }))
    }

    /// The filter alone on the nominal velocity `u` at `p`, in the phase active at `t` for
    /// the current goal, without goal bookkeeping (a query: the loop does not advance; use
    /// `step(p, t, nominal=u)` in a loop). Returns what `step` returns but `goal_point` and
    /// `done`: `{"nominal", "command", "next", "status", "status_text", "intervened",
    /// "halvings", "saturated", "v", "phase", "goal"}`.
    fn filter<'py>(
        &mut self,
        py: Python<'py>,
        p: PyArrayLike1<'py, f64, AllowTypeChange>,
        u: PyArrayLike1<'py, f64, AllowTypeChange>,
        t: f64,
    ) -> PyResult<Bound<'py, PyDict>> {
        let p = point_arg("p", &p)?;
        let u = point_arg("u", &u)?;
        let t = finite_time(t)?;
        let (f, idx, value, goal) = self
            .cell
            .with_dependent_mut(|_, lp| {
                let idx = lp.phase_at(t);
                let value = lp.grid_field(idx).value(p.into());
                lp.filter_in(idx, p, u, t)
                    .map(|f| (f, idx, value, lp.goal()))
            })
            .map_err(|e| value_error(&e))?;
        filtered_dict(py, u, &f, value, idx, goal)
    }

    /// V at `p` in the phase active at `t` for the current goal (1 outside the grid).
    fn value(&self, p: PyArrayLike1<'_, f64, AllowTypeChange>, t: f64) -> PyResult<f64> {
        let p = point_arg("p", &p)?;
        let t = finite_time(t)?;
        let lp = self.cell.borrow_dependent();
        Ok(lp.grid_field(lp.phase_at(t)).value(p.into()))
    }

    /// Index of the current goal.
    #[getter]
    fn goal(&self) -> usize {
        self.cell.borrow_dependent().goal()
    }

    /// Whether every goal has been reached.
    #[getter]
    fn done(&self) -> bool {
        self.cell.borrow_dependent().done()
    }

    /// Back to the first goal and the phase of t = 0.
    fn reset(&mut self) {
        self.cell.with_dependent_mut(|_, lp| lp.reset());
    }
}

/// STL robustness of `formula` at every sample of a uniformly sampled trace: `signals` maps
/// each variable to its samples, `period` is the sampling period in seconds. ±inf appears
/// only where the formula is decided past the end of the trace.
#[pyfunction]
fn robustness<'py>(
    py: Python<'py>,
    formula: &str,
    signals: &Bound<'py, PyDict>,
    period: f64,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let f = hclbf::parse(formula).map_err(|e| value_error(&e))?;
    let mut columns = Vec::new();
    for (k, v) in signals.iter() {
        let name: String = k
            .extract()
            .map_err(|_| PyValueError::new_err("signal names must be strings"))?;
        let arr: PyArrayLike1<'_, f64, AllowTypeChange> = v.extract().map_err(|_| {
            PyValueError::new_err(format!("signal `{name}` is not a 1-D array of numbers"))
        })?;
        let values = arr.as_array().to_vec();
        if let Some(i) = values.iter().position(|x| !x.is_finite()) {
            return Err(PyValueError::new_err(format!(
                "signal `{name}` sample {i} is {} (not finite)",
                values[i]
            )));
        }
        columns.push((name, values));
    }
    let trace = hclbf::Trace::new(period, columns).map_err(|e| value_error(&e))?;
    let rho = hclbf::robustness(&f, &trace).map_err(|e| value_error(&e))?;
    if rho.iter().any(|r| r.is_nan()) {
        return Err(PyValueError::new_err("robustness is NaN (please report)"));
    }
    Ok(PyArray1::from_vec(py, rho))
}

/// The extension module.
#[pymodule]
fn _hclbf(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Scenario>()?;
    m.add_class::<Controller>()?;
    m.add_function(wrap_pyfunction!(robustness, m)?)?;
    // The package version (python/Cargo.toml, kept equal to pyproject.toml's), which
    // recorded episodes store as their provenance.
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
