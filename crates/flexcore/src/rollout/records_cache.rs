//! The batch records' memory kept for the next batch: a cache of freed record buffers.
//!
//! A batch that records every step writes hundreds of megabytes once (the Acrobot benchmark's
//! `x` and `u` at N = 4096: 410 MB), and the first write of every page is a page fault in
//! which the kernel maps and zeroes it: about half the wall time of that batch on the
//! project's machine (docs/performance.md, "Records"), more than the integration. Fresh memory
//! is the only way the allocator can give a block that large (a fresh mapping, unmapped again
//! when numpy frees the array), so a loop of batches (Monte Carlo studies, tuning generations,
//! the benchmarks' repeats) pays those faults on every batch.
//!
//! So a record buffer the caller no longer needs (numpy freed the array that owned it, see
//! flexpy's `records.rs`) is handed back here instead of to the allocator, and the next batch
//! of about the same size takes it, its pages already mapped. What it holds is whatever the
//! previous batch left: a buffer taken from here is written whole by its new batch (every
//! record of every rollout, NaN after a failure; a cancelled batch is discarded), so results do
//! not depend on the cache (`tests/test_record_cache.py` poisons the returned buffers and
//! compares against the cache switched off).
//!
//! Bounded: buffers from [`CACHED_FROM`] bytes (smaller ones are the allocator's business) up
//! to a budget of `FLEXARM_RECORD_CACHE_MB` MiB (read once; default the smaller of 1 GiB and an
//! eighth of the machine's memory; 0 switches the cache off), the least recently returned
//! buffer evicted first. [`release_cached_records`] gives it all back to the system
//! (`flexarm.release_record_memory()`); the batch engine's memory check does so before it
//! refuses a batch.

use super::records_alloc::zeroed_records;
use std::sync::{Mutex, OnceLock};

/// Buffers from this size on (bytes) are cached: below it the allocator's own heap reuses
/// the memory (glibc maps blocks separately only from 128 KiB to 32 MiB up).
pub const CACHED_FROM: usize = 1 << 20;

/// The budget (bytes): `FLEXARM_RECORD_CACHE_MB`, else the smaller of 1 GiB and an eighth of
/// the machine's memory (`MemTotal`; 1 GiB where it cannot be read).
pub fn record_cache_budget() -> usize {
    static BUDGET: OnceLock<usize> = OnceLock::new();
    *BUDGET.get_or_init(|| {
        let from_env = std::env::var("FLEXARM_RECORD_CACHE_MB")
            .ok()
            .and_then(|v| v.trim().parse::<usize>().ok());
        match from_env {
            Some(mib) => mib.saturating_mul(1 << 20),
            None => (1usize << 30).min(total_memory().map_or(usize::MAX, |m| m / 8)),
        }
    })
}

/// The machine's memory (bytes), from `/proc/meminfo`.
fn total_memory() -> Option<usize> {
    let info = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = info.lines().find(|l| l.starts_with("MemTotal:"))?;
    let kib: usize = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

/// The cached buffers, least recently returned first, and their bytes.
struct Cache {
    buffers: Vec<Vec<f64>>,
    bytes: usize,
}

fn cache() -> &'static Mutex<Cache> {
    static CACHE: Mutex<Cache> = Mutex::new(Cache {
        buffers: Vec::new(),
        bytes: 0,
    });
    &CACHE
}

fn lock() -> std::sync::MutexGuard<'static, Cache> {
    // A panic while holding the lock leaves a consistent cache (every operation on it is a
    // push, a remove or an addition), so a poisoned lock is taken over.
    cache()
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner())
}

fn bytes_of(buffer: &Vec<f64>) -> usize {
    buffer.capacity() * std::mem::size_of::<f64>()
}

/// A record buffer of `len` float64 whose every element the caller writes before reading:
/// a cached one of `len` to `2 len` capacity (the smallest; contents: what its last batch left)
/// or a fresh zeroed one ([`zeroed_records`]). `None` when the allocator refuses it.
pub fn record_buffer(len: usize) -> Option<Vec<f64>> {
    if len * std::mem::size_of::<f64>() >= CACHED_FROM {
        let mut cache = lock();
        let best = (cache.buffers.iter().enumerate())
            .filter(|(_, b)| (len..=2 * len).contains(&b.capacity()))
            .min_by_key(|(_, b)| b.capacity())
            .map(|(i, _)| i);
        if let Some(i) = best {
            let mut buffer = cache.buffers.remove(i);
            cache.bytes -= bytes_of(&buffer);
            drop(cache);
            buffer.truncate(len);
            return Some(buffer);
        }
    }
    zeroed_records(len)
}

