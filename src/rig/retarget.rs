//! World-space retargeting of a dance onto another skeleton (docs/output-formats.md).
//!
//! Joints are paired by role. Each paired target joint gets, every frame, the world
//! rotation that points its bones where the source's corresponding bones point: first
//! the source joint's world rotation carried over by a constant rest-pose correction
//! (which keeps the twist), then aimed exactly at the source's bone directions. Joints
//! without a partner keep their rest rotation relative to their parent. The root moves
//! as the source's pelvis, scaled by the ratio of leg lengths, and is shifted so the
//! target's feet meet the floor where the source's do.

use glam::{DMat3, DQuat, DVec3};
use serde::Serialize;

use super::roles::{self, Preset, Role, Side};
use super::{Rig, RigError};
use crate::motion::fk::FkPlan;
use crate::motion::rotation::{euler_for_channels, position_axis, rotation_axis};
use crate::motion::Skeleton;
use crate::output::Figure;
use crate::synthesis::{two_bone_ik, Dance};

/// How the dance was put on the rig.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct RetargetReport {
    pub rig: String,
    pub preset: Option<Preset>,
    /// Joints paired with a library joint.
    pub paired_joints: usize,
    /// Target leg length over source leg length, in their units: the root's scale.
    pub root_scale: f64,
    /// Vertical shift that puts the target's feet on the source's floor, metres.
    pub floor_shift_m: f64,
}

/// A bone of a paired joint: towards the nearest paired joint below it.
#[derive(Debug, Clone, Copy)]
struct Aim {
    /// The bone in the target joint's own frame.
    local: DVec3,
    /// The source joints it corresponds to.
    from: usize,
    to: usize,
    side: Side,
}

/// Rotation taking the frame (p_l, s_l) onto (p_w, s_w): the primary directions exactly,
/// the secondary ones as near as the angle between them allows.
fn triad(p_l: DVec3, s_l: DVec3, p_w: DVec3, s_w: DVec3) -> Option<DQuat> {
    let frame = |p: DVec3, s: DVec3| {
        let e1 = p.try_normalize()?;
        let across = s - e1 * s.dot(e1);
        // Nearly parallel directions leave the frame undetermined.
        if across.length() <= 1e-6 * s.length() {
            return None;
        }
        let e2 = across.normalize();
        Some(DMat3::from_cols(e1, e2, e1.cross(e2)))
    };
    let (l, w) = (frame(p_l, s_l)?, frame(p_w, s_w)?);
    Some(DQuat::from_mat3(&(w * l.transpose())).normalize())
}

/// `candidate` turned by the shortest arc that points `local` along `world`.
fn swing(candidate: DQuat, local: DVec3, world: DVec3) -> DQuat {
    match ((candidate * local).try_normalize(), world.try_normalize()) {
        (Some(a), Some(b)) => (DQuat::from_rotation_arc(a, b) * candidate).normalize(),
        _ => candidate,
    }
}

/// The world rotation of a paired joint, given its aims' world directions `world[k]`.
/// A left/right pair of bones (hips, collars) fixes the lateral axis exactly and the
/// middle bones (spine, neck) the rest; a single bone swings the candidate; a joint
/// without bones keeps the candidate.
fn orient(candidate: DQuat, aims: &[Aim], world: &[DVec3]) -> DQuat {
    // Sums and counts per side, local and world (no allocation: this runs per joint
    // and frame).
    let mut sum = [(DVec3::ZERO, DVec3::ZERO, 0usize); 3];
    for (a, w) in aims.iter().zip(world) {
        let k = match a.side {
            Side::Left => 0,
            Side::Right => 1,
            Side::Middle => 2,
        };
        sum[k].0 += a.local;
        sum[k].1 += *w;
        sum[k].2 += 1;
    }
    let mean = |k: usize| {
        let n = sum[k].2.max(1) as f64;
        (sum[k].0 / n, sum[k].1 / n)
    };
    if sum[0].2 > 0 && sum[1].2 > 0 {
        let ((ll, lw), (rl, rw)) = (mean(0), mean(1));
        let (sec_l, sec_w) = if sum[2].2 == 0 {
            (ll + rl, lw + rw)
        } else {
            mean(2)
        };
        if let Some(q) = triad(ll - rl, sec_l, lw - rw, sec_w) {
            return q;
        }
    }
    // The two longest bones.
    let (mut first, mut second): (Option<usize>, Option<usize>) = (None, None);
    for (i, a) in aims.iter().enumerate() {
        let len = a.local.length_squared();
        if first.is_none_or(|f| len > aims[f].local.length_squared()) {
            second = first;
            first = Some(i);
        } else if second.is_none_or(|s| len > aims[s].local.length_squared()) {
            second = Some(i);
        }
    }
    match (first, second) {
        (None, _) => candidate,
        (Some(a), None) => swing(candidate, aims[a].local, world[a]),
        (Some(a), Some(b)) => triad(aims[a].local, aims[b].local, world[a], world[b])
            .unwrap_or_else(|| swing(candidate, aims[a].local, world[a])),
    }
}

