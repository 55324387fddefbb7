//! A controller's law in the form the batch engine evaluates in SIMD lanes
//! (`rollout::lane_control`), so that a population of such laws (a tuning generation) runs
//! side by side in the lanes, and the saturations a task wraps around them fold into the law.

use super::{Mlp, StateFeedback};

/// A law the lanes evaluate, giving the bits of its scalar evaluation.
#[derive(Debug, Clone)]
pub enum LaneForm {
    /// `u = clamp(u_ff - K (x - x_ref), u_min, u_max)`.
    Feedback(StateFeedback),
    /// The MLP's forward pass, its output clamped into `[lower, upper]`.
    Mlp(ClampedMlp),
}

/// An [`Mlp`] whose output `output_scale * f(y)` is clamped into `[lower, upper]` (N m,
/// `(nu,)` each) in place of its own `[-u_max, u_max]`.
#[derive(Debug, Clone)]
pub struct ClampedMlp {
    pub(crate) net: Mlp,
    pub(crate) lower: Vec<f64>,
    pub(crate) upper: Vec<f64>,
}

impl ClampedMlp {
    /// The network with its own limits (the clamp `Mlp::forward` applies).
    pub fn new(net: Mlp) -> Self {
        let lower = net.u_max.iter().map(|l| -l).collect();
        let upper = net.u_max.clone();
        Self { net, lower, upper }
    }
}

impl LaneForm {
    /// This law followed by `u = clamp(u, lower, upper)` (`(nu,)` each, `lower <= upper`, no
    /// NaN: a `Saturated` wrapper), as one law with the same outputs bit for bit, if for each
    /// input the two intervals overlap (see [`fold_limits`]); `None` otherwise.
    pub fn then_clamped(self, lower: &[f64], upper: &[f64]) -> Option<Self> {
        match self {
            LaneForm::Feedback(mut f) => fold_limits(&mut f.u_min, &mut f.u_max, lower, upper)
                .then_some(LaneForm::Feedback(f)),
            LaneForm::Mlp(mut m) => {
                fold_limits(&mut m.lower, &mut m.upper, lower, upper).then_some(LaneForm::Mlp(m))
            }
        }
    }
}

/// Replaces the limits `[lo, hi]` of a clamp by those of the clamp followed by
/// `clamp(., lower, upper)`: `[clamp(lo, lower, upper), clamp(hi, lower, upper)]`, which gives
/// the same bits as the two clamps (`f64::clamp` returns its input or a bound, and every
/// comparison decides the same way) when the intervals overlap. Disjoint intervals are left
/// alone and give `false`: their nested clamps always return the outer bound, while one clamp
/// returns an input equal to it, which may differ in the sign of a zero.
pub(crate) fn fold_limits(lo: &mut [f64], hi: &mut [f64], lower: &[f64], upper: &[f64]) -> bool {
    let overlap = (0..lo.len()).all(|r| lower[r] <= hi[r] && lo[r] <= upper[r]);
    if overlap {
        for r in 0..lo.len() {
            lo[r] = lo[r].clamp(lower[r], upper[r]);
            hi[r] = hi[r].clamp(lower[r], upper[r]);
        }
    }
    overlap
}

#[cfg(test)]
mod tests {
    use super::fold_limits;

    /// A clamp of a clamp equals the folded clamp bit for bit, over random values and bounds
    /// (signed zeros, infinities, ties, touching intervals) and NaN inputs; disjoint intervals
    /// are not folded.
    #[test]
    fn folded_limits_give_the_bits_of_nested_clamps() {
        let pick = [
            -2.0,
            -1.0,
            -0.5,
            -0.0,
            0.0,
            0.5,
            1.0,
            2.0,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ];
        let mut seed = 12345u64;
        let mut next = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            pick[(seed >> 33) as usize % pick.len()]
        };
        let (mut folded, mut disjoint) = (0, 0);
        for _ in 0..20000 {
            let (a, b, c, d) = (next(), next(), next(), next());
            let (lo1, hi1) = (a.min(b), a.max(b));
            let (lo2, hi2) = (c.min(d), c.max(d));
            let (mut lo, mut hi) = ([lo1], [hi1]);
            if !fold_limits(&mut lo, &mut hi, &[lo2], &[hi2]) {
                assert!(
                    hi1 < lo2 || hi2 < lo1,
                    "[{lo1}, {hi1}] [{lo2}, {hi2}] overlap"
                );
                assert_eq!((lo, hi), ([lo1], [hi1]), "left alone");
                disjoint += 1;
                continue;
            }
            folded += 1;
            for v in [next(), next() * 0.75, f64::NAN] {
                let nested = v.clamp(lo1, hi1).clamp(lo2, hi2);
                let once = v.clamp(lo[0], hi[0]);
                assert_eq!(
                    nested.to_bits(),
                    once.to_bits(),
                    "{v} in [{lo1}, {hi1}] [{lo2}, {hi2}]"
                );
            }
        }
        assert!(
            folded > 10000 && disjoint > 1000,
            "{folded} folded, {disjoint} disjoint"
        );
    }
}
