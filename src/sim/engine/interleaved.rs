//! The pair pass and the per-grain pass interleaved by chunks of grains, on one thread or several: a pair
//! slot is summed into its grains while it is still in the cache that evaluated it, and every number is
//! the one the two passes over all grains would give (docs/performance.md, "Memory traffic").
//!
//! Grains go in chunks, in index order: the pairs whose first grain is in the chunk, then the chunk's
//! grains. A grain's pairs are in its own row or in rows of grains before it, so all are evaluated when it
//! is summed; the pairs of a chunk read grains at or after the chunk's start, which no grain pass has
//! kicked yet. On several threads each takes a contiguous range of grains and goes through it so; the
//! grains of a range that have a pair with a grain of an earlier range are held back (they are read by
//! that range's pairs, and need them) and summed in a second phase, once every pair is evaluated.

use rayon::prelude::*;

use super::Engine;
use super::grain_pass::GrainOutcome;
use super::pairs::pair_kernel;
use super::state::{PairsRead, Span, StepInputs};
use super::step::{GRAIN_CHUNK, grain_kernel_for};
use crate::sim::neighbor::NeighborList;

/// One thread's grains: `start..end`, of which `start..held` are held back to the second phase; its pairs
/// read grains up to `reach` (exclusive), which is at most the `held` of any later range it reaches into.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct ThreadRange {
    start: usize,
    held: usize,
    end: usize,
    reach: usize,
}

/// The ranges of `threads` equal parts of `n` grains for the pairs of `nl`.
pub(super) fn thread_ranges(nl: &NeighborList, n: usize, threads: usize) -> Vec<ThreadRange> {
    let bounds: Vec<usize> = (0..=threads).map(|t| t * n / threads).collect();
    let mut ranges: Vec<ThreadRange> = bounds
        .windows(2)
        .map(|w| ThreadRange {
            start: w[0],
            held: w[0],
            end: w[1],
            reach: w[1],
        })
        .collect();
    let range_of = |i: usize| bounds[1..].partition_point(|&b| b <= i);
    for p in &nl.pairs {
        let (i, j) = (p.i as usize, p.j as usize);
        let (ti, tj) = (range_of(i), range_of(j));
        ranges[ti].reach = ranges[ti].reach.max(j + 1);
        // j is read by a range before its own: it waits until that range's pairs are done.
        for r in &mut ranges[ti + 1..=tj] {
            r.held = r.held.max((j + 1).min(r.end));
        }
    }
    ranges
}

/// A per-grain or per-pair array the threads of the interleaved passes share, each reading and writing
/// only the parts the ranges give it.
#[derive(Clone, Copy)]
struct Shared<T> {
    ptr: *mut T,
    len: usize,
}

// SAFETY: the threads touch disjoint parts for writing (see `Engine::interleaved`).
unsafe impl<T: Send> Send for Shared<T> {}
unsafe impl<T: Send> Sync for Shared<T> {}

impl<T> Shared<T> {
    fn new(v: &mut [T]) -> Self {
        Shared {
            ptr: v.as_mut_ptr(),
            len: v.len(),
        }
    }
    /// Items `a..b` to read.
    ///
    /// # Safety
    /// No other thread writes them while the slice lives.
    unsafe fn read(&self, a: usize, b: usize) -> &[T] {
        assert!(a <= b && b <= self.len);
        // SAFETY: in bounds (checked); no writer, by the caller's contract.
        unsafe { std::slice::from_raw_parts(self.ptr.add(a), b - a) }
    }
    /// Items `a..b` to write.
    ///
    /// # Safety
    /// No other thread reads or writes them while the slice lives.
    #[allow(clippy::mut_from_ref)]
    unsafe fn write(&self, a: usize, b: usize) -> &mut [T] {
        assert!(a <= b && b <= self.len);
        // SAFETY: in bounds (checked); exclusive, by the caller's contract.
        unsafe { std::slice::from_raw_parts_mut(self.ptr.add(a), b - a) }
    }
}

/// The largest pair overlap and what the grain pass found.
type Outcome = (f64, GrainOutcome);

const NOTHING: Outcome = (0.0, GrainOutcome::NONE);

fn combine(a: Outcome, b: Outcome) -> Outcome {
    (a.0.max(b.0), a.1.and(b.1))
}

