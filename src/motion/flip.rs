//! Rotation flips in the source motion, found and repaired at ingest, limb by limb.
//!
//! Some mocap solves flip a limb to another solution for a few frames: in the CMU modern-dance
//! clips (subject 05) the right thigh turns 180° about itself from one 120 fps frame to the
//! next, the foot turns back by 90–160° to keep the toes near where they were, and a few frames
//! later both turn back (CMU 05_18, frames 1293–1295: the knee jumps by half the thigh's length
//! and back). Seen in positions the jump is small (the key points move 4–8× the clip's 95th
//! percentile of acceleration, under `glitch::SPIKE_RATIO`), but a dance that time-warps the
//! clip interpolates through it and shows a knee that swings around in a frame.
//!
//! No joint of a dancer turns by `FLIP_DEG` between two frames of a capture: at 30 fps that is
//! 2700°/s, at 120 fps 10 800°/s. Outside the flips, the largest frame-to-frame turn of such a
//! joint in the bundled library is 6–54° in 42 of its 46 clips (the salsa clips 61_* stay
//! under 1200°/s) and 69–90° in four (a foot or the neck, for one frame: left to the position
//! detector). So a step of that size is a flip, and a return within `glitch::MAX_GLITCH_S`, or
//! one that brings the limb back within `MAX_EXCURSION_S`, closes it. Only joints whose
//! rotation moves one of the body's key points are looked at: finger and thumb channels of the
//! CMU clips flip by 180° all the time and move nothing that the measures or a viewer see.
//!
//! A flip is repaired on its limb only (the topmost joint that turned by at least half of
//! `FLIP_DEG` in the same frame, and every joint below it; where that is the root, the whole
//! body turned and the position detector, which sees that, is left to repair it): the frames between the flip and
//! its return, and `glitch::MARGIN_S` on either side, get `glitch::repair`'s quintic Hermite
//! curve from the good frames beyond; the rest of the body keeps its captured motion. A flip
//! without a return is a step that stays: a curve from one solution to the other would swing
//! the limb round, so `motion::pole` spreads it where the limb's end stays put (the knee turned
//! round the hip–ankle line), and elsewhere only its frame is replaced.

use glam::DQuat;
use serde::{Deserialize, Serialize};

use super::fk::FkPlan;
use super::Clip;

/// A joint's local rotation turning by more than this from one frame to the next is a flip.
pub const FLIP_DEG: f64 = 90.0;
/// A flip and a return this far apart are still one excursion (CMU 60_06 holds the neck
/// turned for 0.67 s); further apart, each is a step of its own.
pub const MAX_EXCURSION_S: f64 = 0.75;

/// The limb a flip was repaired on, and how far its joint turned.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Flip {
    /// Name of the limb's topmost joint: it and the joints below it were replaced.
    pub joint: String,
    /// The largest frame-to-frame turn of a joint in the stretch, degrees.
    pub degrees: f64,
    /// A step (a flip without a return) spread round the line from the limb's top joint to
    /// its end (`motion::pole`); the repair's frames are the spread's.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub spread: bool,
}

/// One stretch of one limb to replace: frames `start..=end` of the joints below `limb`.
#[derive(Debug, Clone, PartialEq)]
pub struct LimbStretch {
    pub limb: usize,
    pub start: usize,
    pub end: usize,
    pub degrees: f64,
    /// A flip without a return (a step that stays): `start == end`, its frame.
    pub step: bool,
}

/// One flip: the frame it lands on (the first frame after the turn), its limb and its size.
#[derive(Debug, Clone, Copy)]
struct Turn {
    frame: usize,
    limb: usize,
    degrees: f64,
}

/// The angle between two rotations, degrees.
fn angle_deg(a: DQuat, b: DQuat) -> f64 {
    let d = a.inverse() * b;
    (2.0 * d.w.abs().min(1.0).acos()).to_degrees()
}

/// Joints whose rotation moves at least one of `points` (indices into joint positions
/// followed by End Site positions, as `fk::clip_points_m` gives them): the owner of an End
/// Site and every ancestor of a point.
pub fn movers(clip: &Clip, points: &[usize]) -> Vec<bool> {
    let joints = &clip.skeleton.joints;
    let n = joints.len();
    let owners: Vec<usize> = (0..n).filter(|&j| joints[j].end_site.is_some()).collect();
    let mut out = vec![false; n];
    for &p in points {
        let mut up = if p >= n {
            owners.get(p - n).copied()
        } else {
            joints[p].parent
        };
        while let Some(j) = up {
            out[j] = true;
            up = joints[j].parent;
        }
    }
    out
}

