//! Learning the bottleneck pose from wrist images: the CNNs f and g (candle), their fast CPU
//! layers and the kernels under them, the optimiser, training and uncertainty.

pub mod adam;
pub mod collect;
pub mod conv;
pub mod dataset;
pub mod kernels;
pub mod net;
pub mod train;
pub mod uncertainty;
