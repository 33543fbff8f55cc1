//! Single-precision matrix product whose result does not depend on the CPU, the vector width,
//! the tiling or the number of threads: `C = (C or 0) + A · B`, every output element one fused
//! multiply-add chain over `k` in increasing order, `c ← fma(a[i, kk], b[kk, j], c)`, starting
//! from `C[i, j]` (accumulate) or `+0`.
//!
//! That order is what makes the trained networks the same on every machine: the AVX-512, AVX2
//! and scalar paths ([`super::simd::level`]) differ only in how many output elements they keep
//! in registers at once. The microkernel holds an `MR × NV·LANES` tile of C in registers for the
//! whole of `k` (no `k` blocking, so no partial sums to combine), broadcasts `A[i, kk]` and loads
//! one row of B's panel per step. B is read in place when its rows are contiguous and its width
//! a whole number of vectors, else packed into zero-padded panels; edge tiles go through a
//! small buffer on the stack. [`reference`] is the plain loop the tests compare every path with,
//! bit for bit.

use std::cell::RefCell;

use rayon::prelude::*;

use super::simd::{level, Level, Scalar, Vector};
#[cfg(target_arch = "x86_64")]
use super::simd::{Avx2, Avx512};

/// Largest tile (MR × NV·LANES floats) of any path: 24 × 16 = 12 × 32 = 8 × 48 = 6 × 64.
const MAX_TILE: usize = 384;

/// `dst := (if read { dst } else { 0 }) + lhs · rhs`, all row-major with the given row strides
/// (`*_rs`) and column strides (`*_cs`), on the calling thread.
#[allow(clippy::too_many_arguments)]
pub fn sgemm(
    m: usize,
    n: usize,
    k: usize,
    dst: &mut [f32],
    dst_rs: usize,
    read: bool,
    lhs: &[f32],
    lhs_rs: usize,
    lhs_cs: usize,
    rhs: &[f32],
    rhs_rs: usize,
    rhs_cs: usize,
) {
    sgemm_par(m, n, k, dst, dst_rs, read, lhs, lhs_rs, lhs_cs, rhs, rhs_rs, rhs_cs, false);
}

/// [`sgemm`], spread over the rayon pool by output tiles when `parallel` (same bits either way).
#[allow(clippy::too_many_arguments)]
pub fn sgemm_par(
    m: usize,
    n: usize,
    k: usize,
    dst: &mut [f32],
    dst_rs: usize,
    read: bool,
    lhs: &[f32],
    lhs_rs: usize,
    lhs_cs: usize,
    rhs: &[f32],
    rhs_rs: usize,
    rhs_cs: usize,
    parallel: bool,
) {
    if m == 0 || n == 0 {
        return;
    }
    // Bounds: the last element each matrix touches must be inside its slice.
    let last = |rs: usize, cs: usize, r: usize, c: usize| (r - 1) * rs + (c - 1) * cs;
    assert!(last(dst_rs, 1, m, n) < dst.len(), "sgemm: dst too small");
    if k == 0 {
        if !read {
            for r in 0..m {
                dst[r * dst_rs..r * dst_rs + n].fill(0.0);
            }
        }
        return;
    }
    assert!(last(lhs_rs, lhs_cs, m, k) < lhs.len(), "sgemm: lhs too small");
    assert!(last(rhs_rs, rhs_cs, k, n) < rhs.len(), "sgemm: rhs too small");
    let p = Problem {
        m,
        n,
        k,
        c: dst.as_mut_ptr(),
        c_rs: dst_rs,
        read,
        a: lhs.as_ptr(),
        a_rs: lhs_rs,
        a_cs: lhs_cs,
        b: rhs.as_ptr(),
        b_rs: rhs_rs,
        b_cs: rhs_cs,
        parallel: parallel && rayon::current_num_threads() > 1,
    };
    // SAFETY: the asserts above keep every access of the strided matrices inside the slices;
    // dst does not alias lhs or rhs (distinct borrows); each path runs only at a level the CPU
    // has (`level()` never exceeds the detected one).
    unsafe {
        match level() {
            #[cfg(target_arch = "x86_64")]
            Level::Avx512 => run_avx512(&p),
            #[cfg(target_arch = "x86_64")]
            Level::Avx2 => run_avx2(&p),
            _ => run_scalar(&p),
        }
    }
}

