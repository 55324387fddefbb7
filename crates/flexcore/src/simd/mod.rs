//! SIMD lanes with run-time CPU dispatch.
//!
//! [`Lanes<W>`] is `W` doubles with elementwise IEEE operations (no fused multiply-add), so a
//! kernel written once over `Lanes<W>` gives the same bits at every width and on every CPU.
//! The kernels are compiled several times, once per [`Level`], inside
//! `#[target_feature(enable = ...)]` functions (the lane operations are `#[inline(always)]`,
//! so they take the instruction set of the kernel they are inlined into), and [`level`] picks
//! one at run time from the CPU's features. A portable build (no `-C target-cpu=native`, as
//! `pip install` makes) therefore runs the AVX2 or AVX-512 kernels on a CPU that has them.
//!
//! `FLEXARM_SIMD=baseline|avx2|avx512` (read once, at the first batch) picks the level, for
//! measurements and tests; a level the CPU lacks falls back to the best one it has.

mod lanes;
mod trig;
#[cfg(target_arch = "x86_64")]
mod whole512;

pub use lanes::{F64x4, F64x8, LaneBuffer, Lanes, Mask};
pub use trig::mask_bools;

use std::sync::atomic::{AtomicBool, AtomicU8, Ordering};

/// An instruction-set level of the lane kernels.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Level {
    /// x86-64 baseline (SSE2), or any other architecture: 4 lanes in 128-bit registers.
    Baseline,
    /// AVX2 (256-bit): 4 lanes.
    Avx2,
    /// AVX-512 F/DQ/VL (512-bit): 16 lanes in two registers (two independent dependency
    /// chains per operation; one register's chain left half the vector units idle, see
    /// `docs/performance.md`, "Two registers per lane group").
    Avx512,
}

impl Level {
    /// The name reported by `flexarm.build_info()` and accepted by `FLEXARM_SIMD`.
    pub fn name(self) -> &'static str {
        match self {
            Level::Baseline => "baseline",
            Level::Avx2 => "avx2",
            Level::Avx512 => "avx512",
        }
    }

    /// Rollouts advanced together by this level's kernels.
    pub fn width(self) -> usize {
        match self {
            Level::Avx512 => 16,
            _ => 4,
        }
    }

    fn from_u8(v: u8) -> Self {
        match v {
            2 => Level::Avx512,
            1 => Level::Avx2,
            _ => Level::Baseline,
        }
    }

    fn parse(s: &str) -> Option<Self> {
        match s.trim().to_ascii_lowercase().as_str() {
            "baseline" | "sse2" | "portable" => Some(Level::Baseline),
            "avx2" => Some(Level::Avx2),
            "avx512" | "avx-512" => Some(Level::Avx512),
            _ => None,
        }
    }
}

/// The best level this CPU supports.
pub fn detected() -> Level {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f")
            && std::arch::is_x86_feature_detected!("avx512dq")
            && std::arch::is_x86_feature_detected!("avx512vl")
        {
            return Level::Avx512;
        }
        if std::arch::is_x86_feature_detected!("avx2") {
            return Level::Avx2;
        }
    }
    Level::Baseline
}

const UNSET: u8 = u8::MAX;
static CHOSEN: AtomicU8 = AtomicU8::new(UNSET);
/// Whether the level was asked for (`FLEXARM_SIMD`, [`set_level`]) rather than defaulted.
static ASKED: AtomicBool = AtomicBool::new(false);

/// The level used unless `FLEXARM_SIMD` asks for another: [`detected`], the widest the CPU
/// has. On x86-64 the 8-lane operations are 512-bit intrinsics in every build (`whole512`):
/// as loops LLVM would split them into 256-bit halves (tuned for an AVX-512 CPU) or vectorise
/// them poorly (a portable build, 0.6x); whole, and two registers at a time (16 lanes), the
/// AVX-512 kernels are the fastest in every build (docs/performance.md, "Where the time goes").
fn default_level() -> Level {
    detected()
}

