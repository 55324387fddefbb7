//! Controllers without a SIMD law on the lane path (`rollout/lane_instances.rs`: each lane runs
//! its own scalar instance while the plant advances in lanes) against the scalar engine, bit
//! for bit: records, inputs, final states and statuses, on every model with a lane kernel
//! (two-link arm, flexible link, planar chain, flexible-joint arm), for batch sizes 1 to 9
//! around the lane widths, 1 and 2 threads, shared and per-rollout models, at every SIMD level
//! the CPU has. The laws: joint PD, computed torque, collocated PFL, PID, the energy swing-up
//! under `Switching` with hysteresis (swing_up_and_balance), seeded noise (`Disturbed`, one
//! stream per rollout, also on a chunk of a study), quantization and delay
//! (`SensorActuator`), a population of such members, and rollouts that fail part-way (NaN
//! inputs, divergence). A counting wrapper shows the lane path is taken, and that a controller
//! giving a generalized force stays on the scalar path.

use crate::lanes_harness::{assert_identical, at_every_level, via_engine, via_scalar};
use crate::support::SplitMix;
use flexcore::beam::{BoundaryCondition, UniformBeam};
use flexcore::control::pd::strain_feedback_gain;
use flexcore::control::population::Population;
use flexcore::control::{
    AntiWindup, Channel, CollocatedPfl, ComputedTorque, Controller, ControllerInstance,
    Disturbance, Disturbed, EnergySwingUp, JointPd, Pid, Reference, SensorActuator, Signal,
    StateFeedback, SwitchCondition, Switching,
};
use flexcore::integrate::IntegratorKind;
use flexcore::model::chain_link::Link;
use flexcore::model::flexible_joint::{ElasticJoint, FlexibleJointArm};
use flexcore::model::flexible_link::{FlexibleLink, FlexibleLinkParams};
use flexcore::model::planar_chain::PlanarChain;
use flexcore::model::two_link::{TwoLinkArm, TwoLinkParams};
use flexcore::rollout::{RolloutConfig, StatusCode};
use flexcore::Mechanism;
use std::f64::consts::PI;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

/// For N = 1 to 9: `ctrl` on `models(N)` from `x0(N)` through the engine at every level on 1
/// and 2 threads equals `run_one` rollout by rollout.
fn equal_for_every_size<M: Mechanism>(
    what: &str,
    models: impl Fn(usize) -> Vec<M>,
    ctrl: &dyn Controller,
    x0: impl Fn(usize) -> Vec<f64>,
    cfg: &RolloutConfig,
) {
    for n in (1..=9).chain([17, 33]) {
        let (models, x0) = (models(n), x0(n));
        let slow = via_scalar(&models, ctrl, &x0, cfg);
        at_every_level(|level| {
            for threads in [Some(1), Some(2)] {
                let fast = via_engine(&models, ctrl, &x0, cfg, threads);
                assert_identical(
                    &fast,
                    &slow,
                    &format!("{what}, N = {n}, {threads:?}, {level:?}"),
                );
            }
        });
    }
}

/// Random states of `nx` components around `center`, each within `spread` of it.
fn states(n: usize, center: &[f64], spread: &[f64], seed: u64) -> Vec<f64> {
    let mut rng = SplitMix(seed);
    (0..n * center.len())
        .map(|k| {
            let i = k % center.len();
            center[i] + rng.uniform(-spread[i], spread[i])
        })
        .collect()
}

fn acrobot(s: f64) -> TwoLinkArm {
    let mut p = TwoLinkParams::spong1995();
    p.m2 *= s;
    p.b1 = 0.05 * s;
    TwoLinkArm::new(p).unwrap()
}

fn acrobots(n: usize) -> Vec<TwoLinkArm> {
    let mut rng = SplitMix(n as u64);
    (0..n).map(|_| acrobot(rng.uniform(0.8, 1.2))).collect()
}

fn full_arm() -> TwoLinkArm {
    let mut p = TwoLinkParams::spong1995();
    p.actuated = [true, true];
    TwoLinkArm::new(p).unwrap()
}

fn lqr() -> Arc<dyn Controller> {
    Arc::new(
        StateFeedback::new(
            4,
            1,
            vec![-266.0, -107.0, -115.0, -54.0],
            vec![PI, 0.0, 0.0, 0.0],
            vec![0.0],
            vec![-20.0],
            vec![20.0],
            vec![true, true, false, false],
        )
        .unwrap(),
    )
}

