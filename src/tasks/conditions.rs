//! Reusable success predicates, judged from the final state (RLBench's `conditions.py` habit):
//! a site inside a box-shaped region site, a joint past a value, a site above a height, contact
//! between two bodies, and their conjunction. Names are resolved once (through [`Names`]) when a
//! task builds its [`Condition`]; evaluating one only reads the state.
//!
//! Every verdict carries the measured numbers and, on failure, a reason a person can act on
//! ("plug pins inserted ≥ 10 mm: pin_l_tip 3.0 mm above the region").

use mujoco_rs::prelude::*;
use mujoco_rs::wrappers::mj_model::traits::ModelType;
use nalgebra::{Matrix3, Vector3};

use crate::error::{Error, Result};

/// Name → id lookups against one model, with typed errors naming what is missing.
pub struct Names<'a> {
    model: &'a MjModel,
    scene: String,
}

impl<'a> Names<'a> {
    /// Lookups in `model`; `scene` names it in errors.
    pub fn new(model: &'a MjModel, scene: &str) -> Self {
        Names { model, scene: scene.to_string() }
    }

    /// The model.
    pub fn model(&self) -> &MjModel {
        self.model
    }

    fn id(&self, kind: MjtObjBase, kind_name: &'static str, name: &str) -> Result<usize> {
        self.model.name_to_id(kind, name).ok_or_else(|| Error::MissingName {
            model: self.scene.clone(),
            kind: kind_name,
            name: name.to_string(),
        })
    }

    /// A site id.
    pub fn site(&self, name: &str) -> Result<usize> {
        self.id(MjtObjBase::mjOBJ_SITE, "site", name)
    }

    /// A body id.
    pub fn body(&self, name: &str) -> Result<usize> {
        self.id(MjtObjBase::mjOBJ_BODY, "body", name)
    }

    /// A joint id.
    pub fn joint(&self, name: &str) -> Result<usize> {
        self.id(MjtObjBase::mjOBJ_JOINT, "joint", name)
    }

    /// An equality constraint id.
    pub fn equality(&self, name: &str) -> Result<usize> {
        self.id(MjtObjBase::mjOBJ_EQUALITY, "equality constraint", name)
    }

    /// A box-shaped site used as a region: its id and half sizes.
    pub fn region(&self, name: &str) -> Result<(usize, [f64; 3])> {
        let id = self.site(name)?;
        if self.model.site_type()[id] != MjtGeomBase::mjGEOM_BOX {
            return Err(Error::Invalid(format!("scene {}: region site '{name}' must be type=\"box\"", self.scene)));
        }
        Ok((id, self.model.site_size()[id]))
    }

    /// The qpos address of a one-dof (hinge or slide) joint.
    pub fn scalar_joint(&self, name: &str) -> Result<usize> {
        let j = self.joint(name)?;
        let t = self.model.jnt_type()[j];
        if t != MjtJoint::mjJNT_HINGE && t != MjtJoint::mjJNT_SLIDE {
            return Err(Error::Invalid(format!("scene {}: joint '{name}' must be a hinge or slide", self.scene)));
        }
        Ok(self.model.jnt_qposadr()[j] as usize)
    }
}

/// The judgement of a condition on one state.
#[derive(Debug, Clone, PartialEq)]
pub struct Verdict {
    /// The condition holds.
    pub ok: bool,
    /// Why not (None when it holds).
    pub reason: Option<String>,
    /// Measured values, named with their unit ("screw_angle_deg", ...).
    pub metrics: Vec<(String, f64)>,
}

/// Units a joint condition reports in.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Unit {
    /// Hinge: radians in the state, degrees in reports.
    Degrees,
    /// Slide: metres in the state, millimetres in reports.
    Millimetres,
}

impl Unit {
    fn scale(self) -> f64 {
        match self {
            Unit::Degrees => 180.0 / std::f64::consts::PI,
            Unit::Millimetres => 1e3,
        }
    }
    fn suffix(self) -> &'static str {
        match self {
            Unit::Degrees => "°",
            Unit::Millimetres => " mm",
        }
    }
    fn key(self) -> &'static str {
        match self {
            Unit::Degrees => "deg",
            Unit::Millimetres => "mm",
        }
    }
}

/// A success predicate over the state, names already resolved.
#[derive(Debug, Clone)]
pub enum Condition {
    /// The origin of `site` lies inside the box site `region` (its frame and half sizes).
    SiteInRegion {
        /// What it means, for reasons ("cap seated on the neck").
        label: String,
        /// Site id and name.
        site: (usize, String),
        /// Region site id, name and half sizes (m).
        region: (usize, String, [f64; 3]),
    },
    /// `sign · (qpos − reference) ≥ threshold` for a hinge or slide joint.
    JointPast {
        /// What it means ("screw turned").
        label: String,
        /// Metric key ("screw_angle").
        key: String,
        /// qpos address.
        qpos: usize,
        /// Reference value (qpos units).
        reference: f64,
        /// +1 or −1: which direction counts.
        sign: f64,
        /// Threshold in qpos units (rad or m).
        threshold: f64,
        /// How to report it.
        unit: Unit,
    },
    /// The origin of `site` is at least `height` above the table (world z).
    SiteAbove {
        /// What it means ("bag lifted").
        label: String,
        /// Metric key.
        key: String,
        /// Site id.
        site: usize,
        /// Height, m.
        height: f64,
    },
    /// Some geom of body `a` touches (distance ≤ `margin`) some geom of body `b`.
    Contact {
        /// What it means ("bag resting on the scoop").
        label: String,
        /// Body ids.
        a: usize,
        /// Body ids.
        b: usize,
        /// Largest gap still counted as touching, m.
        margin: f64,
    },
    /// Every condition holds.
    All(Vec<Condition>),
}