/// Every flip of the joints `movers` from frame `first` on, as the stretches of limbs to
/// replace, sorted by limb and start; nested limbs whose stretches overlap are one stretch of
/// the outer limb.
pub fn find(clip: &Clip, movers: &[bool], first: usize) -> Vec<LimbStretch> {
    let n = clip.frame_count();
    let plan = FkPlan::new(&clip.skeleton);
    let joints = &clip.skeleton.joints;
    let turns_joint: Vec<bool> = joints
        .iter()
        .map(|j| {
            j.channels.iter().any(|c| {
                matches!(
                    c,
                    super::Channel::Xrotation
                        | super::Channel::Yrotation
                        | super::Channel::Zrotation
                )
            })
        })
        .collect();
    let cc = clip.channel_count();
    let rotations = |f: usize| -> Vec<DQuat> {
        let frame = &clip.values[f * cc..(f + 1) * cc];
        (0..joints.len()).map(|j| plan.local(frame, j).1).collect()
    };
    let mut turns: Vec<Turn> = Vec::new();
    let mut whole_body: Vec<usize> = Vec::new();
    if n < 3 {
        return Vec::new();
    }
    let mut before = rotations(first.min(n - 1).max(1) - 1);
    for f in first.max(1)..n {
        let now = rotations(f);
        let step: Vec<f64> = (0..joints.len())
            .map(|j| {
                if turns_joint[j] {
                    angle_deg(before[j], now[j])
                } else {
                    0.0
                }
            })
            .collect();
        for j in (0..joints.len()).filter(|&j| movers[j] && step[j] > FLIP_DEG) {
            // The limb: the topmost joint above j that turned by half as much in this frame
            // (a thigh's flip can come with the pelvis turning too, as in CMU 60_15).
            let mut limb = j;
            let mut up = joints[j].parent;
            while let Some(p) = up {
                if step[p] >= FLIP_DEG / 2.0 {
                    limb = p;
                }
                up = joints[p].parent;
            }
            // A flip of the whole body (the root turning with its children) moves every key
            // point relative to the root: the position detector sees it (22–33× in CMU 60_08
            // and 60_15) and repairs it with the margins it needs.
            if joints[limb].parent.is_none() {
                whole_body.push(f);
                continue;
            }
            match turns.iter_mut().find(|t| t.frame == f && t.limb == limb) {
                Some(t) => t.degrees = t.degrees.max(step[j]),
                None => turns.push(Turn {
                    frame: f,
                    limb,
                    degrees: step[j],
                }),
            }
        }
        before = now;
    }
    let root_rotation = |f: usize, limb: usize| {
        let frame = &clip.values[f * cc..(f + 1) * cc];
        plan.local(frame, limb).1
    };
    // A limb's flip close to one of the whole body is part of it (60_08's spine turns back
    // four frames after the pelvis flips): left to the position detector too.
    let near = ((super::glitch::MAX_GLITCH_S * clip.fps()).round() as usize).max(3);
    turns.retain(|t| !whole_body.iter().any(|&w| w.abs_diff(t.frame) <= near));
    stretches(clip, turns, root_rotation)
}

