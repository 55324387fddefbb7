//! `Simulator`: the persistent batch (`flexcore::rollout::Simulator`) from Python.
//!
//! Everything is checked once, at construction. A step checks only the shape of `u`; a
//! float64 C-contiguous `u` is read in place, anything else numpy can convert takes one
//! conversion. The states and outputs live in numpy arrays owned by the object and updated in
//! place, so `state` and `outputs` are read-only views made once (no copy per step). Small
//! batches step on the calling thread with the interpreter held (releasing it costs more than
//! the step); from `PARALLEL_WORK` state updates per step on, the interpreter is released and
//! the rollouts are spread over the rayon pool, or, for the SIMD lanes with given inputs, over
//! the simulator's own thread team, whose helpers the calling thread works alongside (the
//! results are the same bits either way).

use crate::controller::Controller;
use crate::convert::flat_f64;
use crate::errors::{guard, internal_error, param_err, type_error, value_error};
use crate::model::{AnyModel, Model};
use crate::rollout::config;
use flexcore::control::{self, ControllerInstance};
use flexcore::model::flexible_joint::FlexibleJointArm;
use flexcore::model::flexible_link::FlexibleLink;
use flexcore::model::planar_chain::PlanarChain;
use flexcore::model::two_link::TwoLinkArm;
use flexcore::rollout::{thread_pool, OutputSet, RolloutStatus, Simulator as Core};
use flexcore::Mechanism;
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;
use std::sync::{Arc, Mutex};

/// State updates (`N * control_every * nx`) per step from which the interpreter is released
/// and the rollouts run in parallel: about 50 us of work for the two-link arm with RK4, well
/// above the cost of a release and a rayon dispatch.
const PARALLEL_WORK: usize = 16_384;

/// [`PARALLEL_WORK`] when the simulator steps in SIMD lanes (`Core::uses_lanes`): a state
/// update costs about a third there, and 4096 updates (N = 1024 two-link arms, one interval)
/// are still about 15 us of work per thread against a few us for a release and a dispatch.
const PARALLEL_WORK_LANES: usize = 4_096;

enum AnySim {
    TwoLink(Core<TwoLinkArm>),
    FlexibleLink(Core<FlexibleLink>),
    PlanarChain(Core<PlanarChain>),
    FlexibleJointArm(Core<FlexibleJointArm>),
}

macro_rules! sim_dispatch {
    ($any:expr, $s:ident => $body:expr) => {
        match $any {
            AnySim::TwoLink($s) => $body,
            AnySim::FlexibleLink($s) => $body,
            AnySim::PlanarChain($s) => $body,
            AnySim::FlexibleJointArm($s) => $body,
        }
    };
}

/// The per-rollout models of one concrete type (a mix of kinds is a `TypeError`).
fn typed<M: Clone>(
    models: &[Arc<AnyModel>],
    pick: impl Fn(&AnyModel) -> Option<&M>,
) -> PyResult<Vec<M>> {
    models
        .iter()
        .map(|m| {
            pick(m).cloned().ok_or_else(|| {
                type_error(format!(
                    "models: every model of a simulator must be of one kind; got {} and {}",
                    models[0].kind(),
                    m.kind()
                ))
            })
        })
        .collect()
}

fn build_core<M: Mechanism>(
    models: Vec<M>,
    nu: usize,
    x0: &[f64],
    cfg: flexcore::rollout::RolloutConfig,
    names: &[String],
) -> PyResult<Core<M>> {
    let outputs = OutputSet::new(names, &models).map_err(param_err)?;
    Core::new(models, nu, x0, cfg, outputs).map_err(param_err)
}

/// A built-in controller: one instance per rollout, each borrowing the controller.
struct Law {
    // Declared first, so dropped first: the instances go before the controller they borrow.
    // (A `Mutex` only to make the class `Sync`; `step` has `&mut self` and never waits.)
    instances: Mutex<Vec<Box<dyn ControllerInstance + 'static>>>,
    _controller: Arc<dyn control::Controller>,
}

