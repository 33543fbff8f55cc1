//! The seven target-reaching objects (the paper's §IV-B, Table I) and their artificial
//! bottlenecks.
//!
//! Each object is a scene `scenes/NAME.xml` (listed in [`OBJECTS`]) that includes the arena and
//! the arm and holds one mocap body named [`OBJECT_BODY`] with the object's geoms. The object
//! frame O is that body's frame: the centre of the object's base on the table (z = 0), +x the
//! object's "forward". Its pose in the robot base frame is a mocap pose, changed at run time by
//! [`set_object_pose`] (x, y on the table and a yaw); `World::reset` puts it back at the pose
//! written in the scene (the training pose (0.6, 0, 0), yaw 0).
//!
//! The object's extent is read from the compiled model, not from a table in code: every geom
//! of the object's body (and of any body below it) contributes the 8 corners of its MuJoCo
//! bounding box (`geom_aabb`: centre and half-sizes in the geom's own frame), mapped through
//! `geom_pos`/`geom_quat` (and `body_pos`/`body_quat` for nested bodies) into the object frame.
//! The min/max of those corners give the [`Footprint`] (a 2-D AABB in the object frame) and the
//! top height. Geoms aligned with the object frame (or turned by multiples of 90°) are bounded
//! exactly; other rotated geoms (tilted capsules, ...) conservatively, by the box around their
//! own box.
//!
//! The artificial bottleneck ([`artificial_bottleneck`]) is, as in the paper's target-reaching
//! protocol, a point above the object fixed in the object frame, with the gripper vertical and a
//! yaw: from a seed, x and y uniform over the footprint, height = top + [`CLEARANCE`] (2 cm) +
//! uniform(0, [`HEIGHT_SPREAD`] = 3 cm), yaw uniform in ±[`YAW_RANGE`] (45°).
//!
//! A user's own object: [`ReachObject::from_object_file`] wraps an MJCF file holding one
//! mocap body named `object` into a scene (format in its doc comment).

use std::f64::consts::FRAC_PI_4;
use std::path::{Path, PathBuf};

use mujoco_rs::prelude::*;
use nalgebra::{UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sha2::{Digest, Sha256};

use crate::error::{Error, Result};
use crate::sim::outline::{self, local_pose, Outline};
use crate::sim::pose::{vertical, Pose};
use crate::sim::scene;
use crate::sim::settings::WorldSettings;
use crate::sim::World;

/// The reaching objects, one scene each (`scenes/NAME.xml`), in the order reports use.
pub const OBJECTS: &[&str] = &["mug", "shoe", "truck", "kettle", "cereal", "stapler", "teapot"];

/// The name of the (mocap) body that holds an object's geoms; its frame is the object frame.
pub const OBJECT_BODY: &str = "object";

/// Lowest bottleneck height above the object's top, m (the issue: at least 2 cm).
pub const CLEARANCE: f64 = 0.02;

/// The bottleneck height above `top + CLEARANCE` is uniform in [0, HEIGHT_SPREAD], m.
pub const HEIGHT_SPREAD: f64 = 0.03;

/// How much of an object (m) must stand above the table for the camera to see it.
pub const MIN_HEIGHT: f64 = 0.01;

/// The least height the approach must descend from the start to the highest possible
/// bottleneck, m: with less, f sees the object only from close up and the approach is no test.
pub const MIN_APPROACH: f64 = 0.15;

/// Checks that an object of extent `ext` (named `name`) fits the protocol: its footprint fits
/// the task space at any yaw, and its bottleneck leaves at least [`MIN_APPROACH`] of descent
/// from the start height. The error names the object, its size and the limit.
pub fn check_size(name: &str, ext: &Extent, ts: &crate::sim::settings::TaskSpace) -> Result<()> {
    // On the table: the object's frame is the centre of its base on the table (z = 0). Geoms may
    // reach into the table (the shoe's upper does, hidden by it), but the wrist camera must see
    // the object.
    if ext.top < MIN_HEIGHT {
        return Err(Error::Invalid(format!(
            "object '{name}' lies below the table: its highest point is at z = {:.1} cm (its geoms span z {:.1} … \
             {:.1} cm in the object's frame, whose origin is the centre of its base on the table), so the camera \
             cannot see it; move its geoms up so that it stands on the table (at least {:.0} cm of it above z = 0)",
            ext.top * 100.0,
            ext.bottom * 100.0,
            ext.top * 100.0,
            MIN_HEIGHT * 100.0
        )));
    }
    let f = &ext.footprint;
    let half = ts.size / 2.0;
    if f.radius() > half {
        return Err(Error::Invalid(format!(
            "object '{name}' is {:.1} × {:.1} cm across (radius {:.1} cm about its frame): too large for the {:.0} × {:.0} cm \
             task space, where at most {:.1} cm of radius fits at any yaw; scale it down",
            f.width() * 100.0,
            f.depth() * 100.0,
            f.radius() * 100.0,
            ts.size * 100.0,
            ts.size * 100.0,
            half * 100.0
        )));
    }
    let highest = ext.top + CLEARANCE + HEIGHT_SPREAD;
    let tallest = ts.start_height - MIN_APPROACH - CLEARANCE - HEIGHT_SPREAD;
    if tallest <= MIN_HEIGHT {
        // No object could fit: the start height is at fault, not the object.
        return Err(Error::Invalid(format!(
            "task_space.start_height ({:.0} cm) leaves no room for the protocol: an approach needs {:.0} cm of descent \
             above a bottleneck that is itself {:.0}–{:.0} cm above the object; raise task_space.start_height (the \
             paper's: 50 cm) to at least {:.0} cm plus the objects' height",
            ts.start_height * 100.0,
            MIN_APPROACH * 100.0,
            CLEARANCE * 100.0,
            (CLEARANCE + HEIGHT_SPREAD) * 100.0,
            (MIN_APPROACH + CLEARANCE + HEIGHT_SPREAD + MIN_HEIGHT) * 100.0
        )));
    }
    if ts.start_height - highest < MIN_APPROACH {
        return Err(Error::Invalid(format!(
            "object '{name}' is {:.1} cm tall: its bottleneck (up to {:.1} cm) leaves {:.1} cm of approach below the start \
             height (task_space.start_height {:.0} cm), less than the {:.0} cm the protocol needs; objects up to {:.1} cm tall \
             fit: scale it down",
            ext.top * 100.0,
            highest * 100.0,
            (ts.start_height - highest) * 100.0,
            ts.start_height * 100.0,
            MIN_APPROACH * 100.0,
            (ts.start_height - MIN_APPROACH - CLEARANCE - HEIGHT_SPREAD) * 100.0
        )));
    }
    Ok(())
}

/// The bottleneck's yaw in the object frame is uniform in ±YAW_RANGE, rad (45°).
pub const YAW_RANGE: f64 = FRAC_PI_4;

/// A 2-D axis-aligned box in the object frame (m): what the object covers on the table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Footprint {
    /// Smallest x.
    pub min_x: f64,
    /// Smallest y.
    pub min_y: f64,
    /// Largest x.
    pub max_x: f64,
    /// Largest y.
    pub max_y: f64,
}

