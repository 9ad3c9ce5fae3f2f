//! The process's allocator: the system's, with every allocation of 4 MiB or more advised onto transparent
//! huge pages (Linux `madvise(MADV_HUGEPAGE)`), so a wide cell's arrays cost a TLB entry per 2 MiB and not
//! per 4 KiB (docs/performance.md, "Huge pages, and what this machine's memory gives one process").
//!
//! Linux's default THP mode (`madvise`) gives huge pages only to memory that asks; the engine's per-grain
//! and per-pair arrays at N ≳ 8000 are several MiB each and are swept every step, which on a virtual machine
//! makes every 4 KiB page a nested page walk. Advising changes where memory lies, never a number computed in
//! it. Elsewhere, or with THP `never`, the advice is a no-op.

use std::alloc::{GlobalAlloc, Layout, System};

/// Size of a transparent huge page on x86-64 and aarch64 with 4 KiB base pages.
const HUGE_PAGE: usize = 2 << 20;

/// Allocations from this size on are advised: at least one whole huge page lies inside them.
pub const ADVISED_FROM: usize = 2 * HUGE_PAGE;

/// The system allocator, advising large blocks onto huge pages.
pub struct HugePageAlloc;

/// The whole huge pages inside `size` bytes from `ptr`, as (start, length), if any.
fn huge_interior(ptr: *mut u8, size: usize) -> Option<(usize, usize)> {
    if ptr.is_null() || size < ADVISED_FROM {
        return None;
    }
    let start = (ptr as usize).next_multiple_of(HUGE_PAGE);
    let end = (ptr as usize + size) / HUGE_PAGE * HUGE_PAGE;
    (end > start).then(|| (start, end - start))
}

#[cfg(target_os = "linux")]
fn advise(ptr: *mut u8, size: usize) {
    if let Some((start, len)) = huge_interior(ptr, size) {
        // SAFETY: the range lies inside a block just handed out; MADV_HUGEPAGE changes no content. A failure
        // (a kernel without THP) leaves the block as it was, which is correct, so the result is not needed.
        unsafe {
            libc::madvise(start as *mut libc::c_void, len, libc::MADV_HUGEPAGE);
        }
    }
}

#[cfg(not(target_os = "linux"))]
fn advise(_ptr: *mut u8, _size: usize) {}

// SAFETY: every call is the system allocator's, with the same layout; advice never moves or frees memory.
unsafe impl GlobalAlloc for HugePageAlloc {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        // SAFETY: the caller's contract, passed on.
        let ptr = unsafe { System.alloc(layout) };
        advise(ptr, layout.size());
        ptr
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        // SAFETY: the caller's contract, passed on.
        let ptr = unsafe { System.alloc_zeroed(layout) };
        advise(ptr, layout.size());
        ptr
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: the caller's contract, passed on.
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        // SAFETY: the caller's contract, passed on.
        let new = unsafe { System.realloc(ptr, layout, new_size) };
        advise(new, new_size);
        new
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_whole_huge_pages_inside_the_block_are_advised() {
        let mib = 1 << 20;
        // Below the threshold: nothing.
        assert_eq!(huge_interior((8 * mib) as *mut u8, ADVISED_FROM - 1), None);
        assert_eq!(huge_interior(std::ptr::null_mut(), 64 * mib), None);
        // Aligned start: all of it.
        assert_eq!(
            huge_interior((8 * mib) as *mut u8, 4 * mib),
            Some((8 * mib, 4 * mib))
        );
        // 16 bytes past a boundary, 5 MiB long: the one huge page from the next boundary to the last.
        assert_eq!(
            huge_interior((8 * mib + 16) as *mut u8, 5 * mib),
            Some((10 * mib, 2 * mib))
        );
        // 4 MiB from 1 MiB past a boundary: [2, 4) MiB only.
        assert_eq!(huge_interior((mib) as *mut u8, 4 * mib), Some((2 * mib, 2 * mib)));
    }

    /// The kernel records the advice as the `hg` flag of the mapping (`/proc/self/smaps`), whether or not
    /// huge pages are free at the time, so this holds on any Linux with THP compiled in.
    #[cfg(target_os = "linux")]
    #[test]
    fn a_large_vector_lies_in_a_mapping_advised_for_huge_pages() {
        if !std::path::Path::new("/sys/kernel/mm/transparent_hugepage").exists() {
            return; // a kernel without THP ignores the advice
        }
        let v: Vec<u8> = Vec::with_capacity(16 << 20);
        let addr = v.as_ptr() as usize + (8 << 20);
        let Ok(smaps) = std::fs::read_to_string("/proc/self/smaps") else {
            return; // no procfs: nothing to read the advice back from
        };
        let mut inside = false;
        let mut flags = None;
        for line in smaps.lines() {
            if let Some((range, _)) = line.split_once(' ')
                && let Some((a, b)) = range.split_once('-')
                && let (Ok(a), Ok(b)) = (usize::from_str_radix(a, 16), usize::from_str_radix(b, 16))
            {
                inside = a <= addr && addr < b;
            } else if inside && let Some(f) = line.strip_prefix("VmFlags:") {
                flags = Some(f.split_whitespace().map(str::to_owned).collect::<Vec<_>>());
            }
        }
        let flags = flags.expect("the vector's mapping is in /proc/self/smaps");
        assert!(flags.iter().any(|f| f == "hg"), "mapping flags {flags:?} lack hg");
        drop(v);
    }
}
