//! Combinators: saturation of any controller, and switching between two controllers (latched,
//! or recoverable with a hysteresis region).

// Index loops read as the matrix algebra they implement.
#![allow(clippy::needless_range_loop)]

use super::linalg::{check_finite_all, check_len, check_limits, matrix};
use super::wrapper::{Inner, Wrapper, WrapperState};
use super::{saturate, wrap_angle, ControlFault, Controller, ControllerInstance};
use crate::error::{require_non_negative, ParamError};
use nalgebra::DMatrix;
use std::sync::Arc;

/// `u = clamp(inner(x), u_min, u_max)` elementwise (N m).
#[derive(Clone)]
pub struct Saturated {
    inner: Arc<dyn Controller>,
    lower: Vec<f64>,
    upper: Vec<f64>,
}

impl Saturated {
    /// Limits `(nu,)` each; `u_min <= u_max`, no NaN (use +-inf for an open side).
    pub fn new(
        inner: Arc<dyn Controller>,
        u_min: Vec<f64>,
        u_max: Vec<f64>,
    ) -> Result<Self, ParamError> {
        check_limits(&u_min, &u_max, inner.nu())?;
        Ok(Self {
            inner,
            lower: u_min,
            upper: u_max,
        })
    }

    /// `|u_i| <= u_max` for every input; `u_max >= 0` (N m).
    pub fn symmetric(inner: Arc<dyn Controller>, u_max: f64) -> Result<Self, ParamError> {
        require_non_negative("u_max", u_max)?;
        let nu = inner.nu();
        Self::new(inner, vec![-u_max; nu], vec![u_max; nu])
    }
}

/// A [`Saturated`] instance's state (its limits).
pub struct SaturatedState<'a> {
    lower: &'a [f64],
    upper: &'a [f64],
}

impl WrapperState for SaturatedState<'_> {
    fn control(&mut self, inner: &mut Inner, k: usize, t: f64, x: &[f64], u: &mut [f64]) {
        inner.control(k, t, x, u);
        // NaN stays NaN through clamp, so faults that output NaN still stop the rollout.
        saturate(u, self.lower, self.upper);
    }
}

impl Wrapper for Saturated {
    fn inner(&self) -> &dyn Controller {
        &*self.inner
    }
    type State<'a> = SaturatedState<'a>;
    fn state(&self) -> SaturatedState<'_> {
        SaturatedState {
            lower: &self.lower,
            upper: &self.upper,
        }
    }
    fn lane_form(&self) -> Option<super::LaneForm> {
        // The clamps fold into the inner lane law's (same bits where the intervals overlap).
        self.inner
            .lane_form()?
            .then_clamped(&self.lower, &self.upper)
    }
}

/// The region in which [`Switching`] hands over. Errors `e_i = x_i - center_i` are wrapped to
/// `[-pi, pi)` where `wrap[i]`.
#[derive(Debug, Clone, PartialEq)]
pub enum SwitchCondition {
    /// `sum_i (e_i / scale_i)^2 <= 1` (a wrapped, axis-aligned ellipsoid; `scale_i > 0` in the
    /// units of `x_i`, `+inf` to ignore a component).
    Ball {
        center: Vec<f64>,
        scale: Vec<f64>,
        wrap: Vec<bool>,
    },
    /// `e^T P e <= level` with `P` `(nx, nx)` (e.g. the LQR cost-to-go matrix: a sublevel set
    /// of the balance controller's Lyapunov function).
    Quadratic {
        center: Vec<f64>,
        p: DMatrix<f64>,
        wrap: Vec<bool>,
        level: f64,
    },
}

impl SwitchCondition {
    /// Checked [`SwitchCondition::Ball`].
    pub fn ball(center: Vec<f64>, scale: Vec<f64>, wrap: Vec<bool>) -> Result<Self, ParamError> {
        // `wrap` comes with the model (one flag per state), so it gives the model's nx.
        let nx = wrap.len();
        check_len("center", center.len(), nx, "the model's shape (nx,)")?;
        check_finite_all("center", &center)?;
        check_len("scale", scale.len(), nx, "shape (nx,)")?;
        if let Some(i) = scale.iter().position(|s| s.is_nan() || *s <= 0.0) {
            return Err(ParamError::new(
                format!("scale[{i}]"),
                scale[i],
                "> 0 (inf allowed)",
            ));
        }
        Ok(Self::Ball {
            center,
            scale,
            wrap,
        })
    }