fn upright(level: f64) -> SwitchCondition {
    let p = (0..16)
        .map(|i| if i % 5 == 0 { 1.0 } else { 0.1 })
        .collect();
    SwitchCondition::quadratic(
        vec![PI, 0.0, 0.0, 0.0],
        p,
        vec![true, true, false, false],
        level,
    )
    .unwrap()
}

/// swing_up_and_balance: the energy swing-up, the LQR inside a region around the upright and
/// back to the swing-up outside a larger one (hysteresis).
fn swing_up_and_balance(model: &TwoLinkArm) -> Switching {
    let swing = EnergySwingUp::new(model.clone(), &[PI, 0.0], 20.0, 5.0, 10.0, 6.0).unwrap();
    Switching::new(Arc::new(swing), lqr(), upright(0.3))
        .unwrap()
        .with_leave(upright(0.8))
        .unwrap()
}

/// Acrobot starts: half near the upright (inside or between the two regions), half hanging.
fn acrobot_states(n: usize) -> Vec<f64> {
    let mut rng = SplitMix(100 + n as u64);
    (0..n)
        .flat_map(|i| {
            let top = if i % 2 == 0 { PI } else { 0.0 };
            let w = if i % 2 == 0 { 0.6 } else { 0.3 };
            [
                top + rng.uniform(-w, w),
                rng.uniform(-w, w),
                rng.uniform(-0.5, 0.5),
                rng.uniform(-0.5, 0.5),
            ]
        })
        .collect()
}

/// Measurement noise on the angles and input noise, seeded (one stream per rollout).
fn noisy(inner: Arc<dyn Controller>, seed: u64) -> Disturbed {
    let noise = |channel, index, std, bandwidth| Disturbance {
        channel,
        index,
        signal: Signal::Noise { std, bandwidth },
    };
    let items = vec![
        noise(Channel::Measurement, 0, 0.01, 200.0),
        noise(Channel::Measurement, 1, 0.005, 100.0),
        noise(Channel::Input, 0, 0.05, 50.0),
    ];
    Disturbed::new(inner, items, seed).unwrap()
}

#[test]
fn generic_law_equals_scalar_on_the_acrobot() {
    let cfg = RolloutConfig::new(0.005, 400, IntegratorKind::Rk4);
    let model = acrobot(1.0);
    let sub = swing_up_and_balance(&model);
    equal_for_every_size("swing_up_and_balance", acrobots, &sub, acrobot_states, &cfg);
    let quantized = SensorActuator::new(Arc::new(sub), vec![1e-3, 1e-3, 1e-2, 1e-2], 2).unwrap();
    equal_for_every_size(
        "sensor_actuator",
        acrobots,
        &quantized,
        acrobot_states,
        &cfg,
    );
    equal_for_every_size(
        "noisy LQR",
        acrobots,
        &noisy(lqr(), 11),
        acrobot_states,
        &cfg,
    );
    let one = Reference::sinusoid(vec![0.0], vec![0.5], vec![2.0], vec![0.0]).unwrap();
    let pfl = CollocatedPfl::new(model, one, vec![10.0], vec![5.0]).unwrap();
    let shared = |_| vec![acrobot(1.0)];
    equal_for_every_size("collocated PFL", shared, &pfl, acrobot_states, &cfg);
}

#[test]
fn generic_law_equals_scalar_on_the_fully_actuated_arm() {
    let mut cfg = RolloutConfig::new(0.002, 500, IntegratorKind::Rk4);
    cfg.control_every = 2;
    cfg.record_every = 3;
    let arm = full_arm();
    let quintic = Reference::quintic(vec![0.0, 0.0], vec![1.0, -1.0], 0.0, 0.8).unwrap();
    let pd = JointPd::new(
        arm.clone(),
        quintic.clone(),
        vec![30.0; 2],
        vec![5.0; 2],
        true,
    )
    .unwrap();
    let ct = ComputedTorque::new(arm, quintic, vec![100.0; 2], vec![20.0; 2]).unwrap();
    let x0 = |n| states(n, &[0.0; 4], &[0.4, 0.4, 0.5, 0.5], n as u64);
    equal_for_every_size("joint PD", |_| vec![full_arm()], &pd, x0, &cfg);
    equal_for_every_size("computed torque", |_| vec![full_arm()], &ct, x0, &cfg);
}

