//! The SIMD lane path (two-link arm, state feedback, RK4) against the scalar engine, bit for
//! bit: same records, inputs, final states and statuses, for every batch size around the lane
//! width, per-rollout models, angle wrapping, saturation, control and record strides, and
//! rollouts that fail part-way, at every SIMD level the CPU has (baseline, AVX2, AVX-512);
//! and the lane `sin_cos` and angle wrapping against independent references.

use crate::lanes_harness::{assert_identical, at_every_level, same_bits, via_engine, via_scalar};
use crate::support::SplitMix;
use flexcore::control::{Controller, StateFeedback};
use flexcore::integrate::IntegratorKind;
use flexcore::model::two_link::{TwoLinkArm, TwoLinkParams};
use flexcore::rollout::RolloutConfig;
use flexcore::simd::{self, Lanes, Level};
use std::f64::consts::PI;

fn lqr() -> StateFeedback {
    let gain = vec![-1603.62265789, -801.82695089, -561.28164764, -320.70926785];
    let inf = f64::INFINITY;
    StateFeedback::new(
        4,
        1,
        gain,
        vec![PI, 0.0, 0.0, 0.0],
        vec![0.0],
        vec![-inf],
        vec![inf],
        vec![false; 4],
    )
    .unwrap()
}

fn states(n: usize, amplitude: f64, seed: u64) -> Vec<f64> {
    let mut rng = SplitMix(seed);
    (0..n)
        .flat_map(|_| {
            [
                PI + rng.uniform(-amplitude, amplitude),
                rng.uniform(-amplitude, amplitude),
                rng.uniform(-0.1, 0.1),
                rng.uniform(-0.1, 0.1),
            ]
        })
        .collect()
}

#[test]
fn lanes_equal_scalar_for_every_batch_size() {
    let arm = TwoLinkArm::new(TwoLinkParams::seed()).unwrap();
    let ctrl = lqr();
    let cfg = RolloutConfig::new(0.002, 400, IntegratorKind::Rk4);
    for n in [1, 2, 3, 4, 5, 7, 8, 9, 15, 16, 17, 31, 33] {
        let x0 = states(n, 0.05, n as u64);
        let slow = via_scalar(std::slice::from_ref(&arm), &ctrl, &x0, &cfg);
        at_every_level(|level| {
            let fast = via_engine(std::slice::from_ref(&arm), &ctrl, &x0, &cfg, Some(2));
            assert_identical(&fast, &slow, &format!("N = {n}, {level:?}"));
        });
    }
}

#[test]
fn lanes_equal_scalar_with_strides_wrap_saturation_and_per_rollout_models() {
    let mut rng = SplitMix(9);
    let models: Vec<TwoLinkArm> = (0..11)
        .map(|_| {
            let mut p = TwoLinkParams::spong1995();
            p.m2 = rng.uniform(0.5, 2.0);
            p.b1 = rng.uniform(0.0, 0.2);
            p.gravity = [rng.uniform(-1.0, 1.0), -9.8];
            TwoLinkArm::new(p).unwrap()
        })
        .collect();
    let ctrl = StateFeedback::new(
        4,
        1,
        vec![-200.0, -80.0, -60.0, -30.0],
        vec![PI, 0.0, 0.0, 0.0],
        vec![0.5],
        vec![-8.0],
        vec![6.0],
        vec![true, true, false, false],
    )
    .unwrap();
    let mut cfg = RolloutConfig::new(0.004, 301, IntegratorKind::Rk4);
    cfg.control_every = 3;
    cfg.record_every = 7;
    // Some of these fall and wind around: wrapping and saturation both act.
    let x0 = states(11, 0.6, 3);
    let slow = via_scalar(&models, &ctrl, &x0, &cfg);
    at_every_level(|level| {
        let fast = via_engine(&models, &ctrl, &x0, &cfg, None);
        assert_identical(
            &fast,
            &slow,
            &format!("strided, wrapped, saturated, {level:?}"),
        );
    });
    cfg.record_every = 0;
    let slow = via_scalar(&models, &ctrl, &x0, &cfg);
    at_every_level(|level| {
        let fast = via_engine(&models, &ctrl, &x0, &cfg, Some(1));
        assert_identical(&fast, &slow, &format!("summary mode, {level:?}"));
    });
}