    /// Checked [`SwitchCondition::Quadratic`]; `p` row-major `(nx, nx)`, `level >= 0`.
    pub fn quadratic(
        center: Vec<f64>,
        p: Vec<f64>,
        wrap: Vec<bool>,
        level: f64,
    ) -> Result<Self, ParamError> {
        let nx = wrap.len();
        check_len("center", center.len(), nx, "the model's shape (nx,)")?;
        check_finite_all("center", &center)?;
        let p = matrix("P", &p, nx, nx)?;
        require_non_negative("level", level)?;
        Ok(Self::Quadratic {
            center,
            p,
            wrap,
            level,
        })
    }

    fn nx(&self) -> usize {
        match self {
            Self::Ball { center, .. } | Self::Quadratic { center, .. } => center.len(),
        }
    }

    /// Whether `x` is inside the region (allocation-free).
    pub fn holds(&self, x: &[f64]) -> bool {
        let err = |center: &[f64], wrap: &[bool], i: usize| {
            let e = x[i] - center[i];
            if wrap[i] {
                wrap_angle(e)
            } else {
                e
            }
        };
        match self {
            Self::Ball {
                center,
                scale,
                wrap,
            } => {
                let mut s = 0.0;
                for i in 0..center.len() {
                    let r = err(center, wrap, i) / scale[i];
                    s += r * r;
                }
                s <= 1.0
            }
            Self::Quadratic {
                center,
                p,
                wrap,
                level,
            } => {
                let n = center.len();
                let mut s = 0.0;
                for i in 0..n {
                    let ei = err(center, wrap, i);
                    for j in 0..n {
                        s += ei * p[(i, j)] * err(center, wrap, j);
                    }
                }
                s <= *level
            }
        }
    }
}

/// `first` until the state enters `condition`, then `second`.
///
/// Latched ([`Switching::new`]): `second` for the rest of the rollout. Recoverable
/// ([`Switching::with_leave`]): the region is checked again at every call, and when the state
/// leaves the larger region `leave` the law goes back to `first` (reset with the state at the
/// hand-back), to hand over again when the state enters `condition` again. `leave` should
/// contain `condition` (hysteresis: between the two boundaries the current law stays, so the
/// law does not chatter on one boundary). `second` is reset with the state at each switch and
/// then called with the global control step and time.
#[derive(Clone)]
pub struct Switching {
    first: Arc<dyn Controller>,
    second: Arc<dyn Controller>,
    condition: SwitchCondition,
    leave: Option<SwitchCondition>,
}

impl Switching {
    pub fn new(
        first: Arc<dyn Controller>,
        second: Arc<dyn Controller>,
        condition: SwitchCondition,
    ) -> Result<Self, ParamError> {
        if first.nx() != second.nx() || first.nu() != second.nu() {
            return Err(ParamError::new(
                "second",
                format!("nx = {}, nu = {}", second.nx(), second.nu()),
                format!("nx = {}, nu = {} (as first)", first.nx(), first.nu()),
            ));
        }
        check_len(
            "condition",
            condition.nx(),
            first.nx(),
            "a region in the state space (nx)",
        )?;
        Ok(Self {
            first,
            second,
            condition,
            leave: None,
        })
    }

    /// Recoverable switching: back to `first` whenever the state is outside `leave` while
    /// `second` runs (see the type's docs).
    pub fn with_leave(mut self, leave: SwitchCondition) -> Result<Self, ParamError> {
        check_len(
            "leave",
            leave.nx(),
            self.first.nx(),
            "a region in the state space (nx)",
        )?;
        self.leave = Some(leave);
        Ok(self)
    }

