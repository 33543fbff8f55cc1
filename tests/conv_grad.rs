//! Checks the fast layers of `c2f::learn::conv` (conv block, conv trunk, max-pool, linear)
//! against stock candle: forward outputs and gradients w.r.t. input, weight and bias, for the
//! network's real shapes and odd ones, and the whole `Net`'s loss and gradients,
//! `ConvImpl::Fast` vs `ConvImpl::Stock`.
//!
//! Tolerance: |fast − reference| ≤ 1e-4 · (1 + max |reference|) per tensor.
//!
//! Reference for pooling: stock candle 0.11.1's `max_pool2d` backward multiplies the gradient by
//! the 2×2 average of the argmax mask, i.e. returns ¼ of the true gradient. We compare against a
//! pool built from `reshape` + `max` (whose backward is the true argmax gradient), and check
//! separately that candle's `max_pool2d` gives exactly ¼ of ours.

use c2f::learn::conv::{conv3x3_block, conv3x3_block_no_grad, conv_trunk, linear, max_pool2x2, BlockOptions};
use c2f::learn::net::{heights_to_tensor, images_to_tensor, targets_to_tensor, ConvImpl, Net, NetConfig, IMAGE_BYTES};
use c2f::sim::Channels;
use candle_core::{Device, Tensor, Var, D};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn rand_tensor(rng: &mut ChaCha8Rng, shape: &[usize], scale: f32) -> Tensor {
    let n: usize = shape.iter().product();
    let v: Vec<f32> = (0..n).map(|_| rng.gen_range(-scale..scale)).collect();
    Tensor::from_vec(v, shape, &Device::Cpu).unwrap()
}

fn assert_close(what: &str, got: &Tensor, want: &Tensor) {
    assert_eq!(got.dims(), want.dims(), "{what}: shapes");
    let g = got.flatten_all().unwrap().to_vec1::<f32>().unwrap();
    let w = want.flatten_all().unwrap().to_vec1::<f32>().unwrap();
    let scale = w.iter().fold(0f32, |m, v| m.max(v.abs()));
    let tol = 1e-4 * (1.0 + scale);
    let (i, err) = g.iter().zip(&w).map(|(a, b)| (a - b).abs()).enumerate().fold((0, 0f32), |(bi, be), (i, e)| {
        if e > be {
            (i, e)
        } else {
            (bi, be)
        }
    });
    assert!(err <= tol, "{what}: max error {err} at {i} (got {}, want {}), tolerance {tol}", g[i], w[i]);
}

/// NCHW 2×2 max-pool with a correct (argmax) gradient.
fn ref_pool_nchw(x: &Tensor) -> Tensor {
    let (n, c, h, w) = x.dims4().unwrap();
    x.reshape((n, c, h / 2, 2, w / 2, 2)).unwrap().max(5).unwrap().max(3).unwrap()
}

/// Stock reference of the block on NHWC input: permute → candle conv2d → bias → relu → pool.
fn ref_block(x: &Tensor, w: &Tensor, b: &Tensor, opts: BlockOptions, candle_pool: bool) -> Tensor {
    let xn = x.permute((0, 3, 1, 2)).unwrap();
    let cout = b.dims1().unwrap();
    let mut y = xn.conv2d(w, 1, 1, 1, 1).unwrap().broadcast_add(&b.reshape((1, cout, 1, 1)).unwrap()).unwrap();
    if opts.relu {
        y = y.relu().unwrap();
    }
    if opts.pool {
        y = if candle_pool { y.max_pool2d(2).unwrap() } else { ref_pool_nchw(&y) };
    }
    y.permute((0, 2, 3, 1)).unwrap()
}

/// Forward and gradients (x, w, b) of `sum(block(x) ⊙ r)` for a random `r`.
fn grads_of(
    f: impl Fn(&Tensor, &Tensor, &Tensor) -> Tensor,
    x: &Var,
    w: &Var,
    b: &Var,
    r: &Tensor,
) -> (Tensor, Tensor, Tensor, Tensor) {
    let y = f(x.as_tensor(), w.as_tensor(), b.as_tensor());
    let loss = (&y * r).unwrap().sum_all().unwrap();
    let g = loss.backward().unwrap();
    (
        y,
        g.get(x.as_tensor()).unwrap().clone(),
        g.get(w.as_tensor()).unwrap().clone(),
        g.get(b.as_tensor()).unwrap().clone(),
    )
}

