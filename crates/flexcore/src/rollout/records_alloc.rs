//! The batch records' memory: zeroed `Vec<f64>`s whose large ones are backed by huge pages.
//!
//! A batch writes its records `x (N, T, nx)`, `u`, `y` once, and the first write of every page
//! is a page fault in which the kernel maps and zeroes that page. With 4 KiB pages an Acrobot
//! batch of N = 4096 and 2501 records (410 MB) took 100 000 faults, about a quarter of the
//! batch's CPU time (docs/performance.md, "Records"). Transparent huge pages cut that 512-fold,
//! but in the usual `madvise` mode (`/sys/kernel/mm/transparent_hugepage/enabled`) only for
//! memory that asks for them.
//!
//! So a large buffer is allocated as before (the global allocator's `alloc_zeroed`: for a
//! large block a fresh anonymous mapping, zeroed lazily by the kernel, untouched until the
//! batch writes it) and then, before its first touch, the 2 MiB-aligned part inside it is
//! advised `MADV_HUGEPAGE`. The buffer stays an ordinary `Vec` (freed by the same allocator,
//! handed to numpy without a copy); at most the two partial 2 MiB blocks at its ends keep small
//! pages. Where the kernel refuses the advice (no THP, `never` mode, not Linux) the buffer is
//! the same, with small pages: the advice changes only how the zeroed pages are mapped, never
//! their contents, so results are the same bits either way.
//!
//! Off by default: on the project's machine (a virtual machine whose free memory is handed back
//! to its host, so a fresh 2 MiB block is faulted in again by the host at first touch) the
//! advice cut the faults 70-fold but cost 2-9x the system time (docs/performance.md,
//! "Records"). `FLEXARM_HUGEPAGES=1` (read once, at the first large allocation) turns it on,
//! for machines where huge pages are cheap and for side-by-side measurements
//! (`benchmarks/rollout_acrobot.py`).

use std::alloc::{alloc_zeroed, Layout};
use std::sync::OnceLock;

/// The transparent huge page size of x86-64 and of arm64 with 4 KiB pages (bytes).
const HUGE_PAGE: usize = 2 << 20;

/// Buffers from this size on (bytes) are advised. Smaller ones have at most 2000 small pages
/// (a few milliseconds of faults) and may share huge blocks with unrelated heap memory.
pub const HUGE_PAGES_FROM: usize = 4 * HUGE_PAGE;

/// Whether large record buffers ask for huge pages: only with `FLEXARM_HUGEPAGES=1`.
pub fn huge_pages_enabled() -> bool {
    static ENABLED: OnceLock<bool> = OnceLock::new();
    *ENABLED.get_or_init(|| std::env::var("FLEXARM_HUGEPAGES").is_ok_and(|v| v.trim() == "1"))
}

/// A zeroed buffer of `len` float64, or `None` when the allocator refuses it (an address-space
/// or cgroup limit: the caller reports it, where `vec![0.0; len]` would abort the process).
/// From [`HUGE_PAGES_FROM`] bytes on, where [`huge_pages_enabled`], its 2 MiB-aligned interior
/// is advised for huge pages (see the module docs). The pages are mapped at their first write,
/// by whichever thread writes them.
pub fn zeroed_records(len: usize) -> Option<Vec<f64>> {
    zeroed_records_advised(len, huge_pages_enabled())
}

/// [`zeroed_records`] with the huge-page advice on or off (`huge_pages`).
fn zeroed_records_advised(len: usize, huge_pages: bool) -> Option<Vec<f64>> {
    if len == 0 {
        return Some(Vec::new());
    }
    let layout = Layout::array::<f64>(len).ok()?;
    // SAFETY: `layout` has a non-zero size (len > 0). A non-null result is a zeroed block of
    // `len` f64 (all-zero bits are 0.0) from the global allocator with the layout `Vec<f64>`
    // uses for capacity `len`, so `Vec` may own and free it.
    unsafe {
        let ptr = alloc_zeroed(layout) as *mut f64;
        if ptr.is_null() {
            return None;
        }
        if huge_pages && layout.size() >= HUGE_PAGES_FROM {
            advise_huge_pages(ptr as usize, layout.size());
        }
        Some(Vec::from_raw_parts(ptr, len, len))
    }
}

