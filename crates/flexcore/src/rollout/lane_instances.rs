//! Any controller in the SIMD lane driver: lane `l` runs its own scalar
//! [`ControllerInstance`], while the plant advances in lanes.
//!
//! The law of a group resets lane `l`'s instance with the lane's rollout index and initial
//! state, then at every control period transposes the lane's state out of the lanes, calls the
//! instance with the same `k`, `t`, state and input buffer as `run_one` would, and transposes
//! its input back. The instance sees what it sees on the scalar path and the model kernels are
//! bit-identical to the scalar dynamics, so a rollout gives the same bits on either path.
//! Stopped lanes are not called (the scalar path calls no controller after a failure), padding
//! lanes copy the input of the rollout they repeat (their state is the same bits).
//!
//! The instances are made once per worker (`W` of them, with their own buffers), so the step
//! loop allocates nothing beyond what the instances themselves do (nothing, by the
//! `ControllerInstance` contract). A controller that gives a generalized force
//! (`Controller::has_generalized_force`) does not qualify: the lane kernels take no force.

use super::lane_control::{LaneController, LaneLaw};
use crate::control::{Controller, ControllerInstance};
use crate::simd::Lanes;

/// A controller run per lane through its own instances (see the module docs).
pub(super) struct PerLaneInstances<'d>(pub(super) &'d dyn Controller);

/// A worker's `width` instances and one lane's state `(nx,)` and input `(nu,)`, transposed.
pub(super) struct InstanceWorker<'c> {
    instances: Vec<Box<dyn ControllerInstance + 'c>>,
    x: Vec<f64>,
    u: Vec<f64>,
}

/// The law of one group: the worker's instances, reset for the group's rollouts.
pub(super) struct InstanceLaw<'a, 'c> {
    worker: &'a mut InstanceWorker<'c>,
    /// Lanes `distinct..W` are padding: copies of lane `distinct - 1`.
    distinct: usize,
}

impl<const W: usize> LaneLaw<W> for InstanceLaw<'_, '_> {
    #[inline(always)]
    fn control(&mut self, k: usize, t: f64, live: &[bool; W], x: &[Lanes<W>], u: &mut [Lanes<W>]) {
        let InstanceWorker {
            instances,
            x: xl,
            u: ul,
        } = &mut *self.worker;
        for l in 0..self.distinct {
            if !live[l] {
                continue;
            }
            for (v, lanes) in xl.iter_mut().zip(x) {
                *v = lanes.0[l];
            }
            // The lane's held input, as `run_one` passes its input buffer.
            for (v, lanes) in ul.iter_mut().zip(u.iter()) {
                *v = lanes.0[l];
            }
            instances[l].control(k, t, xl, ul);
            for (lanes, v) in u.iter_mut().zip(ul.iter()) {
                lanes.0[l] = *v;
            }
        }
        let last = self.distinct - 1;
        for lanes in u.iter_mut() {
            for l in self.distinct..W {
                lanes.0[l] = lanes.0[last];
            }
        }
    }
}

impl<'d> LaneController for PerLaneInstances<'d> {
    type Worker<'c>
        = InstanceWorker<'c>
    where
        Self: 'c;
    type Law<'a, 'c: 'a, const W: usize>
        = InstanceLaw<'a, 'c>
    where
        Self: 'c;

    fn nu(&self) -> usize {
        self.0.nu()
    }

    fn scratch_lanes(&self) -> usize {
        0
    }

    fn worker(&self, width: usize) -> InstanceWorker<'_> {
        InstanceWorker {
            instances: (0..width).map(|_| self.0.instance()).collect(),
            x: vec![0.0; self.0.nx()],
            u: vec![0.0; self.0.nu()],
        }
    }

    fn load<'a, 'c: 'a, const W: usize>(
        &'a self,
        rollouts: [usize; W],
        x0: &[Lanes<W>],
        _: &'a mut [Lanes<W>],
        worker: &'a mut InstanceWorker<'c>,
    ) -> InstanceLaw<'a, 'c> {
        let distinct = 1 + (1..W).filter(|&l| rollouts[l] != rollouts[l - 1]).count();
        let InstanceWorker { instances, x, .. } = &mut *worker;
        for l in 0..distinct {
            for (v, lanes) in x.iter_mut().zip(x0) {
                *v = lanes.0[l];
            }
            instances[l].reset(rollouts[l], x);
        }
        InstanceLaw { worker, distinct }
    }
}