/// Flips of one limb no more than `MAX_GLITCH_S` apart are one excursion, and so is a later
/// one within `MAX_EXCURSION_S` that brings the limb back (nearer to its rotation before the
/// excursion than to the frame before it): the frames from the first flip to the last return
/// are replaced, widened by `MARGIN_S` on each side. A flip without a return is a step that
/// stays: only its frame is replaced.
fn stretches(
    clip: &Clip,
    mut turns: Vec<Turn>,
    rotation: impl Fn(usize, usize) -> DQuat,
) -> Vec<LimbStretch> {
    let n = clip.frame_count();
    let fps = clip.fps();
    let max_gap = ((super::glitch::MAX_GLITCH_S * fps).round() as usize).max(3);
    let max_excursion = ((MAX_EXCURSION_S * fps).round() as usize).max(max_gap);
    let returns = |first: usize, back: usize, limb: usize| {
        let before = rotation(first - 1, limb);
        let after = rotation(back, limb);
        angle_deg(before, after) < angle_deg(rotation(back - 1, limb), after)
    };
    let margin = ((super::glitch::MARGIN_S * fps).round() as usize).max(1);
    turns.sort_by_key(|t| (t.limb, t.frame));
    let mut out: Vec<LimbStretch> = Vec::new();
    let mut i = 0;
    while i < turns.len() {
        let mut k = i;
        while k + 1 < turns.len()
            && turns[k + 1].limb == turns[i].limb
            && (turns[k + 1].frame - turns[k].frame <= max_gap
                || (turns[k + 1].frame - turns[i].frame <= max_excursion
                    && returns(turns[i].frame, turns[k + 1].frame, turns[i].limb)))
        {
            k += 1;
        }
        // The excursion ends on the last flip that brings the limb back; flips after it
        // start the next one.
        while k > i && !returns(turns[i].frame, turns[k].frame, turns[i].limb) {
            k -= 1;
        }
        let degrees = turns[i..=k].iter().fold(0.0f64, |m, t| m.max(t.degrees));
        let step = k == i;
        let (start, end) = if !step {
            // Widened by the margin as a detected glitch is: the frames next to a flip are
            // often shaken too (CMU 60_08 turns 20–26° a frame at 60 fps around its flips).
            // The return lands on frame `turns[k].frame`.
            (
                turns[i].frame.saturating_sub(margin).max(1),
                (turns[k].frame + margin - 1).min(n - 1),
            )
        } else {
            // A step that stays: the limb holds the other solution from here on, and a
            // curve from one to the other would swing it round (a thigh turning 180° with
            // the knee bent sweeps the foot through a cone). `motion::pole` spreads it
            // where the limb's end stays put; elsewhere only the frame of the step is
            // replaced, so the jump is spread over two frames.
            (turns[i].frame, turns[i].frame)
        };
        out.push(LimbStretch {
            limb: turns[i].limb,
            start,
            end,
            degrees,
            step,
        });
        i = k + 1;
    }
    nest(clip, out)
}

/// Stretches of nested limbs that overlap (or touch) become one stretch of the outer limb,
/// so that no curve ends on frames another curve replaces.
fn nest(clip: &Clip, mut s: Vec<LimbStretch>) -> Vec<LimbStretch> {
    let joints = &clip.skeleton.joints;
    let inside = |inner: usize, outer: usize| {
        let mut j = Some(inner);
        while let Some(x) = j {
            if x == outer {
                return true;
            }
            j = joints[x].parent;
        }
        false
    };
    loop {
        let mut merged = false;
        'outer: for a in 0..s.len() {
            for b in 0..s.len() {
                if a == b {
                    continue;
                }
                let (x, y) = (&s[a], &s[b]);
                let overlap = x.start <= y.end + 1 && y.start <= x.end + 1;
                if overlap && inside(y.limb, x.limb) {
                    let joined = LimbStretch {
                        limb: x.limb,
                        start: x.start.min(y.start),
                        end: x.end.max(y.end),
                        degrees: x.degrees.max(y.degrees),
                        step: false,
                    };
                    s[a] = joined;
                    s.remove(b);
                    merged = true;
                    break 'outer;
                }
            }
        }
        if !merged {
            break;
        }
    }
    s.sort_by_key(|x| (x.start, x.limb));
    s
}