/// The 2 MiB-aligned blocks inside `[start, start + bytes)`, as `(first, length)` (length 0
/// when none fits).
fn aligned_interior(start: usize, bytes: usize) -> (usize, usize) {
    let first = start.next_multiple_of(HUGE_PAGE);
    let end = (start + bytes) / HUGE_PAGE * HUGE_PAGE;
    (first, end.saturating_sub(first))
}

/// Advises the aligned interior of the allocation `[start, start + bytes)` `MADV_HUGEPAGE`;
/// a refusal (`EINVAL` without THP) leaves small pages, so it is ignored.
#[cfg(target_os = "linux")]
fn advise_huge_pages(start: usize, bytes: usize) {
    let (first, len) = aligned_interior(start, bytes);
    if len > 0 {
        // SAFETY: `[first, first + len)` is page-aligned and inside a live allocation of ours;
        // MADV_HUGEPAGE changes only how its future faults are served, never its contents.
        unsafe {
            libc::madvise(first as *mut libc::c_void, len, libc::MADV_HUGEPAGE);
        }
    }
}

#[cfg(not(target_os = "linux"))]
fn advise_huge_pages(_start: usize, _bytes: usize) {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_interior_is_the_whole_aligned_blocks_inside() {
        let m = HUGE_PAGE;
        assert_eq!(aligned_interior(0, 3 * m), (0, 3 * m));
        assert_eq!(aligned_interior(16, 3 * m), (m, 2 * m));
        assert_eq!(aligned_interior(16, 3 * m - 32), (m, m));
        assert_eq!(aligned_interior(m - 16, 2 * m + 32), (m, 2 * m));
        assert_eq!(aligned_interior(16, m), (m, 0));
        assert_eq!(aligned_interior(m + 1, m - 2), (2 * m, 0));
    }

    #[test]
    fn buffers_are_zero_and_writable_at_every_size() {
        let sizes = [0, 1, 1000, HUGE_PAGES_FROM / 8 + 3, 3 * HUGE_PAGES_FROM / 8];
        for (len, advised) in sizes.into_iter().flat_map(|n| [(n, false), (n, true)]) {
            let mut v = zeroed_records_advised(len, advised).unwrap();
            assert_eq!(v.len(), len);
            assert!(v.iter().all(|x| x.to_bits() == 0));
            v.iter_mut().enumerate().for_each(|(i, x)| *x = i as f64);
            assert!(v.iter().enumerate().all(|(i, x)| *x == i as f64));
        }
    }

    /// The kernel's flags of the mapping holding `addr` (`VmFlags` of /proc/self/smaps).
    #[cfg(target_os = "linux")]
    fn vm_flags(addr: usize) -> Option<Vec<String>> {
        let smaps = std::fs::read_to_string("/proc/self/smaps").ok()?;
        let mut inside = false;
        for line in smaps.lines() {
            let range = line.split_whitespace().next().unwrap_or("");
            if let Some((lo, hi)) = range.split_once('-') {
                if let (Ok(lo), Ok(hi)) =
                    (usize::from_str_radix(lo, 16), usize::from_str_radix(hi, 16))
                {
                    inside = (lo..hi).contains(&addr);
                    continue;
                }
            }
            if let Some(flags) = line.strip_prefix("VmFlags:").filter(|_| inside) {
                return Some(flags.split_whitespace().map(String::from).collect());
            }
        }
        None
    }

    /// The advice reaches the kernel: the aligned interior's mapping carries `hg` (huge pages
    /// advised), the head below it does not. Skipped where THP is not built into the kernel.
    #[cfg(target_os = "linux")]
    #[test]
    fn large_buffers_are_advised_for_huge_pages() {
        let thp = std::path::Path::new("/sys/kernel/mm/transparent_hugepage/enabled");
        if !thp.exists() {
            return;
        }
        let len = 4 * HUGE_PAGES_FROM / 8;
        let v = zeroed_records_advised(len, true).unwrap();
        let (first, bytes) = aligned_interior(v.as_ptr() as usize, len * 8);
        assert!(bytes >= 2 * HUGE_PAGE);
        let inner = vm_flags(first + HUGE_PAGE).unwrap();
        assert!(inner.iter().any(|f| f == "hg"), "{inner:?}");
        if first > v.as_ptr() as usize {
            let head = vm_flags(v.as_ptr() as usize).unwrap();
            assert!(!head.iter().any(|f| f == "hg"), "{head:?}");
        }
    }

    #[test]
    fn a_size_beyond_the_address_space_is_none() {
        assert!(zeroed_records(usize::MAX / 4).is_none());
    }
}
