//! A flip that stays (a step, `motion::flip`), spread over a few frames where the limb's
//! end stays put.
//!
//! In the CMU modern-dance clips a nearly straight leg sometimes flips to the other solve
//! for good: in one 120 fps frame the thigh turns by 170–177°, the knee jumps by 20–30 cm
//! to the other side of the line from hip to ankle, and the ankle goes on as before (CMU
//! 05_05 frame 874, 05_17 frame 703, 05_18 frame 1458). Bone lengths are fixed, so with the
//! hip and the ankle where they were the knee can only have moved round the hip–ankle line:
//! the step is a turn of the knee's pole about that line. Neither solve is wrong by itself,
//! but the jump between them is a pop; a curve of joint rotations from one solve to the
//! other would sweep the lower leg through a cone.
//!
//! So the turn is spread instead. With `H`, `K`, `A` the limb's three points (hip, knee,
//! ankle) and `n = (A − H)/|A − H|`, the pole angle jumps at the step frame `s` by
//! `Δ = φ(s) − φ(s−1)` less the limb's own turning about `n` (the mean of the steps on
//! either side). Over `[s − m, s + m)` (`m` = `SPREAD_S` of frames) the upper and middle
//! bones are turned in the world by `δ(f)` about `n(f)` through `H`: `δ = Δ·g(f)` before
//! the step and `Δ·(g(f) − 1)` from it on, `g` the quintic smoothstep from 0 at `s − m − 1`
//! to 1 at `s + m`, so the knee goes round to the other side within the quarter second and
//! `H` and `A` do not move at all (the axis goes through both). A foot that turned with the
//! step (its world rotation jumped too: 05_05, 05_18) has that jump spread the same way
//! about the ankle. The rest of the body keeps its captured motion.

use glam::{DQuat, DVec3};

use super::fk::FkPlan;
use super::rotation::write_local;
use super::Clip;

/// Time on each side of a step over which it is spread, s.
pub const SPREAD_S: f64 = 0.15;

/// The ankle may move by at most this share of the knee's jump at the step (less their
/// own motion) for the step to be a turn about the hip–ankle line.
const MAX_END_JUMP: f64 = 0.25;

/// Spread the step of the limb whose top joint is `top`, landing on frame `s`. Returns the
/// frames replaced, or `None` (the clip untouched) where the limb is not a chain of three
/// points, the step is too near either end of the clip, or the limb's end jumps too.
pub fn spread(clip: &mut Clip, top: usize, s: usize) -> Option<(usize, usize)> {
    let joints = &clip.skeleton.joints;
    let only_child = |j: usize| {
        let mut c = (0..joints.len()).filter(|&k| joints[k].parent == Some(j));
        match (c.next(), c.next()) {
            (Some(k), None) => Some(k),
            _ => None,
        }
    };
    let parent = joints[top].parent?;
    let mid = only_child(top)?;
    // The limb's end: the middle joint's only child joint, else its End Site.
    let end = only_child(mid);
    let end_site = joints[mid].end_site.map(DVec3::from);
    if end.is_none() && end_site.is_none() {
        return None;
    }
    let n = clip.frame_count();
    let m = ((SPREAD_S * clip.fps()).round() as usize).max(2);
    if s < m + 2 || s + m + 1 >= n {
        return None;
    }
    let plan = FkPlan::new(&clip.skeleton);
    let cc = clip.channel_count();
    let pose = |values: &[f64], f: usize| {
        let (mut pos, mut rot) = (Vec::new(), Vec::new());
        plan.pose(&values[f * cc..(f + 1) * cc], &mut pos, &mut rot);
        let a = match end {
            Some(e) => pos[e],
            None => pos[mid] + rot[mid] * end_site.unwrap_or_default(),
        };
        Pose {
            hip: pos[top],
            knee: pos[mid],
            ankle: a,
            foot: end.map(|e| rot[e]),
            chain: [rot[parent], rot[top], rot[mid]],
        }
    };
    let around = [s - 2, s - 1, s, s + 1];
    let p: Vec<Pose> = around.iter().map(|&f| pose(&clip.values, f)).collect();
    // The jumps at the step, each less the mean of its neighbours' steps.
    let jump = |x: &dyn Fn(&Pose) -> DVec3| {
        let d = |i: usize| x(&p[i + 1]) - x(&p[i]);
        d(1) - 0.5 * (d(0) + d(2))
    };
    let knee_jump = jump(&|q| q.knee - q.hip).length();
    let end_jump = jump(&|q| q.ankle - q.hip).length();
    if knee_jump <= 0.0 || end_jump > MAX_END_JUMP * knee_jump {
        return None;
    }
    let turn = |i: usize| p[i + 1].pole_from(&p[i]);
    let delta = turn(1) - 0.5 * (turn(0) + turn(2));
    let foot_turn = |i: usize| match (p[i].foot, p[i + 1].foot) {
        (Some(a), Some(b)) => shortest(b * a.inverse()).to_scaled_axis(),
        _ => DVec3::ZERO,
    };
    let foot_delta = foot_turn(1) - 0.5 * (foot_turn(0) + foot_turn(2));

    let (first, last) = (s - m, s + m - 1);
    let starts = clip.skeleton.channel_starts();
    let span = (2 * m + 1) as f64;
    for f in first..=last {
        let g = 1.0 - super::ease::blend_weight((f + 1 - first) as f64 / span);
        let share = if f < s { g } else { g - 1.0 };
        let q = pose(&clip.values, f);
        // A limb folded onto its top joint has no line to turn about: left as it is.
        let r = match (q.ankle - q.hip).try_normalize() {
            Some(axis) => DQuat::from_axis_angle(axis, delta * share),
            None => DQuat::IDENTITY,
        };
        let frame = &clip.values[f * cc..(f + 1) * cc];
        let [w_parent, w_top, w_mid] = q.chain;
        let mut out = frame.to_vec();
        let mut put = |j: usize, q: DQuat| {
            let range = starts[j]..starts[j] + joints[j].channels.len();
            let t = plan.local(frame, j).0;
            write_local(&joints[j].channels, t, q, &mut out[range]);
        };
        put(top, w_parent.inverse() * r * w_top);
        if let (Some(e), Some(w_end)) = (end, q.foot) {
            // The middle bone turns with the upper one (its local rotation is kept); the
            // foot keeps its world rotation, less its share of the foot's own jump.
            let foot = DQuat::from_scaled_axis(foot_delta * share);
            put(e, (r * w_mid).inverse() * foot * w_end);
        }
        clip.values[f * cc..(f + 1) * cc].copy_from_slice(&out);
    }
    Some((first, last))
}

