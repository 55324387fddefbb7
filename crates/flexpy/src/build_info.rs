//! How this native module was compiled: the CPU features the batch engine may use, so that a
//! speed figure can say which build produced it.

use pyo3::prelude::*;
use pyo3::types::PyDict;

/// `{"arch", "cpu_features" (list of the SIMD features compiled in), "debug" (bool),
/// "simd_level" (the lane kernels' level in use: "baseline", "avx2" or "avx512", chosen at run
/// time from the CPU, or the one `FLEXARM_SIMD` asks for), "simd_level_two_link" (the two-link
/// arm's kernels' level: "baseline" in a build for an AVX2 CPU, where the build's own code is
/// its fastest, unless a level was asked for), "simd_detected" (the best level this CPU has),
/// "simd_lanes" (rollouts per lane group at that level)}`.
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
    d.set_item(
        "simd_level_two_link",
        flexcore::simd::level_preferring_build_code().name(),
    )?;
    d.set_item("simd_detected", flexcore::simd::detected().name())?;
    d.set_item("simd_lanes", level.width())?;
    Ok(d)
}
