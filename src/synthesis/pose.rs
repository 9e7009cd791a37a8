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

    /// `alpha` of `self` and `1 - alpha` of `other`, each joint turned the shorter way.
    pub fn blend(&self, other: &Pose, alpha: f64) -> Pose {
        self.blend_continuing(other, alpha, &mut None)
    }

    /// [`Pose::blend`] over a run of frames: each joint turns from `self` to `other` the
    /// same way round on every frame. Slerp takes the shorter way, and where two poses hold
    /// a joint about half a turn apart the shorter way flips sides as they move — the blended
    /// limb then swings through the other side in one frame (a pop at the elbow or wrist
    /// mid-blend). So the turn `d = self⁻¹·other` keeps the sign nearest to its value on the
    /// frame before (`turns`, `None` on a blend's first frame: the shorter way), and the
    /// blend is `self · d^(1−alpha)`, by angle up to a whole turn.
    pub fn blend_continuing(
        &self,
        other: &Pose,
        alpha: f64,
        turns: &mut Option<Vec<DQuat>>,
    ) -> Pose {
        let w = 1.0 - alpha;
        let last = turns.take();
        let mut now = Vec::with_capacity(self.rotations.len());
        let rotations = self
            .rotations
            .iter()
            .zip(&other.rotations)
            .enumerate()
            .map(|(j, (a, b))| {
                let mut d = (a.inverse() * *b).normalize();
                let flip = match last.as_ref().and_then(|l| l.get(j)) {
                    Some(p) => d.dot(*p) < 0.0,
                    None => d.w < 0.0,
                };
                if flip {
                    d = -d;
                }
                now.push(d);
                let (axis, angle) = d.to_axis_angle();
                if angle.abs() < 1e-12 || !axis.is_finite() {
                    return *a;
                }
                (*a * DQuat::from_axis_angle(axis, angle * w)).normalize()
            })
            .collect();
        *turns = Some(now);
        Pose {
            translations: self
                .translations
                .iter()
                .zip(&other.translations)
                .map(|(a, b)| a.lerp(*b, w))
                .collect(),
            rotations,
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

#[cfg(test)]
mod tests {
    use super::*;

    /// One joint: `a` still, `b` turning about Z from 160° to 200° over the frames, so
    /// the two are half a turn apart midway and the shorter way round flips sides.
    fn frames() -> Vec<(Pose, Pose)> {
        (0..=40)
            .map(|i| {
                let theta = (160.0 + i as f64).to_radians();
                let pose = |q: DQuat| Pose {
                    translations: vec![DVec3::ZERO],
                    rotations: vec![q],
                };
                (pose(DQuat::IDENTITY), pose(DQuat::from_rotation_z(theta)))
            })
            .collect()
    }

    /// Largest angle (degrees) between the blended rotation of consecutive frames.
    fn largest_step(blended: &[Pose]) -> f64 {
        blended
            .windows(2)
            .map(|w| {
                w[0].rotations[0]
                    .angle_between(w[1].rotations[0])
                    .to_degrees()
            })
            .fold(0.0, f64::max)
    }

    #[test]
    fn a_blend_keeps_turning_the_same_way_round() {
        let f = frames();
        // Half way through the blend: each frame's pose is half of the turn.
        let plain: Vec<Pose> = f.iter().map(|(a, b)| a.blend(b, 0.5)).collect();
        let mut turns = None;
        let continuing: Vec<Pose> = f
            .iter()
            .map(|(a, b)| a.blend_continuing(b, 0.5, &mut turns))
            .collect();
        // The shorter way flips to the other side where `b` passes half a turn: the limb
        // swings by most of a half turn in one frame.
        assert!(largest_step(&plain) > 150.0, "{}", largest_step(&plain));
        // Kept on one side it moves half a degree a frame, as half of `b`'s turn does.
        assert!(
            largest_step(&continuing) < 1.0,
            "{}",
            largest_step(&continuing)
        );
        // On a blend's first frame it is the shorter way, as `blend` is.
        let first = f[0].0.blend_continuing(&f[0].1, 0.5, &mut None);
        assert!(first.rotations[0].angle_between(plain[0].rotations[0]) < 1e-9);
    }
}