impl Footprint {
    /// Extent along x, m.
    pub fn width(&self) -> f64 {
        self.max_x - self.min_x
    }

    /// Extent along y, m.
    pub fn depth(&self) -> f64 {
        self.max_y - self.min_y
    }

    /// The larger of the two extents ("how many cm across"), m.
    pub fn size(&self) -> f64 {
        self.width().max(self.depth())
    }

    /// The box's centre (x, y).
    pub fn center(&self) -> (f64, f64) {
        (0.5 * (self.min_x + self.max_x), 0.5 * (self.min_y + self.max_y))
    }

    /// Whether (x, y) lies inside the box (edges included).
    pub fn contains(&self, x: f64, y: f64) -> bool {
        x >= self.min_x && x <= self.max_x && y >= self.min_y && y <= self.max_y
    }

    /// The radius of the smallest circle about the object frame's origin that holds the box at
    /// any yaw (a placement margin for the task space).
    pub fn radius(&self) -> f64 {
        let rx = self.min_x.abs().max(self.max_x.abs());
        let ry = self.min_y.abs().max(self.max_y.abs());
        rx.hypot(ry)
    }
}

/// The object's extent in its own frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Extent {
    /// What it covers on the table.
    pub footprint: Footprint,
    /// Height of its highest point above the object frame's origin (the table), m.
    pub top: f64,
    /// Height of its lowest point, m (0 for an object standing on the table).
    pub bottom: f64,
}

/// Body and mocap indices of the object in one model.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ObjectHandle {
    /// Body id of [`OBJECT_BODY`].
    pub body: usize,
    /// Its index into `mocap_pos` / `mocap_quat`.
    pub mocap: usize,
}