impl Law {
    fn new(controller: Arc<dyn control::Controller>, n: usize) -> Self {
        let instances = (0..n)
            .map(|_| {
                let instance: Box<dyn ControllerInstance + '_> = controller.instance();
                // SAFETY: an instance borrows the controller it was made from. The controller
                // lives in the `Arc`'s heap allocation, which does not move and is kept alive
                // by `_controller` beside the instances; the instances are dropped before it
                // (field order) and never leave this struct.
                unsafe {
                    std::mem::transmute::<
                        Box<dyn ControllerInstance + '_>,
                        Box<dyn ControllerInstance + 'static>,
                    >(instance)
                }
            })
            .collect();
        Self {
            instances: Mutex::new(instances),
            _controller: controller,
        }
    }

    fn instances(&mut self) -> &mut Vec<Box<dyn ControllerInstance + 'static>> {
        self.instances.get_mut().unwrap_or_else(|e| e.into_inner())
    }
}

/// `N` rollouts advanced one control period per `step(u)` (see the Python class
/// `flexarm.Simulator`).
#[pyclass(module = "flexarm._flexpy")]
pub struct Simulator {
    inner: AnySim,
    /// `(N, nx)` states, written in place by every step and reset.
    state: Py<PyArray2<f64>>,
    /// `(N, ny)` outputs at the current states.
    outputs: Py<PyArray2<f64>>,
    state_view: Py<PyAny>,
    outputs_view: Py<PyAny>,
    pool: Option<Arc<rayon::ThreadPool>>,
    law: Option<Law>,
    n: usize,
    nx: usize,
    nu: usize,
    ny: usize,
    dt: f64,
    control_every: usize,
}

/// A read-only view of `array` (the object keeps the writable original).
fn read_only_view<'py>(array: &Bound<'py, PyAny>) -> PyResult<Py<PyAny>> {
    let view = array.call_method0("view")?;
    view.getattr("flags")?.setattr("writeable", false)?;
    Ok(view.unbind())
}

