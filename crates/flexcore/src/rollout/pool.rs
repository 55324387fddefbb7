//! Rayon pools and task sizes.

use crate::error::ParamError;
use std::sync::{Arc, Mutex};

/// A rayon pool of `threads` workers, built once per thread count and kept: building a pool
/// costs thread start-ups, which would dominate small batches.
pub fn thread_pool(threads: usize) -> Result<Arc<rayon::ThreadPool>, ParamError> {
    static POOLS: Mutex<Vec<(usize, Arc<rayon::ThreadPool>)>> = Mutex::new(Vec::new());
    if threads == 0 {
        return Err(ParamError::new("threads", 0, "an integer >= 1"));
    }
    let mut pools = POOLS.lock().unwrap_or_else(|e| e.into_inner());
    if let Some((_, pool)) = pools.iter().find(|(n, _)| *n == threads) {
        return Ok(pool.clone());
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| ParamError::new("threads", threads, format!("a usable thread count ({e})")))?;
    let pool = Arc::new(pool);
    pools.push((threads, pool.clone()));
    Ok(pool)
}

/// MuJoCo's default chunk: enough work per task to amortise scheduling, enough tasks to
/// balance the load.
pub(super) fn min_chunk(n: usize, threads: usize) -> usize {
    (n / (10 * threads.max(1))).max(1)
}