#[test]
fn lanes_flag_failures_like_scalar() {
    // Without the LQR's saturation some rollouts leave a tight state bound part-way.
    let arm = TwoLinkArm::new(TwoLinkParams::seed()).unwrap();
    let ctrl = lqr();
    let mut cfg = RolloutConfig::new(0.002, 500, IntegratorKind::Rk4);
    cfg.state_bound = 4.0;
    let x0 = states(10, 0.4, 5);
    let slow = via_scalar(std::slice::from_ref(&arm), &ctrl, &x0, &cfg);
    at_every_level(|level| {
        let fast = via_engine(std::slice::from_ref(&arm), &ctrl, &x0, &cfg, Some(2));
        assert!(
            fast.st
                .iter()
                .any(|s| s.code != flexcore::rollout::StatusCode::Ok),
            "no rollout failed: the test needs some"
        );
        assert!(
            fast.st
                .iter()
                .any(|s| s.code == flexcore::rollout::StatusCode::Ok),
            "all failed: the test needs some to survive"
        );
        // NaN records compare by bits too (the poisoning is the same NaN).
        assert_identical(&fast, &slow, &format!("failures, {level:?}"));
    });
}

#[test]
fn fully_actuated_two_inputs() {
    let mut p = TwoLinkParams::spong1995();
    p.actuated = [true, true];
    let arm = TwoLinkArm::new(p).unwrap();
    let inf = f64::INFINITY;
    let ctrl = StateFeedback::new(
        4,
        2,
        vec![30.0, 5.0, 8.0, 1.0, 4.0, 20.0, 1.0, 6.0],
        vec![0.5, -0.3, 0.0, 0.0],
        vec![0.0, 0.0],
        vec![-inf; 2],
        vec![inf; 2],
        vec![false; 4],
    )
    .unwrap();
    let cfg = RolloutConfig::new(0.002, 300, IntegratorKind::Rk4);
    let x0 = states(6, 0.3, 8);
    let slow = via_scalar(std::slice::from_ref(&arm), &ctrl, &x0, &cfg);
    at_every_level(|level| {
        let fast = via_engine(std::slice::from_ref(&arm), &ctrl, &x0, &cfg, None);
        assert_identical(&fast, &slow, &format!("two inputs, {level:?}"));
    });
}

#[test]
fn thread_count_does_not_change_bits_at_any_level() {
    let arm = TwoLinkArm::new(TwoLinkParams::seed()).unwrap();
    let ctrl = lqr();
    let cfg = RolloutConfig::new(0.002, 200, IntegratorKind::Rk4);
    let x0 = states(37, 0.2, 21);
    let one = via_engine(std::slice::from_ref(&arm), &ctrl, &x0, &cfg, Some(1));
    at_every_level(|level| {
        let two = via_engine(std::slice::from_ref(&arm), &ctrl, &x0, &cfg, Some(2));
        assert_identical(&two, &one, &format!("2 threads vs 1, {level:?}"));
    });
}

/// Arguments for the `sin_cos` and wrapping checks: a dense sweep of the range the models
/// see, multiples of `pi/4` (quadrant edges), signed zeros, huge values and non-finite ones.
fn arguments() -> Vec<f64> {
    let mut rng = SplitMix(77);
    let mut v: Vec<f64> = (0..4000).map(|_| rng.uniform(-40.0, 40.0)).collect();
    v.extend((0..400).map(|_| rng.uniform(-1e6, 1e6)));
    v.extend((-64..=64).map(|k| k as f64 * std::f64::consts::FRAC_PI_4));
    v.extend([
        0.0,
        -0.0,
        1e-300,
        -1e-300,
        1e15,
        -3e15,
        1e17,
        1e300,
        f64::MAX,
    ]);
    v.extend([f64::INFINITY, f64::NEG_INFINITY, f64::NAN]);
    v
}

