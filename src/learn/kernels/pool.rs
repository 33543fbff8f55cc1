//! The element-wise kernels around the convolution: bias + ReLU + 2×2 max-pool with the
//! argmax (forward), and the pooled gradient spread back to the argmax with the ReLU mask and
//! summed into the bias gradient (backward). Channels innermost, blocked by 16 lanes.
//!
//! Per element these are IEEE compares, selects and one add; the bias gradient adds the cells
//! in a fixed order. So every vector level gives the same bits.

use super::simd::multiversioned;

/// `max(a, b)` as one compare-and-select (vectorises; `f32::max`'s NaN rules do not).
#[inline(always)]
pub(crate) fn fmax(a: f32, b: f32) -> f32 {
    if a > b {
        a
    } else {
        b
    }
}

/// ReLU as one compare-and-select.
#[inline(always)]
pub(crate) fn relu0(v: f32) -> f32 {
    if v > 0.0 {
        v
    } else {
        0.0
    }
}

// Pooling kernels

/// `out[cell, c] = act(max over the 2×2 window of z[·, c] + bias[c])`, with the argmax (0..4,
/// row-major in the window) in `arg` when given. `z` holds `count` images of `h×w×c`.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn bias_act_pool_impl(
    z: &[f32],
    count: usize,
    h: usize,
    w: usize,
    c: usize,
    bias: &[f32],
    relu: bool,
    out: &mut [f32],
    mut arg: Option<&mut [u8]>,
) {
    let (ph, pw) = (h / 2, w / 2);
    for i in 0..count {
        for py in 0..ph {
            for px in 0..pw {
                let r00 = ((i * h + 2 * py) * w + 2 * px) * c;
                let r10 = r00 + w * c;
                let z00 = &z[r00..r00 + c];
                let z01 = &z[r00 + c..r00 + 2 * c];
                let z10 = &z[r10..r10 + c];
                let z11 = &z[r10 + c..r10 + 2 * c];
                let cell = ((i * ph + py) * pw + px) * c;
                let o = &mut out[cell..cell + c];
                let mut a = arg.as_deref_mut().map(|a| &mut a[cell..cell + c]);
                // blocks of LANES channels: constant trip counts, so each line is one vector op
                let mut j = 0;
                while j < c {
                    let l = (c - j).min(LANES);
                    let r = j..j + l;
                    let zs = [&z00[r.clone()], &z01[r.clone()], &z10[r.clone()], &z11[r.clone()]];
                    let (o, b) = (&mut o[r.clone()], &bias[r.clone()]);
                    let a = a.as_deref_mut().map(|a| &mut a[r]);
                    if l == LANES {
                        pool_lanes::<LANES>(zs, b, relu, o, a);
                    } else {
                        pool_lanes::<0>(zs, b, relu, o, a);
                    }
                    j += l;
                }
            }
        }
    }
}

/// Vector width (f32 lanes) the element-wise kernels are blocked by.
const LANES: usize = 16;

/// One pooled cell for `N` channels (`N == 0`: as many as `o` has): max of the four window
/// values `zs`, plus bias, activation, argmax into `a` when given.
#[inline(always)]
fn pool_lanes<const N: usize>(zs: [&[f32]; 4], bias: &[f32], relu: bool, o: &mut [f32], a: Option<&mut [u8]>) {
    let n = if N > 0 { N } else { o.len() };
    let (z00, z01, z10, z11) = (&zs[0][..n], &zs[1][..n], &zs[2][..n], &zs[3][..n]);
    let (bias, o) = (&bias[..n], &mut o[..n]);
    match a {
        Some(a) => {
            let a = &mut a[..n];
            for j in 0..n {
                let mut m = z00[j];
                let mut idx = 0u8;
                if z01[j] > m {
                    m = z01[j];
                    idx = 1;
                }
                if z10[j] > m {
                    m = z10[j];
                    idx = 2;
                }
                if z11[j] > m {
                    m = z11[j];
                    idx = 3;
                }
                let v = m + bias[j];
                o[j] = if relu { relu0(v) } else { v };
                a[j] = idx;
            }
        }
        None => {
            for j in 0..n {
                let m = fmax(fmax(z00[j], z01[j]), fmax(z10[j], z11[j]));
                let v = m + bias[j];
                o[j] = if relu { relu0(v) } else { v };
            }
        }
    }
}