fn check_block(n: usize, h: usize, wd: usize, cin: usize, cout: usize, opts: BlockOptions, seed: u64) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let x = Var::from_tensor(&rand_tensor(&mut rng, &[n, h, wd, cin], 1.0)).unwrap();
    let w = Var::from_tensor(&rand_tensor(&mut rng, &[cout, cin, 3, 3], 0.5)).unwrap();
    let b = Var::from_tensor(&rand_tensor(&mut rng, &[cout], 0.3)).unwrap();
    let (oh, ow) = if opts.pool { (h / 2, wd / 2) } else { (h, wd) };
    let r = rand_tensor(&mut rng, &[n, oh, ow, cout], 1.0);
    let fast = grads_of(|x, w, b| conv3x3_block(x, w, b, opts).unwrap(), &x, &w, &b, &r);
    let refr = grads_of(|x, w, b| ref_block(x, w, b, opts, false), &x, &w, &b, &r);
    let tag = format!("n{n} {h}x{wd} {cin}->{cout} {opts:?}");
    assert_close(&format!("{tag} forward"), &fast.0, &refr.0);
    let ng = conv3x3_block_no_grad(x.as_tensor(), w.as_tensor(), b.as_tensor(), opts).unwrap();
    assert_close(&format!("{tag} forward (no grad)"), &ng, &refr.0);
    assert_close(&format!("{tag} d/dx"), &fast.1, &refr.1);
    assert_close(&format!("{tag} d/dw"), &fast.2, &refr.2);
    assert_close(&format!("{tag} d/db"), &fast.3, &refr.3);
}

#[test]
fn block_matches_stock_on_network_shapes() {
    let all = BlockOptions { relu: true, pool: true };
    // base 16/32/32/64 and wide 32/64/64/128, batch 4 (uneven split is tested below)
    for (i, (side, cin, cout)) in [(64, 3, 16), (32, 16, 32), (16, 32, 32), (8, 32, 64)].into_iter().enumerate() {
        check_block(4, side, side, cin, cout, all, 10 + i as u64);
    }
    for (i, (side, cin, cout)) in [(64, 3, 32), (32, 32, 64), (16, 64, 64), (8, 64, 128)].into_iter().enumerate() {
        check_block(2, side, side, cin, cout, all, 20 + i as u64);
    }
}

#[test]
fn block_matches_stock_on_odd_shapes_and_options() {
    for (k, opts) in [
        BlockOptions { relu: true, pool: true },
        BlockOptions { relu: false, pool: true },
        BlockOptions { relu: true, pool: false },
        BlockOptions { relu: false, pool: false },
    ]
    .into_iter()
    .enumerate()
    {
        check_block(3, 6, 10, 5, 7, opts, 30 + k as u64);
        check_block(1, 2, 2, 1, 1, opts, 40 + k as u64);
        check_block(5, 4, 8, 2, 3, opts, 50 + k as u64);
    }
    // batch 33: more than one image group per thread at the small layers
    check_block(33, 8, 8, 4, 6, BlockOptions::default(), 60);
}

/// The fused trunk against a chain of stock reference blocks: output and all gradients.
fn check_trunk(n: usize, side: usize, chans: &[usize], seed: u64) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let x = Var::from_tensor(&rand_tensor(&mut rng, &[n, side, side, chans[0]], 1.0)).unwrap();
    let mut vars = Vec::new();
    for c in chans.windows(2) {
        let w = Var::from_tensor(&rand_tensor(&mut rng, &[c[1], c[0], 3, 3], 0.4)).unwrap();
        let b = Var::from_tensor(&rand_tensor(&mut rng, &[c[1]], 0.1)).unwrap();
        vars.push((w, b));
    }
    let layers: Vec<(Tensor, Tensor)> =
        vars.iter().map(|(w, b)| (w.as_tensor().clone(), b.as_tensor().clone())).collect();
    let out_side = side >> (chans.len() - 1);
    let r = rand_tensor(&mut rng, &[n, out_side, out_side, chans[chans.len() - 1]], 1.0);
    let fast = conv_trunk(x.as_tensor(), &layers, true).unwrap();
    let mut refr = x.as_tensor().clone();
    for (w, b) in &layers {
        refr = ref_block(&refr, w, b, BlockOptions::default(), false);
    }
    let tag = format!("trunk n{n} {side}² {chans:?}");
    assert_close(&format!("{tag} forward"), &fast, &refr);
    let no_grad = conv_trunk(x.as_tensor(), &layers, false).unwrap();
    assert_close(&format!("{tag} forward (no grad)"), &no_grad, &refr);
    let gf = (&fast * &r).unwrap().sum_all().unwrap().backward().unwrap();
    let gr = (&refr * &r).unwrap().sum_all().unwrap().backward().unwrap();
    assert_close(&format!("{tag} d/dx"), gf.get(x.as_tensor()).unwrap(), gr.get(x.as_tensor()).unwrap());
    for (i, (w, b)) in layers.iter().enumerate() {
        assert_close(&format!("{tag} d/dw{i}"), gf.get(w).unwrap(), gr.get(w).unwrap());
        assert_close(&format!("{tag} d/db{i}"), gf.get(b).unwrap(), gr.get(b).unwrap());
    }
}

