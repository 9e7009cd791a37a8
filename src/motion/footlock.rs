//! Foot locking: a pass over channel values that holds each foot's ankle (nearly) still
//! horizontally while the foot is on the ground, with analytic two-bone IK on the thigh
//! and shin. It cleans the library's clips at ingest (mocap feet slide a little) and,
//! in synthesis, the transition blends (two differently placed feet interpolated).
//! Formulas: docs/synthesis.md.

use glam::{DQuat, DVec3};
use serde::Serialize;

use super::body::BodyMap;
use super::ease::blend_weight;
use super::fk::FkPlan;
use super::rotation::{euler_for_channels, rotation_axis};
use super::Skeleton;

#[derive(Debug, Clone, PartialEq)]
pub struct FootLockOptions {
    /// A foot can be planted while its ankle is at most this high above the ground, m.
    pub contact_height_m: f64,
    /// ... and moves horizontally no faster than this, m/s.
    pub contact_speed_m_s: f64,
    /// Shorter contacts are left alone, s.
    pub min_contact_s: f64,
    /// Ease in and out of a lock over this long on each side, s.
    pub ramp_s: f64,
    /// The ankle is never moved further than this from where the motion put it, m.
    pub max_shift_m: f64,
    /// A planted foot keeps the shape of its own small movements, scaled down so that it
    /// creeps no faster than this, m/s: pinning it dead still would flatten the leg's
    /// speed and move the body's accents off the beat.
    pub creep_m_s: f64,
}

impl Default for FootLockOptions {
    fn default() -> Self {
        Self {
            contact_height_m: 0.10,
            contact_speed_m_s: 1.2,
            min_contact_s: 0.1,
            ramp_s: 0.15,
            max_shift_m: 0.25,
            creep_m_s: 0.15,
        }
    }
}

/// What the pass did.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct FootLockReport {
    /// Contact intervals locked, both feet together.
    pub intervals: usize,
    /// Foot-frames whose leg was changed (ramps included).
    pub adjusted_frames: usize,
    /// Why nothing was done, when nothing could be.
    pub skipped: Option<String>,
}

/// One leg: joint indices and the frame indices of their three rotation channels.
#[derive(Debug, Clone)]
struct Leg {
    hip: usize,
    knee: usize,
    ankle: usize,
    hip_parent: Option<usize>,
    knee_parent: usize,
    ankle_parent: usize,
    /// Per chain joint (hip, knee, ankle): channel index of each listed rotation channel.
    rot_channels: [[usize; 3]; 3],
}

/// World data of one leg in one frame, file units.
#[derive(Debug, Clone, Copy)]
struct LegFrame {
    hip_p: DVec3,
    knee_p: DVec3,
    ankle_p: DVec3,
    hip_parent_r: DQuat,
    hip_r: DQuat,
    knee_parent_r: DQuat,
    knee_r: DQuat,
    ankle_parent_r: DQuat,
    ankle_r: DQuat,
}

/// Lock the feet of `values` (`frames * channel_count` channel values on `skeleton`,
/// file units of `unit_m` metres, `fps` frames per second) in place. The root is
/// never touched; only the thigh, shin and foot rotations of each leg change.
pub fn lock_feet(
    skeleton: &Skeleton,
    unit_m: f64,
    fps: f64,
    values: &mut [f64],
    opts: &FootLockOptions,
) -> FootLockReport {
    lock_feet_near(skeleton, unit_m, fps, values, opts, None)
}

