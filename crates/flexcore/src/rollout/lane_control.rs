//! The controller side of the SIMD lane driver: a law evaluated for `W` rollouts at once from
//! the lane state, the laws that qualify, and the test that picks them.
//!
//! Two laws run in lanes, each mirroring `StateFeedback::evaluate` operation for operation (so
//! a rollout's inputs are the same bits on either path):
//!
//! * one [`StateFeedback`] shared by every rollout (its gains splatted over the lanes), and
//! * a population of state feedbacks ([`PopulationFeedback`]): lane `l` runs the member of its
//!   rollout, so each lane gathers its own gain, reference, feedforward and limits (once per
//!   group, not per step). A tuning generation is one: every candidate a saturated state
//!   feedback (`Saturated`'s lane form folds its limits into the law's clamp).
//!
//! A population of MLPs is in `lane_mlp`; any other controller runs per lane through its own
//! scalar instances (`lane_instances`). [`lane_law_of`] picks the form for a population.

// Index loops on purpose: they mirror the scalar code line for line (same operation order).
#![allow(clippy::needless_range_loop)]

use super::lane_mlp::PopulationMlp;
use crate::control::{Controller, LaneForm, StateFeedback};
use crate::simd::Lanes;

/// A law over `W` lanes, loaded for one group of rollouts.
pub(super) trait LaneLaw<const W: usize> {
    /// `u` (`nu` lanes) from the state `x` (`nx` lanes) of the group's rollouts at control
    /// step `k`, time `t` (s), as the scalar path calls `ControllerInstance::control`. Lanes
    /// not `live` (stopped) may be left as they are: their inputs are no longer used.
    fn control(&mut self, k: usize, t: f64, live: &[bool; W], x: &[Lanes<W>], u: &mut [Lanes<W>]);
}

/// A controller the lane driver can evaluate in lanes.
pub(super) trait LaneController: Sync {
    /// Per-worker state its laws reuse from group to group (made once per worker, borrowing
    /// the controller for `'c`).
    type Worker<'c>
    where
        Self: 'c;

    /// The law of one group, borrowing its per-lane data from worker scratch and the worker.
    type Law<'a, 'c: 'a, const W: usize>: LaneLaw<W>
    where
        Self: 'c;

    /// Input size.
    fn nu(&self) -> usize;

    /// Lanes of worker scratch [`load`](Self::load) takes.
    fn scratch_lanes(&self) -> usize;

    /// The worker state for groups of `width` lanes.
    fn worker(&self, width: usize) -> Self::Worker<'_>;

    /// The law for the group whose lane `l` is study rollout `rollouts[l]` (padding lanes
    /// repeat the last rollout) starting from `x0` (`nx` lanes), `scratch`:
    /// [`scratch_lanes`](Self::scratch_lanes) lanes.
    fn load<'a, 'c: 'a, const W: usize>(
        &'a self,
        rollouts: [usize; W],
        x0: &[Lanes<W>],
        scratch: &'a mut [Lanes<W>],
        worker: &'a mut Self::Worker<'c>,
    ) -> Self::Law<'a, 'c, W>;
}

/// `u = clamp(u_ff - K (x - x_ref))` lane by lane with one law for all lanes; mirrors
/// `StateFeedback::evaluate`.
pub(super) struct SharedFeedback<'a>(&'a StateFeedback);

impl<const W: usize> LaneLaw<W> for SharedFeedback<'_> {
    #[inline(always)]
    fn control(&mut self, _: usize, _: f64, _: &[bool; W], x: &[Lanes<W>], u: &mut [Lanes<W>]) {
        let ctrl = self.0;
        let nx = x.len();
        for r in 0..u.len() {
            let row = &ctrl.gain[r * nx..(r + 1) * nx];
            let mut acc = Lanes::splat(ctrl.u_ff[r]);
            for i in 0..nx {
                let mut e = x[i] - Lanes::splat(ctrl.x_ref[i]);
                if ctrl.wrap[i] {
                    e = e.wrap_angle();
                }
                acc -= Lanes::splat(row[i]) * e;
            }
            u[r] = acc.clamp(ctrl.u_min[r], ctrl.u_max[r]);
        }
    }
}

impl LaneController for StateFeedback {
    type Worker<'c> = ();
    type Law<'a, 'c: 'a, const W: usize> = SharedFeedback<'a>;

    fn nu(&self) -> usize {
        self.nu
    }