/// World positions (units) and rotations of a skeleton's rest pose.
fn rest_world(skel: &Skeleton, rest: &[DQuat]) -> (Vec<DVec3>, Vec<DQuat>) {
    let mut pos: Vec<DVec3> = Vec::with_capacity(skel.joints.len());
    let mut rot: Vec<DQuat> = Vec::with_capacity(skel.joints.len());
    for (j, joint) in skel.joints.iter().enumerate() {
        let t = DVec3::from(joint.offset);
        let (p, q) = match joint.parent {
            None => (t, rest[j]),
            Some(pi) => (pos[pi] + rot[pi] * t, rot[pi] * rest[j]),
        };
        pos.push(p);
        rot.push(q.normalize());
    }
    (pos, rot)
}

fn is_below(skel: &Skeleton, above: usize, below: usize) -> bool {
    let mut at = skel.joints[below].parent;
    while let Some(p) = at {
        if p == above {
            return true;
        }
        at = skel.joints[p].parent;
    }
    false
}

/// The library skeleton's roles, by the preset its names fit.
pub fn library_roles(skel: &Skeleton) -> Result<Vec<Option<Role>>, RigError> {
    let preset = Preset::detect(skel);
    Ok(roles::assign(skel, preset, &Default::default())?)
}

/// The source joint each target joint follows: by role, then, for joints without one,
/// by identical name where the source joint lies below the partner of the target
/// joint's nearest paired ancestor (so a rig of the library's own topology pairs fully).
fn partners(
    ss: &Skeleton,
    source_roles: &[Option<Role>],
    ts: &Skeleton,
    target_roles: &[Option<Role>],
) -> Vec<Option<usize>> {
    let mut partner: Vec<Option<usize>> = target_roles
        .iter()
        .map(|r| r.and_then(|r| find(source_roles, r)))
        .collect();
    let mut taken: Vec<bool> = vec![false; ss.joints.len()];
    for s in partner.iter().flatten() {
        taken[*s] = true;
    }
    for j in 0..ts.joints.len() {
        if partner[j].is_some() {
            continue;
        }
        let Some(s) = ss.joint_index(&ts.joints[j].name).filter(|&s| !taken[s]) else {
            continue;
        };
        let mut ancestor = ts.joints[j].parent;
        while let Some(a) = ancestor {
            if partner[a].is_some() {
                break;
            }
            ancestor = ts.joints[a].parent;
        }
        let fits = match ancestor.and_then(|a| partner[a]) {
            Some(sa) => is_below(ss, sa, s),
            None => ss.joints[s].parent.is_none() == ts.joints[j].parent.is_none(),
        };
        if fits {
            partner[j] = Some(s);
            taken[s] = true;
        }
    }
    partner
}

/// Everything about the pairing that does not change from frame to frame.
struct Plan {
    /// Source joint of each target joint.
    partner: Vec<Option<usize>>,
    aims: Vec<Vec<Aim>>,
    /// `C[j]`: target world rotation = source world rotation · `C[j]`, before aiming.
    correction: Vec<DQuat>,
    rest: Vec<DQuat>,
    /// Foot points (ankles and toes) of source and target.
    source_feet: Vec<usize>,
    target_feet: Vec<usize>,
    source_pelvis: usize,
    target_pelvis: usize,
    legs: Vec<Leg>,
    scale: f64,
}

impl Plan {
    /// Midpoint of the source's hip joints.
    fn source_hips(&self, sp: &[DVec3]) -> DVec3 {
        self.legs.iter().map(|l| sp[l.source_hip]).sum::<DVec3>() / self.legs.len().max(1) as f64
    }

    /// Midpoint of the target's hip joints.
    fn target_hips(&self, at: &[DVec3]) -> DVec3 {
        self.legs.iter().map(|l| at[l.hip]).sum::<DVec3>() / self.legs.len().max(1) as f64
    }
}