/// [`lock_feet`] for the contacts that overlap one of the inclusive frame ranges `near`
/// only (all contacts with `None`).
pub fn lock_feet_near(
    skeleton: &Skeleton,
    unit_m: f64,
    fps: f64,
    values: &mut [f64],
    opts: &FootLockOptions,
    near: Option<&[(usize, usize)]>,
) -> FootLockReport {
    let skip = |why: &str| FootLockReport {
        skipped: Some(why.to_string()),
        ..Default::default()
    };
    let plan = FkPlan::new(skeleton);
    let cc = plan.channel_count();
    if cc == 0 || !values.len().is_multiple_of(cc) {
        return skip("channel values do not match the skeleton");
    }
    if !(unit_m.is_finite() && unit_m > 0.0 && fps.is_finite() && fps > 0.0) {
        return skip("unit or frame rate is not positive");
    }
    let frames = values.len() / cc;
    if frames < 3 {
        return skip("too few frames");
    }
    let body = match BodyMap::find(skeleton) {
        Ok(b) => b,
        Err(e) => return skip(&format!("no legs found: {e}")),
    };
    let legs: Vec<Leg> = [&body.left, &body.right]
        .into_iter()
        .filter_map(|l| leg(skeleton, l.hip, l.knee, l.ankle))
        .collect();
    if legs.is_empty() {
        return skip("no leg is a thigh-shin-foot chain with three rotation channels each");
    }

    let world = leg_poses(&plan, &legs, values, cc);
    let Some(ground) = ground_height(&world, unit_m) else {
        return skip("no finite ankle positions");
    };

    let mut report = FootLockReport::default();
    for (l, w) in legs.iter().zip(&world) {
        let ankles_m: Vec<DVec3> = w.iter().map(|x| x.ankle_p * unit_m).collect();
        let mut intervals = contacts(&ankles_m, ground, fps, opts);
        let shifts = match near {
            Some(near) => {
                intervals.retain(|&(s, e)| near.iter().any(|&(a, b)| s <= b && e >= a));
                seam_shifts(&ankles_m, &intervals, near, fps, opts)
            }
            None => shifts(&ankles_m, &intervals, fps, opts),
        };
        report.intervals += intervals.len();
        report.adjusted_frames += move_ankles(skeleton, l, w, &shifts, unit_m, values, cc);
    }
    report
}

/// World poses of the legs in every frame of `values` (`cc` channels a frame).
fn leg_poses(plan: &FkPlan, legs: &[Leg], values: &[f64], cc: usize) -> Vec<Vec<LegFrame>> {
    let frames = values.len() / cc;
    let (mut pos, mut rot) = (Vec::new(), Vec::new());
    let mut world: Vec<Vec<LegFrame>> = vec![Vec::with_capacity(frames); legs.len()];
    for f in 0..frames {
        plan.pose(&values[f * cc..(f + 1) * cc], &mut pos, &mut rot);
        for (l, w) in legs.iter().zip(&mut world) {
            w.push(LegFrame {
                hip_p: pos[l.hip],
                knee_p: pos[l.knee],
                ankle_p: pos[l.ankle],
                hip_parent_r: l.hip_parent.map_or(DQuat::IDENTITY, |p| rot[p]),
                hip_r: rot[l.hip],
                knee_parent_r: rot[l.knee_parent],
                knee_r: rot[l.knee],
                ankle_parent_r: rot[l.ankle_parent],
                ankle_r: rot[l.ankle],
            });
        }
    }
    world
}

/// The ground as the evaluation sees it: 1st percentile of both ankles' heights, metres
/// (None without a finite one).
fn ground_height(world: &[Vec<LegFrame>], unit_m: f64) -> Option<f64> {
    let mut heights: Vec<f64> = world
        .iter()
        .flat_map(|w| w.iter().map(|x| x.ankle_p.y * unit_m))
        .filter(|h| h.is_finite())
        .collect();
    if heights.is_empty() {
        return None;
    }
    heights.sort_by(f64::total_cmp);
    Some(heights[heights.len() / 100])
}