impl ObjectHandle {
    /// Looks up the object body: it must exist, be a mocap body and hold at least one geom.
    pub fn new(model: &MjModel) -> Result<ObjectHandle> {
        let body = model.name_to_id(MjtObjBase::mjOBJ_BODY, OBJECT_BODY).ok_or_else(|| Error::MissingName {
            model: "scene".into(),
            kind: "body",
            name: OBJECT_BODY.into(),
        })?;
        let mocap = model.body_mocapid()[body];
        if mocap < 0 {
            return Err(Error::Invalid(format!(
                "body '{OBJECT_BODY}' must be a mocap body (mocap=\"true\", a direct child of <worldbody>) so its \
                 pose can be set at run time"
            )));
        }
        let h = ObjectHandle { body, mocap: mocap as usize };
        if !model.geom_bodyid().iter().any(|&b| h.holds(model, b as usize)) {
            return Err(Error::Invalid(format!("body '{OBJECT_BODY}' has no geoms")));
        }
        Ok(h)
    }

    fn holds(&self, model: &MjModel, b: usize) -> bool {
        outline::body_in(model, self.body, b).is_some()
    }

    /// The object's extent in its own frame: mesh geoms by their vertices, other geoms by their
    /// bounding boxes (exact for boxes, tight for spheres, capsules and cylinders).
    pub fn extent(&self, model: &MjModel) -> Extent {
        let mut lo = Vector3::repeat(f64::INFINITY);
        let mut hi = Vector3::repeat(f64::NEG_INFINITY);
        for p in outline::subtree_points(model, self.body) {
            lo = lo.inf(&p.coords);
            hi = hi.sup(&p.coords);
        }
        Extent { footprint: Footprint { min_x: lo.x, min_y: lo.y, max_x: hi.x, max_y: hi.y }, top: hi.z, bottom: lo.z }
    }

    /// The object's outline on the table, in its own frame.
    pub fn outline(&self, model: &MjModel) -> Outline {
        Outline::of_body(model, self.body)
    }
}

/// One reaching object: a name and the scene file that holds it.
#[derive(Debug, Clone, PartialEq)]
pub struct ReachObject {
    name: String,
    scene: PathBuf,
    source: Option<PathBuf>,
}

impl ReachObject {
    /// A registered object ([`OBJECTS`]); an unknown name is an error listing them.
    pub fn named(name: &str) -> Result<ReachObject> {
        if !OBJECTS.contains(&name) {
            return Err(Error::UnknownScene {
                name: name.to_string(),
                available: OBJECTS.iter().map(|s| s.to_string()).collect(),
            });
        }
        Ok(ReachObject { name: name.to_string(), scene: scene::path(name)?, source: None })
    }

    /// Every registered object, in [`OBJECTS`] order.
    pub fn all() -> Result<Vec<ReachObject>> {
        OBJECTS.iter().map(|n| Self::named(n)).collect()
    }