/// A target leg and the source leg it follows.
struct Leg {
    hip: usize,
    knee: usize,
    ankle: usize,
    source_hip: usize,
    source_ankle: usize,
}

fn legs(source_roles: &[Option<Role>], target_roles: &[Option<Role>]) -> Vec<Leg> {
    [
        (Role::LeftHip, Role::LeftKnee, Role::LeftAnkle),
        (Role::RightHip, Role::RightKnee, Role::RightAnkle),
    ]
    .into_iter()
    .filter_map(|(h, k, a)| {
        Some(Leg {
            hip: find(target_roles, h)?,
            knee: find(target_roles, k)?,
            ankle: find(target_roles, a)?,
            source_hip: find(source_roles, h)?,
            source_ankle: find(source_roles, a)?,
        })
    })
    .collect()
}

fn find(roles: &[Option<Role>], r: Role) -> Option<usize> {
    roles.iter().position(|x| *x == Some(r))
}

fn feet(roles: &[Option<Role>]) -> Vec<usize> {
    [
        Role::LeftAnkle,
        Role::RightAnkle,
        Role::LeftFoot,
        Role::RightFoot,
    ]
    .into_iter()
    .filter_map(|r| find(roles, r))
    .collect()
}

fn no_pelvis() -> RigError {
    RigError::Invalid("a skeleton has no pelvis".into())
}

fn plan(
    source: &Figure,
    source_roles: &[Option<Role>],
    rig: &Rig,
    rest: &[DQuat],
) -> Result<Plan, RigError> {
    let (ss, ts) = (&source.skeleton, &rig.skeleton);
    let partner = partners(ss, source_roles, ts, &rig.roles);
    let (sp, sq) = rest_world(ss, &source.rest);
    let (tp, tq) = rest_world(ts, rest);
    // Aims: from each paired joint down to the nearest paired joints below it.
    let mut aims: Vec<Vec<Aim>> = vec![Vec::new(); ts.joints.len()];
    for d in 0..ts.joints.len() {
        let (Some(s_d), Some(role)) = (partner[d], rig.roles[d]) else {
            continue;
        };
        let mut at = ts.joints[d].parent;
        while let Some(j) = at {
            if let Some(s_j) = partner[j] {
                let local = tq[j].inverse() * (tp[d] - tp[j]);
                let source_bone = sp[s_d] - sp[s_j];
                if is_below(ss, s_j, s_d) && local.length() > 1e-9 && source_bone.length() > 1e-9 {
                    aims[j].push(Aim {
                        local,
                        from: s_j,
                        to: s_d,
                        side: role.side(),
                    });
                }
                break;
            }
            at = ts.joints[j].parent;
        }
    }
    // The rest pose aligned to the source's: top down, the same aiming as every frame.
    let mut aligned: Vec<DQuat> = Vec::with_capacity(ts.joints.len());
    let mut correction = vec![DQuat::IDENTITY; ts.joints.len()];
    for (j, joint) in ts.joints.iter().enumerate() {
        let candidate = match joint.parent {
            None => rest[j],
            Some(p) => aligned[p] * rest[j],
        };
        let a = match partner[j] {
            Some(s) => {
                let world: Vec<DVec3> = aims[j].iter().map(|a| sp[a.to] - sp[a.from]).collect();
                let a = orient(candidate, &aims[j], &world);
                correction[j] = (sq[s].inverse() * a).normalize();
                a
            }
            None => candidate,
        };
        aligned.push(a.normalize());
    }
    let leg_s = super::load::leg_length_units(ss, source_roles);
    let leg_t = super::load::leg_length_units(ts, &rig.roles);
    if !(leg_s > 0.0 && leg_t > 0.0) {
        return Err(RigError::Invalid("a skeleton's legs have no length".into()));
    }
    Ok(Plan {
        partner,
        aims,
        correction,
        rest: rest.to_vec(),
        source_feet: feet(source_roles),
        target_feet: feet(&rig.roles),
        source_pelvis: find(source_roles, Role::Pelvis).ok_or_else(no_pelvis)?,
        target_pelvis: find(&rig.roles, Role::Pelvis).ok_or_else(no_pelvis)?,
        legs: legs(source_roles, &rig.roles),
        scale: leg_t / leg_s,
    })
}

/// Low percentile of the per-frame lowest foot height: the floor (one glitch cannot sink it).
fn floor_height(lowest: &mut [f64]) -> f64 {
    if lowest.is_empty() {
        return 0.0;
    }
    lowest.sort_by(f64::total_cmp);
    lowest[lowest.len() / 100]
}