/// The level the lane kernels run at: the default (see `default_level`), or the one
/// `FLEXARM_SIMD` asks for (capped at [`detected`]).
pub fn level() -> Level {
    let v = CHOSEN.load(Ordering::Relaxed);
    if v != UNSET {
        return Level::from_u8(v);
    }
    let best = detected();
    let asked = std::env::var("FLEXARM_SIMD")
        .ok()
        .and_then(|s| Level::parse(&s));
    ASKED.store(asked.is_some(), Ordering::Relaxed);
    let chosen = asked.map_or_else(default_level, |asked| asked.min(best));
    CHOSEN.store(chosen as u8, Ordering::Relaxed);
    chosen
}

/// Whether the level was asked for (`FLEXARM_SIMD`, [`set_level`]) rather than defaulted.
pub fn level_asked() -> bool {
    level();
    ASKED.load(Ordering::Relaxed)
}

/// Runs the lane kernels at `asked` (capped at [`detected`]) from now on, process-wide;
/// returns the level in use. Results are the same bits at every level: this is for
/// measurements and for the tests that show it.
pub fn set_level(asked: Level) -> Level {
    let chosen = asked.min(detected());
    ASKED.store(true, Ordering::Relaxed);
    CHOSEN.store(chosen as u8, Ordering::Relaxed);
    chosen
}

/// A lane kernel: code generic over the lane width, run by [`dispatch`] at the width and with
/// the instruction set of a level. `run` must be `#[inline(always)]` (and everything it calls
/// on lanes), so that it is compiled inside the level's `#[target_feature]` function.
pub trait Kernel {
    type Output;
    fn run<const W: usize>(self) -> Self::Output;
}

/// Runs `kernel` at `level` (which must not exceed [`detected`]: [`level`] and [`set_level`]
/// guarantee it): `W = 16` on AVX-512, else `W = 4`.
#[inline]
pub fn dispatch<K: Kernel>(level: Level, kernel: K) -> K::Output {
    assert!(level <= detected(), "SIMD level {level:?} beyond this CPU");
    match level {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: the CPU has AVX-512 F/DQ/VL (asserted above).
        Level::Avx512 => unsafe { run_avx512(kernel) },
        // A build whose target has AVX2 runs its own code: it has every feature of the AVX2
        // level, and a `#[target_feature]` copy of it on an AVX-512 target was measured 1.5x
        // slower (LLVM joined some 256-bit halves into 512-bit instructions, which take port
        // 1's vector unit from the 256-bit rest; docs/performance.md).
        #[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
        Level::Avx2 => on_aligned_frame(|| kernel.run::<4>()),
        #[cfg(all(target_arch = "x86_64", not(target_feature = "avx2")))]
        // SAFETY: the CPU has AVX2 (asserted above).
        Level::Avx2 => unsafe { run_avx2(kernel) },
        _ => on_aligned_frame(|| kernel.run::<4>()),
    }
}

/// A cache line's alignment, for [`on_aligned_frame`].
#[repr(C, align(64))]
struct CacheLineAligned([u8; 64]);

/// Runs `f` (inlined) in a stack frame realigned to 64 bytes. The kernels keep arrays of lanes
/// on the stack (stage values, spilled registers) at fixed offsets from the stack pointer, which
/// the caller leaves aligned to 16 bytes only: where it fell within a cache line decided how
/// many of those 64-byte loads and stores straddled two lines, so the same kernel ran at 32-47
/// M steps/s from process to process (the Acrobot on the main thread, whose stack offset moves
/// with the size of the environment; docs/performance.md, "An aligned stack frame"). An
/// aligned local the compiler cannot remove makes it realign the frame in the prologue.
#[inline(always)]
fn on_aligned_frame<R>(f: impl FnOnce() -> R) -> R {
    let anchor = CacheLineAligned([0; 64]);
    std::hint::black_box(&anchor);
    f()
}

#[cfg(all(target_arch = "x86_64", not(target_feature = "avx2")))]
#[target_feature(enable = "avx2")]
unsafe fn run_avx2<K: Kernel>(kernel: K) -> K::Output {
    on_aligned_frame(|| kernel.run::<4>())
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512dq,avx512vl")]
unsafe fn run_avx512<K: Kernel>(kernel: K) -> K::Output {
    on_aligned_frame(|| kernel.run::<16>())
}