impl Condition {
    /// `site` inside `region`.
    pub fn site_in_region(names: &Names, label: &str, site: &str, region: &str) -> Result<Condition> {
        let (rid, half) = names.region(region)?;
        Ok(Condition::SiteInRegion {
            label: label.into(),
            site: (names.site(site)?, site.into()),
            region: (rid, region.into(), half),
        })
    }

    /// Joint `joint` moved at least `threshold` (rad or m) in direction `sign` from its
    /// reference position in the model (qpos0).
    pub fn joint_past(
        names: &Names,
        label: &str,
        joint: &str,
        sign: f64,
        threshold: f64,
        unit: Unit,
    ) -> Result<Condition> {
        let qpos = names.scalar_joint(joint)?;
        Ok(Condition::JointPast {
            label: label.into(),
            key: joint.into(),
            qpos,
            reference: names.model().qpos0()[qpos],
            sign: sign.signum(),
            threshold,
            unit,
        })
    }

    /// `site` at least `height` above the table.
    pub fn site_above(names: &Names, label: &str, site: &str, height: f64) -> Result<Condition> {
        Ok(Condition::SiteAbove { label: label.into(), key: format!("{site}_height"), site: names.site(site)?, height })
    }

    /// Bodies `a` and `b` in contact (gap ≤ 1 mm).
    pub fn contact(names: &Names, label: &str, a: &str, b: &str) -> Result<Condition> {
        Ok(Condition::Contact { label: label.into(), a: names.body(a)?, b: names.body(b)?, margin: 1e-3 })
    }

    /// Judges the condition on `data` (positions must be current: after a step or `forward`).
    pub fn judge<M: ModelType>(&self, model: &MjModel, data: &MjData<M>) -> Verdict {
        match self {
            Condition::SiteInRegion { label, site, region } => {
                let p = Vector3::from(data.site_xpos()[site.0]);
                let c = Vector3::from(data.site_xpos()[region.0]);
                let m = data.site_xmat()[region.0];
                let r = Matrix3::new(m[0], m[1], m[2], m[3], m[4], m[5], m[6], m[7], m[8]);
                let local = r.transpose() * (p - c);
                let half = region.2;
                let mut worst = (0.0, 0usize);
                for i in 0..3 {
                    let excess = local[i].abs() - half[i];
                    if excess > worst.0 {
                        worst = (excess, i);
                    }
                }
                let metrics = vec![(format!("{}_outside_mm", site.1), worst.0 * 1e3)];
                if worst.0 <= 0.0 {
                    return Verdict { ok: true, reason: None, metrics };
                }
                let i = worst.1;
                let dir = match (i, local[i] > 0.0) {
                    (2, true) => "above",
                    (2, false) => "below",
                    (0, true) => "beyond +x of",
                    (0, false) => "beyond −x of",
                    (_, true) => "beyond +y of",
                    (_, false) => "beyond −y of",
                };
                Verdict {
                    ok: false,
                    reason: Some(format!(
                        "{label}: {} is {:.1} mm {dir} the region {}",
                        site.1,
                        worst.0 * 1e3,
                        region.1
                    )),
                    metrics,
                }
            }
            Condition::JointPast { label, key, qpos, reference, sign, threshold, unit } => {
                let v = sign * (data.qpos()[*qpos] - reference);
                let s = unit.scale();
                let metrics = vec![(format!("{key}_{}", unit.key()), v * s)];
                if v >= *threshold {
                    Verdict { ok: true, reason: None, metrics }
                } else {
                    Verdict {
                        ok: false,
                        reason: Some(format!(
                            "{label}: {:.1}{u} < {:.1}{u} ({:.1}{u} short)",
                            v * s,
                            threshold * s,
                            (threshold - v) * s,
                            u = unit.suffix()
                        )),
                        metrics,
                    }
                }
            }
            Condition::SiteAbove { label, key, site, height } => {
                let z = data.site_xpos()[*site][2];
                let metrics = vec![(format!("{key}_mm"), z * 1e3)];
                if z >= *height {
                    Verdict { ok: true, reason: None, metrics }
                } else {
                    Verdict {
                        ok: false,
                        reason: Some(format!("{label}: {:.1} mm high, needs ≥ {:.1} mm", z * 1e3, height * 1e3)),
                        metrics,
                    }
                }
            }
            Condition::Contact { label, a, b, margin } => {
                let n = data.ncon() as usize;
                let gb = model.geom_bodyid();
                let touching = data.contact().iter().take(n).any(|c| {
                    let (b1, b2) = (gb[c.geom[0] as usize] as usize, gb[c.geom[1] as usize] as usize);
                    ((b1 == *a && b2 == *b) || (b1 == *b && b2 == *a)) && c.dist <= *margin
                });
                let metrics = vec![(format!("{}_contact", label.replace(' ', "_")), touching as u8 as f64)];
                if touching {
                    Verdict { ok: true, reason: None, metrics }
                } else {
                    Verdict { ok: false, reason: Some(format!("{label}: no contact")), metrics }
                }
            }
            Condition::All(list) => {
                let mut ok = true;
                let mut reasons = Vec::new();
                let mut metrics = Vec::new();
                for c in list {
                    let v = c.judge(model, data);
                    ok &= v.ok;
                    reasons.extend(v.reason);
                    metrics.extend(v.metrics);
                }
                Verdict { ok, reason: if reasons.is_empty() { None } else { Some(reasons.join("; ")) }, metrics }
            }
        }
    }
}