/// Spreads the pooled gradient `g` back to the 2×2 windows of `dz` (gradient at the argmax,
/// 0 elsewhere), masked by `res > 0` when `relu`; adds the masked gradient into `db`.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn unpool_grad_impl(
    g: &[f32],
    res: &[f32],
    arg: &[u8],
    count: usize,
    h: usize,
    w: usize,
    c: usize,
    relu: bool,
    dz: &mut [f32],
    db: &mut [f32],
) {
    let (ph, pw) = (h / 2, w / 2);
    for i in 0..count {
        for py in 0..ph {
            for px in 0..pw {
                let cell = ((i * ph + py) * pw + px) * c;
                let r00 = ((i * h + 2 * py) * w + 2 * px) * c;
                let r10 = r00 + w * c;
                let mut j = 0;
                while j < c {
                    let l = (c - j).min(LANES);
                    let cj = cell + j;
                    // the window's four rows: [r00, r00 + c) … [r10 + c, r10 + 2c), channels j..j+l
                    let (top, bottom) = dz.split_at_mut(r10);
                    let (t0, t1) = top.split_at_mut(r00 + c);
                    let (b0, b1) = bottom.split_at_mut(c);
                    let ds = [&mut t0[r00 + j..r00 + j + l], &mut t1[j..j + l], &mut b0[j..j + l], &mut b1[j..j + l]];
                    let (gc, rc, ac) = (&g[cj..cj + l], &res[cj..cj + l], &arg[cj..cj + l]);
                    let db = &mut db[j..j + l];
                    if l == LANES {
                        unpool_lanes::<LANES>(gc, rc, ac, relu, ds, db);
                    } else {
                        unpool_lanes::<0>(gc, rc, ac, relu, ds, db);
                    }
                    j += l;
                }
            }
        }
    }
}

/// One pooled cell for `N` channels (`N == 0`: as many as `g` has): the (ReLU-masked) gradient
/// goes to the argmax position of the four window rows `ds`, 0 to the others, and into `db`.
#[inline(always)]
fn unpool_lanes<const N: usize>(g: &[f32], res: &[f32], arg: &[u8], relu: bool, ds: [&mut [f32]; 4], db: &mut [f32]) {
    let n = if N > 0 { N } else { g.len() };
    let (g, res, arg, db) = (&g[..n], &res[..n], &arg[..n], &mut db[..n]);
    let mut gm = [0f32; LANES];
    let gm = &mut gm[..n];
    if relu {
        for j in 0..n {
            // branch-free select (`g` where the ReLU output is positive, else +0)
            let keep = 0u32.wrapping_sub(u32::from(res[j] > 0.0));
            gm[j] = f32::from_bits(g[j].to_bits() & keep);
        }
    } else {
        gm.copy_from_slice(g);
    }
    for j in 0..n {
        db[j] += gm[j];
    }
    for (q, d) in ds.into_iter().enumerate() {
        let d = &mut d[..n];
        let q = q as u8;
        for j in 0..n {
            d[j] = if arg[j] == q { gm[j] } else { 0.0 };
        }
    }
}

multiversioned!(
    /// See [`bias_act_pool_impl`]: bias, activation and 2×2 max-pool with argmax.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn bias_act_pool = bias_act_pool_impl(
        z: &[f32],
        count: usize,
        h: usize,
        w: usize,
        c: usize,
        bias: &[f32],
        relu: bool,
        out: &mut [f32],
        arg: Option<&mut [u8]>,
    )
);
multiversioned!(
    /// See [`unpool_grad_impl`]: pooled gradient → pre-activation gradient, bias gradient.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn unpool_grad = unpool_grad_impl(
        g: &[f32],
        res: &[f32],
        arg: &[u8],
        count: usize,
        h: usize,
        w: usize,
        c: usize,
        relu: bool,
        dz: &mut [f32],
        db: &mut [f32],
    )
);