/// Moves leg `l`'s ankle by `shifts` (metres, per frame) with two-bone IK, the foot keeping
/// its world orientation; returns the frames changed.
fn move_ankles(
    skeleton: &Skeleton,
    l: &Leg,
    w: &[LegFrame],
    shifts: &[DVec3],
    unit_m: f64,
    values: &mut [f64],
    cc: usize,
) -> usize {
    let mut adjusted = 0;
    // Bend axis in the thigh's frame, kept for frames where the leg is straight.
    let mut bend_local = DVec3::X;
    for (f, x) in w.iter().enumerate() {
        let (u, v) = (x.hip_p - x.knee_p, x.ankle_p - x.knee_p);
        let n = u.cross(v);
        if n.length() > 1e-3 * u.length() * v.length() {
            bend_local = x.hip_r.inverse() * n.normalize();
        }
        let d = shifts[f] / unit_m;
        if d.length_squared() < 1e-18 {
            continue;
        }
        let target = x.ankle_p + d;
        let Some((dh, dk)) =
            two_bone_ik(x.hip_p, x.knee_p, x.ankle_p, target, x.hip_r * bend_local)
        else {
            continue;
        };
        // New local rotations: the thigh turns by dh about the hip and the shin by dk
        // about the knee (world deltas); the foot keeps its world orientation.
        let hip_l = x.hip_parent_r.inverse() * dh * x.hip_r;
        let knee_l = x.knee_parent_r.inverse() * dk * x.knee_r;
        let ankle_l = (dh * dk * x.ankle_parent_r).inverse() * x.ankle_r;
        let frame = &mut values[f * cc..(f + 1) * cc];
        let mut written = [[0.0; 3]; 3];
        let mut ok = true;
        for (k, (q, joint)) in [(hip_l, l.hip), (knee_l, l.knee), (ankle_l, l.ankle)]
            .into_iter()
            .enumerate()
        {
            written[k] = euler_for_channels(q.normalize(), &skeleton.joints[joint].channels);
            ok &= written[k].iter().all(|a| a.is_finite());
        }
        if !ok {
            continue;
        }
        for (k, idx) in l.rot_channels.iter().enumerate() {
            for (c, &i) in idx.iter().enumerate() {
                frame[i] = written[k][c];
            }
        }
        adjusted += 1;
    }
    adjusted
}

/// The leg's chain, when the shin hangs below the thigh, the foot below the shin and
/// all three have three distinct rotation channels (so any rotation can be written).
fn leg(skel: &Skeleton, hip: usize, knee: usize, ankle: usize) -> Option<Leg> {
    let n = skel.joints.len();
    if hip >= n || knee >= n || ankle >= n || hip == knee || knee == ankle {
        return None;
    }
    let below = |child: usize, anc: usize| {
        let mut j = skel.joints[child].parent;
        while let Some(p) = j {
            if p == anc {
                return true;
            }
            j = skel.joints[p].parent;
        }
        false
    };
    if !below(knee, hip) || !below(ankle, knee) {
        return None;
    }
    let starts = {
        let mut s = Vec::with_capacity(n);
        let mut next = 0;
        for j in &skel.joints {
            s.push(next);
            next += j.channels.len();
        }
        s
    };
    let mut rot_channels = [[0; 3]; 3];
    for (k, &j) in [hip, knee, ankle].iter().enumerate() {
        let mut axes = Vec::new();
        let mut idx = Vec::new();
        for (c, ch) in skel.joints[j].channels.iter().enumerate() {
            if let Some(a) = rotation_axis(*ch) {
                axes.push(a);
                idx.push(starts[j] + c);
            }
        }
        axes.sort_unstable();
        axes.dedup();
        if idx.len() != 3 || axes.len() != 3 {
            return None;
        }
        rot_channels[k] = [idx[0], idx[1], idx[2]];
    }
    Some(Leg {
        hip,
        knee,
        ankle,
        hip_parent: skel.joints[hip].parent,
        knee_parent: skel.joints[knee].parent?,
        ankle_parent: skel.joints[ankle].parent?,
        rot_channels,
    })
}