/// The definition every path must equal bit for bit: one `mul_add` chain per element.
#[allow(clippy::too_many_arguments)]
pub fn reference(
    m: usize,
    n: usize,
    k: usize,
    dst: &mut [f32],
    dst_rs: usize,
    read: bool,
    lhs: &[f32],
    lhs_rs: usize,
    lhs_cs: usize,
    rhs: &[f32],
    rhs_rs: usize,
    rhs_cs: usize,
) {
    for i in 0..m {
        for j in 0..n {
            let mut acc = if read { dst[i * dst_rs + j] } else { 0.0 };
            for kk in 0..k {
                acc = lhs[i * lhs_rs + kk * lhs_cs].mul_add(rhs[kk * rhs_rs + j * rhs_cs], acc);
            }
            dst[i * dst_rs + j] = acc;
        }
    }
}

/// One product, as raw parts (checked by [`sgemm_par`]).
struct Problem {
    m: usize,
    n: usize,
    k: usize,
    c: *mut f32,
    c_rs: usize,
    read: bool,
    a: *const f32,
    a_rs: usize,
    a_cs: usize,
    b: *const f32,
    b_rs: usize,
    b_cs: usize,
    parallel: bool,
}

// SAFETY: the pointers are only dereferenced inside `run`, where parallel tasks write disjoint
// tiles of C and only read A and B.
unsafe impl Sync for Problem {}

/// Runs tiles `t0..t1` (tile `t`: panel `t / blocks`, row block `t % blocks`) of a product
/// whose panels and padded last row block are prepared.
type TileRange = unsafe fn(&Problem, &[Panel], *const f32, usize, usize);

