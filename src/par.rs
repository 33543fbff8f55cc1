//! Parallel map over items with one worker per thread: each of rayon's threads makes its worker
//! on its first item and keeps it for the rest, pulling items one at a time (so long and short
//! items balance). rayon's own `map_init` makes a worker per job split, dozens for a few
//! hundred items; here a worker is a MuJoCo scene with a GL camera (≈ 0.1 s to make, under
//! the process-wide GL lock), so the difference is seconds per stage.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// `f(worker, i)` for every item `i` in `0..n`, in parallel; the results in item order. `make`
/// runs at most once per thread, and only in threads that get an item.
pub fn map_with_worker<W, R: Send>(
    n: usize,
    make: impl Fn() -> W + Sync,
    f: impl Fn(&mut W, usize) -> R + Sync,
) -> Vec<R> {
    let next = AtomicUsize::new(0);
    let done: Mutex<Vec<(usize, R)>> = Mutex::new(Vec::with_capacity(n));
    let run = || {
        let mut worker: Option<W> = None;
        let mut mine = Vec::new();
        loop {
            let i = next.fetch_add(1, Ordering::Relaxed);
            if i >= n {
                break;
            }
            let w = worker.get_or_insert_with(&make);
            mine.push((i, f(w, i)));
        }
        done.lock().unwrap_or_else(|e| e.into_inner()).extend(mine);
    };
    if n <= 1 || rayon::current_num_threads() <= 1 {
        run();
    } else {
        rayon::broadcast(|_| run());
    }
    let mut out = done.into_inner().unwrap_or_else(|e| e.into_inner());
    out.sort_unstable_by_key(|(i, _)| *i);
    out.into_iter().map(|(_, r)| r).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn results_come_back_in_item_order_with_at_most_one_worker_per_thread() {
        let made = AtomicUsize::new(0);
        let items: Vec<u64> = (0..500).collect();
        let out = map_with_worker(
            items.len(),
            || {
                made.fetch_add(1, Ordering::Relaxed);
                0u64
            },
            |count, i| {
                let x = items[i];
                *count += 1;
                // Uneven work, so threads take different numbers of items.
                let spin = (x % 7) * 1000;
                let mut acc = x;
                for k in 0..spin {
                    acc = acc.wrapping_mul(6364136223846793005).wrapping_add(k);
                }
                std::hint::black_box(acc);
                (i, x * x)
            },
        );
        assert_eq!(out, items.iter().map(|&x| (x as usize, x * x)).collect::<Vec<_>>());
        let m = made.load(Ordering::Relaxed);
        assert!(m >= 1 && m <= rayon::current_num_threads(), "{m} workers made");
        assert!(map_with_worker(0, || (), |_, _| 0).is_empty());
    }
}
