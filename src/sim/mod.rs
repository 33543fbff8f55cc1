//! The simulated robot: scenes, the MuJoCo world stepped at the control rate, the arm's
//! kinematics and differential IK, the two motion primitives the method needs, and the cameras.

pub mod camera;
pub mod check;
pub mod gl;
pub mod ik;
pub mod motion;
pub mod outline;
pub mod pose;
pub mod realism;
pub mod render;
pub mod robot;
pub mod scene;
pub mod settings;
pub mod world;

pub use camera::{Camera, Channels, Image};
pub use motion::{LineMove, Twist};
pub use pose::{vertical, Pose};
pub use settings::WorldSettings;
pub use world::World;