/// Defines a tile-range function for one vector type, compiled with its CPU features, so that
/// the microkernel and its intrinsics are inlined into it (no closure in between: closures do
/// not inherit target features).
macro_rules! tile_range_for {
    ($(#[$m:meta])* $name:ident, $v:ty) => {
        $(#[$m])*
        unsafe fn $name<const MR: usize, const NV: usize>(
            p: &Problem,
            panels: &[Panel],
            apad: *const f32,
            t0: usize,
            t1: usize,
        ) {
            let blocks = p.m.div_ceil(MR);
            for t in t0..t1 {
                let (pi, bi) = (t / blocks, t % blocks);
                let pn = panels[pi];
                // Rows [i0, i0 + MR) of which the tile keeps [lo, hi): a whole tile, the last
                // tile shifted up to overlap its neighbour (keeping only its own rows), or the
                // padded A of a product with fewer than MR rows.
                let (i0, lo, hi) = if p.m < MR {
                    (0, 0, p.m)
                } else if (bi + 1) * MR <= p.m {
                    (bi * MR, 0, MR)
                } else {
                    (p.m - MR, bi * MR - (p.m - MR), MR)
                };
                let (a, a_rs, a_cs) = if p.m < MR { (apad, 1, MR) } else { (p.a.add(i0 * p.a_rs), p.a_rs, p.a_cs) };
                let c = p.c.add(i0 * p.c_rs + pn.j0);
                tile_dispatch::<$v, MR, NV>(p.k, a, a_rs, a_cs, pn, c, p.c_rs, lo, hi, p.read);
            }
        }
    };
}

#[cfg(target_arch = "x86_64")]
tile_range_for!(
    #[target_feature(enable = "avx512f,avx512bw,avx512vl,avx512dq,avx2,fma,bmi1,bmi2,lzcnt,popcnt")]
    tiles_avx512,
    Avx512
);
#[cfg(target_arch = "x86_64")]
tile_range_for!(
    #[target_feature(enable = "avx2,fma,bmi1,bmi2,lzcnt,popcnt")]
    tiles_avx2,
    Avx2
);
tile_range_for!(tiles_scalar, Scalar);

#[cfg(target_arch = "x86_64")]
unsafe fn run_avx512(p: &Problem) {
    // 32 registers: MR × NV accumulators + NV for B's row + 1 broadcast.
    match choose_nv(p.n, Avx512::LANES, 4) {
        1 => run::<24, 1>(p, Avx512::LANES, tiles_avx512::<24, 1>),
        2 => run::<12, 2>(p, Avx512::LANES, tiles_avx512::<12, 2>),
        3 => run::<8, 3>(p, Avx512::LANES, tiles_avx512::<8, 3>),
        _ => run::<6, 4>(p, Avx512::LANES, tiles_avx512::<6, 4>),
    }
}

#[cfg(target_arch = "x86_64")]
unsafe fn run_avx2(p: &Problem) {
    // 16 registers.
    match choose_nv(p.n, Avx2::LANES, 3) {
        1 => run::<12, 1>(p, Avx2::LANES, tiles_avx2::<12, 1>),
        2 => run::<6, 2>(p, Avx2::LANES, tiles_avx2::<6, 2>),
        _ => run::<3, 3>(p, Avx2::LANES, tiles_avx2::<3, 3>),
    }
}

unsafe fn run_scalar(p: &Problem) {
    run::<4, 4>(p, Scalar::LANES, tiles_scalar::<4, 4>)
}

/// Vectors per panel: the widest of `1..=max` that splits `n`'s vectors evenly, else `max`
/// (with a narrower last panel).
fn choose_nv(n: usize, lanes: usize, max: usize) -> usize {
    let nl = n.div_ceil(lanes);
    if nl <= max {
        return nl;
    }
    (2..=max).rev().find(|nv| nl.is_multiple_of(*nv)).unwrap_or(max)
}

thread_local! {
    /// Packed B panels, and A padded to MR rows (products of fewer rows).
    static PACK: RefCell<(Vec<f32>, Vec<f32>)> = const { RefCell::new((Vec::new(), Vec::new())) };
}

/// A panel of B: its first column, width (columns of C it covers), vectors, and where its rows
/// are read (pointer and stride between rows).
#[derive(Clone, Copy)]
struct Panel {
    j0: usize,
    cols: usize,
    nv: usize,
    b: *const f32,
    b_step: usize,
}

// SAFETY: a panel's pointer is only read (B or its packed copy, alive for the whole call).
unsafe impl Sync for Panel {}
unsafe impl Send for Panel {}

/// Runs the product with `MR × NV` tiles (`NV` vectors of `V`; the last panel may be narrower).
unsafe fn run<const MR: usize, const NV: usize>(p: &Problem, l: usize, tiles: TileRange) {
    let nr = NV * l;
    let (m, n, k) = (p.m, p.n, p.k);
    // The buffers are taken out of the thread-local for the call, so that a nested call (rayon
    // may run another job on this thread while it waits for the tiles) finds none borrowed.
    let (mut bpack, mut apad) = PACK.with(|cell| std::mem::take(&mut *cell.borrow_mut()));
    {
        let (bpack, apad) = (&mut bpack, &mut apad);
        // Panels of B: read in place when the panel's rows are contiguous and it is whole
        // vectors wide, else packed (zero-padded to whole vectors).
        let mut panels = Vec::with_capacity(n.div_ceil(nr));
        let mut j0 = 0;
        let mut packed_len = 0;
        while j0 < n {
            let cols = nr.min(n - j0);
            let nv = cols.div_ceil(l);
            let direct = p.b_cs == 1 && cols == nv * l;
            panels.push(Panel { j0, cols, nv, b: if direct { p.b.add(j0) } else { std::ptr::null() }, b_step: p.b_rs });
            if !direct {
                packed_len += k * nv * l;
            }
            j0 += cols;
        }
        if packed_len > 0 {
            if bpack.len() < packed_len {
                bpack.resize(packed_len, 0.0);
            }
            let mut off = 0;
            for pn in panels.iter_mut().filter(|pn| pn.b.is_null()) {
                let w = pn.nv * l;
                let dst = &mut bpack[off..off + k * w];
                if p.b_rs == 1 {
                    // B is a transpose: read each column contiguously.
                    for jj in 0..w {
                        if jj < pn.cols {
                            let col = p.b.add((pn.j0 + jj) * p.b_cs);
                            for kk in 0..k {
                                dst[kk * w + jj] = *col.add(kk);
                            }
                        } else {
                            for kk in 0..k {
                                dst[kk * w + jj] = 0.0;
                            }
                        }
                    }
                } else {
                    for kk in 0..k {
                        let row = &mut dst[kk * w..(kk + 1) * w];
                        let src = p.b.add(kk * p.b_rs + pn.j0 * p.b_cs);
                        for (jj, v) in row[..pn.cols].iter_mut().enumerate() {
                            *v = *src.add(jj * p.b_cs);
                        }
                        row[pn.cols..].fill(0.0);
                    }
                }
                pn.b = dst.as_ptr();
                pn.b_step = w;
                off += k * w;
            }
        }
        // Fewer rows than one tile: A padded with zero rows to MR, laid out [k][MR]. (With at
        // least MR rows, the last tile overlaps the one before it instead, and keeps only its
        // own rows.)
        if m < MR {
            let need = k * MR;
            if apad.len() < need {
                apad.resize(need, 0.0);
            }
            for kk in 0..k {
                for i in 0..MR {
                    apad[kk * MR + i] = if i < m { *p.a.add(i * p.a_rs + kk * p.a_cs) } else { 0.0 };
                }
            }
        }
        let apad_ptr = SendPtr(apad.as_ptr());
        let total = panels.len() * m.div_ceil(MR);
        if p.parallel && total > 1 {
            // About four tile ranges per thread; each writes its own tiles of C.
            let per = total.div_ceil(4 * rayon::current_num_threads()).max(1);
            (0..total.div_ceil(per)).into_par_iter().for_each(|r| {
                let (t0, t1) = (r * per, ((r + 1) * per).min(total));
                // SAFETY: tile ranges are disjoint; see `sgemm_par`.
                unsafe { tiles(p, &panels, apad_ptr.get(), t0, t1) }
            });
        } else {
            tiles(p, &panels, apad_ptr.get(), 0, total);
        }
    }
    PACK.with(|cell| *cell.borrow_mut() = (bpack, apad));
}

/// A read-only pointer shared with rayon's workers.
#[derive(Clone, Copy)]
struct SendPtr<T>(*const T);

impl<T> SendPtr<T> {
    /// The pointer (a method, so that closures capture the whole wrapper, not its field).
    fn get(self) -> *const T {
        self.0
    }
}
// SAFETY: see the type's doc.
unsafe impl<T> Send for SendPtr<T> {}
// SAFETY: as above.
unsafe impl<T> Sync for SendPtr<T> {}

/// One tile: the panel's own vector count (`NV` or fewer at the right edge), straight into C
/// when the tile is whole, else through a buffer.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
unsafe fn tile_dispatch<V: Vector, const MR: usize, const NV: usize>(
    k: usize,
    a: *const f32,
    a_rs: usize,
    a_cs: usize,
    pn: Panel,
    c: *mut f32,
    c_rs: usize,
    lo: usize,
    hi: usize,
    read: bool,
) {
    macro_rules! go {
        ($nv:literal) => {
            tile_edge::<V, MR, $nv>(k, a, a_rs, a_cs, pn, c, c_rs, lo, hi, read)
        };
    }
    // Only the last panel can be narrower than NV vectors.
    match pn.nv {
        nv if nv == NV => tile_edge::<V, MR, NV>(k, a, a_rs, a_cs, pn, c, c_rs, lo, hi, read),
        1 if NV > 1 => go!(1),
        2 if NV > 2 => go!(2),
        3 if NV > 3 => go!(3),
        nv => unreachable!("a panel of {nv} vectors in a kernel of {NV}"),
    }
}

#[allow(clippy::too_many_arguments)]
#[inline(always)]
unsafe fn tile_edge<V: Vector, const MR: usize, const NV: usize>(
    k: usize,
    a: *const f32,
    a_rs: usize,
    a_cs: usize,
    pn: Panel,
    c: *mut f32,
    c_rs: usize,
    lo: usize,
    hi: usize,
    read: bool,
) {
    let nr = NV * V::LANES;
    if lo == 0 && hi == MR && pn.cols == nr {
        micro::<V, MR, NV>(k, a, a_rs, a_cs, pn.b, pn.b_step, c, c_rs, read);
        return;
    }
    debug_assert!(MR * nr <= MAX_TILE);
    let mut buf = [0f32; MAX_TILE];
    if read {
        for i in lo..hi {
            for j in 0..pn.cols {
                buf[i * nr + j] = *c.add(i * c_rs + j);
            }
        }
    }
    micro::<V, MR, NV>(k, a, a_rs, a_cs, pn.b, pn.b_step, buf.as_mut_ptr(), nr, read);
    for i in lo..hi {
        for j in 0..pn.cols {
            *c.add(i * c_rs + j) = buf[i * nr + j];
        }
    }
}

/// The microkernel: `C[0..MR, 0..NV·LANES] = (C or 0) + A[0..MR, 0..k] · B[0..k, panel]`, the
/// tile held in registers for all of `k`.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
unsafe fn micro<V: Vector, const MR: usize, const NV: usize>(
    k: usize,
    a: *const f32,
    a_rs: usize,
    a_cs: usize,
    b: *const f32,
    b_step: usize,
    c: *mut f32,
    c_rs: usize,
    read: bool,
) {
    let l = V::LANES;
    let mut acc = [[V::zero(); NV]; MR];
    if read {
        for (i, row) in acc.iter_mut().enumerate() {
            for (v, x) in row.iter_mut().enumerate() {
                *x = V::load(c.add(i * c_rs + v * l));
            }
        }
    }
    let (mut ap, mut bp) = (a, b);
    for _ in 0..k {
        let mut bv = [V::zero(); NV];
        for (v, x) in bv.iter_mut().enumerate() {
            *x = V::load(bp.add(v * l));
        }
        for (i, row) in acc.iter_mut().enumerate() {
            let s = V::splat(*ap.add(i * a_rs));
            for (x, bb) in row.iter_mut().zip(bv.iter()) {
                *x = V::fmadd(s, *bb, *x);
            }
        }
        ap = ap.add(a_cs);
        bp = bp.add(b_step);
    }
    for (i, row) in acc.iter().enumerate() {
        for (v, x) in row.iter().enumerate() {
            x.store(c.add(i * c_rs + v * l));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::simd::{available, force};
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Random shapes, strides (row-major and transposed operands) and accumulate flags: every
    /// level, single and parallel, equals [`reference`] bit for bit.
    #[test]
    fn every_path_equals_the_reference_bit_for_bit() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let shapes = [(1, 1, 1), (3, 5, 7), (27, 16, 300), (144, 32, 70), (70, 288, 32), (33, 1025, 9), (50, 4, 65)];
        for &(m, n, k) in &shapes {
            for trans in 0..4 {
                let (ta, tb) = (trans & 1 == 1, trans & 2 == 2);
                let a: Vec<f32> = (0..m * k).map(|_| rng.gen_range(-1.0..1.0)).collect();
                let b: Vec<f32> = (0..k * n).map(|_| rng.gen_range(-1.0..1.0)).collect();
                let c0: Vec<f32> = (0..m * n).map(|_| rng.gen_range(-1.0..1.0)).collect();
                let (a_rs, a_cs) = if ta { (1, m) } else { (k, 1) };
                let (b_rs, b_cs) = if tb { (1, k) } else { (n, 1) };
                for read in [false, true] {
                    let mut want = c0.clone();
                    reference(m, n, k, &mut want, n, read, &a, a_rs, a_cs, &b, b_rs, b_cs);
                    for lvl in available() {
                        force(Some(lvl));
                        for par in [false, true] {
                            let mut got = c0.clone();
                            sgemm_par(m, n, k, &mut got, n, read, &a, a_rs, a_cs, &b, b_rs, b_cs, par);
                            let same = got.iter().zip(&want).all(|(x, y)| x.to_bits() == y.to_bits());
                            assert!(same, "{m}×{n}×{k} ta={ta} tb={tb} read={read} {lvl:?} par={par}");
                        }
                    }
                    force(None);
                }
            }
        }
    }

    #[test]
    fn zero_k_zeroes_or_keeps() {
        let mut c = vec![1.0f32; 6];
        sgemm(2, 3, 0, &mut c, 3, true, &[], 1, 1, &[], 1, 1);
        assert_eq!(c, vec![1.0; 6]);
        sgemm(2, 3, 0, &mut c, 3, false, &[], 1, 1, &[], 1, 1);
        assert_eq!(c, vec![0.0; 6]);
    }
}