impl Engine {
    /// The interleaved passes on one thread, with the next step's drift if `next_drift` (the plain kernel
    /// only): the largest pair overlap and what the grain pass found.
    fn interleaved_serial(&mut self, c: &StepInputs, kick: bool, next_drift: bool) -> Outcome {
        let n = self.kin.len();
        let kernel = grain_kernel_for(c);
        let mut out = NOTHING;
        for start in (0..n).step_by(GRAIN_CHUNK) {
            let end = (start + GRAIN_CHUNK).min(n);
            let rows = self.nlist.row_start[start] as usize..self.nlist.row_start[end] as usize;
            let a = pair_kernel(
                &mut self.nlist.pairs[rows],
                Span::all(&self.kin),
                Span::all(&self.sleepers),
                c,
            );
            let g = kernel(
                start,
                &mut self.kin[start..end],
                &mut self.loads[start..end],
                &mut self.walls[start..end],
                &mut self.wall_touch[start..end],
                &mut self.sleepers[start..end],
                &self.free,
                PairsRead::all(&self.nlist),
                &self.external,
                c,
                kick,
                next_drift.then(|| &self.nlist.reference[start..end]),
            );
            out = combine(out, (a, g));
        }
        out
    }

    /// The interleaved passes on the engine's threads, one range of grains each, then the held grains; on
    /// one thread when the engine has one or the cell too few grains for its threads (`workers`).
    pub(super) fn interleaved(&mut self, c: &StepInputs, kick: bool, next_drift: bool) -> Outcome {
        let Some(pool) = super::workers(&self.pool, self.kin.len(), self.parallel_from) else {
            return self.interleaved_serial(c, kick, next_drift);
        };
        let threads = pool.current_num_threads();
        if self.ranges.0 != (self.nlist.builds, threads) {
            self.ranges = (
                (self.nlist.builds, threads),
                thread_ranges(&self.nlist, self.kin.len(), threads),
            );
        }
        let ranges = &self.ranges.1;
        let kernel = grain_kernel_for(c);
        let nl = &mut self.nlist;
        let (row_start, rev_start, rev_pairs) = (&nl.row_start[..], &nl.rev_start[..], &nl.rev_pairs[..]);
        let reference = &nl.reference[..];
        let refs = |a: usize, b: usize| next_drift.then(|| &reference[a..b]);
        let (free, external) = (&self.free, &self.external);
        let pairs = Shared::new(&mut nl.pairs);
        let kin = Shared::new(&mut self.kin);
        let loads = Shared::new(&mut self.loads);
        let walls = Shared::new(&mut self.walls);
        let touch = Shared::new(&mut self.wall_touch);
        let sleepers = Shared::new(&mut self.sleepers);
        let row = |i: usize| row_start[i] as usize;
        // The grain pass over grains a..b, reading pair slots first..last. Each call below states why no
        // other thread reads or writes those grains, or writes those slots, while it runs.
        let grains = |a: usize, b: usize, first: usize, last: usize| {
            // SAFETY: by the callers' statements.
            unsafe {
                let slots = Span {
                    items: pairs.read(first, last),
                    base: first,
                };
                let view = PairsRead {
                    slots,
                    row_start,
                    rev_start,
                    rev_pairs,
                };
                let (k, l, w) = (kin.write(a, b), loads.write(a, b), walls.write(a, b));
                let (t, s) = (touch.write(a, b), sleepers.write(a, b));
                kernel(a, k, l, w, t, s, free, view, external, c, kick, refs(a, b))
            }
        };
        // Phase 1. A range writes the pair slots of its rows and the grains `held..end`, and reads the grains
        // `start..reach` and the slots of its rows. `reach` is at most the `held` of any later range, and an
        // earlier range's `reach` is at most this one's `held`, so no thread reads what another writes.
        let first = |r: &ThreadRange| -> Outcome {
            let mut out = NOTHING;
            for start in (r.start..r.end).step_by(GRAIN_CHUNK) {
                let end = (start + GRAIN_CHUNK).min(r.end);
                // SAFETY: this range's rows; its grains start..reach, written by no thread while read (above),
                // and by this one only after the views end.
                let a = unsafe {
                    let (k, s) = (kin.read(r.start, r.reach), sleepers.read(r.start, r.reach));
                    let kin = Span {
                        items: k,
                        base: r.start,
                    };
                    let sl = Span {
                        items: s,
                        base: r.start,
                    };
                    pair_kernel(pairs.write(row(start), row(end)), kin, sl, c)
                };
                let lo = start.max(r.held);
                // Grains lo..end are this range's and not held: no other thread reads them; the slots read
                // are this range's rows up to this chunk's, written by no other thread.
                let g = if lo < end {
                    grains(lo, end, row(r.start), row(end))
                } else {
                    GrainOutcome::NONE
                };
                out = combine(out, (a, g));
            }
            out
        };
        let p1 = pool.install(|| ranges.par_iter().map(first).reduce(|| NOTHING, combine));
        // Phase 2: the held grains start..held of each range, written by its thread only; every pair slot
        // is only read now.
        let second = |r: &ThreadRange| -> Outcome {
            if r.held == r.start {
                return NOTHING;
            }
            (0.0, grains(r.start, r.held, 0, pairs.len))
        };
        let p2 = pool.install(|| ranges.par_iter().map(second).reduce(|| NOTHING, combine));
        combine(p1, p2)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::neighbor::PairSlot;
    use crate::sim::pack::{DEFAULT_AREA_FRACTION, random_column};
    use crate::sim::params::{DIAMETER, Params};
    use nalgebra::Vector3;

    fn list(n: usize, pairs: &[(u32, u32)]) -> NeighborList {
        let slot = |&(i, j): &(u32, u32)| PairSlot {
            i,
            j,
            force: Vector3::zeros(),
            torque: Vector3::zeros(),
            overlap: 0.0,
            history: Vector3::zeros(),
            tangential: Vector3::zeros(),
        };
        let mut nl = NeighborList::new(DIAMETER);
        nl.restore(pairs.iter().map(slot).collect(), vec![Vector3::zeros(); n], 1);
        nl
    }

    #[test]
    fn ranges_hold_back_every_grain_an_earlier_range_reads() {
        // Ranges 0..4, 4..8, 8..12. Pair (3, 9) reads over the whole middle range, so all of it waits;
        // (7, 8) and (3, 9) make the last range wait up to grain 9.
        let nl = list(12, &[(0, 1), (2, 5), (3, 9), (6, 7), (7, 8)]);
        let r = thread_ranges(&nl, 12, 3);
        let range = |start, held, end, reach| ThreadRange {
            start,
            held,
            end,
            reach,
        };
        assert_eq!(
            r,
            vec![range(0, 0, 4, 10), range(4, 8, 8, 9), range(8, 10, 12, 12)]
        );
        // Without pairs across ranges nothing waits and nothing reaches out.
        let nl = list(12, &[(0, 3), (4, 7), (8, 11)]);
        let r = thread_ranges(&nl, 12, 3);
        assert!(r.iter().all(|r| r.held == r.start && r.reach == r.end), "{r:?}");
    }

    /// A landed pour of 260 grains, stirred so that contacts open and close and the list is rebuilt.
    fn stirred() -> (Params, crate::sim::engine::Snapshot) {
        let params = Params {
            width: 12.3,
            ..Params::default()
        };
        let pos = random_column(&params, 260, 5, DEFAULT_AREA_FRACTION).unwrap();
        let mut e = Engine::new(params.clone(), &pos, 1).unwrap();
        e.run(60_000).unwrap();
        for i in 0..e.len() {
            let s = (i as f64 * 0.618).fract() - 0.5;
            e.set_velocity(i, Vector3::new(4.0 * s, 0.0, -2.0 * s));
        }
        (params, e.snapshot())
    }

    #[test]
    fn a_run_leaves_the_bits_of_as_many_single_steps() {
        // `run` fuses each step's drift into the step before and stores no loads in a fused step; `step`
        // does neither. The states, loads included, are the same bits after every run (a grain pass that
        // stored no loads in the plain kernel at all fails here).
        let (params, snap) = stirred();
        let mut fused = Engine::from_snapshot(params.clone(), &snap, 1).unwrap();
        let mut single = Engine::from_snapshot(params, &snap, 1).unwrap();
        for n in [1, 2, 700, 2300] {
            fused.run(n).unwrap();
            for _ in 0..n {
                single.step().unwrap();
            }
            assert!(fused.snapshot() == single.snapshot(), "after a run of {n}");
        }
        assert!(
            single.nlist.builds > snap.builds,
            "the stirred pack rebuilt its list"
        );
    }

    #[test]
    fn interleaved_passes_give_the_same_bits_on_any_number_of_threads() {
        let (params, snap) = stirred();
        let run = |threads| {
            let mut e = Engine::from_snapshot(params.clone(), &snap, threads).unwrap();
            // Every thread count takes the parallel passes, few as the grains are.
            e.parallel_from = 0;
            e.run(3000).unwrap();
            let s = e.snapshot();
            assert!(e.nlist.builds > snap.builds, "the stirred pack rebuilt its list");
            s
        };
        let one = run(1);
        let ranges = |threads| thread_ranges(&one_list(&one), one.kin.len(), threads);
        assert!(
            ranges(3).iter().skip(1).all(|r| r.held > r.start),
            "every boundary has grains held back"
        );
        for threads in [2, 3, 5] {
            assert!(run(threads) == one, "{threads} threads differ from one");
        }
    }

    fn one_list(s: &crate::sim::engine::Snapshot) -> NeighborList {
        let mut nl = NeighborList::new(DIAMETER);
        nl.restore(s.pairs.clone(), s.reference.clone(), s.builds);
        nl
    }
}
