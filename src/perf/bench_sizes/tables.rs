//! The tables and figure series of `tapas bench-sizes`: ranges over the repetitions with paired ratios, and
//! the fastest repetition of each code.

use super::{Measured, SCRAMBLED, Timing};
use crate::perf::lammps_steps::Phase;

/// Lowest and highest of `v` (NaN-free input; empty gives NaN, NaN).
fn range(v: impl Iterator<Item = f64>) -> (f64, f64) {
    v.fold((f64::NAN, f64::NAN), |(lo, hi), x| (lo.min(x), hi.max(x)))
}

fn span((lo, hi): (f64, f64), digits: usize) -> String {
    if lo.is_nan() {
        "–".into()
    } else {
        format!("{lo:.digits$}–{hi:.digits$}")
    }
}

/// The timings of `code` on `threads` threads in `phase`, one per repetition.
fn pick<'a>(
    m: &'a Measured,
    code: &'a str,
    phase: Phase,
    threads: usize,
) -> impl Iterator<Item = &'a Timing> {
    m.timings
        .iter()
        .filter(move |t| t.code == code && t.phase == phase && t.threads == threads)
}

/// Per-repetition ratios of two series of timings (paired by repetition).
fn ratios<'a>(
    a: impl Iterator<Item = &'a Timing>,
    b: impl Iterator<Item = &'a Timing>,
    f: impl Fn(&Timing, &Timing) -> f64,
) -> (f64, f64) {
    range(a.zip(b).map(|(x, y)| f(x, y)))
}

/// The table (Markdown): ranges over the repetitions of p-steps per CPU second (1 thread), per wall second
/// (2 threads), the 2-thread speedup, LAMMPS, the ratio to LAMMPS, and tapas against its N = 546 speed.
pub fn table(measured: &[Measured]) -> String {
    use std::fmt::Write as _;
    let mut s = String::from(
        "| N | L [d] | h [d] | phase | tapas, 1 thread [10⁶ p-steps/CPU s] | scrambled order, 1 thread | tapas, 2 threads \
         [10⁶ p-steps/wall s] | 2-thread speedup (wall) | LAMMPS [10⁶ p-steps/s] | tapas ÷ LAMMPS | tapas ÷ tapas at the \
         smallest N |\n|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    let first = measured.first();
    for m in measured {
        for phase in [Phase::Rest, Phase::Tap] {
            if pick(m, "tapas", phase, 1).next().is_none() {
                continue;
            }
            let mega = |v: (f64, f64)| (v.0 / 1e6, v.1 / 1e6);
            let one = range(pick(m, "tapas", phase, 1).map(Timing::per_cpu_s));
            let two = range(pick(m, "tapas", phase, 2).map(Timing::per_wall_s));
            let mixed = range(pick(m, SCRAMBLED, phase, 1).map(Timing::per_cpu_s));
            let speedup = ratios(pick(m, "tapas", phase, 2), pick(m, "tapas", phase, 1), |a, b| {
                a.per_wall_s() / b.per_wall_s()
            });
            let lmp = range(pick(m, "LAMMPS", phase, 1).map(Timing::per_cpu_s));
            let vs = ratios(pick(m, "tapas", phase, 1), pick(m, "LAMMPS", phase, 1), |a, b| {
                a.per_cpu_s() / b.per_cpu_s()
            });
            let flat = first.map_or((f64::NAN, f64::NAN), |f| {
                ratios(pick(m, "tapas", phase, 1), pick(f, "tapas", phase, 1), |a, b| {
                    a.per_cpu_s() / b.per_cpu_s()
                })
            });
            let _ = writeln!(
                s,
                "| {} | {:.1} | {:.0} | {} | {} | {} | {} | {} | {} | {} | {} |",
                m.case.n(),
                m.case.width(),
                m.height,
                phase.label(),
                span(mega(one), 2),
                span(mega(mixed), 2),
                span(mega(two), 2),
                span(speedup, 2),
                span(mega(lmp), 2),
                span(vs, 2),
                span(flat, 2)
            );
        }
    }
    s
}

/// The fastest of the repetitions of `code` on `threads` threads in `phase` (per CPU s on one thread, per
/// wall s on more; NaN if none).
fn best(m: &Measured, code: &str, phase: Phase, threads: usize) -> f64 {
    range(pick(m, code, phase, threads).map(Timing::rate)).1
}

/// The table of the fastest repetition of each code (Markdown). Another tenant of the machine can only slow
/// a timing down, so the fastest of several is the closest to what the code itself does; the ratios are of
/// those fastest (not paired).
pub fn best_table(measured: &[Measured]) -> String {
    use std::fmt::Write as _;
    let mut s = String::from(
        "| N | phase | tapas, 1 thread [10⁶ p-steps/CPU s] | tapas, 2 threads [10⁶ p-steps/wall s] | 2-thread speedup | \
         LAMMPS [10⁶ p-steps/s] | tapas ÷ LAMMPS | tapas ÷ tapas at the smallest N |\n|---|---|---|---|---|---|---|---|\n",
    );
    let cell = |x: f64, digits: usize| {
        if x.is_nan() {
            "–".to_string()
        } else {
            format!("{x:.digits$}")
        }
    };
    for m in measured {
        for phase in [Phase::Rest, Phase::Tap] {
            let one = best(m, "tapas", phase, 1);
            if one.is_nan() {
                continue;
            }
            let two = best(m, "tapas", phase, 2);
            let lmp = best(m, "LAMMPS", phase, 1);
            let first = measured.first().map_or(f64::NAN, |f| best(f, "tapas", phase, 1));
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} | {} | {} | {} |",
                m.case.n(),
                phase.label(),
                cell(one / 1e6, 2),
                cell(two / 1e6, 2),
                cell(two / one, 2),
                cell(lmp / 1e6, 2),
                cell(one / lmp, 2),
                cell(one / first, 2)
            );
        }
    }
    s
}

