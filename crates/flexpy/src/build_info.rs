//! How this native module was compiled and which SIMD level its lane kernels run at in this
//! process, so that a speed figure can say which build and which kernels produced it.

use pyo3::prelude::*;
use pyo3::types::PyDict;

/// `{"arch", "cpu_features", "debug", "simd_level", "simd_detected", "simd_lanes"}`. Fixed at
/// compile time: `arch` (the target architecture), `cpu_features` (those of `sse4.2`, `avx`,
/// `avx2`, `fma`, `avx512f`, `neon` the build's target enables: all but `neon` for
/// `-C target-cpu=native` on an AVX-512 x86-64), `debug` (whether debug assertions are on).
/// Read at run time: `simd_level` (the level of every lane kernel: `"baseline"`, `"avx2"` or
/// `"avx512"`; the one `FLEXARM_SIMD` or `simd::set_level` asks for, capped at
/// `simd_detected`, else `simd_detected`), `simd_detected` (the best level this CPU has) and
/// `simd_lanes` (rollouts advanced together at `simd_level`: 16 for `"avx512"`, in two 512-bit
/// registers, else 4).
#[pyfunction]
pub fn build_info<'py>(py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
    let mut features: Vec<&str> = Vec::new();
    if cfg!(target_feature = "sse4.2") {
        features.push("sse4.2");
    }
    if cfg!(target_feature = "avx") {
        features.push("avx");
    }
    if cfg!(target_feature = "avx2") {
        features.push("avx2");
    }
    if cfg!(target_feature = "fma") {
        features.push("fma");
    }
    if cfg!(target_feature = "avx512f") {
        features.push("avx512f");
    }
    if cfg!(target_feature = "neon") {
        features.push("neon");
    }
    let d = PyDict::new(py);
    d.set_item("arch", std::env::consts::ARCH)?;
    d.set_item("cpu_features", features)?;
    d.set_item("debug", cfg!(debug_assertions))?;
    let level = flexcore::simd::level();
    d.set_item("simd_level", level.name())?;
    d.set_item("simd_detected", flexcore::simd::detected().name())?;
    d.set_item("simd_lanes", level.width())?;
    Ok(d)
}