/// Contact intervals `[first, last]` (frames, inclusive) of one ankle track in metres:
/// low above `ground`, slow horizontally (central differences), long enough.
fn contacts(
    ankles: &[DVec3],
    ground: f64,
    fps: f64,
    opts: &FootLockOptions,
) -> Vec<(usize, usize)> {
    let n = ankles.len();
    let on: Vec<bool> = (0..n)
        .map(|i| {
            let (a, b) = (i.saturating_sub(1), (i + 1).min(n - 1));
            let speed = flat(ankles[b] - ankles[a]).length() * fps / (b - a).max(1) as f64;
            ankles[i].y - ground <= opts.contact_height_m && speed <= opts.contact_speed_m_s
        })
        .collect();
    let min_len = ((opts.min_contact_s * fps).round() as usize).max(2);
    let mut out = Vec::new();
    let mut i = 0;
    while i < n {
        if !on[i] {
            i += 1;
            continue;
        }
        let start = i;
        while i < n && on[i] {
            i += 1;
        }
        if i - start >= min_len {
            out.push((start, i - 1));
        }
    }
    out
}

/// Horizontal shift of the ankle per frame (m). Each contact `k` pulls the ankle to
/// its mean position `c_k` with a weight `w_k` that is 1 inside the contact and falls
/// smoothly to 0 over the ramps around it: `target = p + Σ w_k (c_k − p) / max(1, Σ w_k)`.
/// At a contact's ends `w = 1` and `w' = 0`, so the ankle stops and starts without a
/// jump in velocity; close contacts share their ramps. Capped at `max_shift_m`.
fn shifts(
    ankles: &[DVec3],
    intervals: &[(usize, usize)],
    fps: f64,
    opts: &FootLockOptions,
) -> Vec<DVec3> {
    let mut pulls = Pulls::new(ankles.len(), fps, opts);
    for &(s, e) in intervals {
        let count = (e - s + 1) as f64;
        let lock = flat(ankles[s..=e].iter().copied().sum::<DVec3>() / count);
        // The contact's own movement about its mean, shrunk to creep at most.
        let fastest = (s..e)
            .map(|f| flat(ankles[f + 1] - ankles[f]).length() * fps)
            .fold(0.0, f64::max);
        let keep = if fastest > opts.creep_m_s {
            opts.creep_m_s / fastest
        } else {
            1.0
        };
        let target = |f: usize| lock + (flat(ankles[f]) - lock) * keep;
        pulls.add(s, e, |f| target(f.clamp(s, e)) - flat(ankles[f]));
    }
    pulls.shifts(opts)
}

/// The horizontal part of `d`.
fn flat(d: DVec3) -> DVec3 {
    DVec3::new(d.x, 0.0, d.z)
}

/// Per frame, the pulls of the contacts on the ankle, each weighted 1 inside its contact
/// and fading with the blend weight over the ramps around it.
struct Pulls {
    pull: Vec<DVec3>,
    weight: Vec<f64>,
    ramp: usize,
}

impl Pulls {
    fn new(frames: usize, fps: f64, opts: &FootLockOptions) -> Pulls {
        Pulls {
            pull: vec![DVec3::ZERO; frames],
            weight: vec![0.0; frames],
            ramp: (opts.ramp_s * fps).round().max(0.0) as usize,
        }
    }

    /// Adds the pull `offset(f)` of contact `(s, e)` over it and its ramps.
    fn add(&mut self, s: usize, e: usize, offset: impl Fn(usize) -> DVec3) {
        let n = self.pull.len();
        let lo = s.saturating_sub(self.ramp);
        let hi = (e + self.ramp).min(n - 1);
        for f in lo..=hi {
            let out = if f < s { s - f } else { f.saturating_sub(e) };
            let w = blend_weight(out as f64 / (self.ramp + 1) as f64);
            self.pull[f] += offset(f) * w;
            self.weight[f] += w;
        }
    }

    /// The weighted mean pull per frame, uncapped.
    fn means(&self) -> Vec<DVec3> {
        self.pull
            .iter()
            .zip(&self.weight)
            .map(|(&p, &w)| p / w.max(1.0))
            .collect()
    }

