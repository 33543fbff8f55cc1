//! Learning the bottleneck pose from wrist images: the CNNs f and g (candle), their fast CPU
//! convolution layers, training and uncertainty.

pub mod collect;
pub mod conv;
pub mod dataset;
pub mod net;
pub mod train;
pub mod uncertainty;
