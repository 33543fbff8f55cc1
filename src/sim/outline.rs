//! What an object covers: the points of a body's subtree (mesh vertices, other geoms' bounding-box
//! corners) in that body's frame, and its outline on the table (their convex hull in x, y), which
//! decides whether the object lies wholly inside the task space at a given pose.

use mujoco_rs::prelude::*;
use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion, Vector3};

use crate::sim::settings::TaskSpace;

/// The pose of body `b`'s frame in body `root`'s frame, if `b` is `root` or below it.
pub fn body_in(model: &MjModel, root: usize, b: usize) -> Option<Isometry3<f64>> {
    let parents = model.body_parentid();
    let mut t = Isometry3::identity();
    let mut b = b;
    loop {
        if b == root {
            return Some(t);
        }
        if b == 0 {
            return None;
        }
        t = local_pose(&model.body_pos()[b], &model.body_quat()[b]) * t;
        b = parents[b] as usize;
    }
}

/// A pose from MuJoCo's position and (w, x, y, z) quaternion.
pub fn local_pose(p: &[f64; 3], q: &[f64; 4]) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(p[0], p[1], p[2]),
        UnitQuaternion::from_quaternion(Quaternion::new(q[0], q[1], q[2], q[3])),
    )
}

/// Every point that bounds the geoms of `root` and the bodies below it, in `root`'s frame: a mesh
/// geom's own vertices, any other geom's bounding-box corners (exact for boxes, tight for
/// spheres, capsules and cylinders). Geoms of every group count: a fixture is what it is, drawn
/// or not.
pub fn subtree_points(model: &MjModel, root: usize) -> Vec<Point3<f64>> {
    let mut out = Vec::new();
    let (aabb, pos, quat) = (model.geom_aabb(), model.geom_pos(), model.geom_quat());
    let (types, dataid) = (model.geom_type(), model.geom_dataid());
    let (vadr, vnum, verts) = (model.mesh_vertadr(), model.mesh_vertnum(), model.mesh_vert());
    for (g, &b) in model.geom_bodyid().iter().enumerate() {
        let Some(tb) = body_in(model, root, b as usize) else { continue };
        let t = tb * local_pose(&pos[g], &quat[g]);
        if types[g] == MjtGeomBase::mjGEOM_MESH && dataid[g] >= 0 {
            let m = dataid[g] as usize;
            let (a, n) = (vadr[m] as usize, vnum[m] as usize);
            out.extend(verts[a..a + n].iter().map(|v| t * Point3::new(v[0] as f64, v[1] as f64, v[2] as f64)));
            continue;
        }
        let c = Vector3::new(aabb[g][0], aabb[g][1], aabb[g][2]);
        let h = Vector3::new(aabb[g][3], aabb[g][4], aabb[g][5]);
        for k in 0..8 {
            let s = Vector3::new(sign(k & 1), sign(k & 2), sign(k & 4));
            out.push(t * Point3::from(c + h.component_mul(&s)));
        }
    }
    out
}

fn sign(bit: usize) -> f64 {
    if bit != 0 {
        1.0
    } else {
        -1.0
    }
}

/// An object's outline on the table: the convex hull of its points' (x, y) in its own frame,
/// counter-clockwise. A convex polygon lies inside a square exactly when its corners do.
#[derive(Debug, Clone, PartialEq)]
pub struct Outline {
    /// Hull corners (x, y), m, in the object frame.
    pub corners: Vec<[f64; 2]>,
}

impl Outline {
    /// The outline of `points` (their x, y).
    pub fn of(points: &[Point3<f64>]) -> Outline {
        Outline { corners: hull(points.iter().map(|p| [p.x, p.y]).collect()) }
    }

    /// The outline of body `root`'s subtree ([`subtree_points`]).
    pub fn of_body(model: &MjModel, root: usize) -> Outline {
        Outline::of(&subtree_points(model, root))
    }

