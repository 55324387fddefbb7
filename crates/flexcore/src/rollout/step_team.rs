//! A team of threads for one caller's back-to-back short parallel calls (the persistent
//! [`Simulator`](super::Simulator)'s steps, tens of microseconds each).
//!
//! A rayon call from a thread outside the pool hands the whole job to the pool and puts the
//! caller to sleep until a worker wakes it: on 2 cores that is a wake-up of the pool, a second
//! one for the other worker, and a third for the caller, per call (about 11 us of a 42 us step
//! at N = 1024, measured idle). Here the caller works too: it posts the call to `threads - 1`
//! helper threads of its own and claims chunks of the work from a shared counter alongside
//! them, so a helper that wakes late simply takes fewer chunks, and nobody sleeps while work is
//! left. Between calls a helper spins for [`HELPER_SPIN`] (the gap between back-to-back calls
//! is a few microseconds) and then parks, so an idle team costs no CPU.
//!
//! Which thread runs a chunk is not fixed, so the work of a chunk must depend only on its
//! index (the simulator's chunks are lane groups by index): the results are then the same for
//! any number of threads.

use std::cell::UnsafeCell;
use std::marker::PhantomData;
use std::panic::{catch_unwind, resume_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, AtomicPtr, AtomicU8, AtomicUsize, Ordering};
use std::sync::Arc;
use std::thread::{self, JoinHandle, Thread};
use std::time::{Duration, Instant};

/// How long a helper waits for the next call, spinning, before it parks (a parked helper
/// takes a futex wake-up, several microseconds, to start on the next call).
pub const HELPER_SPIN: Duration = Duration::from_micros(50);

/// How long the caller spins for its helpers to finish their last chunks before it parks.
const CALLER_SPIN: Duration = Duration::from_micros(200);

/// A helper's slot: no call posted.
const IDLE: u8 = 0;
/// A call is posted and not yet taken.
const POSTED: u8 = 1;
/// The helper is running the posted call.
const TAKEN: u8 = 2;
/// The team is being dropped: the helper exits.
const SHUTDOWN: u8 = 3;

/// One call: `f(c)` for every chunk `c < chunks`, each claimed once from `next`.
struct Call<'a> {
    next: AtomicUsize,
    chunks: usize,
    f: &'a (dyn Fn(usize) + Sync),
    /// Woken by a helper when it finishes (the caller may have parked waiting for it).
    caller: Thread,
    /// Whether `f` panicked on a helper (the caller panics in turn once all are done).
    helper_panicked: AtomicBool,
}

impl Call<'_> {
    fn work(&self) {
        loop {
            let c = self.next.fetch_add(1, Ordering::Relaxed);
            if c >= self.chunks {
                return;
            }
            (self.f)(c);
        }
    }
}

struct Slot {
    state: AtomicU8,
    /// The posted call (valid while `state` is `POSTED` or `TAKEN`).
    call: AtomicPtr<Call<'static>>,
}

struct Helper {
    slot: Arc<Slot>,
    thread: Option<JoinHandle<()>>,
}

/// `threads - 1` helper threads that run the chunks of [`run`](Self::run) with its caller.
pub struct StepTeam {
    helpers: Vec<Helper>,
}

impl StepTeam {
    /// A team for `threads` threads in all (the caller and `threads - 1` helpers; `threads`
    /// of 0 or 1 makes a team that runs every call on the caller alone). Fails only when the
    /// system cannot start a thread.
    pub fn new(threads: usize) -> std::io::Result<Self> {
        let mut team = Self {
            helpers: Vec::new(),
        };
        for k in 1..threads.max(1) {
            let slot = Arc::new(Slot {
                state: AtomicU8::new(IDLE),
                call: AtomicPtr::new(std::ptr::null_mut()),
            });
            let mine = slot.clone();
            // On failure `team` is dropped here, which stops the helpers already started.
            let thread = thread::Builder::new()
                .name(format!("flexarm-sim-{k}"))
                .spawn(move || helper_loop(&mine))?;
            team.helpers.push(Helper {
                slot,
                thread: Some(thread),
            });
        }
        Ok(team)
    }

    /// Threads that take part in a call (the caller and the helpers).
    pub fn threads(&self) -> usize {
        self.helpers.len() + 1
    }

    /// Calls `f(c)` once for every `c` in `0..chunks`, spread over the caller and the
    /// helpers; returns when every call has returned. Allocates nothing.
    pub fn run(&self, chunks: usize, f: &(dyn Fn(usize) + Sync)) {
        let call = Call {
            next: AtomicUsize::new(0),
            chunks,
            f,
            caller: thread::current(),
            helper_panicked: AtomicBool::new(false),
        };
        if self.helpers.is_empty() || chunks <= 1 {
            call.work();
            return;
        }
        // SAFETY (lifetime erasure): a helper dereferences the pointer only after taking the
        // call (`POSTED` -> `TAKEN`) and not after it sets `IDLE`; below, this function does
        // not return before every slot is back to `IDLE` (each taken call finished, each
        // untaken one withdrawn), so `call` outlives every use.
        let ptr = std::ptr::from_ref(&call).cast_mut().cast::<Call<'static>>();
        for h in &self.helpers {
            h.slot.call.store(ptr, Ordering::Relaxed);
            h.slot.state.store(POSTED, Ordering::Release);
            if let Some(t) = &h.thread {
                // Only a parked helper costs a system call here.
                t.thread().unpark();
            }
        }
        // Even if a chunk panics here, the helpers must be done with `call` before it goes.
        let mine = catch_unwind(AssertUnwindSafe(|| call.work()));
        for h in &self.helpers {
            let state = &h.slot.state;
            // A helper that has not taken the call yet never will: the chunks are all done.
            if state
                .compare_exchange(POSTED, IDLE, Ordering::Acquire, Ordering::Acquire)
                .is_ok()
            {
                continue;
            }
            let start = Instant::now();
            while state.load(Ordering::Acquire) != IDLE {
                if start.elapsed() < CALLER_SPIN {
                    std::hint::spin_loop();
                } else {
                    // The helper unparks the caller after it sets `IDLE` (a stale wake-up
                    // from an earlier call only costs one more loop).
                    thread::park();
                }
            }
        }
        if let Err(panic) = mine {
            resume_unwind(panic);
        }
        if call.helper_panicked.load(Ordering::Relaxed) {
            panic!("a chunk panicked on a helper thread of the step team");
        }
    }
}

