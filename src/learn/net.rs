//! The paper-shaped CNN that regresses (x, y, sin θ, cos θ) of the bottleneck from a 64×64 image.
