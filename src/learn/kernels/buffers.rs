//! Buffers of the kernels: uninitialised allocation (every caller overwrites), per-thread
//! scratch for im2col rows and gradients, and process-wide pools that recycle the conv
//! trunk's activation buffers between steps (avoids page faults and allocator work).

use std::cell::RefCell;
use std::sync::Mutex;

/// A `Vec<f32>` of length `len` whose contents are unspecified; every caller writes each element
/// before anything reads it (this avoids the zero fill, which costs as much as a gemm here).
#[allow(clippy::uninit_vec)]
pub(crate) fn alloc_f32(len: usize) -> Vec<f32> {
    let mut v = Vec::with_capacity(len);
    // SAFETY: f32 has no invalid bit patterns and no drop glue; every caller overwrites all
    // `len` elements before reading any of them.
    unsafe { v.set_len(len) };
    v
}

thread_local! {
    /// Per-thread scratch: im2col rows, pre-activation values / gradients, col gradients.
    static SCRATCH: RefCell<[Vec<f32>; 3]> = const { RefCell::new([Vec::new(), Vec::new(), Vec::new()]) };
}

/// Borrows three scratch buffers of at least the given lengths (contents unspecified).
pub(crate) fn with_scratch<R>(lens: [usize; 3], f: impl FnOnce(&mut [f32], &mut [f32], &mut [f32]) -> R) -> R {
    SCRATCH.with(|cell| {
        let mut bufs = cell.borrow_mut();
        for (buf, &len) in bufs.iter_mut().zip(lens.iter()) {
            if buf.len() < len {
                *buf = alloc_f32(len);
            }
        }
        let [a, b, c] = &mut *bufs;
        f(&mut a[..lens[0]], &mut b[..lens[1]], &mut c[..lens[2]])
    })
}

/// Recycled activation / argmax buffers of the trunk (avoids page faults and allocator work).
pub(crate) static F32_POOL: Mutex<Vec<Vec<f32>>> = Mutex::new(Vec::new());
pub(crate) static U8_POOL: Mutex<Vec<Vec<u8>>> = Mutex::new(Vec::new());
const POOL_MAX: usize = 64;

/// A buffer of `len` elements with unspecified contents, from `pool` when one fits.
pub(crate) fn pool_take<T: Copy>(pool: &Mutex<Vec<Vec<T>>>, len: usize) -> Vec<T> {
    let found = pool.lock().ok().and_then(|mut p| {
        let best = p
            .iter()
            .enumerate()
            .filter(|(_, v)| v.capacity() >= len)
            .min_by_key(|(_, v)| v.capacity())
            .map(|(i, _)| i)?;
        Some(p.swap_remove(best))
    });
    let mut v = found.unwrap_or_else(|| Vec::with_capacity(len));
    v.clear();
    // SAFETY: `T` is f32 or u8 here (no invalid bit patterns, no drop glue) and every caller
    // writes all `len` elements before reading any.
    #[allow(clippy::uninit_vec)]
    unsafe {
        v.set_len(len)
    };
    v
}

pub(crate) fn pool_give<T>(pool: &Mutex<Vec<Vec<T>>>, v: Vec<T>) {
    if let Ok(mut p) = pool.lock() {
        if p.len() < POOL_MAX {
            p.push(v);
        }
    }
}