#[test]
fn trunk_matches_stock_chain() {
    check_trunk(4, 64, &[3, 16, 32, 32, 64], 70);
    check_trunk(3, 64, &[3, 32, 64, 64, 128], 71);
    check_trunk(1, 16, &[2, 5, 3], 72);
    check_trunk(7, 8, &[4, 6, 8, 2], 73);
}

#[test]
fn linear_matches_candle_nn() {
    use candle_core::Module;
    for (k, (m, kin, n)) in [(32, 1025, 256), (5, 7, 3), (1, 64, 4), (50, 256, 128)].into_iter().enumerate() {
        for relu in [false, true] {
            let mut rng = ChaCha8Rng::seed_from_u64(80 + k as u64);
            let x = Var::from_tensor(&rand_tensor(&mut rng, &[m, kin], 1.0)).unwrap();
            let w = Var::from_tensor(&rand_tensor(&mut rng, &[n, kin], 0.2)).unwrap();
            let b = Var::from_tensor(&rand_tensor(&mut rng, &[n], 0.2)).unwrap();
            let r = rand_tensor(&mut rng, &[m, n], 1.0);
            let fast = grads_of(|x, w, b| linear(x, w, b, relu, true).unwrap(), &x, &w, &b, &r);
            let stock = grads_of(
                |x, w, b| {
                    let y = candle_nn::Linear::new(w.clone(), Some(b.clone())).forward(x).unwrap();
                    if relu {
                        y.relu().unwrap()
                    } else {
                        y
                    }
                },
                &x,
                &w,
                &b,
                &r,
            );
            let tag = format!("linear {m}x{kin}->{n} relu {relu}");
            assert_close(&format!("{tag} forward"), &fast.0, &stock.0);
            assert_close(&format!("{tag} d/dx"), &fast.1, &stock.1);
            assert_close(&format!("{tag} d/dw"), &fast.2, &stock.2);
            assert_close(&format!("{tag} d/db"), &fast.3, &stock.3);
            let ng = linear(x.as_tensor(), w.as_tensor(), b.as_tensor(), relu, false).unwrap();
            assert_close(&format!("{tag} forward (no grad)"), &ng, &stock.0);
        }
    }
}

#[test]
fn max_pool_matches_reference_and_candle_is_quarter() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let x = Var::from_tensor(&rand_tensor(&mut rng, &[3, 6, 4, 5], 1.0)).unwrap();
    let r = rand_tensor(&mut rng, &[3, 3, 2, 5], 1.0);
    let ours = max_pool2x2(x.as_tensor()).unwrap();
    let g_ours = (&ours * &r).unwrap().sum_all().unwrap().backward().unwrap();
    let g_ours = g_ours.get(x.as_tensor()).unwrap();
    let nchw = |t: &Tensor| t.permute((0, 3, 1, 2)).unwrap();
    let nhwc = |t: &Tensor| t.permute((0, 2, 3, 1)).unwrap();
    for candle_pool in [false, true] {
        let y = if candle_pool {
            nhwc(&nchw(x.as_tensor()).max_pool2d(2).unwrap())
        } else {
            nhwc(&ref_pool_nchw(&nchw(x.as_tensor())))
        };
        assert_close("pool forward", &ours, &y);
        let g = (&y * &r).unwrap().sum_all().unwrap().backward().unwrap();
        let g = g.get(x.as_tensor()).unwrap();
        let g = if candle_pool { (g * 4.0).unwrap() } else { g.clone() };
        assert_close(&format!("pool grad (candle max_pool2d ×4: {candle_pool})"), g_ours, &g);
    }
}