    /// The region `second` hands back outside of, if recoverable.
    pub fn leave(&self) -> Option<&SwitchCondition> {
        self.leave.as_ref()
    }
}

struct SwitchingInstance<'a> {
    owner: &'a Switching,
    first: Box<dyn ControllerInstance + 'a>,
    second: Box<dyn ControllerInstance + 'a>,
    rollout: usize,
    switched: bool,
}

impl ControllerInstance for SwitchingInstance<'_> {
    fn reset(&mut self, rollout: usize, x0: &[f64]) {
        self.rollout = rollout;
        self.switched = false;
        self.first.reset(rollout, x0);
        self.second.reset(rollout, x0);
    }
    fn control(&mut self, k: usize, t: f64, x: &[f64], u: &mut [f64]) {
        if self.switched {
            if let Some(leave) = &self.owner.leave {
                if !leave.holds(x) {
                    self.switched = false;
                    self.first.reset(self.rollout, x);
                }
            }
        } else if self.owner.condition.holds(x) {
            self.switched = true;
            self.second.reset(self.rollout, x);
        }
        if self.switched {
            self.second.control(k, t, x, u);
        } else {
            self.first.control(k, t, x, u);
        }
    }
    fn fault(&self) -> Option<ControlFault> {
        self.first.fault().or(self.second.fault())
    }
}

impl Controller for Switching {
    fn nx(&self) -> usize {
        self.first.nx()
    }
    fn nu(&self) -> usize {
        self.first.nu()
    }
    fn instance(&self) -> Box<dyn ControllerInstance + '_> {
        Box::new(SwitchingInstance {
            owner: self,
            first: self.first.instance(),
            second: self.second.instance(),
            rollout: 0,
            switched: false,
        })
    }
    fn check_batch(&self, n: usize, steps: usize) -> Result<(), ParamError> {
        self.first.check_batch(n, steps)?;
        self.second.check_batch(n, steps)
    }
}

use super::registry::{Built, KindSpec, ParamSpec, ParamType, Params, U_MAX, U_MIN};

/// Registry description of [`Saturated`].
pub const SATURATED: KindSpec = KindSpec {
    name: "saturated",
    doc: "u = clamp(inner(x), u_min, u_max) elementwise.",
    needs_model: false,
    params: &[
        ParamSpec::new(
            "inner",
            ParamType::Controller,
            "",
            "the controller whose output is limited",
        ),
        U_MAX,
        U_MIN,
    ],
};

/// Builds [`SATURATED`].
pub fn build_saturated(p: &Params) -> Result<Built, ParamError> {
    let inner = p.controller("inner")?;
    let (u_min, u_max) = p.input_limits(inner.nu())?;
    Ok(Built::new(Saturated::new(inner, u_min, u_max)?))
}

/// Registry description of [`Switching`].
pub const SWITCHING: KindSpec = KindSpec {
    name: "switching",
    doc: "first until the state enters condition, then second: for the rest of the rollout \
          (latched) or, with leave, until the state leaves that larger region (recoverable, \
          with hysteresis); each law is reset with the state at its switch.",
    needs_model: false,
    params: &[
        ParamSpec::new(
            "first",
            ParamType::Controller,
            "",
            "the controller until the switch",
        ),
        ParamSpec::new(
            "second",
            ParamType::Controller,
            "",
            "the controller from the switch on",
        ),
        ParamSpec::new("condition", ParamType::Region, "", "where to hand over"),
        ParamSpec::new(
            "leave",
            ParamType::Region,
            "",
            "where second hands back to first when the state leaves it (containing \
             condition); latched where omitted",
        )
        .optional(),
    ],
};

/// Builds [`SWITCHING`].
pub fn build_switching(p: &Params) -> Result<Built, ParamError> {
    let switching = Switching::new(
        p.controller("first")?,
        p.controller("second")?,
        p.region("condition")?,
    )?;
    Ok(Built::new(if p.has("leave") {
        switching.with_leave(p.region("leave")?)?
    } else {
        switching
    }))
}