/// The limb of `root`: it and every joint below it.
pub fn limb_mask(clip: &Clip, root: usize) -> Vec<bool> {
    let joints = &clip.skeleton.joints;
    let mut mask = vec![false; joints.len()];
    // Joints come in BVH order, parents before children.
    for j in 0..joints.len() {
        mask[j] = j == root || joints[j].parent.is_some_and(|p| mask[p]);
    }
    mask
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::parse_bvh;

    /// A three-joint chain at 120 fps: the root turns steadily (a spin at `spin` °/s), the
    /// thigh swings; `flip` frames hold the thigh turned by 180° about its own axis.
    fn chain(spin: f64, flip: &[usize]) -> Clip {
        let mut s = String::from(
            "HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\nCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n\
             JOINT Thigh\n{\nOFFSET 0 -1 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n\
             JOINT Shin\n{\nOFFSET 0 -1 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n\
             End Site\n{\nOFFSET 0 -1 0\n}\n}\n}\n}\nMOTION\nFrames: 240\nFrame Time: 0.00833333\n",
        );
        for f in 0..240 {
            let t = f as f64 / 120.0;
            let twist = if flip.contains(&f) { 180.0 } else { 0.0 };
            s += &format!(
                "0 1 0 0 0 {:.4} {:.4} 0 {:.4} 20 0 0\n",
                spin * t,
                30.0 * (4.0 * t).sin(),
                twist
            );
        }
        parse_bvh(s.as_bytes()).unwrap()
    }

    /// Find the chain's flips and repair the first on its limb, as ingest does.
    fn repair_first(clip: &mut Clip) -> LimbStretch {
        let s = find(clip, &[true, true, true], 0).remove(0);
        let mask = limb_mask(clip, s.limb);
        crate::motion::glitch::repair_joints(
            clip,
            s.start,
            s.end,
            &[(s.start, s.end)],
            Some(&mask),
        );
        s
    }

    #[test]
    fn a_flip_and_its_return_are_one_stretch_of_the_limb() {
        let clip = chain(0.0, &[100, 101, 102]);
        let movers = movers(&clip, &[2, 3]);
        assert_eq!(movers, vec![true, true, true]);
        let found = find(&clip, &movers, 0);
        assert_eq!(found.len(), 1, "{found:?}");
        // The excursion and 0.1 s (12 frames) on each side.
        assert_eq!((found[0].limb, found[0].start, found[0].end), (1, 88, 114));
        assert!(found[0].degrees > 170.0);
        assert_eq!(limb_mask(&clip, 1), vec![false, true, true]);
    }

    #[test]
    fn a_fast_spin_is_not_a_flip_and_a_lone_flip_is_a_step() {
        // Three turns a second of the whole body: 9° a frame at 120 fps.
        assert!(find(&chain(1080.0, &[]), &[true, true, true], 0).is_empty());
        // The whole body turning 180° for a frame is the position detector's (it sees it),
        // and so is a limb's flip next to it.
        let mut body = chain(0.0, &[]);
        let cc = body.channel_count();
        body.values[60 * cc + 5] += 180.0;
        body.values[62 * cc + 8] += 180.0;
        assert!(find(&body, &[true, true, true], 0).is_empty());
        let held: Vec<usize> = (150..240).collect();
        let found = find(&chain(0.0, &held), &[true, true, true], 0);
        assert_eq!(found.len(), 1, "{found:?}");
        // Only the frame of the step: a curve to the other solution would swing the limb.
        assert_eq!((found[0].start, found[0].end), (150, 150));
    }

    #[test]
    fn a_repair_on_a_limb_leaves_the_rest_of_the_body_as_captured() {
        let mut clip = chain(1080.0, &[100, 101, 102]);
        let before = clip.clone();
        let s = repair_first(&mut clip);
        let cc = clip.channel_count();
        for f in s.start..=s.end {
            let (new, old) = (&clip.values[f * cc..][..cc], &before.values[f * cc..][..cc]);
            // The root's six channels are untouched; the thigh's twist is gone.
            assert_eq!(new[..6], old[..6], "frame {f}");
            assert!(new[8].abs() < 1.0, "frame {f}: thigh twist {}", new[8]);
        }
        assert!(find(&clip, &[true, true, true], 0).is_empty());
    }

    #[test]
    fn a_limb_repair_turns_the_limb_in_the_world_past_a_twitching_parent() {
        // Over the flip the pelvis twitches by 9° and the captured thigh turns back to keep
        // the leg where it was (as CMU 05_19 does at frame 422): the repaired leg must not
        // take the twitch on.
        let mut clip = chain(0.0, &[100, 101, 102]);
        let cc = clip.channel_count();
        for f in 99..=103 {
            clip.values[f * cc + 3] += 9.0; // the root's Zrotation
            clip.values[f * cc + 6] -= 9.0; // the thigh's Zrotation
        }
        repair_first(&mut clip);
        let plan = FkPlan::new(&clip.skeleton);
        // The foot seen from the hip (the hip itself moves with the pelvis, which the repair
        // keeps as captured).
        let foot = |c: &Clip, f: usize| {
            let p = plan.pose_points(c.frame(f), 1.0, &mut Vec::new());
            p[3] - p[1]
        };
        let clean = chain(0.0, &[]);
        let jolt = |c: &Clip| {
            (80..=120)
                .map(|f| (foot(c, f + 1) - 2.0 * foot(c, f) + foot(c, f - 1)).length())
                .fold(0.0, f64::max)
        };
        // The foot's largest second difference stays within a few times the clean swing's
        // (a curve relative to the twitching pelvis gives ~0.3 units, the twitch's sweep).
        let (got, swing) = (jolt(&clip), jolt(&clean));
        assert!(got < 3.0 * swing + 1e-3, "{got} vs {swing}");
    }

    #[test]
    fn nested_limbs_are_repaired_as_the_outer_one() {
        let clip = chain(0.0, &[]);
        let s = |limb, start, end| LimbStretch {
            limb,
            start,
            end,
            degrees: 100.0,
            step: false,
        };
        let out = nest(&clip, vec![s(2, 50, 53), s(1, 52, 60), s(2, 90, 91)]);
        assert_eq!(
            out.iter()
                .map(|x| (x.limb, x.start, x.end))
                .collect::<Vec<_>>(),
            vec![(1, 50, 60), (2, 90, 91)]
        );
    }
}