    /// A user's own object from an MJCF file, wrapped into a reaching scene.
    ///
    /// The file is a complete MJCF document whose `<mujoco>` root holds, besides optional
    /// `<asset>` (and `<default>`) sections, a `<worldbody>` with exactly the object: one body
    /// named `object` with `mocap="true"`, placed at the training pose (normally
    /// `pos="0.6 0 0"`), its frame at the centre of the object's base on the table (z = 0), e.g.
    ///
    /// ```xml
    /// <mujoco model="block">
    ///   <asset>
    ///     <texture name="block" type="2d" file="block.png"/>
    ///     <material name="block" texture="block"/>
    ///   </asset>
    ///   <worldbody>
    ///     <body name="object" mocap="true" pos="0.6 0 0">
    ///       <geom type="box" size="0.08 0.04 0.03" pos="0 0 0.03" material="block"
    ///             contype="2" conaffinity="3"/>
    ///     </body>
    ///   </worldbody>
    /// </mujoco>
    /// ```
    ///
    /// The generated scene includes `common/arena.xml` and `common/robot.xml` of the scene
    /// directory and then the user's file, all by absolute path, so the arena's compiler
    /// settings apply (angles in radians, `eulerseq="XYZ"`). Texture and mesh `file`s are
    /// resolved relative to the user file's directory (the wrapper sets `texturedir` and
    /// `meshdir` there), so the file must not have its own `<compiler>`; an `<include>` inside
    /// it is resolved relative to the file itself (MuJoCo 3.17). Names must not clash
    /// with the arena's or the arm's (`table`, `floor`, `sky`, `arm`, `finger`, ...). Use
    /// `contype="2" conaffinity="3"` for the geoms to collide with the arm like the built-in
    /// objects. Geom groups 0–2 are seen by the wrist camera.
    ///
    /// The wrapper is written to `wrappers/NAME-HASH.xml` (NAME = the file's stem, HASH from its
    /// absolute path; the benches use `<cache>/objects/`) and loaded once here, so a bad file
    /// fails now: with MuJoCo's message and line number in the user's file (the file is loaded on
    /// its own to find it), a `<compiler>` element named by its line, and a name that clashes
    /// with the arena or the arm said to be one.
    pub fn from_object_file(path: &Path, wrappers: &Path) -> Result<ReachObject> {
        let abs = std::fs::canonicalize(path).map_err(|e| Error::ModelLoad {
            path: path.to_path_buf(),
            message: format!("cannot open the object file: {e}"),
        })?;
        if !abs.is_file() {
            return Err(Error::ModelLoad { path: abs, message: "not a file".into() });
        }
        let text = std::fs::read_to_string(&abs).map_err(Error::io("reading the object file", &abs))?;
        if let Some(line) = text.lines().position(|l| l.contains("<compiler")) {
            return Err(Error::ModelLoad {
                path: abs,
                message: format!(
                    "line {}: a <compiler> element; remove it: the harness sets the compiler (angles in radians, \
                     eulerseq XYZ, textures and meshes found next to your file), and yours would change the arm too",
                    line + 1
                ),
            });
        }
        let common = std::fs::canonicalize(scene::scenes_dir().join("common"))
            .map_err(Error::io("finding the scene directory's common/ in", scene::scenes_dir()))?;
        let dir = abs.parent().unwrap_or(Path::new("/"));
        let stem = abs.file_stem().and_then(|s| s.to_str()).unwrap_or("object").to_string();
        let xml = format!(
            "<!-- Generated by c2f (tasks::reach) from {note}: the arena, the arm and the user's object. -->\n\
             <mujoco model=\"{stem}\">\n  <include file=\"{arena}\"/>\n  <include file=\"{robot}\"/>\n  \
             <compiler texturedir=\"{dir}\" meshdir=\"{dir}\"/>\n  <include file=\"{src}\"/>\n</mujoco>\n",
            src = xml_attr(&abs),
            note = xml_attr(&abs).replace("--", "- -"),
            stem = xml_escape(&stem),
            arena = xml_attr(&common.join("arena.xml")),
            robot = xml_attr(&common.join("robot.xml")),
            dir = xml_attr(dir),
        );
        let hash = Sha256::digest(abs.to_string_lossy().as_bytes());
        let tag: String = hash.iter().take(8).map(|b| format!("{b:02x}")).collect();
        let wrapper = wrappers.join(format!("{}-{tag}.xml", sanitize(&stem)));
        crate::files::write_atomic(&wrapper, xml.as_bytes())?;
        let model = scene::load_file(&wrapper).map_err(|e| match e {
            Error::ModelLoad { message, .. } => Self::explain(&abs, &wrapper, message),
            other => other,
        })?;
        ObjectHandle::new(&model).map_err(|e| Error::Invalid(format!("object file {}: {e}", abs.display())))?;
        Ok(ReachObject { name: stem, scene: wrapper, source: Some(abs) })
    }

    /// Turns MuJoCo's message about the wrapper into one about the user's file: its elements are
    /// reported at "line 0" through the include, so the file is loaded on its own for the line;
    /// if it loads alone, a repeated name clashes with the arena or the arm.
    fn explain(abs: &Path, wrapper: &Path, message: String) -> Error {
        match scene::load_file(abs) {
            Err(Error::ModelLoad { message: alone, .. }) if !alone.contains("repeated name") => {
                Error::ModelLoad { path: abs.to_path_buf(), message: alone }
            }
            _ if message.contains("repeated name") => Error::ModelLoad {
                path: abs.to_path_buf(),
                message: format!(
                    "{}: the name is already used by the arena or the arm (scenes/common/arena.xml, robot.xml); \
                     rename it in your file",
                    message.lines().next().unwrap_or(&message).trim()
                ),
            },
            _ => Error::ModelLoad {
                path: abs.to_path_buf(),
                message: format!("{message} (loaded through the generated scene {})", wrapper.display()),
            },
        }
    }

    /// The object's name (a registered name, or the user file's stem).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The scene file that holds it (for a user's object: the generated wrapper).
    pub fn scene(&self) -> &Path {
        &self.scene
    }

    /// The user's object file, if this object came from one.
    pub fn source(&self) -> Option<&Path> {
        self.source.as_deref()
    }

    /// Loads a world over the object's scene; checks that the object body is usable.
    pub fn load(&self, cfg: &WorldSettings) -> Result<World> {
        let world = World::from_file(&self.scene, cfg)?;
        ObjectHandle::new(world.model())?;
        Ok(world)
    }
}

/// Loads a registered reaching object's world: `ReachObject::named(name)?.load(cfg)`.
pub fn load(name: &str, cfg: &WorldSettings) -> Result<World> {
    ReachObject::named(name)?.load(cfg)
}