/// Takes back a record buffer the caller is done with: cached if it is large enough and the
/// budget allows, the oldest buffers evicted to make room; else freed. The evicted buffers are
/// freed after the lock is released (unmapping a large buffer takes milliseconds).
pub fn return_record_buffer(buffer: Vec<f64>) {
    return_within(buffer, record_cache_budget());
}

/// [`return_record_buffer`] with the budget `budget` (bytes).
fn return_within(mut buffer: Vec<f64>, budget: usize) {
    let bytes = bytes_of(&buffer);
    if bytes < CACHED_FROM || bytes > budget {
        return;
    }
    // Whole capacity again: every element of it was initialised (zeroed at allocation, then
    // written as f64), and a later batch may take it for a larger request.
    // SAFETY: the capacity's elements are initialised f64 values (see above).
    unsafe { buffer.set_len(buffer.capacity()) };
    let mut evicted = Vec::new();
    {
        let mut cache = lock();
        while cache.bytes + bytes > budget && !cache.buffers.is_empty() {
            let oldest = cache.buffers.remove(0);
            cache.bytes -= bytes_of(&oldest);
            evicted.push(oldest);
        }
        cache.bytes += bytes;
        cache.buffers.push(buffer);
    }
    drop(evicted);
}

/// Frees every cached buffer; returns the bytes given back to the system.
pub fn release_cached_records() -> usize {
    let buffers = {
        let mut cache = lock();
        cache.bytes = 0;
        std::mem::take(&mut cache.buffers)
    };
    buffers.iter().map(bytes_of).sum()
}

/// The bytes the cache holds now.
pub fn cached_record_bytes() -> usize {
    lock().bytes
}

#[cfg(test)]
mod tests {
    use super::*;

    // One test for the whole process-wide cache: tests run in parallel threads.
    #[test]
    fn buffers_come_back_by_size_and_leave_within_the_budget() {
        release_cached_records();
        let len = CACHED_FROM / 8 * 3;
        let mut first = record_buffer(len).unwrap();
        assert_eq!(first.len(), len);
        assert!(
            first.iter().all(|x| x.to_bits() == 0),
            "fresh buffers are zeroed"
        );
        first.fill(7.0);
        let address = first.as_ptr();
        return_record_buffer(first);
        assert_eq!(cached_record_bytes(), len * 8);

        // Too large (more than twice the request) and too small are not taken.
        let too_small = record_buffer(len / 3).unwrap();
        let too_large = record_buffer(len + 1).unwrap();
        assert_ne!(too_small.as_ptr(), address);
        assert_ne!(too_large.as_ptr(), address);
        // A request of half to all of it takes it, with the last batch's contents.
        let again = record_buffer(len / 2 + 1).unwrap();
        assert_eq!(again.as_ptr(), address);
        assert_eq!(again.len(), len / 2 + 1);
        assert!(again.iter().all(|x| *x == 7.0));
        assert_eq!(cached_record_bytes(), 0);
        // It comes back whole and serves a request of its full size.
        return_record_buffer(again);
        let whole = record_buffer(len).unwrap();
        assert_eq!((whole.as_ptr(), whole.len()), (address, len));
        return_record_buffer(whole);

        // Small buffers are not kept.
        return_record_buffer(vec![0.0; 16]);
        assert_eq!(cached_record_bytes(), len * 8);

        // Within the budget: returning a third buffer to a budget of two and a half evicts the
        // oldest; a buffer larger than the budget is not kept.
        let budget = len * 8 * 5 / 2;
        release_cached_records();
        let buffers: Vec<Vec<f64>> = (0..3).map(|i| vec![i as f64; len]).collect();
        let addresses: Vec<*const f64> = buffers.iter().map(|b| b.as_ptr()).collect();
        buffers.into_iter().for_each(|b| return_within(b, budget));
        assert_eq!(cached_record_bytes(), 2 * len * 8);
        let kept: Vec<Vec<f64>> = (0..2).map(|_| record_buffer(len).unwrap()).collect();
        let mut kept_addresses: Vec<*const f64> = kept.iter().map(|b| b.as_ptr()).collect();
        kept_addresses.sort();
        let mut newest = addresses[1..].to_vec();
        newest.sort();
        assert_eq!(kept_addresses, newest);
        kept.into_iter().for_each(|b| return_within(b, budget));
        return_within(vec![0.0; 3 * len], budget);
        assert_eq!(cached_record_bytes(), 2 * len * 8);
        assert!(release_cached_records() > 0);
        assert_eq!(cached_record_bytes(), 0);
    }
}