fn link(hub_inertia: f64, tip_mass: f64) -> FlexibleLink {
    let md = UniformBeam::new(1.0, 1.0, 10.0)
        .unwrap()
        .modal_data(
            2,
            BoundaryCondition::ClampedMass {
                mass: tip_mass,
                inertia: 0.0,
            },
            0.02,
        )
        .unwrap();
    let p = FlexibleLinkParams {
        hub_inertia,
        tip_mass,
        gravity: [0.0, 0.0],
        hub_friction: 0.05,
        ..Default::default()
    };
    FlexibleLink::new(md, p).unwrap()
}

fn links(n: usize) -> Vec<FlexibleLink> {
    let mut rng = SplitMix(7 + n as u64);
    (0..n)
        .map(|_| link(rng.uniform(0.05, 0.2), rng.uniform(0.0, 0.2)))
        .collect()
}

fn link_states(n: usize) -> Vec<f64> {
    states(
        n,
        &[0.0; 6],
        &[0.3, 0.01, 0.01, 0.2, 0.2, 0.2],
        3 + n as u64,
    )
}

/// The bench's strain PD (a state feedback) towards 0.5 rad, limited to 2 N m.
fn strain_pd(model: &FlexibleLink, kp: f64) -> Arc<dyn Controller> {
    let gain = strain_feedback_gain(model, [kp, 0.8, -20.0, -0.5]).unwrap();
    let mut x_ref = vec![0.0; 6];
    x_ref[0] = 0.5;
    Arc::new(
        StateFeedback::new(
            6,
            1,
            gain,
            x_ref,
            vec![0.0],
            vec![-2.0],
            vec![2.0],
            vec![false; 6],
        )
        .unwrap(),
    )
}

fn hub_pd(model: &FlexibleLink, kp: f64) -> JointPd<FlexibleLink> {
    let step = Reference::step(vec![0.0], vec![0.5], 0.1).unwrap();
    JointPd::new(model.clone(), step, vec![kp], vec![0.6], false).unwrap()
}

#[test]
fn generic_law_equals_scalar_on_the_flexible_link() {
    let mut cfg = RolloutConfig::new(0.001, 400, IntegratorKind::Rk4);
    cfg.control_every = 2;
    let nominal = link(0.1, 0.1);
    equal_for_every_size("hub PD", links, &hub_pd(&nominal, 3.0), link_states, &cfg);
    let noisy_strain = noisy(strain_pd(&nominal, 3.0), 5);
    equal_for_every_size("noisy strain PD", links, &noisy_strain, link_states, &cfg);
    let mut c = vec![0.0; 6];
    c[0] = 1.0;
    let pid = Pid::new(
        6,
        1,
        c,
        None,
        vec![0.5],
        vec![4.0],
        vec![1.0],
        vec![0.5],
        vec![0.01],
        vec![0.0],
        vec![-2.0],
        vec![2.0],
        AntiWindup::Clamp,
    )
    .unwrap();
    equal_for_every_size("PID", |_| vec![link(0.1, 0.1)], &pid, link_states, &cfg);
}

fn rigid_chain(s: f64) -> PlanarChain {
    PlanarChain::new(
        vec![
            Link::rigid(1.0 * s, 0.8, 0.4, 0.05).with_friction(0.05),
            Link::rigid(0.6, 0.6 * s, 0.3, 0.02).with_tip(0.1, 0.001),
        ],
        [0.0, -9.81],
    )
    .unwrap()
}

fn flexible_chain(s: f64) -> PlanarChain {
    let modal = |l: f64, ei: f64| {
        UniformBeam::new(l, 1.0, ei)
            .unwrap()
            .modal_data(2, BoundaryCondition::ClampedFree, 0.02)
            .unwrap()
    };
    PlanarChain::new(
        vec![
            Link::flexible(modal(1.0, 50.0 * s)).with_joint_inertia(0.1),
            Link::flexible(modal(0.8, 25.0))
                .with_joint_inertia(0.05)
                .with_tip(0.1 * s, 0.0),
        ],
        [0.0, -9.81],
    )
    .unwrap()
}

fn scaled<M>(make: fn(f64) -> M) -> impl Fn(usize) -> Vec<M> {
    move |n| {
        let mut rng = SplitMix(40 + n as u64);
        (0..n).map(|_| make(rng.uniform(0.8, 1.2))).collect()
    }
}