/// One target pose being solved: world rotations, then positions with the root at the
/// origin.
struct Solver<'a> {
    skel: &'a Skeleton,
    plan: &'a Plan,
    world_rot: Vec<DQuat>,
    at: Vec<DVec3>,
    aim_world: Vec<DVec3>,
}

impl Solver<'_> {
    /// Paired joints aimed at the source's bones, the others at rest under their parent.
    fn rotations(&mut self, sp: &[DVec3], sq: &[DQuat]) {
        for (j, joint) in self.skel.joints.iter().enumerate() {
            let parent = joint.parent.map_or(DQuat::IDENTITY, |p| self.world_rot[p]);
            self.world_rot[j] = match self.plan.partner[j] {
                Some(s) => {
                    let aims = &self.plan.aims[j];
                    self.aim_world.clear();
                    self.aim_world
                        .extend(aims.iter().map(|a| sp[a.to] - sp[a.from]));
                    orient(sq[s] * self.plan.correction[j], aims, &self.aim_world)
                }
                None => parent * self.plan.rest[j],
            };
        }
    }

    /// Unpaired joints follow their parents again (after the legs moved).
    fn refresh_unpaired(&mut self) {
        for (j, joint) in self.skel.joints.iter().enumerate() {
            if self.plan.partner[j].is_none() {
                let parent = joint.parent.map_or(DQuat::IDENTITY, |p| self.world_rot[p]);
                self.world_rot[j] = parent * self.plan.rest[j];
            }
        }
    }

    fn positions(&mut self) {
        for (j, joint) in self.skel.joints.iter().enumerate() {
            self.at[j] = match joint.parent {
                Some(p) => self.at[p] + self.world_rot[p] * DVec3::from(joint.offset),
                None => DVec3::ZERO,
            };
        }
    }

    /// Two-bone IK on each leg: the ankle goes where the source's ankle is, scaled, so
    /// proportions that differ (hip width, thigh to shin, where the pelvis joint sits)
    /// do not slide planted feet. The root is at `translation`; the foot keeps its
    /// world orientation.
    fn legs(&mut self, sp: &[DVec3], translation: DVec3) {
        let p = self.plan;
        let lateral = match (p.legs.first(), p.legs.get(1)) {
            (Some(a), Some(b)) => self.at[a.hip] - self.at[b.hip],
            _ => DVec3::X,
        };
        let mut moved = false;
        for leg in &p.legs {
            let target = sp[leg.source_ankle] * p.scale - translation;
            let (h, k, a) = (self.at[leg.hip], self.at[leg.knee], self.at[leg.ankle]);
            if let Some((dh, dk)) = two_bone_ik(h, k, a, target, lateral) {
                self.world_rot[leg.hip] = (dh * self.world_rot[leg.hip]).normalize();
                self.world_rot[leg.knee] = (dh * dk * self.world_rot[leg.knee]).normalize();
                moved = true;
            }
        }
        if moved {
            self.refresh_unpaired();
            self.positions();
        }
    }

    /// The root's translation: the source pelvis' position, scaled, plus `lift`.
    fn translation(&self, sp: &[DVec3], lift: f64) -> DVec3 {
        let p = self.plan;
        sp[p.source_pelvis] * p.scale - self.at[p.target_pelvis] + DVec3::new(0.0, lift, 0.0)
    }

    /// Channel values of the solved pose, the root at `translation`.
    fn write(&self, translation: DVec3, out: &mut Vec<f64>) {
        for (j, joint) in self.skel.joints.iter().enumerate() {
            let local = match joint.parent {
                Some(p) => (self.world_rot[p].inverse() * self.world_rot[j]).normalize(),
                None => self.world_rot[j],
            };
            let euler = euler_for_channels(local, &joint.channels);
            let mut k = 0;
            for &c in &joint.channels {
                if let Some(axis) = position_axis(c) {
                    out.push(match joint.parent {
                        None => translation[axis],
                        Some(_) => joint.offset[axis],
                    });
                } else if rotation_axis(c).is_some() {
                    out.push(euler[k]);
                    k += 1;
                }
            }
        }
    }
}

fn lowest(points: &[DVec3], feet: &[usize]) -> f64 {
    feet.iter()
        .map(|&f| points[f].y)
        .fold(f64::INFINITY, f64::min)
}