#[test]
fn lane_sin_cos_is_accurate_and_the_same_bits_at_every_width() {
    let xs = arguments();
    for chunk in xs.chunks(8) {
        let mut a = [0.0; 8];
        a[..chunk.len()].copy_from_slice(chunk);
        let (s8, c8) = sin_cos_8(a);
        for (l, &x) in chunk.iter().enumerate() {
            let (s1, c1) = Lanes::<1>::splat(x).sin_cos();
            let (s4, c4) = Lanes::<4>::splat(x).sin_cos();
            for (p, q) in [
                (s1.0[0], s8.0[l]),
                (c1.0[0], c8.0[l]),
                (s4.0[3], s1.0[0]),
                (c4.0[3], c1.0[0]),
            ] {
                assert_eq!(p.to_bits(), q.to_bits(), "x = {x:e}: lanes differ");
            }
            let (s, c) = (s1.0[0], c1.0[0]);
            if !x.is_finite() {
                assert!(s.is_nan() && c.is_nan(), "x = {x}: not NaN");
            } else if x.abs() < 1e6 {
                // libm is correctly rounded to within an ulp; VCL's polynomials are accurate
                // to about an ulp of 1 after a Cody-Waite reduction whose error grows with |x|.
                let tol = 4.0 * f64::EPSILON * x.abs().max(1.0);
                assert!((s - x.sin()).abs() <= tol, "sin({x:e}) = {s:e}");
                assert!((c - x.cos()).abs() <= tol, "cos({x:e}) = {c:e}");
            }
            let (fs, fc) = flexcore::Real::sin_cos_fast(x);
            assert_eq!(
                fs.to_bits(),
                s.to_bits(),
                "sin_cos_fast({x:e}) is not the lanes'"
            );
            assert_eq!(
                fc.to_bits(),
                c.to_bits(),
                "sin_cos_fast({x:e}) is not the lanes'"
            );
        }
    }
}