impl Drop for StepTeam {
    fn drop(&mut self) {
        for h in &mut self.helpers {
            h.slot.state.store(SHUTDOWN, Ordering::Release);
            if let Some(t) = h.thread.take() {
                t.thread().unpark();
                // A helper that panicked has nothing left to clean up.
                let _ = t.join();
            }
        }
    }
}

/// A helper: waits for a posted call (spinning, then parked), runs chunks of it, repeats.
fn helper_loop(slot: &Slot) {
    loop {
        let start = Instant::now();
        loop {
            match slot.state.load(Ordering::Acquire) {
                POSTED => break,
                SHUTDOWN => return,
                _ if start.elapsed() < HELPER_SPIN => std::hint::spin_loop(),
                // The caller unparks after posting; a wake-up before the park is kept.
                _ => thread::park(),
            }
        }
        if slot
            .state
            .compare_exchange(POSTED, TAKEN, Ordering::Acquire, Ordering::Relaxed)
            .is_err()
        {
            // Withdrawn by the caller (or shut down): look again.
            continue;
        }
        // SAFETY: the call stays alive until this slot is `IDLE` again (see `StepTeam::run`).
        let call = unsafe { &*slot.call.load(Ordering::Relaxed) };
        if catch_unwind(AssertUnwindSafe(|| call.work())).is_err() {
            call.helper_panicked.store(true, Ordering::Relaxed);
        }
        let caller = call.caller.clone();
        slot.state.store(IDLE, Ordering::Release);
        caller.unpark();
    }
}

/// A mutable slice that the chunks of one [`StepTeam::run`] split among themselves: chunk `c`
/// takes rows `c * rows_per_chunk ..` (disjoint for distinct `c`).
pub struct ChunkedRows<'a, T> {
    ptr: *mut T,
    len: usize,
    rows_per_chunk: usize,
    _rows: PhantomData<&'a mut [T]>,
    _not_sync_by_default: PhantomData<UnsafeCell<()>>,
}

// SAFETY: distinct chunks get disjoint rows (`chunk`), each chunk is claimed by one thread
// once per call, so sharing the view across threads hands each `&mut` row to one thread only.
unsafe impl<T: Send> Sync for ChunkedRows<'_, T> {}

impl<'a, T> ChunkedRows<'a, T> {
    pub fn new(rows: &'a mut [T], rows_per_chunk: usize) -> Self {
        Self {
            ptr: rows.as_mut_ptr(),
            len: rows.len(),
            rows_per_chunk: rows_per_chunk.max(1),
            _rows: PhantomData,
            _not_sync_by_default: PhantomData,
        }
    }

    /// The rows of chunk `c` (shorter for the last chunk, empty past the end).
    ///
    /// # Safety
    /// At most one caller at a time may hold the rows of a given `c` (in [`StepTeam::run`]
    /// every `c` is handed out once).
    #[allow(clippy::mut_from_ref)]
    pub unsafe fn chunk(&self, c: usize) -> &mut [T] {
        let start = (c * self.rows_per_chunk).min(self.len);
        let end = (start + self.rows_per_chunk).min(self.len);
        // SAFETY: `start..end` lies within the borrowed slice, and the caller guarantees that
        // no other reference to these rows exists.
        unsafe { std::slice::from_raw_parts_mut(self.ptr.add(start), end - start) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_chunk_runs_once_for_any_team_size() {
        for threads in 1..=4 {
            let team = StepTeam::new(threads).unwrap();
            assert_eq!(team.threads(), threads);
            for chunks in [0, 1, 2, 7, 100] {
                for _ in 0..50 {
                    let mut hits = vec![0u32; chunks];
                    let rows = ChunkedRows::new(&mut hits, 1);
                    // SAFETY: `run` hands out every chunk index once.
                    team.run(chunks, &|c| unsafe { rows.chunk(c)[0] += 1 });
                    assert!(hits.iter().all(|&h| h == 1), "{threads} {chunks}");
                }
            }
        }
    }

    #[test]
    fn chunks_split_the_rows_without_overlap() {
        let mut v: Vec<usize> = vec![0; 10];
        let rows = ChunkedRows::new(&mut v, 4);
        // SAFETY: one chunk at a time.
        unsafe {
            assert_eq!(rows.chunk(0).len(), 4);
            assert_eq!(rows.chunk(2).len(), 2);
            assert_eq!(rows.chunk(3).len(), 0);
        }
    }
}
