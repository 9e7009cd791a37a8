//! Forward kinematics with per-joint data precomputed once per skeleton.
//!
//! A joint's local translation is its OFFSET, except that position channels (on any joint,
//! root or not) replace the matching offset component. World: `p_j = p_parent + R_parent·t_j`,
//! `R_j = R_parent·L_j`.

use super::rotation::{axis_rotation, position_axis, rotation_axis};
use super::{Clip, Skeleton};
use glam::{DQuat, DVec3};

/// Per-joint data for FK, built once and reused for every frame.
#[derive(Debug, Clone)]
pub struct FkPlan {
    parents: Vec<Option<usize>>,
    offsets: Vec<DVec3>,
    /// Per joint: `(axis, index into the frame)` of each position channel.
    positions: Vec<Vec<(usize, usize)>>,
    /// Per joint: `(axis, index into the frame)` of each rotation channel, in listed order.
    rotations: Vec<Vec<(usize, usize)>>,
    /// End Sites: owning joint and offset.
    ends: Vec<(usize, DVec3)>,
    channel_count: usize,
}

impl FkPlan {
    pub fn new(skel: &Skeleton) -> Self {
        let mut next = 0;
        let mut positions = Vec::with_capacity(skel.joints.len());
        let mut rotations = Vec::with_capacity(skel.joints.len());
        for j in &skel.joints {
            let mut p = Vec::new();
            let mut r = Vec::new();
            for c in &j.channels {
                if let Some(a) = position_axis(*c) {
                    p.push((a, next));
                } else if let Some(a) = rotation_axis(*c) {
                    r.push((a, next));
                }
                next += 1;
            }
            positions.push(p);
            rotations.push(r);
        }
        FkPlan {
            parents: skel.joints.iter().map(|j| j.parent).collect(),
            offsets: skel.joints.iter().map(|j| DVec3::from(j.offset)).collect(),
            positions,
            rotations,
            ends: skel
                .joints
                .iter()
                .enumerate()
                .filter_map(|(i, j)| j.end_site.map(|e| (i, DVec3::from(e))))
                .collect(),
            channel_count: next,
        }
    }

    pub fn joint_count(&self) -> usize {
        self.parents.len()
    }

    pub fn channel_count(&self) -> usize {
        self.channel_count
    }

    /// Owning joint of each End Site, in the order [`FkPlan::pose_points`] appends them.
    pub fn end_site_owners(&self) -> Vec<usize> {
        self.ends.iter().map(|(j, _)| *j).collect()
    }

    /// Local translation and rotation of joint `j` in `frame`.
    #[inline]
    pub fn local(&self, frame: &[f64], j: usize) -> (DVec3, DQuat) {
        let mut t = self.offsets[j];
        for &(a, i) in &self.positions[j] {
            t[a] = frame[i];
        }
        let mut q = DQuat::IDENTITY;
        for &(a, i) in &self.rotations[j] {
            q *= axis_rotation(a, frame[i]);
        }
        (t, q)
    }

    /// World rotation of joint `j` in `frame`: its ancestors' local rotations and its own,
    /// root first (`R_j = R_parent·L_j`, as `pose` composes them).
    pub fn world_rotation(&self, frame: &[f64], j: usize) -> DQuat {
        let local = self.local(frame, j).1;
        match self.parents[j] {
            Some(p) => self.world_rotation(frame, p) * local,
            None => local,
        }
    }

    /// World positions and rotations of all joints; the output vectors are cleared first.
    pub fn pose(&self, frame: &[f64], pos: &mut Vec<DVec3>, rot: &mut Vec<DQuat>) {
        pos.clear();
        rot.clear();
        for j in 0..self.parents.len() {
            let (t, q) = self.local(frame, j);
            match self.parents[j] {
                None => {
                    pos.push(t);
                    rot.push(q);
                }
                Some(p) => {
                    let (pp, pr) = (pos[p], rot[p]);
                    pos.push(pp + pr * t);
                    rot.push(pr * q);
                }
            }
        }
    }

    /// Joint positions followed by End Site positions, scaled by `scale`.
    pub fn pose_points(&self, frame: &[f64], scale: f64, rot: &mut Vec<DQuat>) -> Vec<DVec3> {
        let mut pos = Vec::with_capacity(self.parents.len() + self.ends.len());
        self.pose(frame, &mut pos, rot);
        for &(j, e) in &self.ends {
            let p = pos[j] + rot[j] * e;
            pos.push(p);
        }
        for p in &mut pos {
            *p *= scale;
        }
        pos
    }
}

/// World joint positions for one frame, in file units.
pub fn world_positions(skel: &Skeleton, frame: &[f64]) -> Vec<DVec3> {
    let plan = FkPlan::new(skel);
    let (mut pos, mut rot) = (Vec::new(), Vec::new());
    plan.pose(frame, &mut pos, &mut rot);
    pos
}

/// End Site positions for one frame: `(owning joint, position)`, file units.
pub fn end_site_positions(skel: &Skeleton, frame: &[f64]) -> Vec<(usize, DVec3)> {
    let plan = FkPlan::new(skel);
    let mut rot = Vec::new();
    let pts = plan.pose_points(frame, 1.0, &mut rot);
    let n = plan.joint_count();
    plan.end_site_owners()
        .into_iter()
        .zip(pts[n..].iter().copied())
        .collect()
}

/// Root translation (root offset with its position channels applied) and every joint's local
/// rotation.
pub fn local_pose(skel: &Skeleton, frame: &[f64]) -> (DVec3, Vec<DQuat>) {
    let plan = FkPlan::new(skel);
    let mut root = DVec3::ZERO;
    let mut rots = Vec::with_capacity(plan.joint_count());
    for j in 0..plan.joint_count() {
        let (t, q) = plan.local(frame, j);
        if j == 0 {
            root = t;
        }
        rots.push(q);
    }
    (root, rots)
}

/// World joint positions of every frame, multiplied by `unit_m` (metres per file unit).
pub fn clip_positions_m(clip: &Clip, unit_m: f64) -> Vec<Vec<DVec3>> {
    let plan = FkPlan::new(&clip.skeleton);
    let mut rot = Vec::new();
    clip.frames()
        .map(|f| {
            let mut pos = Vec::with_capacity(plan.joint_count());
            plan.pose(f, &mut pos, &mut rot);
            for p in &mut pos {
                *p *= unit_m;
            }
            pos
        })
        .collect()
}

/// Joint positions followed by End Site positions for every frame, times `unit_m`.
pub fn clip_points_m(clip: &Clip, unit_m: f64) -> Vec<Vec<DVec3>> {
    let plan = FkPlan::new(&clip.skeleton);
    let mut rot = Vec::new();
    clip.frames()
        .map(|f| plan.pose_points(f, unit_m, &mut rot))
        .collect()
}

/// Joint and End Site positions of the rest pose (offsets only, no channel values).
pub fn rest_points(skel: &Skeleton) -> Vec<DVec3> {
    let mut bare = skel.clone();
    for j in &mut bare.joints {
        j.channels.clear();
    }
    let plan = FkPlan::new(&bare);
    let mut rot = Vec::new();
    plan.pose_points(&[], 1.0, &mut rot)
}
