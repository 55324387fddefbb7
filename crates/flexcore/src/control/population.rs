//! A population of controllers in one batch: rollout `i` is driven by member
//! `i / rollouts_per_member`, so a tuner evaluates a whole generation of candidate parameters
//! (each on the same set of plants) in one batch rollout call.
//!
//! Each worker's instance holds one instance of every member (made once, in `instance`), so
//! `reset` only picks the member and `control` forwards to it without allocating. The member
//! sees the rollout's index in the whole batch (so per-rollout noise streams stay distinct).

use super::registry::{Built, KindSpec, ParamSpec, ParamType, Params};
use super::{Controller, ControllerInstance};
use crate::error::ParamError;
use std::sync::Arc;

/// Members sharing `nx` and `nu`, each for `per_member` consecutive rollouts.
pub struct Population {
    members: Vec<Arc<dyn Controller>>,
    per_member: usize,
}

impl Population {
    pub fn new(members: Vec<Arc<dyn Controller>>, per_member: usize) -> Result<Self, ParamError> {
        let Some(first) = members.first() else {
            return Err(ParamError::new(
                "members",
                "empty",
                "at least one controller",
            ));
        };
        if per_member == 0 {
            return Err(ParamError::new("rollouts_per_member", 0, "an integer >= 1"));
        }
        let (nx, nu) = (first.nx(), first.nu());
        for (i, m) in members.iter().enumerate() {
            if m.nx() != nx || m.nu() != nu {
                return Err(ParamError::new(
                    format!("members[{i}]"),
                    format!("nx = {}, nu = {}", m.nx(), m.nu()),
                    format!("the sizes of members[0] (nx = {nx}, nu = {nu})"),
                ));
            }
        }
        Ok(Self {
            members,
            per_member,
        })
    }

    /// The members, in order.
    pub fn members(&self) -> &[Arc<dyn Controller>] {
        &self.members
    }

    /// Consecutive rollouts per member.
    pub fn rollouts_per_member(&self) -> usize {
        self.per_member
    }

    /// The index of the member driving rollout `rollout` (its index in the whole study).
    #[inline]
    pub fn member_of(&self, rollout: usize) -> usize {
        (rollout / self.per_member).min(self.members.len() - 1)
    }
}

struct PopulationInstance<'a> {
    owner: &'a Population,
    members: Vec<Box<dyn ControllerInstance + 'a>>,
    active: usize,
}

impl ControllerInstance for PopulationInstance<'_> {
    fn reset(&mut self, rollout: usize, x0: &[f64]) {
        self.active = self.owner.member_of(rollout);
        self.members[self.active].reset(rollout, x0);
    }
    fn control(&mut self, k: usize, t: f64, x: &[f64], u: &mut [f64]) {
        self.members[self.active].control(k, t, x, u);
    }
    fn fault(&self) -> Option<super::ControlFault> {
        self.members[self.active].fault()
    }
    fn generalized_force(&self) -> Option<&[f64]> {
        self.members[self.active].generalized_force()
    }
}

impl Controller for Population {
    fn nx(&self) -> usize {
        self.members[0].nx()
    }
    fn nu(&self) -> usize {
        self.members[0].nu()
    }
    fn instance(&self) -> Box<dyn ControllerInstance + '_> {
        Box::new(PopulationInstance {
            owner: self,
            members: self.members.iter().map(|m| m.instance()).collect(),
            active: 0,
        })
    }
    fn as_population(&self) -> Option<&Population> {
        Some(self)
    }
    /// Any member's generalized force reaches the dynamics (the batch engine then runs the
    /// population on its scalar path: the lane kernels take no force).
    fn has_generalized_force(&self) -> bool {
        self.members.iter().any(|m| m.has_generalized_force())
    }
    fn check_batch(&self, n_rollouts: usize, n_control_steps: usize) -> Result<(), ParamError> {
        let want = self.members.len() * self.per_member;
        if n_rollouts != want {
            return Err(ParamError::new(
                "N",
                n_rollouts,
                format!(
                    "{want} rollouts ({} members x rollouts_per_member = {})",
                    self.members.len(),
                    self.per_member
                ),
            ));
        }
        for m in &self.members {
            m.check_batch(n_rollouts, n_control_steps)?;
        }
        Ok(())
    }
}

/// Registry description of [`Population`].
pub const POPULATION: KindSpec = KindSpec {
    name: "population",
    doc: "Rollout i is driven by members[i // rollouts_per_member]: a generation of candidates in one batch.",
    needs_model: false,
    params: &[
        ParamSpec::new(
            "members",
            ParamType::Controllers,
            "",
            "native controllers with equal nx and nu",
        ),
        ParamSpec::new(
            "rollouts_per_member",
            ParamType::Count,
            "",
            "consecutive rollouts per member (the batch has len(members) x this)",
        ),
    ],
};

/// Builds [`POPULATION`].
pub fn build_population(p: &Params) -> Result<Built, ParamError> {
    let c = Population::new(
        p.controllers("members")?,
        p.count("rollouts_per_member")? as usize,
    )?;
    Ok(Built::new(c))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::{Channel, Disturbance, Disturbed, Signal, ZeroInput};

    /// A population built in Rust (the registry refuses forced members, naming them) passes
    /// on the active member's generalized force, so the batch engine applies it.
    #[test]
    fn the_active_members_generalized_force_is_the_populations() {
        let forced = Disturbed::new(
            Arc::new(ZeroInput::new(4, 1)),
            vec![Disturbance {
                channel: Channel::Coordinate,
                index: 1,
                signal: Signal::Step {
                    t_on: 0.0,
                    amplitude: 2.5,
                },
            }],
            0,
        )
        .unwrap();
        let members: Vec<Arc<dyn Controller>> =
            vec![Arc::new(ZeroInput::new(4, 1)), Arc::new(forced)];
        let population = Population::new(members, 2).unwrap();
        assert!(population.has_generalized_force());
        let mut inst = population.instance();
        let mut u = [0.0];
        for (rollout, want) in [
            (0, None),
            (1, None),
            (2, Some([0.0, 2.5])),
            (3, Some([0.0, 2.5])),
        ] {
            inst.reset(rollout, &[0.0; 4]);
            inst.control(0, 0.0, &[0.0; 4], &mut u);
            assert_eq!(inst.generalized_force(), want.as_ref().map(|f| &f[..]));
        }
        let unforced: Vec<Arc<dyn Controller>> = vec![Arc::new(ZeroInput::new(4, 1))];
        assert!(!Population::new(unforced, 1)
            .unwrap()
            .has_generalized_force());
    }
}
