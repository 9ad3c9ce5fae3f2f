//! CPU seconds of the calling thread and of waited-for child processes, for benchmarks that report CPU
//! seconds rather than wall seconds on a shared machine (Linux `/proc`; elsewhere `None`).

/// Clock ticks per second of `/proc/*/stat` times: USER_HZ, 100 on every Linux ABI.
const USER_HZ: f64 = 100.0;

/// Fields 14–17 of a `/proc/.../stat` line (utime, stime, cutime, cstime) in seconds.
fn stat_times(path: &str) -> Option<[f64; 4]> {
    parse_stat(&std::fs::read_to_string(path).ok()?)
}

/// Fields 14–17 of the text of a `/proc/.../stat` file, in seconds.
fn parse_stat(text: &str) -> Option<[f64; 4]> {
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

/// User + system CPU seconds of this process, all its threads.
pub fn process_seconds() -> Option<f64> {
    stat_times("/proc/self/stat").map(|t| t[0] + t[1])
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
    fn stat_fields_are_read_after_a_command_name_with_spaces_and_parentheses() {
        // Fields 3–13, then utime 250, stime 50, cutime 1234, cstime 6 ticks, then the rest.
        let line = "4242 (tap (a) b) S 1 2 3 4 5 6 7 8 9 10 250 50 1234 6 20 0 1 0";
        assert_eq!(parse_stat(line), Some([2.5, 0.5, 12.34, 0.06]));
        assert_eq!(parse_stat("4242 (cut) S 1 2"), None);
        assert_eq!(parse_stat("no parenthesis"), None);
    }

    #[test]
    fn timed_reports_the_cpu_a_loop_spent_on_the_thread_clock() {
        let Some(_) = thread_seconds() else {
            return; // not Linux
        };
        // The loop ends when the thread clock has advanced 5 ticks, whatever the machine's load, so
        // `timed` must report at least those 5 ticks, read on the same clock.
        let (_, busy) = timed(|| {
            let start = thread_seconds().unwrap();
            let mut x = 0u64;
            while thread_seconds().unwrap() - start < 0.05 {
                for _ in 0..10_000 {
                    x = x.wrapping_mul(6364136223846793005).wrapping_add(1);
                }
            }
            std::hint::black_box(x)
        });
        assert!(busy >= 0.05 - 1e-9, "busy loop: {busy} s");
    }
}