    fn scratch_lanes(&self) -> usize {
        0
    }

    fn worker(&self, _: usize) {}

    #[inline(always)]
    fn load<'a, 'c: 'a, const W: usize>(
        &'a self,
        _: [usize; W],
        _: &[Lanes<W>],
        _: &'a mut [Lanes<W>],
        _: &'a mut (),
    ) -> Self::Law<'a, 'c, W> {
        SharedFeedback(self)
    }
}

/// A population whose members are all state feedback with the same angle wrapping: rollout
/// `r` runs `members[member_of(r)]`, as `Population` does on the scalar path.
pub(super) struct PopulationFeedback {
    members: Vec<StateFeedback>,
    per_member: usize,
    nx: usize,
    nu: usize,
    wrap: Vec<bool>,
}

impl PopulationFeedback {
    /// The lane form of `members` (each driving `per_member` consecutive rollouts) if each is
    /// a state feedback and all wrap the same state components; `None` otherwise.
    pub(super) fn of(members: &[LaneForm], per_member: usize) -> Option<Self> {
        let members: Vec<StateFeedback> = members
            .iter()
            .map(|m| match m {
                LaneForm::Feedback(f) => Some(f.clone()),
                LaneForm::Mlp(_) => None,
            })
            .collect::<Option<_>>()?;
        let first = members.first()?;
        let (nx, nu, wrap) = (first.nx, first.nu, first.wrap.clone());
        if members.iter().any(|m| m.wrap != wrap) {
            return None;
        }
        Some(Self {
            members,
            per_member,
            nx,
            nu,
            wrap,
        })
    }

    /// A member, for the model kernels' tests of sizes (all members share `nx` and `nu`).
    pub(super) fn representative(&self) -> &StateFeedback {
        &self.members[0]
    }

    #[inline(always)]
    fn member_of(&self, rollout: usize) -> &StateFeedback {
        &self.members[(rollout / self.per_member).min(self.members.len() - 1)]
    }
}

/// [`PopulationFeedback`]'s law for one group: each lane's gain `(nu, nx)`, reference `(nx,)`,
/// feedforward and limits `(nu,)` gathered into lanes.
pub(super) struct PerLaneFeedback<'a, const W: usize> {
    gain: &'a [Lanes<W>],
    x_ref: &'a [Lanes<W>],
    u_ff: &'a [Lanes<W>],
    u_min: &'a [Lanes<W>],
    u_max: &'a [Lanes<W>],
    wrap: &'a [bool],
}

/// `f64::clamp` lane by lane with per-lane bounds (the same comparisons in the same order).
#[inline(always)]
fn clamp_lanes<const W: usize>(x: Lanes<W>, lo: Lanes<W>, hi: Lanes<W>) -> Lanes<W> {
    let x = x.simd_lt(lo).select(lo, x);
    x.simd_gt(hi).select(hi, x)
}

impl<const W: usize> LaneLaw<W> for PerLaneFeedback<'_, W> {
    #[inline(always)]
    fn control(&mut self, _: usize, _: f64, _: &[bool; W], x: &[Lanes<W>], u: &mut [Lanes<W>]) {
        let nx = x.len();
        for r in 0..u.len() {
            let row = &self.gain[r * nx..(r + 1) * nx];
            let mut acc = self.u_ff[r];
            for i in 0..nx {
                let mut e = x[i] - self.x_ref[i];
                if self.wrap[i] {
                    e = e.wrap_angle();
                }
                acc -= row[i] * e;
            }
            u[r] = clamp_lanes(acc, self.u_min[r], self.u_max[r]);
        }
    }
}

/// Hands out the first `len` lanes of `scratch`, lane `l` of component `k` being
/// `f(member of lane l)[k]`; `scratch` keeps the rest. Shared by the population laws (state
/// feedback here, MLPs in `lane_mlp`).
#[inline(always)]
pub(super) fn gather<'a, T, const W: usize>(
    scratch: &mut &'a mut [Lanes<W>],
    members: &[&T; W],
    len: usize,
    f: impl Fn(&T) -> &[f64],
) -> &'a [Lanes<W>] {
    let (out, rest) = std::mem::take(scratch).split_at_mut(len);
    for (k, v) in out.iter_mut().enumerate() {
        *v = Lanes::new(std::array::from_fn(|l| f(members[l])[k]));
    }
    *scratch = rest;
    out
}

