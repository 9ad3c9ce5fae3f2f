//! CPU seconds of the calling thread and of waited-for child processes, for benchmarks that report CPU
//! seconds rather than wall seconds on a shared machine (Linux `/proc`; elsewhere `None`).

/// Clock ticks per second of `/proc/*/stat` times: USER_HZ, 100 on every Linux ABI.
const USER_HZ: f64 = 100.0;

/// Fields 14–17 of a `/proc/.../stat` line (utime, stime, cutime, cstime) in seconds.
fn stat_times(path: &str) -> Option<[f64; 4]> {
    let text = std::fs::read_to_string(path).ok()?;
    // The command name (field 2) is in parentheses and may contain spaces: split after the last ')'.
    let rest = &text[text.rfind(')')? + 1..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    // `rest` starts at field 3 (state), so field k is f[k - 3].
    let get = |k: usize| f.get(k - 3)?.parse::<f64>().ok().map(|t| t / USER_HZ);
    Some([get(14)?, get(15)?, get(16)?, get(17)?])
}

/// User + system CPU seconds of the calling thread (10 ms resolution).
pub fn thread_seconds() -> Option<f64> {
    stat_times("/proc/thread-self/stat").map(|t| t[0] + t[1])
}

/// User + system CPU seconds of this process's children that have been waited for.
pub fn children_seconds() -> Option<f64> {
    stat_times("/proc/self/stat").map(|t| t[2] + t[3])
}

/// Runs `f` and returns its result with the calling thread's CPU seconds (wall seconds where `/proc` is
/// missing). `f` must not hand work to other threads.
pub fn timed<T>(f: impl FnOnce() -> T) -> (T, f64) {
    let wall = std::time::Instant::now();
    let c0 = thread_seconds();
    let out = f();
    let secs = match (c0, thread_seconds()) {
        (Some(a), Some(b)) => b - a,
        _ => wall.elapsed().as_secs_f64(),
    };
    (out, secs)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_busy_loop_costs_cpu_and_a_sleep_does_not() {
        let Some(_) = thread_seconds() else {
            return; // not Linux
        };
        let (_, busy) = timed(|| {
            let t = std::time::Instant::now();
            let mut x = 0u64;
            while t.elapsed().as_secs_f64() < 0.3 {
                x = x.wrapping_mul(6364136223846793005).wrapping_add(1);
            }
            std::hint::black_box(x)
        });
        let (_, idle) = timed(|| std::thread::sleep(std::time::Duration::from_millis(300)));
        // Busy for 0.3 s of wall time: at least 0.1 s of CPU even on a loaded machine; a sleep uses none.
        assert!(busy > 0.1 && busy < 0.5, "busy loop: {busy} s");
        assert!(idle < 0.05, "sleep: {idle} s");
    }
}
