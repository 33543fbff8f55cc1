//! Fast CPU convolution layers for candle (im2col + gemm, fused forward/backward).