impl LaneController for PopulationFeedback {
    type Worker<'c> = ();
    type Law<'a, 'c: 'a, const W: usize> = PerLaneFeedback<'a, W>;

    fn nu(&self) -> usize {
        self.nu
    }

    fn scratch_lanes(&self) -> usize {
        self.nu * self.nx + self.nx + 3 * self.nu
    }

    fn worker(&self, _: usize) {}

    #[inline(always)]
    fn load<'a, 'c: 'a, const W: usize>(
        &'a self,
        rollouts: [usize; W],
        _: &[Lanes<W>],
        mut scratch: &'a mut [Lanes<W>],
        _: &'a mut (),
    ) -> Self::Law<'a, 'c, W> {
        let members = rollouts.map(|r| self.member_of(r));
        let (nx, nu) = (self.nx, self.nu);
        let s = &mut scratch;
        PerLaneFeedback {
            gain: gather(s, &members, nu * nx, |m| &m.gain),
            x_ref: gather(s, &members, nx, |m| &m.x_ref),
            u_ff: gather(s, &members, nu, |m| &m.u_ff),
            u_min: gather(s, &members, nu, |m| &m.u_min),
            u_max: gather(s, &members, nu, |m| &m.u_max),
            wrap: &self.wrap,
        }
    }
}

/// The lane law of a population: every member a state feedback, or every member an MLP.
pub(super) enum PopulationLaw {
    Feedback(PopulationFeedback),
    Mlp(PopulationMlp),
}

/// The lane law of `controller` if it is a population whose members all have one lane form
/// of one kind and shape (see [`PopulationFeedback::of`], [`PopulationMlp::of`]).
pub(super) fn lane_law_of(controller: &dyn Controller) -> Option<PopulationLaw> {
    let population = controller.as_population()?;
    let forms: Vec<LaneForm> = population
        .members()
        .iter()
        .map(|m| m.lane_form())
        .collect::<Option<_>>()?;
    let per = population.rollouts_per_member();
    PopulationFeedback::of(&forms, per)
        .map(PopulationLaw::Feedback)
        .or_else(|| PopulationMlp::of(&forms, per).map(PopulationLaw::Mlp))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::population::Population;
    use crate::control::{Saturated, ZeroInput};
    use std::sync::Arc;

    fn feedback(wrap: bool) -> StateFeedback {
        StateFeedback::new(
            2,
            1,
            vec![1.0, 0.5],
            vec![0.0; 2],
            vec![0.0],
            vec![-2.0],
            vec![3.0],
            vec![wrap, false],
        )
        .unwrap()
    }

    fn saturated(wrap: bool) -> Arc<dyn Controller> {
        Arc::new(Saturated::symmetric(Arc::new(feedback(wrap)), 1.0).unwrap())
    }

    fn forms(members: &[Arc<dyn Controller>]) -> Vec<LaneForm> {
        members.iter().map(|m| m.lane_form().unwrap()).collect()
    }

    /// The tests in `tests/flexcore/lanes_population.rs` compare populations of (saturated)
    /// state feedbacks and MLPs with the scalar engine; here, that such populations take the
    /// lanes and others do not.
    #[test]
    fn populations_of_lane_laws_take_the_lanes_and_others_do_not() {
        let p = Population::new(vec![saturated(false), Arc::new(feedback(false))], 2).unwrap();
        let Some(PopulationLaw::Feedback(lanes)) = lane_law_of(&p) else {
            panic!("a population of state feedbacks");
        };
        assert_eq!((lanes.nx, lanes.nu, lanes.per_member), (2, 1, 2));
        assert_eq!(lanes.members[0].u_min, [-1.0]);
        assert_eq!(lanes.members[0].u_max, [1.0]);
        // Members wrapping different components, a member with no lane form, a member
        // saturated into a disjoint interval, or no population at all stay on the scalar path.
        let mixed = [saturated(false), saturated(true)];
        assert!(PopulationFeedback::of(&forms(&mixed), 1).is_none());
        let zero = Population::new(vec![saturated(false), Arc::new(ZeroInput::new(2, 1))], 1);
        assert!(lane_law_of(&zero.unwrap()).is_none());
        let far = Saturated::new(Arc::new(feedback(false)), vec![5.0], vec![6.0]).unwrap();
        let disjoint = Population::new(vec![saturated(false), Arc::new(far)], 1).unwrap();
        assert!(lane_law_of(&disjoint).is_none());
        assert!(lane_law_of(&feedback(false)).is_none());
    }
}