/// The figure's series: tapas on each thread count and LAMMPS, per phase.
pub fn figure_series(measured: &[Measured]) -> Vec<crate::plot::bench::RateSeries> {
    let mut out = Vec::new();
    let lines: [(&str, usize, &str); 4] = [
        ("tapas", 1, "tapas, 1 thread (per CPU s)"),
        (SCRAMBLED, 1, "tapas, scrambled order, 1 thread"),
        ("tapas", 2, "tapas, 2 threads (per wall s)"),
        ("LAMMPS", 1, "LAMMPS 1 process"),
    ];
    for phase in [Phase::Rest, Phase::Tap] {
        for (code, threads, label) in lines {
            let points: Vec<(usize, f64, f64)> = measured
                .iter()
                .filter_map(|m| {
                    let (lo, hi) = range(pick(m, code, phase, threads).map(Timing::rate));
                    (!lo.is_nan()).then_some((m.case.n(), lo, hi))
                })
                .collect();
            if !points.is_empty() {
                out.push(crate::plot::bench::RateSeries {
                    label: format!("{label}, {}", phase.label()),
                    points,
                });
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::perf::bench_sizes::SIZES;

    fn timing(code: &str, threads: usize, wall: f64) -> Timing {
        Timing {
            code: code.into(),
            n: 1000,
            phase: Phase::Rest,
            threads,
            steps: 10_000,
            wall,
            cpu: wall * threads as f64,
        }
    }

    #[test]
    fn the_table_gives_ranges_over_repetitions_and_paired_ratios() {
        // Two repetitions: tapas 1 thread 1 s then 1.25 s (1e7, 8e6), 2 threads 0.5 s then 0.8 s, LAMMPS 2 s twice.
        let m = Measured {
            case: SIZES[0],
            height: 20.0,
            timings: vec![
                timing("tapas", 1, 1.0),
                timing("tapas", 2, 0.5),
                timing("LAMMPS", 1, 2.0),
                timing("tapas", 1, 1.25),
                timing("tapas", 2, 0.8),
                timing("LAMMPS", 1, 2.0),
            ],
        };
        let t = table(std::slice::from_ref(&m));
        let row = t.lines().nth(2).unwrap();
        // 1 thread 8.00–10.00; 2 threads 12.50–20.00 per wall s; speedups 2.00 and 1.5625; LAMMPS 5.00;
        // ratios 2.00 and 1.60; against itself 1.00.
        assert_eq!(
            row,
            "| 546 | 27.3 | 20 | rest | 8.00–10.00 | – | 12.50–20.00 | 1.56–2.00 | 5.00–5.00 | 1.60–2.00 | 1.00–1.00 |"
        );
        assert_eq!(t.lines().count(), 3, "{t}");
        // The fastest of each: 1e7, 2e7 per wall s (speedup 2.00), LAMMPS 5e6 (2.00×), itself 1.00.
        let b = best_table(std::slice::from_ref(&m));
        assert_eq!(
            b.lines().nth(2).unwrap(),
            "| 546 | rest | 10.00 | 20.00 | 2.00 | 5.00 | 2.00 | 1.00 |"
        );
        // A second, slower size: 1 thread at best 4e6, so 0.40 of the smallest; no 2-thread or LAMMPS timing.
        let mut wide = m.clone();
        wide.case = SIZES[3];
        wide.timings = vec![timing("tapas", 1, 2.5), timing("tapas", 1, 5.0)];
        let b = best_table(&[m, wide]);
        assert_eq!(
            b.lines().nth(3).unwrap(),
            "| 38376 | rest | 4.00 | – | – | – | – | 0.40 |"
        );
    }
}
