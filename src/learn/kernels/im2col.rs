//! im2col and its inverse on NHWC images, for 3×3 convolutions with padding 1: each output
//! pixel's row holds its nine taps of `c_in` floats, so a convolution is one gemm.
//!
//! Both are pure copies and fixed-order sums (col2im adds a pixel's nine taps in tap order), so
//! they give the same bits at every vector level.

use super::simd::multiversioned;

/// Writes the im2col rows of `imgs` (NHWC, `h×w×cin` each) into `col`:
/// `col[((i*h + y)*w + x)*9cin + (ky*3 + kx)*cin + ci] = x_i[y+ky-1, x+kx-1, ci]` (0 outside).
#[inline(always)]
fn im2col_impl(imgs: &[f32], h: usize, w: usize, cin: usize, col: &mut [f32]) {
    match cin {
        3 => im2col_c::<3>(imgs, h, w, cin, col),
        4 => im2col_c::<4>(imgs, h, w, cin, col),
        16 => im2col_c::<16>(imgs, h, w, cin, col),
        32 => im2col_c::<32>(imgs, h, w, cin, col),
        64 => im2col_c::<64>(imgs, h, w, cin, col),
        _ => im2col_c::<0>(imgs, h, w, cin, col),
    }
}

/// [`im2col`] with the channel count fixed at compile time (`C > 0`) or taken from `cin`
/// (`C == 0`), so that the short copies inline.
#[inline(always)]
fn im2col_c<const C: usize>(imgs: &[f32], h: usize, w: usize, cin: usize, col: &mut [f32]) {
    let cin = if C > 0 { C } else { cin };
    let k = 9 * cin;
    let img_len = h * w * cin;
    for (i, img) in imgs.chunks_exact(img_len).enumerate() {
        let base = i * h * w * k;
        for y in 0..h {
            for x in 0..w {
                let row = &mut col[base + (y * w + x) * k..][..k];
                for ky in 0..3 {
                    let dst = &mut row[ky * 3 * cin..][..3 * cin];
                    let sy = y + ky;
                    if sy == 0 || sy > h {
                        dst.fill(0.0);
                        continue;
                    }
                    let src_row = &img[(sy - 1) * w * cin..][..w * cin];
                    if x >= 1 && x + 1 < w {
                        dst.copy_from_slice(&src_row[(x - 1) * cin..][..3 * cin]);
                    } else {
                        for kx in 0..3 {
                            let d = &mut dst[kx * cin..][..cin];
                            let sx = x + kx;
                            if sx == 0 || sx > w {
                                d.fill(0.0);
                            } else {
                                d.copy_from_slice(&src_row[(sx - 1) * cin..][..cin]);
                            }
                        }
                    }
                }
            }
        }
    }
}

/// Inverse of [`im2col`] for gradients: `dx[y, x, :] = Σ_{ky,kx} dcol[row(y+1-ky, x+1-kx), tap]`,
/// writing every element of `dx` once (the centre tap is always in range and initialises it).
#[inline(always)]
fn col2im_impl(dcol: &[f32], h: usize, w: usize, cin: usize, dx: &mut [f32]) {
    match cin {
        3 => col2im_c::<3>(dcol, h, w, cin, dx),
        16 => col2im_c::<16>(dcol, h, w, cin, dx),
        32 => col2im_c::<32>(dcol, h, w, cin, dx),
        64 => col2im_c::<64>(dcol, h, w, cin, dx),
        _ => col2im_c::<0>(dcol, h, w, cin, dx),
    }
}

/// [`col2im`] with the channel count fixed at compile time (`C > 0`) or from `cin` (`C == 0`).
#[inline(always)]
fn col2im_c<const C: usize>(dcol: &[f32], h: usize, w: usize, cin: usize, dx: &mut [f32]) {
    let cin = if C > 0 { C } else { cin };
    let k = 9 * cin;
    let img_len = h * w * cin;
    for (i, dimg) in dx.chunks_exact_mut(img_len).enumerate() {
        let base = i * h * w * k;
        for y in 0..h {
            for x in 0..w {
                let d = &mut dimg[(y * w + x) * cin..][..cin];
                d.copy_from_slice(&dcol[base + (y * w + x) * k + 4 * cin..][..cin]);
                for ky in 0..3 {
                    // output row oy = y + 1 - ky must be in 0..h
                    let oy1 = y + 1; // oy + ky
                    if oy1 < ky || oy1 - ky >= h {
                        continue;
                    }
                    let oy = oy1 - ky;
                    for kx in 0..3 {
                        if ky == 1 && kx == 1 {
                            continue;
                        }
                        let ox1 = x + 1;
                        if ox1 < kx || ox1 - kx >= w {
                            continue;
                        }
                        let ox = ox1 - kx;
                        let s = &dcol[base + (oy * w + ox) * k + (ky * 3 + kx) * cin..][..cin];
                        for (a, b) in d.iter_mut().zip(s) {
                            *a += *b;
                        }
                    }
                }
            }
        }
    }
}

multiversioned!(
    /// See [`im2col_impl`] (the doc above it): NHWC images → im2col rows.
    pub(crate) fn im2col = im2col_impl(imgs: &[f32], h: usize, w: usize, cin: usize, col: &mut [f32])
);
multiversioned!(
    /// See [`col2im_impl`]: im2col-row gradients → NHWC input gradient.
    pub(crate) fn col2im = col2im_impl(dcol: &[f32], h: usize, w: usize, cin: usize, dx: &mut [f32])
);
