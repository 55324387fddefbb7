//! Rayon pools and task sizes.

use crate::error::ParamError;
use std::sync::{Arc, Mutex};

/// The cached pools, most recently used last.
static POOLS: Mutex<Vec<(usize, Arc<rayon::ThreadPool>)>> = Mutex::new(Vec::new());

/// The largest pool [`thread_pool`] builds: far more workers than any machine has cores, yet
/// a bound, so a mistyped `threads` cannot start millions of OS threads.
pub const MAX_THREADS: usize = 1024;

/// How many pools [`thread_pool`] keeps. A process that asks for many distinct sizes (a
/// `threads` sweep) would otherwise keep every pool's threads alive until exit.
pub const MAX_CACHED_POOLS: usize = 4;

/// A rayon pool of `threads` workers. Building a pool costs thread start-ups, which would
/// dominate small batches, so the most recently used [`MAX_CACHED_POOLS`] pools are kept; an
/// older one is dropped from the cache (its threads exit once no running batch holds it).
pub fn thread_pool(threads: usize) -> Result<Arc<rayon::ThreadPool>, ParamError> {
    if threads == 0 {
        return Err(ParamError::new("threads", 0, "an integer >= 1"));
    }
    if threads > MAX_THREADS {
        return Err(ParamError::new(
            "threads",
            threads,
            format!("an integer <= {MAX_THREADS}"),
        ));
    }
    let mut pools = POOLS.lock().unwrap_or_else(|e| e.into_inner());
    if let Some(i) = pools.iter().position(|(n, _)| *n == threads) {
        let entry = pools.remove(i);
        let pool = entry.1.clone();
        pools.push(entry);
        return Ok(pool);
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| ParamError::new("threads", threads, format!("a usable thread count ({e})")))?;
    let pool = Arc::new(pool);
    if pools.len() >= MAX_CACHED_POOLS {
        pools.remove(0);
    }
    pools.push((threads, pool.clone()));
    Ok(pool)
}

/// Number of pools [`thread_pool`] holds now (at most [`MAX_CACHED_POOLS`]).
pub fn cached_pools() -> usize {
    POOLS.lock().unwrap_or_else(|e| e.into_inner()).len()
}

/// MuJoCo's default chunk: enough work per task to amortise scheduling, enough tasks to
/// balance the load.
pub(super) fn min_chunk(n: usize, threads: usize) -> usize {
    (n / (10 * threads.max(1))).max(1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_pool_cache_is_bounded() {
        for t in 1..=MAX_CACHED_POOLS + 3 {
            let pool = thread_pool(t).unwrap();
            assert_eq!(pool.current_num_threads(), t);
        }
        assert!(cached_pools() <= MAX_CACHED_POOLS);
        // A cached size is returned again, not rebuilt.
        let a = thread_pool(2).unwrap();
        let b = thread_pool(2).unwrap();
        assert!(Arc::ptr_eq(&a, &b));
    }
}