/// Puts `dance` (on `source`, whose joints have `source_roles`) on `rig`.
pub fn retarget(
    source: &Figure,
    source_roles: &[Option<Role>],
    dance: &Dance,
    rig: &Rig,
) -> Result<(Figure, Dance, RetargetReport), RigError> {
    let figure = rig.figure();
    let ts = &figure.skeleton;
    let plan = plan(source, source_roles, rig, &figure.rest)?;
    let source_plan = FkPlan::new(&source.skeleton);
    let n = ts.joints.len();
    let root = ts
        .joints
        .iter()
        .position(|j| j.parent.is_none())
        .unwrap_or(0);
    let root_y_column = ts.joints[root]
        .channels
        .iter()
        .position(|c| position_axis(*c) == Some(1))
        .map(|k| ts.channel_starts()[root] + k);
    let frames = dance.frame_count();
    let mut values = Vec::with_capacity(frames * ts.channel_count());
    let (mut sp, mut sq) = (Vec::new(), Vec::new());
    let mut solver = Solver {
        skel: ts,
        plan: &plan,
        world_rot: vec![DQuat::IDENTITY; n],
        at: vec![DVec3::ZERO; n],
        aim_world: Vec::new(),
    };
    let mut lowest_source = Vec::with_capacity(frames);
    let mut lowest_target = Vec::with_capacity(frames);
    let rows = || dance.values.chunks_exact(dance.channel_count.max(1));
    // Skeletons put their pelvis joint at different heights above the hip joints (CMU's
    // is 10 cm up, others sit between the hips): lift the root by the mean difference,
    // so the hips carry the leg-length scale and the legs can reach.
    // A mean: every 4th frame (a 7.5 Hz sample at 30 fps) is plenty.
    let (mut lift, mut sampled) = (0.0, 0usize);
    for frame in rows().step_by(4) {
        source_plan.pose(frame, &mut sp, &mut sq);
        solver.rotations(&sp, &sq);
        solver.positions();
        let hips = plan.source_hips(&sp) * plan.scale - plan.target_hips(&solver.at);
        lift += (hips - solver.translation(&sp, 0.0)).y;
        sampled += 1;
    }
    lift /= sampled.max(1) as f64;
    for frame in rows() {
        source_plan.pose(frame, &mut sp, &mut sq);
        solver.rotations(&sp, &sq);
        solver.positions();
        let translation = solver.translation(&sp, lift);
        solver.legs(&sp, translation);
        lowest_source.push(lowest(&sp, &plan.source_feet) * plan.scale);
        lowest_target.push(lowest(&solver.at, &plan.target_feet) + translation.y);
        solver.write(translation, &mut values);
    }
    let shift = floor_height(&mut lowest_source) - floor_height(&mut lowest_target);
    if let Some(col) = root_y_column {
        let width = ts.channel_count().max(1);
        for row in values.chunks_exact_mut(width) {
            row[col] += shift;
        }
    }
    let report = RetargetReport {
        rig: rig.name.clone(),
        preset: rig.preset,
        paired_joints: plan.partner.iter().flatten().count(),
        root_scale: plan.scale,
        floor_shift_m: shift * figure.unit_m,
    };
    let out = Dance {
        fps: dance.fps,
        channel_count: ts.channel_count(),
        values,
        seams_s: dance.seams_s.clone(),
        placements: dance.placements.clone(),
        warp: dance.warp.clone(),
    };
    Ok((figure, out, report))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn triad_maps_both_directions() {
        let q = DQuat::from_euler(glam::EulerRot::ZXY, 0.3, -1.1, 2.0);
        let (p, s) = (DVec3::new(1.0, 0.2, 0.0), DVec3::new(0.1, 1.0, 0.3));
        let r = triad(p, s, q * p, q * s).unwrap();
        assert!(
            r.abs_diff_eq(q, 1e-9) || r.abs_diff_eq(-q, 1e-9),
            "{r:?} vs {q:?}"
        );
        assert!(
            triad(p, p * 2.0, p, s).is_none(),
            "parallel vectors fix no frame"
        );
    }

    #[test]
    fn swing_aims_and_keeps_twist_about_the_bone() {
        let candidate = DQuat::from_rotation_y(0.7);
        let local = DVec3::X;
        let world = DVec3::new(0.0, -1.0, 0.0);
        let q = swing(candidate, local, world);
        assert!((q * local).abs_diff_eq(world, 1e-12));
        // Already aimed: nothing changes.
        let same = swing(candidate, local, candidate * local);
        assert!(same.abs_diff_eq(candidate, 1e-12));
    }
}