#[test]
fn whole_net_fast_matches_stock() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let n = 5;
    let imgs: Vec<Vec<u8>> = (0..n).map(|_| (0..IMAGE_BYTES).map(|_| rng.gen()).collect()).collect();
    let x = images_to_tensor(&imgs, Channels::Rgb, Some((0.1, &mut rng))).unwrap();
    let h = heights_to_tensor(&[0.1, 0.2, 0.3, 0.15, 0.25]).unwrap();
    let t: Vec<[f32; 4]> = (0..n).map(|i| [0.03 * i as f32, -0.05, 0.6, 0.8]).collect();
    let t = targets_to_tensor(&t).unwrap();
    for cfg in [NetConfig::default(), NetConfig::wide()] {
        let mut net = Net::new(cfg.clone(), ConvImpl::Fast, 3).unwrap();
        let run = |net: &Net| {
            let raw = net.forward(&x, Some(&h), Some(&mut ChaCha8Rng::seed_from_u64(9))).unwrap();
            let loss = net.loss(&raw, &t).unwrap();
            (raw, loss.clone(), loss.backward().unwrap())
        };
        let (raw_f, loss_f, g_f) = run(&net);
        net.set_conv_impl(ConvImpl::Stock);
        let (raw_s, loss_s, g_s) = run(&net);
        assert_close("net raw outputs", &raw_f, &raw_s);
        assert_close("net loss", &loss_f, &loss_s);
        assert!(loss_f.to_scalar::<f32>().unwrap() > 0.0);
        for (name, var) in net.vars() {
            let gf = g_f.get(var.as_tensor()).unwrap();
            let gs = g_s.get(var.as_tensor()).unwrap();
            // conv layer i sits before 4 − i pools; candle's max_pool2d scales by ¼ each
            let gs = match name.strip_prefix("conv").and_then(|s| s[..1].parse::<i32>().ok()) {
                Some(i) => (gs * 4f64.powi(4 - i)).unwrap(),
                None => gs.clone(),
            };
            assert_close(&format!("{:?} grad {name}", cfg.channels), gf, &gs);
        }
        // inference paths agree too
        let pf = net.predict(&x, Some(&h)).unwrap();
        net.set_conv_impl(ConvImpl::Fast);
        let ps = net.predict(&x, Some(&h)).unwrap();
        assert_close("predict", &pf, &ps);
        assert_eq!(pf.dim(D::Minus1).unwrap(), 4);
    }
}

#[test]
fn any_batch_on_any_thread_count_gives_the_single_thread_result() {
    // 5 images on 4 threads split into chunks of 2, 2, 1: three tasks, not four (a fourth,
    // empty task once indexed past the batch and panicked). Training step and inference alike;
    // predictions are per image, so they are identical.
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    let pool = |t: usize| rayon::ThreadPoolBuilder::new().num_threads(t).build().unwrap();
    for n in [1usize, 2, 3, 5, 7, 9] {
        let imgs: Vec<Vec<u8>> = (0..n).map(|_| (0..IMAGE_BYTES).map(|_| rng.gen()).collect()).collect();
        let x = images_to_tensor(&imgs, Channels::Rgb, None).unwrap();
        let h = heights_to_tensor(&vec![0.2; n]).unwrap();
        let t = targets_to_tensor(&vec![[0.01, -0.02, 0.6, 0.8]; n]).unwrap();
        let net = Net::new(NetConfig::default(), ConvImpl::Fast, 5).unwrap();
        let run = || {
            let p = net.predict(&x, Some(&h)).unwrap().flatten_all().unwrap().to_vec1::<f32>().unwrap();
            let raw = net.forward(&x, Some(&h), Some(&mut ChaCha8Rng::seed_from_u64(1))).unwrap();
            let loss = net.loss(&raw, &t).unwrap();
            let grads = loss.backward().unwrap();
            let g: Vec<f32> = net
                .vars()
                .iter()
                .flat_map(|(_, v)| grads.get(v.as_tensor()).unwrap().flatten_all().unwrap().to_vec1::<f32>().unwrap())
                .collect();
            (p, g)
        };
        let one = pool(1).install(run);
        for threads in [2, 3, 4, 6, 8] {
            let many = pool(threads).install(run);
            assert_eq!(one.0, many.0, "predictions, {n} images on {threads} threads");
            // Gradients are summed over fixed chunks in chunk order: the same bits on any pool.
            let same = one.1.iter().zip(&many.1).all(|(a, b)| a.to_bits() == b.to_bits());
            assert!(same, "gradients, {n} images on {threads} threads differ");
        }
    }
}