#[pymethods]
impl Simulator {
    #[new]
    #[pyo3(signature = (models, x0, *, dt, control_every=1, integrator="rk4", rtol=1e-8, atol=1e-10, state_bound=1e6, threads=None, outputs=Vec::new(), controller=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        models: Vec<PyRef<'_, Model>>,
        x0: &Bound<'_, PyAny>,
        dt: f64,
        control_every: usize,
        integrator: &str,
        rtol: f64,
        atol: f64,
        state_bound: f64,
        threads: Option<usize>,
        outputs: Vec<String>,
        controller: Option<PyRef<'_, Controller>>,
    ) -> PyResult<Self> {
        if models.is_empty() {
            return Err(value_error("models: at least one model is needed"));
        }
        let pool = match threads {
            Some(t) => Some(thread_pool(t).map_err(param_err)?),
            None => None,
        };
        let cfg = config(dt, 1, control_every, 0, integrator, rtol, atol, state_bound)?;
        let models: Vec<Arc<AnyModel>> = models.iter().map(|m| m.inner.clone()).collect();
        let (nx, nu) = (models[0].nx(), models[0].nu());
        let (x0, shape) = flat_f64(x0, "x0")?;
        if shape.len() != 2 || shape[1] != nx || shape[0] == 0 {
            return Err(value_error(format!(
                "x0 must have shape (N >= 1, nx = {nx}), got {shape:?}"
            )));
        }
        let n = shape[0];
        let mut inner = guard(|| {
            Ok(match &*models[0] {
                AnyModel::TwoLink(_) => AnySim::TwoLink(build_core(
                    typed(&models, |m| match m {
                        AnyModel::TwoLink(a) => Some(a),
                        _ => None,
                    })?,
                    nu,
                    &x0,
                    cfg,
                    &outputs,
                )?),
                AnyModel::FlexibleLink(_) => AnySim::FlexibleLink(build_core(
                    typed(&models, |m| match m {
                        AnyModel::FlexibleLink(a) => Some(a),
                        _ => None,
                    })?,
                    nu,
                    &x0,
                    cfg,
                    &outputs,
                )?),
                AnyModel::PlanarChain(_) => AnySim::PlanarChain(build_core(
                    typed(&models, |m| match m {
                        AnyModel::PlanarChain(a) => Some(a),
                        _ => None,
                    })?,
                    nu,
                    &x0,
                    cfg,
                    &outputs,
                )?),
                AnyModel::FlexibleJointArm(_) => AnySim::FlexibleJointArm(build_core(
                    typed(&models, |m| match m {
                        AnyModel::FlexibleJointArm(a) => Some(a),
                        _ => None,
                    })?,
                    nu,
                    &x0,
                    cfg,
                    &outputs,
                )?),
            })
        })?;
        let mut law = match &controller {
            None => None,
            Some(c) => {
                if c.inner.nu() != nu || c.inner.nx() != nx {
                    return Err(value_error(format!(
                        "controller {} has nx = {}, nu = {}; the model has nx = {nx}, nu = {nu}",
                        c.name,
                        c.inner.nx(),
                        c.inner.nu()
                    )));
                }
                if c.inner.has_generalized_force() {
                    return Err(value_error(format!(
                        "controller {} has generalized-force disturbances (channel 2): \
                         the Simulator does not apply them; use fa.rollout",
                        c.name
                    )));
                }
                c.inner.check_batch(n, 1).map_err(param_err)?;
                Some(Law::new(c.inner.clone(), n))
            }
        };
        // A lane-path simulator large enough to step in parallel gets its own thread team:
        // the calling thread steps lane groups alongside the helpers, instead of handing the
        // step to the rayon pool and sleeping until it is woken (the same bits either way).
        if sim_dispatch!(&inner, s => s.uses_lanes())
            && n * control_every * nx >= PARALLEL_WORK_LANES
        {
            let threads = threads.unwrap_or_else(rayon::current_num_threads);
            guard(|| sim_dispatch!(&mut inner, s => s.use_threads(threads)).map_err(param_err))?;
        }
        let ny = sim_dispatch!(&inner, s => s.ny());
        let state = PyArray1::from_vec(py, vec![0.0; n * nx]).reshape([n, nx])?;
        let out = PyArray1::from_vec(py, vec![0.0; n * ny]).reshape([n, ny])?;
        {
            let (mut xs, mut ys) = (state.readwrite(), out.readwrite());
            let (xs, ys) = (xs.as_slice_mut()?, ys.as_slice_mut()?);
            let instances = law.as_mut().map(|l| &mut l.instances()[..]);
            guard(|| {
                sim_dispatch!(&mut inner, s => s.reset(xs, &x0, None, ys, instances))
                    .map_err(param_err)
            })?;
        }
        let sim = Self {
            inner,
            state_view: read_only_view(state.as_any())?,
            outputs_view: read_only_view(out.as_any())?,
            state: state.unbind(),
            outputs: out.unbind(),
            pool,
            law,
            n,
            nx,
            nu,
            ny,
            dt,
            control_every,
        };
        Ok(sim)
    }

    /// Advances every live rollout by one control period under `u (N, nu)` (`(N,)` when
    /// `nu = 1`), or under the built-in controller when `u` is `None`; returns the states (the
    /// read-only live view, or `out` filled with a copy).
    #[pyo3(signature = (u=None, out=None))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        u: Option<&Bound<'py, PyAny>>,
        out: Option<&Bound<'py, PyArray2<f64>>>,
    ) -> PyResult<Py<PyAny>> {
        let (n, nu) = (self.n, self.nu);
        let fast;
        let converted;
        let given: Option<&[f64]> =
            match u {
                None if self.law.is_none() => {
                    return Err(type_error(
                        "u is required: this simulator has no built-in controller",
                    ))
                }
                None => None,
                Some(u) => {
                    // The fast path: a float64 C-contiguous aligned array of the right size (`(N,)`
                    // too when `nu = 1`), read in place. Anything else (an unaligned buffer, say)
                    // numpy copies first.
                    let aligned = |a: &Bound<'py, numpy::PyArrayDyn<f64>>| {
                        a.is_c_contiguous()
                            && (a.data() as usize).is_multiple_of(std::mem::align_of::<f64>())
                    };
                    fast = u
                        .cast::<numpy::PyArrayDyn<f64>>()
                        .ok()
                        .filter(|a| {
                            let shape = a.shape();
                            (shape == [n, nu] || (nu == 1 && shape == [n])) && aligned(a)
                        })
                        .map(|a| a.readonly());
                    match &fast {
                        Some(a) => Some(a.as_slice().map_err(|e| {
                            internal_error(format!("u: not readable in place ({e})"))
                        })?),
                        None => {
                            let (data, shape) = flat_f64(u, "u")?;
                            let ok = (shape.len() == 2 && shape[0] == n && shape[1] == nu)
                                || (nu == 1 && shape.len() == 1 && shape[0] == n);
                            if !ok {
                                return Err(value_error(format!(
                                    "u must have shape ({n}, {nu}), got {shape:?}"
                                )));
                            }
                            converted = data;
                            Some(&converted[..])
                        }
                    }
                }
            };
        {
            let mut xs = self.state.bind(py).readwrite();
            let mut ys = self.outputs.bind(py).readwrite();
            let (xs, ys) = (xs.as_slice_mut()?, ys.as_slice_mut()?);
            let lanes = sim_dispatch!(&self.inner, s => s.uses_lanes());
            let threshold = if lanes && given.is_some() {
                PARALLEL_WORK_LANES
            } else {
                PARALLEL_WORK
            };
            let parallel = n * self.control_every * self.nx >= threshold;
            // The team runs on the calling thread (no pool to enter).
            let team = lanes
                && given.is_some()
                && sim_dispatch!(&self.inner, s => s.team_threads()).is_some();
            let pool = if team { None } else { self.pool.clone() };
            let core = &mut self.inner;
            let mut instances = self.law.as_mut().map(|l| l.instances());
            let mut run = || match given {
                Some(u) => sim_dispatch!(&mut *core, s => s.step(xs, u, ys, parallel)),
                None => {
                    let c = instances.as_deref_mut().expect("checked above");
                    sim_dispatch!(&mut *core, s => s.step_controlled(xs, c, ys, parallel))
                }
            };
            guard(|| {
                if !parallel {
                    run();
                } else {
                    py.detach(|| match &pool {
                        Some(p) => p.install(run),
                        None => run(),
                    });
                }
                Ok(())
            })?;
        }
        match out {
            Some(o) => {
                self.copy_state_into(py, o)?;
                Ok(o.clone().into_any().unbind())
            }
            None => Ok(self.state_view.clone_ref(py)),
        }
    }

    /// Starts all rollouts (or those with `mask[i]`) afresh from `x0 (N, nx)` (finite).
    #[pyo3(signature = (x0, mask=None))]
    fn reset(
        &mut self,
        py: Python<'_>,
        x0: &Bound<'_, PyAny>,
        mask: Option<Vec<bool>>,
    ) -> PyResult<()> {
        let (n, nx) = (self.n, self.nx);
        let (x0, shape) = flat_f64(x0, "x0")?;
        if shape != [n, nx] {
            return Err(value_error(format!(
                "x0 must have shape ({n}, {nx}), got {shape:?}"
            )));
        }
        let mut xs = self.state.bind(py).readwrite();
        let mut ys = self.outputs.bind(py).readwrite();
        let (xs, ys) = (xs.as_slice_mut()?, ys.as_slice_mut()?);
        let core = &mut self.inner;
        let instances = self.law.as_mut().map(|l| &mut l.instances()[..]);
        guard(|| {
            sim_dispatch!(core, s => s.reset(xs, &x0, mask.as_deref(), ys, instances))
                .map_err(param_err)
        })
    }

    /// `(N, nx)` current states: a read-only view, updated in place by `step` and `reset`.
    #[getter]
    fn state(&self, py: Python<'_>) -> Py<PyAny> {
        self.state_view.clone_ref(py)
    }

    /// Copies the states into `out (N, nx)` (float64, C-contiguous).
    fn copy_state_into(&self, py: Python<'_>, out: &Bound<'_, PyArray2<f64>>) -> PyResult<()> {
        if out.shape() != [self.n, self.nx] {
            return Err(value_error(format!(
                "out must have shape ({}, {}), got {:?}",
                self.n,
                self.nx,
                out.shape()
            )));
        }
        let mut o = out
            .try_readwrite()
            .map_err(|e| value_error(format!("out: {e}")))?;
        let o = o
            .as_slice_mut()
            .map_err(|e| value_error(format!("out: {e}")))?;
        o.copy_from_slice(self.state.bind(py).readonly().as_slice()?);
        Ok(())
    }

    /// `(N, ny)` outputs at the current states (NaN for a failed rollout): a read-only view.
    #[getter]
    fn outputs(&self, py: Python<'_>) -> Py<PyAny> {
        self.outputs_view.clone_ref(py)
    }

    /// The `ny` output labels.
    #[getter]
    fn output_names(&self) -> Vec<String> {
        sim_dispatch!(&self.inner, s => s.output_labels().to_vec())
    }

    /// `(N,)` status codes (uint8, the order of `flexarm.rollout.STATUS_NAMES`).
    #[getter]
    fn status<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u8>> {
        let codes: Vec<u8> = (0..self.n).map(|i| self.status_of(i).code as u8).collect();
        PyArray1::from_vec(py, codes)
    }

    /// `(N,)` sample index since the last reset at which each rollout stopped (-1 if live).
    #[getter]
    fn fail_step<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        let steps: Vec<i64> = (0..self.n)
            .map(|i| {
                let s = self.status_of(i);
                if s.code as u8 == 0 {
                    -1
                } else {
                    s.step as i64
                }
            })
            .collect();
        PyArray1::from_vec(py, steps)
    }

    /// `(N,)` sample intervals each rollout has advanced since its last reset.
    #[getter]
    fn steps_taken<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        let steps: Vec<i64> = (0..self.n)
            .map(|i| sim_dispatch!(&self.inner, s => s.steps_taken(i)) as i64)
            .collect();
        PyArray1::from_vec(py, steps)
    }

    #[getter]
    fn n(&self) -> usize {
        self.n
    }
    #[getter]
    fn nx(&self) -> usize {
        self.nx
    }
    #[getter]
    fn nu(&self) -> usize {
        self.nu
    }
    #[getter]
    fn ny(&self) -> usize {
        self.ny
    }
    /// Sample interval (s).
    #[getter]
    fn dt(&self) -> f64 {
        self.dt
    }
    #[getter]
    fn control_every(&self) -> usize {
        self.control_every
    }
    /// Whether `step()` without `u` runs a built-in controller.
    #[getter]
    fn has_controller(&self) -> bool {
        self.law.is_some()
    }

    fn __repr__(&self) -> String {
        format!(
            "<flexarm native simulator: N={}, nx={}, nu={}, dt={}, control_every={}>",
            self.n, self.nx, self.nu, self.dt, self.control_every
        )
    }
}

impl Simulator {
    fn status_of(&self, i: usize) -> RolloutStatus {
        sim_dispatch!(&self.inner, s => s.status(i))
    }
}
