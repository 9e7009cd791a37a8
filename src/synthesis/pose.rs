//! Local poses: sampled between frames, moved on the floor, blended.

use glam::{DQuat, DVec3};

use crate::graph::FloorAlignment;
use crate::motion::fk::FkPlan;
use crate::motion::rotation::write_local;
use crate::motion::Skeleton;
use crate::store::StoredClip;

/// Every joint's local translation (offset with position channels applied) and rotation.
#[derive(Debug, Clone, PartialEq)]
pub struct Pose {
    pub translations: Vec<DVec3>,
    pub rotations: Vec<DQuat>,
}

impl Pose {
    /// The clip's pose at a fractional frame: translations linearly, rotations by slerp.
    pub fn sample(plan: &FkPlan, clip: &StoredClip, frame: f64) -> Pose {
        let last = clip.frame_count.saturating_sub(1);
        let f = frame.clamp(0.0, last as f64);
        let i0 = f.floor() as usize;
        let i1 = (i0 + 1).min(last);
        let w = f - i0 as f64;
        let (a, b) = (clip.frame(i0), clip.frame(i1));
        let n = plan.joint_count();
        let mut pose = Pose {
            translations: Vec::with_capacity(n),
            rotations: Vec::with_capacity(n),
        };
        for j in 0..n {
            let (ta, qa) = plan.local(a, j);
            if w == 0.0 {
                pose.translations.push(ta);
                pose.rotations.push(qa);
            } else {
                let (tb, qb) = plan.local(b, j);
                pose.translations.push(ta.lerp(tb, w));
                pose.rotations.push(qa.slerp(qb, w));
            }
        }
        pose
    }

    /// Move the root on the floor: `t` in metres, the pose in file units of `unit_m` metres.
    pub fn place(&mut self, t: &FloorAlignment, unit_m: f64) {
        let units = FloorAlignment {
            theta: t.theta,
            dx: t.dx / unit_m,
            dz: t.dz / unit_m,
        };
        let r = self.translations[0];
        let moved = units.apply([r.x, r.y, r.z]);
        self.translations[0] = DVec3::new(moved[0], moved[1], moved[2]);
        self.rotations[0] = DQuat::from_rotation_y(t.theta) * self.rotations[0];
    }

    /// `alpha` of `self` and `1 - alpha` of `other`.
    pub fn blend(&self, other: &Pose, alpha: f64) -> Pose {
        let w = 1.0 - alpha;
        Pose {
            translations: self
                .translations
                .iter()
                .zip(&other.translations)
                .map(|(a, b)| a.lerp(*b, w))
                .collect(),
            rotations: self
                .rotations
                .iter()
                .zip(&other.rotations)
                .map(|(a, b)| a.slerp(*b, w))
                .collect(),
        }
    }

    /// Channel values in the skeleton's channel layout, appended to `out`.
    pub fn to_channels(&self, skeleton: &Skeleton, out: &mut Vec<f64>) {
        for (j, joint) in skeleton.joints.iter().enumerate() {
            let at = out.len();
            out.resize(at + joint.channels.len(), 0.0);
            write_local(
                &joint.channels,
                self.translations[j],
                self.rotations[j],
                &mut out[at..],
            );
        }
    }
}

pub use crate::motion::ease::blend_weight;