/// The limb's three points and the end joint's world rotation in one frame, with the world
/// rotations of the top joint's parent, the top joint and the middle one.
struct Pose {
    hip: DVec3,
    knee: DVec3,
    ankle: DVec3,
    foot: Option<DQuat>,
    chain: [DQuat; 3],
}

impl Pose {
    /// The signed turn (radians) of the knee about the hip–ankle line from `before` to
    /// this frame, measured about this frame's line.
    fn pole_from(&self, before: &Pose) -> f64 {
        let n = (self.ankle - self.hip).normalize_or_zero();
        let off = |p: &Pose| {
            let v = p.knee - p.hip;
            v - n * v.dot(n)
        };
        let (a, b) = (off(before), off(self));
        if a.length_squared() == 0.0 || b.length_squared() == 0.0 {
            return 0.0;
        }
        a.cross(b).dot(n).atan2(a.dot(b))
    }
}

/// The same rotation with a non-negative real part (the shorter way round).
fn shortest(q: DQuat) -> DQuat {
    if q.w < 0.0 {
        -q
    } else {
        q
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::parse_bvh;

    /// Hips → Thigh → Shin → Foot (→ toe End Site) at 120 fps, the leg nearly straight and
    /// swinging; from frame `step` on the thigh (and the shin with it) is turned 180° about
    /// the hip–ankle line, the other solve of the same hip and ankle.
    fn leg(step: usize) -> Clip {
        let mut text = String::from(
            "HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\nCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n\
             JOINT Thigh\n{\nOFFSET 0 -1 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n\
             JOINT Shin\n{\nOFFSET 0 -1 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n\
             JOINT Foot\n{\nOFFSET 0 -1 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n\
             End Site\n{\nOFFSET 0 0 0.3\n}\n}\n}\n}\n}\nMOTION\nFrames: 240\nFrame Time: 0.00833333\n",
        );
        text += &"0 1 0 0 0 0 0 0 0 0 0 0 0 0 0\n".repeat(240);
        let mut clip = parse_bvh(text.as_bytes()).unwrap();
        let plan = FkPlan::new(&clip.skeleton);
        let cc = clip.channel_count();
        let chans = |j: usize| clip.skeleton.joints[j].channels.clone();
        let (thigh, shin, foot) = (chans(1), chans(2), chans(3));
        for f in 0..240 {
            let t = f as f64 / 120.0;
            let swing = DQuat::from_rotation_x(0.6 * (3.0 * t).sin());
            let q_thigh = swing * DQuat::from_rotation_z(-0.2);
            let q_shin = DQuat::from_rotation_z(0.4);
            let q_foot = DQuat::from_rotation_x(0.3 * (5.0 * t).cos());
            let row = &mut clip.values[f * cc..(f + 1) * cc];
            write_local(&thigh, DVec3::new(0.0, -1.0, 0.0), q_thigh, &mut row[6..9]);
            write_local(&shin, DVec3::new(0.0, -1.0, 0.0), q_shin, &mut row[9..12]);
            write_local(&foot, DVec3::new(0.0, -1.0, 0.0), q_foot, &mut row[12..15]);
            if f >= step {
                // The other solve: thigh and shin turned half a turn about hip → ankle, the
                // foot keeping its world rotation.
                let (mut pos, mut rot) = (Vec::new(), Vec::new());
                plan.pose(row, &mut pos, &mut rot);
                let r = DQuat::from_axis_angle((pos[3] - pos[1]).normalize(), std::f64::consts::PI);
                let w_foot = rot[3];
                write_local(
                    &thigh,
                    DVec3::new(0.0, -1.0, 0.0),
                    r * q_thigh,
                    &mut row[6..9],
                );
                let w_shin = r * rot[2];
                write_local(
                    &foot,
                    DVec3::new(0.0, -1.0, 0.0),
                    w_shin.inverse() * w_foot,
                    &mut row[12..15],
                );
            }
        }
        clip
    }

    fn points(clip: &Clip) -> Vec<Vec<DVec3>> {
        let plan = FkPlan::new(&clip.skeleton);
        let mut rot = Vec::new();
        clip.frames()
            .map(|f| plan.pose_points(f, 1.0, &mut rot))
            .collect()
    }

    fn largest_step(p: &[Vec<DVec3>], j: usize) -> f64 {
        p.windows(2)
            .map(|w| (w[1][j] - w[0][j]).length())
            .fold(0.0, f64::max)
    }

    #[test]
    fn a_knee_that_jumps_round_the_hip_ankle_line_goes_round_smoothly() {
        let mut clip = leg(120);
        let before = points(&clip);
        // The knee jumps (twice its offset from the line, 0.4 units) and the ankle does not.
        assert!(
            largest_step(&before, 2) > 0.3,
            "{}",
            largest_step(&before, 2)
        );
        let (first, last) = spread(&mut clip, 1, 120).expect("a chain of three");
        assert_eq!((first, last), (102, 137));
        let after = points(&clip);
        // Hip and ankle stay where they were in every frame, and the toe all but (the foot
        // did not jump, so only the second difference of its own turning is spread); the
        // knee's largest frame-to-frame move is now that of the swing, not the jump.
        for f in 0..240 {
            for (j, tol) in [(1, 1e-9), (3, 1e-9), (4, 1e-3)] {
                let d = (after[f][j] - before[f][j]).length();
                assert!(d < tol, "frame {f} point {j}: {d}");
            }
        }
        let swing = largest_step(&points(&leg(1000)), 2);
        assert!(
            largest_step(&after, 2) < 2.0 * swing + 0.02,
            "{} vs {swing}",
            largest_step(&after, 2)
        );
        // Outside the spread nothing changed.
        let cc = clip.channel_count();
        let untouched = leg(120);
        for f in (0..first).chain(last + 1..240) {
            assert_eq!(
                clip.values[f * cc..][..cc],
                untouched.values[f * cc..][..cc]
            );
        }
    }

    #[test]
    fn the_repair_of_a_clip_reports_its_step_as_spread() {
        let mut clip = leg(120);
        let points = crate::motion::fk::clip_points_m(&clip, 1.0);
        let found = crate::motion::glitch::repair_clip(&mut clip, &points, 0, &[], 1.0, &[2, 3, 4]);
        let steps: Vec<_> = found.iter().filter(|r| r.flip.is_some()).collect();
        assert_eq!(steps.len(), 1, "{found:?}");
        assert_eq!((steps[0].start, steps[0].end), (102, 137));
        let flip = steps[0].flip.as_ref().unwrap();
        assert!(flip.spread && flip.joint == "Thigh", "{flip:?}");
        // The spread leaves nothing for the position detector: the knee no longer jumps.
        assert_eq!(found.len(), 1, "{found:?}");
    }

    #[test]
    fn a_step_that_moves_the_limbs_end_is_not_spread() {
        let mut clip = leg(120);
        let cc = clip.channel_count();
        // The shin turns too: the ankle jumps with the knee.
        for f in 120..240 {
            clip.values[f * cc + 9] += 40.0;
        }
        let before = clip.values.clone();
        assert_eq!(spread(&mut clip, 1, 120), None);
        assert_eq!(clip.values, before);
        // Too near the clip's end for the spread to fit.
        assert_eq!(spread(&mut leg(230), 1, 230), None);
    }
}