    fn shifts(&self, opts: &FootLockOptions) -> Vec<DVec3> {
        cap(self.means(), opts)
    }
}

/// Every shift no longer than `max_shift_m`.
fn cap(shifts: Vec<DVec3>, opts: &FootLockOptions) -> Vec<DVec3> {
    shifts
        .into_iter()
        .map(|d| {
            let l = d.length();
            if l > opts.max_shift_m {
                d * (opts.max_shift_m / l)
            } else {
                d
            }
        })
        .collect()
}

/// Ankle shifts that take out what a blend slides a planted foot, and nothing else: in a
/// contact `(s, e)` that a blend window `(a, b)` overlaps, the foot is held where it
/// stands at one end of the blend, and the shorter side of the contact moves rigidly by
/// the blend's slide, so the foot joins the longer side with no slide; that side, and
/// every frame outside the contact but for the ramp, keeps its own motion. A constant
/// offset leaves the leg's speed as it was, so the body's speed minima, the accents
/// pinned to the beats, stay where the warp put them (scaling the foot's own movement
/// over the whole contact, as [`shifts`] does for a whole clip, moved them). A contact
/// with more than one blend in it falls back to [`shifts`].
fn seam_shifts(
    ankles: &[DVec3],
    intervals: &[(usize, usize)],
    near: &[(usize, usize)],
    fps: f64,
    opts: &FootLockOptions,
) -> Vec<DVec3> {
    let n = ankles.len();
    let mut pulls = Pulls::new(n, fps, opts);
    let mut crowded = Vec::new();
    for &(s, e) in intervals {
        let inside: Vec<(usize, usize)> = near
            .iter()
            .filter(|&&(a, b)| s <= b && e >= a)
            .map(|&(a, b)| (a.max(s), b.min(e)))
            .collect();
        let [(a, b)] = inside[..] else {
            crowded.push((s, e));
            continue;
        };
        let slide = flat(ankles[b.min(n - 1)] - ankles[a.min(n - 1)]);
        // Keep the longer side as it is; the blend holds the foot where that side has it.
        let keep_after = e - b >= a - s;
        let goal = |f: usize| -> DVec3 {
            let here = flat(ankles[f]);
            match (keep_after, f) {
                (true, f) if f >= b => here,
                (true, f) if f >= a => flat(ankles[b]),
                (true, _) => here + slide,
                (false, f) if f <= a => here,
                (false, f) if f <= b => flat(ankles[a]),
                (false, _) => here - slide,
            }
        };
        // Outside the contact the ramp carries the moved side's offset, fading.
        pulls.add(s, e, |f| {
            let c = f.clamp(s, e);
            goal(c) - flat(ankles[c])
        });
    }
    let mut out = pulls.means();
    if !crowded.is_empty() {
        for (f, d) in shifts(ankles, &crowded, fps, opts).into_iter().enumerate() {
            if d != DVec3::ZERO {
                out[f] = d;
            }
        }
    }
    cap(out, opts)
}

