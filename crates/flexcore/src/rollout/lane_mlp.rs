//! A population of MLP policies in SIMD lanes: lane `l` runs the network of its rollout's
//! member, each lane's weights gathered once per group, the matrix-vector products done over
//! the `W` lanes. The forward pass mirrors `Mlp::forward` operation for operation (the same
//! sums in the same order, `tanh` and `relu` by the scalar `f64` functions lane by lane), so a
//! rollout's inputs are the same bits on either path.

// Index loops on purpose: they mirror the scalar code line for line (same operation order).
#![allow(clippy::needless_range_loop)]

use super::lane_control::{gather, LaneController, LaneLaw};
use crate::control::mlp::{weight_count, Activation, OutputMap};
use crate::control::{ClampedMlp, LaneForm};
use crate::simd::Lanes;

/// Members that are all MLPs of one architecture (layer sizes, activation, output map, angle
/// wrapping); weights, input normalisation, output scale and limits may differ per member.
pub(super) struct PopulationMlp {
    members: Vec<ClampedMlp>,
    per_member: usize,
    sizes: Vec<usize>,
    activation: Activation,
    output: OutputMap,
    wrap: Vec<bool>,
    width: usize,
}

impl PopulationMlp {
    /// The lane form of `members` (each driving `per_member` consecutive rollouts) if each is
    /// an MLP and all share one architecture; `None` otherwise.
    pub(super) fn of(members: &[LaneForm], per_member: usize) -> Option<Self> {
        let members: Vec<ClampedMlp> = members
            .iter()
            .map(|m| match m {
                LaneForm::Mlp(n) => Some(n.clone()),
                LaneForm::Feedback(_) => None,
            })
            .collect::<Option<_>>()?;
        let first = &members.first()?.net;
        let same = |m: &ClampedMlp| {
            m.net.sizes == first.sizes
                && m.net.activation == first.activation
                && m.net.output == first.output
                && m.net.wrap == first.wrap
        };
        if !members.iter().all(same) {
            return None;
        }
        Some(Self {
            sizes: first.sizes.clone(),
            activation: first.activation,
            output: first.output,
            wrap: first.wrap.clone(),
            width: first.width,
            per_member,
            members,
        })
    }

    fn n_in(&self) -> usize {
        self.sizes[0]
    }

    fn n_out(&self) -> usize {
        self.sizes[self.sizes.len() - 1]
    }

    #[inline(always)]
    fn member_of(&self, rollout: usize) -> &ClampedMlp {
        &self.members[(rollout / self.per_member).min(self.members.len() - 1)]
    }
}

/// [`PopulationMlp`]'s law for one group: the lanes' weights, input normalisation, output
/// scale and limits, and two activation buffers of the widest layer.
pub(super) struct PerLaneMlp<'a, const W: usize> {
    owner: &'a PopulationMlp,
    weights: &'a [Lanes<W>],
    mean: &'a [Lanes<W>],
    inv_scale: &'a [Lanes<W>],
    output_scale: &'a [Lanes<W>],
    lower: &'a [Lanes<W>],
    upper: &'a [Lanes<W>],
    a: &'a mut [Lanes<W>],
    b: &'a mut [Lanes<W>],
}

/// `f` of every lane by the scalar function (so the bits are the scalar path's).
#[inline(always)]
fn per_lane<const W: usize>(v: Lanes<W>, f: impl Fn(f64) -> f64) -> Lanes<W> {
    Lanes::new(std::array::from_fn(|l| f(v.0[l])))
}

impl<const W: usize> LaneLaw<W> for PerLaneMlp<'_, W> {
    #[inline(always)]
    fn control(&mut self, _: usize, _: f64, _: &[bool; W], x: &[Lanes<W>], u: &mut [Lanes<W>]) {
        let o = self.owner;
        let n_in = o.n_in();
        let (mut cur, mut next) = (&mut *self.a, &mut *self.b);
        for i in 0..n_in {
            let mut e = x[i] - self.mean[i];
            if o.wrap[i] {
                e = e.wrap_angle();
            }
            cur[i] = e * self.inv_scale[i];
        }
        let n_layers = o.sizes.len() - 1;
        let mut offset = 0;
        for l in 0..n_layers {
            let (n, m) = (o.sizes[l], o.sizes[l + 1]);
            let w = &self.weights[offset..offset + m * n];
            let bias = &self.weights[offset + m * n..offset + m * n + m];
            offset += m * n + m;
            let last = l + 1 == n_layers;
            for j in 0..m {
                let row = &w[j * n..(j + 1) * n];
                let mut acc = Lanes::splat(0.0);
                for i in 0..n {
                    acc += row[i] * cur[i];
                }
                let v = acc + bias[j];
                next[j] = if last {
                    v
                } else {
                    match o.activation {
                        Activation::Tanh => per_lane(v, f64::tanh),
                        Activation::Relu => per_lane(v, |s| s.max(0.0)),
                    }
                };
            }
            std::mem::swap(&mut cur, &mut next);
        }
        for (k, out) in u.iter_mut().enumerate() {
            let y = match o.output {
                OutputMap::Linear => cur[k],
                OutputMap::Tanh => per_lane(cur[k], f64::tanh),
            };
            let v = self.output_scale[k] * y;
            // `f64::clamp`'s comparisons in its order, with per-lane bounds.
            let v = v.simd_lt(self.lower[k]).select(self.lower[k], v);
            *out = v.simd_gt(self.upper[k]).select(self.upper[k], v);
        }
    }
}

impl LaneController for PopulationMlp {
    type Worker<'c> = ();
    type Law<'a, 'c: 'a, const W: usize> = PerLaneMlp<'a, W>;

    fn nu(&self) -> usize {
        self.n_out()
    }

    fn scratch_lanes(&self) -> usize {
        weight_count(&self.sizes) + 2 * self.n_in() + 3 * self.n_out() + 2 * self.width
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
        let (n_in, n_out) = (self.n_in(), self.n_out());
        let s = &mut scratch;
        let weights = gather(s, &members, weight_count(&self.sizes), |m| &m.net.weights);
        let mean = gather(s, &members, n_in, |m| &m.net.mean);
        let inv_scale = gather(s, &members, n_in, |m| &m.net.inv_scale);
        let output_scale = gather(s, &members, n_out, |m| &m.net.output_scale);
        let lower = gather(s, &members, n_out, |m| &m.lower);
        let upper = gather(s, &members, n_out, |m| &m.upper);
        let (a, b) = std::mem::take(s).split_at_mut(self.width);
        PerLaneMlp {
            owner: self,
            weights,
            mean,
            inv_scale,
            output_scale,
            lower,
            upper,
            a,
            b: &mut b[..self.width],
        }
    }
}