/// Moves the object to (x, y) on the table with yaw `yaw` (rad) about the vertical, and
/// recomputes the kinematics. The height stays the scene's (0 for the built-in objects).
pub fn set_object_pose(world: &mut World, x: f64, y: f64, yaw: f64) -> Result<()> {
    let h = ObjectHandle::new(world.model())?;
    let z = world.model().body_pos()[h.body][2];
    let q = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw);
    world.data.mocap_pos_mut()[h.mocap] = [x, y, z];
    world.data.mocap_quat_mut()[h.mocap] = [q.w, q.i, q.j, q.k];
    world.data.forward();
    Ok(())
}

/// The object's pose T_RO in the robot base frame (its mocap pose).
pub fn object_pose(world: &World) -> Result<Pose> {
    let h = ObjectHandle::new(world.model())?;
    Ok(local_pose(&world.data.mocap_pos()[h.mocap], &world.data.mocap_quat()[h.mocap]))
}

/// The object's footprint and top height, in the object frame (see the module docs).
pub fn extent(world: &World) -> Result<Extent> {
    Ok(ObjectHandle::new(world.model())?.extent(world.model()))
}

/// The object's outline on the table, in the object frame (the test poses' "inside" reading).
pub fn outline(world: &World) -> Result<Outline> {
    Ok(ObjectHandle::new(world.model())?.outline(world.model()))
}

/// The object's footprint in the object frame.
pub fn footprint(world: &World) -> Result<Footprint> {
    Ok(extent(world)?.footprint)
}

/// The height of the object's highest point above the table, m.
pub fn top_height(world: &World) -> Result<f64> {
    Ok(extent(world)?.top)
}

/// The artificial bottleneck T_OB for `seed`, in the object frame: x, y uniform over the
/// footprint, z = top + 2 cm + uniform(0, 3 cm), vertical, yaw uniform in ±45°. The same seed
/// gives the same pose (ChaCha8, draws in the order x, y, z, yaw).
pub fn artificial_bottleneck(world: &World, seed: u64) -> Result<Pose> {
    Ok(bottleneck_for(&extent(world)?, seed))
}

/// [`artificial_bottleneck`] for a known extent.
pub fn bottleneck_for(ext: &Extent, seed: u64) -> Pose {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let f = &ext.footprint;
    let x = rng.gen_range(f.min_x..=f.max_x);
    let y = rng.gen_range(f.min_y..=f.max_y);
    let z = ext.top + CLEARANCE + rng.gen_range(0.0..=HEIGHT_SPREAD);
    let yaw = rng.gen_range(-YAW_RANGE..=YAW_RANGE);
    vertical(x, y, z, yaw)
}

/// The artificial bottleneck in the robot base frame at the object's current pose:
/// T_RB = T_RO · T_OB.
pub fn bottleneck_in_world(world: &World, seed: u64) -> Result<Pose> {
    Ok(object_pose(world)? * artificial_bottleneck(world, seed)?)
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('"', "&quot;").replace('<', "&lt;").replace('>', "&gt;")
}

fn xml_attr(p: &Path) -> String {
    xml_escape(&p.to_string_lossy())
}

fn sanitize(s: &str) -> String {
    s.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' { c } else { '_' }).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn footprint_geometry() {
        let f = Footprint { min_x: -0.1, min_y: -0.02, max_x: 0.05, max_y: 0.03 };
        assert!((f.width() - 0.15).abs() < 1e-12 && (f.depth() - 0.05).abs() < 1e-12);
        assert!((f.size() - 0.15).abs() < 1e-12);
        assert!(f.contains(0.0, 0.0) && !f.contains(0.06, 0.0));
        assert!((f.radius() - 0.1f64.hypot(0.03)).abs() < 1e-12);
    }

    #[test]
    fn bottleneck_draws_are_in_range_and_seeded() {
        let ext = Extent {
            footprint: Footprint { min_x: -0.1, min_y: -0.05, max_x: 0.1, max_y: 0.05 },
            top: 0.08,
            bottom: 0.0,
        };
        for seed in 0..200 {
            let b = bottleneck_for(&ext, seed);
            let t = b.translation.vector;
            assert!(ext.footprint.contains(t.x, t.y));
            assert!(t.z >= 0.10 - 1e-12 && t.z <= 0.13 + 1e-12);
            let yaw = crate::sim::pose::yaw_of(&b.rotation);
            assert!(yaw.abs() <= YAW_RANGE + 1e-9);
            assert_eq!(b, bottleneck_for(&ext, seed));
        }
        assert_ne!(bottleneck_for(&ext, 1), bottleneck_for(&ext, 2));
    }
}