#[test]
fn generic_law_equals_scalar_on_the_planar_chain() {
    let cfg = RolloutConfig::new(0.001, 300, IntegratorKind::Rk4);
    let quintic = Reference::quintic(vec![0.0, 0.0], vec![1.0, -0.5], 0.0, 0.3).unwrap();
    let rigid = rigid_chain(1.0);
    let ct = ComputedTorque::new(
        rigid.clone(),
        quintic.clone(),
        vec![100.0; 2],
        vec![20.0; 2],
    )
    .unwrap();
    let x0 = |n| states(n, &[0.0; 4], &[0.3, 0.3, 0.5, 0.5], 60 + n as u64);
    equal_for_every_size("computed torque", scaled(rigid_chain), &ct, x0, &cfg);
    let flexible = flexible_chain(1.0);
    let pd = JointPd::new(flexible.clone(), quintic, vec![40.0; 2], vec![6.0; 2], true).unwrap();
    let nx = flexible.nx();
    let mut spread = vec![0.01; nx];
    spread[..2].fill(0.3);
    let x0 = |n| states(n, &vec![0.0; nx], &spread, 70 + n as u64);
    equal_for_every_size(
        "PD on a flexible chain",
        scaled(flexible_chain),
        &pd,
        x0,
        &cfg,
    );
}

fn joint_arm(s: f64) -> FlexibleJointArm {
    let chain = PlanarChain::new(
        vec![
            Link::rigid(1.0 * s, 0.8, 0.4, 0.05).with_friction(0.05),
            Link::rigid(0.6, 0.6 * s, 0.3, 0.02).with_tip(0.1, 0.001),
        ],
        [0.0, -9.81],
    )
    .unwrap();
    let joints = vec![
        ElasticJoint::new(0.3 * s, 80.0),
        ElasticJoint::new(0.1, 40.0 * s),
    ];
    FlexibleJointArm::new(chain, joints).unwrap()
}

#[test]
fn generic_law_equals_scalar_on_the_flexible_joint_arm() {
    let mut cfg = RolloutConfig::new(0.0005, 400, IntegratorKind::Rk4);
    cfg.control_every = 4;
    let arm = joint_arm(1.0);
    // A motor PD towards (0.5, -0.3) rad (x = [links, motors, their rates]).
    let mut gain = vec![0.0; 16];
    for r in 0..2 {
        gain[r * 8 + 2 + r] = 30.0;
        gain[r * 8 + 6 + r] = 3.0;
    }
    let x_ref = vec![0.5, -0.3, 0.5, -0.3, 0.0, 0.0, 0.0, 0.0];
    let limits = (vec![-20.0; 2], vec![20.0; 2]);
    let motor_pd = StateFeedback::new(
        8,
        2,
        gain,
        x_ref,
        vec![0.0; 2],
        limits.0,
        limits.1,
        vec![false; 8],
    );
    let pd = noisy(Arc::new(motor_pd.unwrap()), 4);
    assert_eq!(arm.nx(), 8);
    let x0 = |n| {
        states(
            n,
            &[0.0; 8],
            &[0.2, 0.2, 0.2, 0.2, 0.5, 0.5, 0.5, 0.5],
            n as u64,
        )
    };
    equal_for_every_size("noisy motor PD", scaled(joint_arm), &pd, x0, &cfg);
    let delayed = SensorActuator::new(Arc::new(pd), vec![1e-3; 8], 1).unwrap();
    equal_for_every_size(
        "quantized, delayed PD",
        scaled(joint_arm),
        &delayed,
        x0,
        &cfg,
    );
}

/// A population of a hub PD, a noisy strain PD and a quantized, delayed strain PD per member
/// (a tuning generation of `_noisy` / `@v2` members), also as a chunk of a larger study whose
/// first row is inside a member (rollout indices pick the member and the noise stream).
#[test]
fn generic_law_equals_scalar_for_a_population_and_a_chunk_of_a_study() {
    let cfg = RolloutConfig::new(0.001, 300, IntegratorKind::Rk4);
    let nominal = link(0.1, 0.1);
    let members = |j: usize| -> Arc<dyn Controller> {
        let kp = 2.0 + j as f64;
        match j % 3 {
            0 => Arc::new(hub_pd(&nominal, kp)),
            1 => Arc::new(noisy(strain_pd(&nominal, kp), 9)),
            _ => Arc::new(SensorActuator::new(strain_pd(&nominal, kp), vec![1e-3; 6], 1).unwrap()),
        }
    };
    for (n_members, per) in [(3, 3), (5, 1), (2, 4)] {
        let ctrl = Population::new((0..n_members).map(members).collect(), per).unwrap();
        let n = n_members * per;
        let (models, x0) = (links(n), link_states(n));
        let slow = via_scalar(&models, &ctrl, &x0, &cfg);
        at_every_level(|level| {
            for threads in [Some(1), Some(2)] {
                let fast = via_engine(&models, &ctrl, &x0, &cfg, threads);
                let what = format!("{n_members} x {per}, {threads:?}, {level:?}");
                assert_identical(&fast, &slow, &what);
            }
        });
    }
    // Rows 0..7 are rollouts 5..12 of a study of 15 (5 members x 3).
    let mut chunk = cfg;
    chunk.first_rollout = 5;
    chunk.study_rollouts = Some(15);
    let ctrl = Population::new((0..5).map(members).collect(), 3).unwrap();
    let (models, x0) = (links(7), link_states(7));
    let slow = via_scalar(&models, &ctrl, &x0, &chunk);
    at_every_level(|level| {
        let fast = via_engine(&models, &ctrl, &x0, &chunk, Some(2));
        assert_identical(&fast, &slow, &format!("chunk from 5, {level:?}"));
    });
}