    /// The corners placed at (x, y) with yaw `yaw` (rad) on the table.
    pub fn placed(&self, x: f64, y: f64, yaw: f64) -> impl Iterator<Item = [f64; 2]> + '_ {
        let (s, c) = yaw.sin_cos();
        self.corners.iter().map(move |p| [x + c * p[0] - s * p[1], y + s * p[0] + c * p[1]])
    }

    /// Whether the object placed at (x, y, yaw) lies wholly inside the task space (edges
    /// included, in x and y; the height is not the task space's business).
    pub fn inside(&self, ts: &TaskSpace, x: f64, y: f64, yaw: f64) -> bool {
        let h = ts.size / 2.0 + 1e-12;
        self.placed(x, y, yaw).all(|p| (p[0] - ts.center_x).abs() <= h && (p[1] - ts.center_y).abs() <= h)
    }

    /// The largest distance of a corner from the object frame's origin, m.
    pub fn radius(&self) -> f64 {
        self.corners.iter().map(|p| p[0].hypot(p[1])).fold(0.0, f64::max)
    }
}

/// Andrew's monotone chain: the convex hull of `p`, counter-clockwise, without collinear points.
fn hull(mut p: Vec<[f64; 2]>) -> Vec<[f64; 2]> {
    p.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let cross = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]);
    let mut h: Vec<[f64; 2]> = Vec::with_capacity(2 * p.len());
    for pass in 0..2 {
        let start = h.len();
        let it: Box<dyn Iterator<Item = &[f64; 2]>> =
            if pass == 0 { Box::new(p.iter()) } else { Box::new(p.iter().rev()) };
        for &q in it {
            while h.len() >= start + 2 && cross(h[h.len() - 2], h[h.len() - 1], q) <= 0.0 {
                h.pop();
            }
            h.push(q);
        }
        h.pop();
    }
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_hull_of_a_square_and_its_inner_points_is_the_square() {
        let mut pts: Vec<Point3<f64>> =
            [[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]].iter().map(|p| Point3::new(p[0], p[1], 0.0)).collect();
        pts.extend([[0.0, 0.0], [0.5, -0.2], [1.0, 0.0]].iter().map(|p| Point3::new(p[0], p[1], 3.0)));
        let o = Outline::of(&pts);
        assert_eq!(o.corners.len(), 4, "{:?}", o.corners);
        assert!((o.radius() - 2f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn inside_follows_the_footprint_at_the_drawn_yaw() {
        // A 10 × 2 cm bar in a 40 cm task space centred at (0.6, 0).
        let ts = TaskSpace::default();
        let bar: Vec<Point3<f64>> = [[-0.05, -0.01], [0.05, -0.01], [0.05, 0.01], [-0.05, 0.01]]
            .iter()
            .map(|p| Point3::new(p[0], p[1], 0.0))
            .collect();
        let o = Outline::of(&bar);
        let (cx, cy, h) = (ts.center_x, ts.center_y, ts.size / 2.0);
        // Along x, the bar's half-length (5 cm) must fit; across, only its half-width (1 cm).
        assert!(o.inside(&ts, cx + h - 0.05, cy, 0.0));
        assert!(!o.inside(&ts, cx + h - 0.049, cy, 0.0));
        assert!(o.inside(&ts, cx, cy + h - 0.01, 0.0));
        // Turned 90°, the two swap.
        let q = std::f64::consts::FRAC_PI_2;
        assert!(!o.inside(&ts, cx, cy + h - 0.01, q));
        assert!(o.inside(&ts, cx + h - 0.01, cy, q));
        // At 45° the corner reaches (5 + 1) / √2 cm along each axis.
        let r = 0.06 / 2f64.sqrt();
        assert!(o.inside(&ts, cx + h - r, cy, q / 2.0));
        assert!(!o.inside(&ts, cx + h - r + 1e-3, cy, q / 2.0));
    }
}
