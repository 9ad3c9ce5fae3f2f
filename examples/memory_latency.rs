//! What this machine's memory gives one process: the latency of a load that cannot be prefetched (a
//! pointer chase around a random cycle of 64-byte lines) in blocks of 512 KiB to 64 MiB, on 4 KiB pages and
//! on transparent huge pages, and the bandwidth of a streamed read-modify-write (diagnostic; the table of
//! docs/performance.md, "Huge pages, and what this machine's memory gives one process").
//!
//! `cargo run --example memory_latency`
use std::alloc::{GlobalAlloc, Layout, System};
use std::time::Instant;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

const LINE: usize = 64;
const HUGE_PAGE: usize = 2 << 20;
const HOPS: usize = 10_000_000;

/// A block of `bytes` from the system allocator (not the library's, which advises large blocks itself),
/// aligned to a huge page and advised onto huge pages if `huge`.
struct Block {
    ptr: *mut usize,
    layout: Layout,
}

impl Block {
    fn new(bytes: usize, huge: bool) -> Block {
        let layout = Layout::from_size_align(bytes.max(HUGE_PAGE), HUGE_PAGE).expect("valid layout");
        // SAFETY: a non-zero size.
        let ptr = unsafe { System.alloc(layout) }.cast::<usize>();
        assert!(!ptr.is_null(), "out of memory");
        #[cfg(target_os = "linux")]
        if huge {
            // SAFETY: the whole block, just allocated.
            unsafe { libc::madvise(ptr.cast(), layout.size(), libc::MADV_HUGEPAGE) };
        }
        #[cfg(not(target_os = "linux"))]
        let _ = huge;
        Block { ptr, layout }
    }

    fn words(&mut self, bytes: usize) -> &mut [usize] {
        // SAFETY: `bytes` ≤ the block's size, and usize has no invalid bit patterns once written (every
        // word is written before it is read: `chase` writes one word a line and reads only those).
        unsafe { std::slice::from_raw_parts_mut(self.ptr, bytes / size_of::<usize>()) }
    }
}

impl Drop for Block {
    fn drop(&mut self) {
        // SAFETY: allocated with this layout by `System`.
        unsafe { System.dealloc(self.ptr.cast(), self.layout) }
    }
}

/// Nanoseconds per dependent load around a random cycle through every line of the block.
fn chase(bytes: usize, huge: bool, rng: &mut ChaCha8Rng) -> f64 {
    let mut block = Block::new(bytes, huge);
    let words = block.words(bytes);
    let stride = LINE / size_of::<usize>();
    let lines = bytes / LINE;
    // A random cyclic order of the lines (Fisher–Yates), each line holding the index of the next.
    let mut order: Vec<usize> = (0..lines).collect();
    for k in (1..lines).rev() {
        order.swap(k, rng.random_range(0..=k));
    }
    for k in 0..lines {
        words[order[k] * stride] = order[(k + 1) % lines] * stride;
    }
    let mut at = order[0] * stride;
    let start = Instant::now();
    for _ in 0..HOPS {
        at = words[at];
    }
    let ns = start.elapsed().as_secs_f64() * 1e9 / HOPS as f64;
    std::hint::black_box(at);
    ns
}

/// GB/s of `x = 1.0000001 x + 1` over every double of a block of `bytes` (read and written), about 1 GB.
fn stream(bytes: usize) -> f64 {
    let mut x = vec![1.0f64; bytes / size_of::<f64>()];
    let sweeps = ((1usize << 30) / bytes).max(2);
    let start = Instant::now();
    for _ in 0..sweeps {
        for v in x.iter_mut() {
            *v = *v * 1.000_000_1 + 1.0;
        }
        std::hint::black_box(&mut x);
    }
    2.0 * (sweeps * bytes) as f64 / start.elapsed().as_secs_f64() / 1e9
}

fn main() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    println!("| block | chase, 4 KiB pages [ns] | chase, huge pages [ns] | read-modify-write [GB/s] |");
    println!("|---|---|---|---|");
    for kib in [512, 1024, 2048, 4096, 8192, 16_384, 65_536] {
        let bytes = kib << 10;
        let small = chase(bytes, false, &mut rng);
        let huge = chase(bytes, true, &mut rng);
        let label = if kib < 1024 {
            format!("{kib} KiB")
        } else {
            format!("{} MiB", kib >> 10)
        };
        println!("| {label} | {small:.1} | {huge:.1} | {:.1} |", stream(bytes));
    }
}
