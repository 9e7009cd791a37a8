//! The dance's frames as transforms: what the quaternion formats write.

use glam::{DQuat, DVec3};

use super::Figure;
use crate::motion::fk::FkPlan;
use crate::synthesis::Dance;

/// One frame of the dance, every vector in metres.
#[derive(Debug, Clone, Default)]
pub struct FramePose {
    /// Each joint's translation from its parent (its offset, or its position channels).
    pub local_translations: Vec<DVec3>,
    /// Each joint's rotation relative to its parent, unit length, `w ≥ 0` not guaranteed.
    pub local_rotations: Vec<DQuat>,
    pub world_positions: Vec<DVec3>,
    pub world_rotations: Vec<DQuat>,
}

/// Walks the dance frame by frame, reusing one [`FramePose`].
pub struct Poses<'a> {
    plan: FkPlan,
    parents: Vec<Option<usize>>,
    unit_m: f64,
    frames: std::slice::ChunksExact<'a, f64>,
    pose: FramePose,
}

impl<'a> Poses<'a> {
    pub fn new(figure: &Figure, dance: &'a Dance) -> Poses<'a> {
        Poses::over(figure, dance, 0..dance.frame_count())
    }

    /// The frames `range` of the dance only (clamped to its length).
    pub fn over(figure: &Figure, dance: &'a Dance, range: std::ops::Range<usize>) -> Poses<'a> {
        let plan = FkPlan::new(&figure.skeleton);
        let n = plan.joint_count();
        let width = plan.channel_count().max(1);
        let total = dance.values.len() / width;
        let (start, end) = (range.start.min(total), range.end.min(total));
        Poses {
            plan,
            parents: figure.skeleton.joints.iter().map(|j| j.parent).collect(),
            unit_m: figure.unit_m,
            frames: dance.values[start * width..end * width].chunks_exact(width),
            pose: FramePose {
                local_translations: Vec::with_capacity(n),
                local_rotations: Vec::with_capacity(n),
                world_positions: Vec::with_capacity(n),
                world_rotations: Vec::with_capacity(n),
            },
        }
    }

    /// The next frame's pose, or `None` after the last.
    pub fn next_pose(&mut self) -> Option<&FramePose> {
        let frame = self.frames.next()?;
        let p = &mut self.pose;
        p.local_translations.clear();
        p.local_rotations.clear();
        p.world_positions.clear();
        p.world_rotations.clear();
        for (j, parent) in self.parents.iter().enumerate() {
            let (t, q) = self.plan.local(frame, j);
            let t = t * self.unit_m;
            let q = q.normalize();
            let (wp, wq) = match parent {
                None => (t, q),
                Some(pi) => {
                    let (pp, pq) = (p.world_positions[*pi], p.world_rotations[*pi]);
                    (pp + pq * t, pq * q)
                }
            };
            p.local_translations.push(t);
            p.local_rotations.push(q);
            p.world_positions.push(wp);
            p.world_rotations.push(wq);
        }
        Some(&self.pose)
    }
}