/// Analytic two-bone IK. Returns world-space delta rotations `(thigh about the hip, shin
/// about the knee)` that bring the ankle to `target` (or as close as the leg reaches:
/// the hip-ankle distance is kept strictly between fully folded and fully stretched).
/// The knee stays in its current bending plane; `bend_axis` stands in for the plane's
/// normal when the leg is straight. `None` for degenerate input.
pub fn two_bone_ik(
    hip: DVec3,
    knee: DVec3,
    ankle: DVec3,
    target: DVec3,
    bend_axis: DVec3,
) -> Option<(DQuat, DQuat)> {
    let (u, v) = (hip - knee, ankle - knee);
    let (l1, l2) = (u.length(), v.length());
    // (NaN lengths fail the comparisons too.)
    if !(l1 > 1e-9 && l2 > 1e-9 && target.is_finite()) {
        return None;
    }
    let reach = l1 + l2;
    let dist = (target - hip)
        .length()
        .clamp((l1 - l2).abs() + 1e-4 * reach, reach * (1.0 - 1e-4));
    // Interior knee angle now, and the one that puts the ankle at `dist` from the hip.
    let cross = u.cross(v);
    let now = cross.length().atan2(u.dot(v));
    let want = ((l1 * l1 + l2 * l2 - dist * dist) / (2.0 * l1 * l2))
        .clamp(-1.0, 1.0)
        .acos();
    let axis = if cross.length() > 1e-6 * l1 * l2 {
        cross.normalize()
    } else {
        // Straight leg: any normal of the thigh, preferably the given bend axis.
        let a = bend_axis - u * (bend_axis.dot(u) / (l1 * l1));
        if a.length() > 1e-9 && a.is_finite() {
            a.normalize()
        } else {
            u.any_orthonormal_vector()
        }
    };
    let dk = DQuat::from_axis_angle(axis, want - now);
    let reached = knee + dk * v - hip;
    let to = target - hip;
    if reached.length() < 1e-9 || to.length() < 1e-9 {
        return None;
    }
    let dh = DQuat::from_rotation_arc(reached.normalize(), to.normalize());
    (dh.is_finite() && dk.is_finite()).then_some((dh, dk))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A planted foot that creeps along z and, in a blend over frames 40–50, slides 8 cm
    /// along x from where one run plants it to where the next does.
    fn blended_contact() -> Vec<DVec3> {
        (0..80)
            .map(|f| {
                let x = 0.08 * ((f as f64 - 40.0) / 10.0).clamp(0.0, 1.0);
                DVec3::new(x, 0.0, 0.002 * f as f64)
            })
            .collect()
    }

    #[test]
    fn a_seam_lock_takes_out_the_blends_slide_and_keeps_the_foots_own_motion() {
        let ankles = blended_contact();
        let opts = FootLockOptions::default();
        let d = seam_shifts(&ankles, &[(10, 69)], &[(40, 50)], 30.0, &opts);
        let locked: Vec<DVec3> = ankles.iter().zip(&d).map(|(a, s)| *a + *s).collect();
        // The longer side, before the blend (30 frames against 19), is left as it is.
        for (f, s) in d.iter().enumerate().take(41).skip(10) {
            assert!(s.length() < 1e-12, "frame {f}: {s:?}");
        }
        // The shorter side moves rigidly back by the blend's slide (8 cm along x and the
        // 2 cm it crept meanwhile): its own creep is kept exactly.
        for (f, s) in d.iter().enumerate().take(70).skip(50) {
            assert!(
                (*s - DVec3::new(-0.08, 0.0, -0.02)).length() < 1e-12,
                "frame {f}"
            );
        }
        // No horizontal slide through the blend but the foot's own creep: at most that.
        for f in 10..69 {
            let step = locked[f + 1] - locked[f];
            assert!(
                step.x.abs() < 1e-12 && step.z.abs() <= 0.002 + 1e-12,
                "frame {f}: {step:?}"
            );
        }
        // After the contact the offset fades out over the ramp, and is gone beyond it;
        // before it nothing moves.
        assert!(d[72].length() > 0.0 && d[72].length() < 0.08);
        assert!(d[79].length() < 1e-12 && d[5].length() < 1e-12);
    }

    #[test]
    fn the_whole_clip_lock_scales_the_foots_motion_over_the_contact() {
        // What the seam lock avoids: the creep scaling changes the foot's speed far from
        // the blend, where nothing slid.
        let ankles = blended_contact();
        let opts = FootLockOptions::default();
        let d = shifts(&ankles, &[(10, 69)], 30.0, &opts);
        assert!(d[65].length() > 0.01, "{:?}", d[65]);
    }

    fn check(hip: DVec3, knee: DVec3, ankle: DVec3, target: DVec3) -> DVec3 {
        let (dh, dk) = two_bone_ik(hip, knee, ankle, target, DVec3::X).unwrap();
        let k = hip + dh * (knee - hip);
        let a = k + dh * dk * (ankle - knee);
        // Bone lengths are kept.
        assert!(((k - hip).length() - (knee - hip).length()).abs() < 1e-9);
        assert!(((a - k).length() - (ankle - knee).length()).abs() < 1e-9);
        a
    }

    #[test]
    fn reaches_targets_inside_the_reach_exactly() {
        let hip = DVec3::new(0.0, 1.0, 0.0);
        let knee = DVec3::new(0.0, 0.55, 0.1);
        let ankle = DVec3::new(0.0, 0.1, 0.0);
        for target in [
            DVec3::new(0.1, 0.1, 0.05),
            DVec3::new(-0.2, 0.3, 0.2),
            DVec3::new(0.0, 0.5, 0.0),
        ] {
            let a = check(hip, knee, ankle, target);
            assert!(a.distance(target) < 1e-9, "{a} vs {target}");
        }
    }

    #[test]
    fn straight_leg_bends_and_far_targets_are_approached() {
        let hip = DVec3::new(0.0, 1.0, 0.0);
        let knee = DVec3::new(0.0, 0.5, 0.0);
        let ankle = DVec3::new(0.0, 0.0, 0.0);
        let near = DVec3::new(0.0, 0.2, 0.1);
        assert!(check(hip, knee, ankle, near).distance(near) < 1e-9);
        // Out of reach: the ankle goes as far as the leg allows, towards the target.
        let far = DVec3::new(0.0, -1.0, 0.0);
        let a = check(hip, knee, ankle, far);
        assert!(a.is_finite() && (a - hip).length() <= 1.0 && a.y < 0.01);
        assert!(two_bone_ik(hip, hip, ankle, near, DVec3::X).is_none());
        assert!(two_bone_ik(hip, knee, ankle, DVec3::NAN, DVec3::X).is_none());
    }

    #[test]
    fn shifts_slow_the_foot_to_a_creep_about_its_mean_and_ease_to_zero() {
        // A foot sliding 1 cm per frame (0.3 m/s) on the ground for 20 frames, lifted around it.
        let ankles: Vec<DVec3> = (0..40)
            .map(|i| {
                let y = if (10..30).contains(&i) { 0.05 } else { 0.5 };
                DVec3::new(0.01 * i as f64, y, 0.0)
            })
            .collect();
        let opts = FootLockOptions::default();
        let iv = contacts(&ankles, 0.05, 30.0, &opts);
        assert_eq!(iv, vec![(10, 29)]);
        let s = shifts(&ankles, &iv, 30.0, &opts);
        // In contact the foot keeps its own movement about the mean (0.195), shrunk so
        // that it creeps at `creep_m_s` instead of sliding at 0.3 m/s.
        let keep = opts.creep_m_s / 0.3;
        let planted = |f: usize| 0.195 + (ankles[f].x - 0.195) * keep;
        for f in 10..30 {
            assert!(
                (ankles[f].x + s[f].x - planted(f)).abs() < 1e-12,
                "frame {f}"
            );
        }
        for f in 10..29 {
            let v = (ankles[f + 1].x + s[f + 1].x - ankles[f].x - s[f].x) * 30.0;
            assert!(v <= opts.creep_m_s + 1e-9, "frame {f}: {v} m/s");
        }
        assert_eq!(s[0], DVec3::ZERO);
        assert_eq!(s[39], DVec3::ZERO);
        // On the ramps the pull weight `shift / (goal − ankle)` rises from 0 to 1, the
        // goal being where the contact starts (or ends).
        let w = |f: usize| {
            let goal = if f < 10 { planted(10) } else { planted(29) };
            s[f].x / (goal - ankles[f].x)
        };
        for f in 5..9 {
            assert!(w(f) > 0.0 && w(f) < w(f + 1) && w(f + 1) < 1.0, "frame {f}");
        }
        for f in 30..34 {
            assert!(w(f) < 1.0 && w(f + 1) < w(f) && w(f + 1) > 0.0, "frame {f}");
        }
    }
}