/// Without FMA (how `cargo test` compiles by default) `wide::f64x4::sin_cos` is the same
/// algorithm with plain multiplies and adds: a second implementation to agree with bit for bit
/// wherever the reduction is meaningful.
#[cfg(not(target_feature = "fma"))]
#[test]
fn lane_sin_cos_equals_wide_without_fma() {
    for x in arguments().into_iter().filter(|x| x.abs() < 1e15) {
        let (s, c) = Lanes::<1>::splat(x).sin_cos();
        let (ws, wc) = wide::f64x4::splat(x).sin_cos();
        assert_eq!(s.0[0].to_bits(), ws.as_array()[0].to_bits(), "sin({x:e})");
        assert_eq!(c.0[0].to_bits(), wc.as_array()[0].to_bits(), "cos({x:e})");
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512dq,avx512vl")]
unsafe fn sin_cos_avx512(x: [f64; 8]) -> ([f64; 8], [f64; 8]) {
    let (s, c) = Lanes::<8>::new(x).sin_cos();
    (s.0, c.0)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512dq,avx512vl")]
unsafe fn sin_cos_avx512_16(x: [f64; 16]) -> ([f64; 16], [f64; 16]) {
    let (s, c) = Lanes::<16>::new(x).sin_cos();
    (s.0, c.0)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn sin_cos_avx2(x: [f64; 4]) -> ([f64; 4], [f64; 4]) {
    let (s, c) = Lanes::<4>::new(x).sin_cos();
    (s.0, c.0)
}

/// 8-lane `sin_cos`: on x86-64 the 8-lane operations are AVX-512 instructions, so they run
/// inside an AVX-512 function where the CPU has it, else as two 4-lane halves.
fn sin_cos_8(a: [f64; 8]) -> (Lanes<8>, Lanes<8>) {
    #[cfg(target_arch = "x86_64")]
    {
        if simd::detected() >= Level::Avx512 {
            // SAFETY: the CPU has AVX-512 F/DQ/VL (detected above).
            let (s, c) = unsafe { sin_cos_avx512(a) };
            return (Lanes(s), Lanes(c));
        }
        let halves: Vec<_> = (0..2)
            .map(|h| Lanes::<4>::new(std::array::from_fn(|l| a[4 * h + l])).sin_cos())
            .collect();
        let join = |f: fn(&(Lanes<4>, Lanes<4>)) -> Lanes<4>| {
            Lanes(std::array::from_fn(|l| f(&halves[l / 4]).0[l % 4]))
        };
        (join(|p| p.0), join(|p| p.1))
    }
    #[cfg(not(target_arch = "x86_64"))]
    Lanes::<8>::new(a).sin_cos()
}

#[cfg(target_arch = "x86_64")]
#[test]
fn lane_sin_cos_is_the_same_bits_on_every_instruction_set() {
    let xs = arguments();
    let best = simd::detected();
    for chunk in xs.chunks(8) {
        let mut a = [0.0; 8];
        a[..chunk.len()].copy_from_slice(chunk);
        let (s, c) = sin_cos_8(a);
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        if best >= Level::Avx2 {
            for half in 0..2 {
                let q: [f64; 4] = std::array::from_fn(|l| a[4 * half + l]);
                // SAFETY: the CPU has AVX2 (detected above).
                let (s4, c4) = unsafe { sin_cos_avx2(q) };
                assert_eq!(bits(&s4), bits(&s.0[4 * half..4 * half + 4]), "avx2 sin");
                assert_eq!(bits(&c4), bits(&c.0[4 * half..4 * half + 4]), "avx2 cos");
            }
        }
        if best >= Level::Avx512 {
            // SAFETY: the CPU has AVX-512 F/DQ/VL (detected above).
            let (s8, c8) = unsafe { sin_cos_avx512(a) };
            assert_eq!(bits(&s8), bits(&s.0), "avx512 sin");
            assert_eq!(bits(&c8), bits(&c.0), "avx512 cos");
            // The level's 16 lanes: two 512-bit halves, each the 8-lane bits (the second
            // half holds the arguments reversed, so each lane meets another neighbour).
            let mut a16 = [0.0; 16];
            a16[..8].copy_from_slice(&a);
            for l in 0..8 {
                a16[15 - l] = a[l];
            }
            // SAFETY: the CPU has AVX-512 F/DQ/VL (detected above).
            let (s16, c16) = unsafe { sin_cos_avx512_16(a16) };
            let reversed = |v: &[f64]| v.iter().rev().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&s16[..8]), bits(&s.0), "avx512 16-lane sin");
            assert_eq!(bits(&c16[..8]), bits(&c.0), "avx512 16-lane cos");
            assert_eq!(
                reversed(&s16[8..]),
                bits(&s.0),
                "avx512 16-lane sin, high half"
            );
            assert_eq!(
                reversed(&c16[8..]),
                bits(&c.0),
                "avx512 16-lane cos, high half"
            );
        }
    }
}

#[test]
fn lane_wrap_angle_equals_the_scalar_wrap() {
    let mut xs = arguments();
    // The vector path's edges: a + pi at -2 pi, 0, 2 pi and 4 pi, and one ulp either side
    // (`a = 0 - pi` is nonzero, so its neighbours by bits are finite).
    for edge in [-2.0 * PI, 0.0, 2.0 * PI, 4.0 * PI] {
        let a = edge - PI;
        xs.extend([
            a,
            f64::from_bits(a.to_bits() + 1),
            f64::from_bits(a.to_bits() - 1),
        ]);
    }
    for chunk in xs.chunks(4) {
        let mut a = [0.0; 4];
        a[..chunk.len()].copy_from_slice(chunk);
        let w = Lanes::<4>::new(a).wrap_angle();
        for (l, &x) in chunk.iter().enumerate() {
            let want = flexcore::scalar::wrap_angle(x);
            assert_eq!(w.0[l].to_bits(), want.to_bits(), "wrap({x:e})");
        }
    }
}

/// The simulator's SIMD step (given inputs) against its scalar step (the same inputs from
/// open-loop controller instances, which the scalar stepper serves), bit for bit: states,
/// outputs, statuses and step counts, with per-rollout models, failures part-way, a masked
/// reset, a group shorter than the lanes, and no allocation per step.
#[test]
fn simulator_lanes_equal_its_scalar_steps() {
    use crate::support::allocations;
    use flexcore::control::OpenLoop;
    use flexcore::rollout::{OutputSet, Simulator};
    use std::sync::Arc;

    let mut rng = SplitMix(31);
    let n = 11;
    let models: Vec<TwoLinkArm> = (0..n)
        .map(|_| {
            let mut p = TwoLinkParams::spong1995();
            p.m2 = rng.uniform(0.5, 2.0);
            p.b2 = rng.uniform(0.0, 0.1);
            TwoLinkArm::new(p).unwrap()
        })
        .collect();
    let (t, every) = (60, 3);
    let mut cfg = RolloutConfig::new(0.01, t * every, IntegratorKind::Rk4);
    cfg.control_every = every;
    cfg.state_bound = 6.0;
    // Odd rollouts start near upright and fall past the bound; even ones hang and stay in it.
    let mut x0 = states(n, 1.0, 4);
    for i in (0..n).step_by(2) {
        x0[i * 4] -= PI;
    }
    let u: Vec<f64> = (0..n * t).map(|_| rng.uniform(-0.5, 0.5)).collect();
    let open_loop = OpenLoop::new(4, 1, n, t, Arc::from(u.clone())).unwrap();
    let outputs = || OutputSet::new(&["tip_position", "energy"], &models).unwrap();
    let ny = outputs().ny();
    let mask: Vec<bool> = (0..n).map(|i| i % 3 == 1).collect();

    // The scalar reference: the controller's own instances.
    let mut scalar = Simulator::new(models.clone(), 1, &x0, cfg, outputs()).unwrap();
    assert!(scalar.uses_lanes());
    let (mut xs, mut ys) = (vec![0.0; n * 4], vec![0.0; n * ny]);
    let mut instances: Vec<_> = (0..n).map(|_| open_loop.instance()).collect();
    scalar
        .reset(&mut xs, &x0, None, &mut ys, Some(&mut instances))
        .unwrap();
    let mut scalar_trace = Vec::new();
    for k in 0..t {
        if k == t / 2 {
            scalar
                .reset(&mut xs, &x0, Some(&mask), &mut ys, Some(&mut instances))
                .unwrap();
        }
        scalar.step_controlled(&mut xs, &mut instances, &mut ys, false);
        scalar_trace.push((xs.clone(), ys.clone()));
    }
    let scalar_status: Vec<_> = (0..n).map(|i| scalar.status(i)).collect();
    let scalar_steps: Vec<_> = (0..n).map(|i| scalar.steps_taken(i)).collect();
    assert!(scalar_status
        .iter()
        .any(|s| s.code != flexcore::rollout::StatusCode::Ok));
    assert!(scalar_status
        .iter()
        .any(|s| s.code == flexcore::rollout::StatusCode::Ok));

    at_every_level(|level| {
        for parallel in [false, true] {
            let mut sim = Simulator::new(models.clone(), 1, &x0, cfg, outputs()).unwrap();
            let (mut x, mut y) = (vec![0.0; n * 4], vec![0.0; n * ny]);
            sim.reset(&mut x, &x0, None, &mut y, None).unwrap();
            // Open-loop inputs are indexed by control period since the rollout's last reset.
            let mut period = vec![0usize; n];
            let mut u_k = vec![0.0; n];
            for (k, (x_want, y_want)) in scalar_trace.iter().enumerate() {
                if k == t / 2 {
                    sim.reset(&mut x, &x0, Some(&mask), &mut y, None).unwrap();
                    for i in 0..n {
                        if mask[i] {
                            period[i] = 0;
                        }
                    }
                }
                for i in 0..n {
                    u_k[i] = u[i * t + period[i]];
                    period[i] += 1;
                }
                let before = allocations();
                sim.step(&mut x, &u_k, &mut y, parallel);
                if !parallel {
                    assert_eq!(allocations() - before, 0, "{level:?}: a step allocated");
                }
                let what = format!("{level:?}, parallel {parallel}, period {k}");
                assert!(same_bits(&x, x_want), "{what}: states differ");
                assert!(same_bits(&y, y_want), "{what}: outputs differ");
            }
            for i in 0..n {
                assert_eq!(sim.status(i), scalar_status[i], "{level:?}: status {i}");
                assert_eq!(sim.steps_taken(i), scalar_steps[i], "{level:?}: steps {i}");
            }
        }
    });
}