/// `inner`, whose rollouts `r % 3 == 1` output NaN from control step 7 on.
struct NanFor {
    inner: Arc<dyn Controller>,
}

struct NanForInstance<'a> {
    inner: Box<dyn ControllerInstance + 'a>,
    poisoned: bool,
}

impl Controller for NanFor {
    fn nx(&self) -> usize {
        self.inner.nx()
    }
    fn nu(&self) -> usize {
        self.inner.nu()
    }
    fn instance(&self) -> Box<dyn ControllerInstance + '_> {
        Box::new(NanForInstance {
            inner: self.inner.instance(),
            poisoned: false,
        })
    }
}

impl ControllerInstance for NanForInstance<'_> {
    fn reset(&mut self, rollout: usize, x0: &[f64]) {
        self.poisoned = rollout % 3 == 1;
        self.inner.reset(rollout, x0);
    }
    fn control(&mut self, k: usize, t: f64, x: &[f64], u: &mut [f64]) {
        self.inner.control(k, t, x, u);
        if self.poisoned && k >= 7 {
            u[0] = f64::NAN;
        }
    }
}

#[test]
fn generic_law_flags_failures_like_scalar() {
    // NaN inputs in some rollouts, and a state bound the swinging rates cross in others.
    let mut cfg = RolloutConfig::new(0.005, 300, IntegratorKind::Rk4);
    cfg.state_bound = 6.0;
    cfg.record_every = 2;
    let model = acrobot(1.0);
    let ctrl = NanFor {
        inner: Arc::new(swing_up_and_balance(&model)),
    };
    let slow = via_scalar(&acrobots(9), &ctrl, &acrobot_states(9), &cfg);
    let codes: Vec<StatusCode> = slow.st.iter().map(|s| s.code).collect();
    assert!(codes.contains(&StatusCode::NonFinite), "{codes:?}");
    assert!(codes.contains(&StatusCode::Diverged), "{codes:?}");
    assert!(codes.contains(&StatusCode::Ok), "{codes:?}");
    equal_for_every_size("failures", acrobots, &ctrl, acrobot_states, &cfg);
}

/// `inner`, counting the instances made; `force`: claims a generalized force.
struct Counted {
    inner: Arc<dyn Controller>,
    made: AtomicUsize,
    force: bool,
}

impl Controller for Counted {
    fn nx(&self) -> usize {
        self.inner.nx()
    }
    fn nu(&self) -> usize {
        self.inner.nu()
    }
    fn instance(&self) -> Box<dyn ControllerInstance + '_> {
        self.made.fetch_add(1, Ordering::Relaxed);
        self.inner.instance()
    }
    fn has_generalized_force(&self) -> bool {
        self.force
    }
}

/// On one thread the lane path makes one instance per lane of its level's width, the scalar
/// path one; a controller with a generalized force (which the lane kernels do not take) stays
/// scalar.
#[test]
fn generic_law_takes_the_lanes_unless_the_controller_gives_a_force() {
    let cfg = RolloutConfig::new(0.005, 20, IntegratorKind::Rk4);
    let x0 = acrobot_states(9);
    at_every_level(|level| {
        for force in [false, true] {
            let ctrl = Counted {
                inner: Arc::new(swing_up_and_balance(&acrobot(1.0))),
                made: AtomicUsize::new(0),
                force,
            };
            via_engine(&acrobots(9), &ctrl, &x0, &cfg, Some(1));
            // rayon may run the init of a worker more than once: whole sets of W on the lanes.
            let (made, w) = (ctrl.made.into_inner(), level.width());
            let lanes = made >= w && made % w == 0;
            assert_eq!(lanes, !force, "force {force}: {made} instances, {level:?}");
        }
    });
}
