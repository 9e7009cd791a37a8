//! One-frame pose jumps in the source motion, found and repaired at ingest.
//!
//! Optical mocap sometimes swaps or loses markers for a frame or two: a limb jumps away
//! and back. Played in a dance, that is a visible pop. A glitch shows as a spike of the
//! summed root-relative joint acceleration
//! `A(t) = Σ_j ‖r_j(t+1) − 2·r_j(t) + r_j(t−1)‖`, `r_j = p_j − p_root`, summed over the
//! body's 16 key points (pelvis, chest, neck, head, shoulders, elbows, wrists, knees,
//! ankles, toes: `BodyMap::key_points`) rather than every joint, so that a skeleton with
//! many spine, finger or face joints (43 in the DAZ rigs) does not dilute a limb's jump,
//! far above the clip's own 95th percentile, over a short stretch of frames; real dance
//! accelerations spread over many frames and stay within a few times that percentile.
//! A glitch is repaired by a cubic Hermite curve of every joint's local transform (rotations
//! as rotation vectors) from the last good frame before it to the first good one after, with
//! the velocities of the good frames (`repair`).

use glam::{DQuat, DVec3};
use serde::{Deserialize, Serialize};

use super::fk::FkPlan;
use super::rotation::write_local;
use super::Clip;

/// A spike this many times the clip's 95th percentile of `A(t)` is a glitch. Clean CMU
/// dance peaks at ≤ 9×, marker swaps at 11–31× (measured with `A(t)` over every joint of
/// the 31-joint CMU skeleton, whose joints are nearly the key points; over the key points
/// the bundled library's detections are the same but for one of 17 clips:
/// docs/motion-features.md).
pub const SPIKE_RATIO: f64 = 10.0;
/// A spike lasting longer than this is fast motion, not a glitch.
pub const MAX_GLITCH_S: f64 = 0.15;

/// One repaired stretch of a clip.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Repair {
    /// First and last frame of the detected stretch (inclusive); the repair also replaces
    /// `MARGIN_S` on each side of a detected one.
    pub start: usize,
    pub end: usize,
    /// Peak `A(t)` over the clip's 95th percentile (0 for ranges given by the manifest).
    pub peak_ratio: f64,
    /// For a rotation flip (`motion::flip`): the limb that was replaced, the rest of the
    /// body kept as captured.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub flip: Option<super::flip::Flip>,
}

/// Summed root-relative acceleration per frame (entries 0 and n−1 are 0).
fn relative_acceleration(points: &[Vec<DVec3>], joints: &[usize]) -> Vec<f64> {
    let n = points.len();
    let mut a = vec![0.0; n];
    for t in 1..n.saturating_sub(1) {
        let (p0, p1, p2) = (&points[t - 1], &points[t], &points[t + 1]);
        a[t] = joints
            .iter()
            .map(|&j| {
                let r0 = p0[j] - p0[0];
                let r1 = p1[j] - p1[0];
                let r2 = p2[j] - p2[0];
                (r2 - 2.0 * r1 + r0).length()
            })
            .sum();
    }
    a
}

fn percentile(mut v: Vec<f64>, q: f64) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * q).round() as usize]
}

/// Stretches of frames (inclusive) that hold a glitch, from frame `first` on; `A(t)` sums
/// the points `joints` of each frame.
pub fn detect(points: &[Vec<DVec3>], joints: &[usize], fps: f64, first: usize) -> Vec<Repair> {
    let a = relative_acceleration(points, joints);
    let n = a.len();
    if n < 5 || first + 3 >= n {
        return Vec::new();
    }
    let scale = percentile(a[first..].to_vec(), 0.95);
    if scale <= 0.0 {
        return Vec::new();
    }
    let max_len = ((MAX_GLITCH_S * fps).round() as usize).max(3);
    let mut out: Vec<Repair> = Vec::new();
    let mut t = first.max(1);
    while t < n - 1 {
        if a[t] / scale <= SPIKE_RATIO {
            t += 1;
            continue;
        }
        // The spike's extent: frames above a third of the threshold, gaps of one allowed.
        let low = SPIKE_RATIO / 3.0;
        let (mut s, mut e) = (t, t);
        while s > first.max(1) && a[s - 1] / scale > low {
            s -= 1;
        }
        while e + 2 < n && (a[e + 1] / scale > low || a[e + 2] / scale > SPIKE_RATIO) {
            e += 1;
        }
        let peak = a[s..=e].iter().fold(0.0f64, |m, v| m.max(*v)) / scale;
        t = e + 1;
        if e - s + 1 > max_len + 2 {
            continue; // long: real fast motion
        }
        // A displaced frame f shows in the second difference at f−1, f and f+1; a
        // marker swap often shakes the frames around it too. Replace the whole stretch.
        if s == 0 || e + 1 >= n {
            continue;
        }
        out.push(Repair {
            start: s,
            end: e,
            peak_ratio: peak,
            flip: None,
        });
    }
    out
}

/// Replace frames `start..=end` of `clip` by a quintic Hermite curve of each joint's local
/// transform from frame `start − 1` to frame `end + 1`, with the velocities and
/// accelerations of the good frames on either side, so the motion goes through the gap
/// without a kink or a jolt (rotations as rotation vectors relative to the frame before
/// the gap). Frames inside `skip` (other stretches being repaired) are left out of the
/// ends' fits. Ranges touching the clip's ends hold the nearest good frame.
pub fn repair(clip: &mut Clip, start: usize, end: usize, skip: &[(usize, usize)]) {
    repair_joints(clip, start, end, skip, None);
}

/// `repair` of the joints `only` marks (every joint when `None`); the others keep their
/// channel values, and the top joint of the marked limb is curved against a steady
/// reference in the world rather than against its parent (`Basis`).
pub fn repair_joints(
    clip: &mut Clip,
    start: usize,
    end: usize,
    skip: &[(usize, usize)],
    only: Option<&[bool]>,
) {
    let n = clip.frame_count();
    if n < 2 || start > end || start >= n {
        return;
    }
    let end = end.min(n - 1);
    let plan = FkPlan::new(&clip.skeleton);
    let cc = clip.channel_count();
    let frame = |values: &[f64], f: usize| values[f * cc..(f + 1) * cc].to_vec();
    let (a, b) = match (start.checked_sub(1), (end + 1 < n).then_some(end + 1)) {
        (Some(a), Some(b)) => (a, b),
        (Some(a), None) => (a, a),
        (None, Some(b)) => (b, b),
        (None, None) => return,
    };
    let fa = frame(&clip.values, a);
    let starts = clip.skeleton.channel_starts();
    let keep = |j: usize| only.is_some_and(|m| !m[j]);
    if a == b {
        for f in start..=end {
            for (j, joint) in clip.skeleton.joints.iter().enumerate() {
                if !keep(j) {
                    let range = starts[j]..starts[j] + joint.channels.len();
                    clip.values[f * cc + range.start..f * cc + range.end]
                        .copy_from_slice(&fa[range]);
                }
            }
        }
        return;
    }
    // Each end's velocity and acceleration from a least-squares quadratic over the good
    // frames beyond it (`END_FIT_S`): mocap is noisy frame to frame, and the curve's
    // acceleration terms grow with the gap's length squared.
    let k = ((END_FIT_S * clip.fps()).round() as usize).max(2) + 1;
    let good = |f: usize| !skip.iter().any(|&(s, e)| f >= s && f <= e);
    let (xa, xb) = (
        fit_frames(a, k, good, |f, i| f.checked_sub(i)),
        fit_frames(b, k, good, |f, i| (f + i < n).then_some(f + i)),
    );
    let (fit_a, fit_b) = (EndFit::new(&xa), EndFit::new(&xb));
    let before: Vec<Vec<f64>> = xa
        .iter()
        .map(|&x| frame(&clip.values, a - x as usize))
        .collect();
    let after: Vec<Vec<f64>> = xb
        .iter()
        .map(|&x| frame(&clip.values, b + x as usize))
        .collect();
    let h = (b - a).max(1) as f64;
    let joints = clip.skeleton.joints.len();
    let values = &clip.values;
    let bases: Vec<Basis> = (0..joints)
        .map(|j| match clip.skeleton.joints[j].parent {
            Some(p) if only.is_some() && !keep(j) && keep(p) => {
                Basis::steady(&plan, (a..=b).map(|f| frame(values, f)), p)
            }
            _ => Basis::Parent,
        })
        .collect();
    // Per joint: both ends as (value, velocity, acceleration) of the translation and of the
    // rotation vector relative to the rotation at `a` (small across a short gap).
    let at_a: Vec<DQuat> = (0..joints)
        .map(|j| bases[j].rotation(&plan, &before[0], j, 0.0))
        .collect();
    let ends: Vec<[End; 4]> = (0..joints)
        .map(|j| {
            let turn = |v: &[f64], x: f64| bases[j].rotation(&plan, v, j, x / h);
            let qa = at_a[j];
            let rel = |q: DQuat| {
                let d = qa.inverse() * q;
                let d = if d.w < 0.0 { -d } else { d };
                d.to_scaled_axis()
            };
            let side = |frames: &[Vec<f64>], xs: &[f64], fit: &EndFit| {
                let (t, r): (Vec<DVec3>, Vec<DVec3>) = frames
                    .iter()
                    .zip(xs)
                    .map(|(f, &x)| (plan.local(f, j).0, rel(turn(f, x))))
                    .unzip();
                (fit.end(&t), fit.end(&r))
            };
            let before_x: Vec<f64> = xa.iter().map(|x| -x).collect();
            let after_x: Vec<f64> = xb.iter().map(|x| h + x).collect();
            let (ta, ra) = side(&before, &before_x, &fit_a);
            let (tb, rb) = side(&after, &after_x, &fit_b);
            [ta.backward(), tb, ra.backward(), rb]
        })
        .collect();
    for f in start..=end {
        let w = QuinticHermite::at((f - a) as f64 / h);
        let mut out = frame(&clip.values, f);
        for (j, joint) in clip.skeleton.joints.iter().enumerate() {
            if keep(j) {
                continue;
            }
            let [ta, tb, ra, rb] = &ends[j];
            let t = w.curve(ta, tb, h);
            let q = at_a[j] * DQuat::from_scaled_axis(w.curve(ra, rb, h));
            let q = bases[j].local(&plan, &out, (f - a) as f64 / h, q);
            let range = starts[j]..starts[j] + joint.channels.len();
            write_local(&joint.channels, t, q, &mut out[range]);
        }
        clip.values[f * cc..(f + 1) * cc].copy_from_slice(&out);
    }
}

/// What a repaired joint's rotation is measured against for its curve.
///
/// Every joint of a whole-body repair, and every joint below the top of a limb repaired on
/// its own, against its parent, which is on a curve too. The top joint of such a limb
/// (whose parent keeps its captured motion) against a reference that turns at a steady
/// rate from the parent's world rotation at the gap's start to that at its end: where the
/// parent twitches with the glitch (CMU 05_19 turns the pelvis by 9° in one 120 fps frame
/// where the thigh flips, and the captured thigh turned back to keep the leg in place) a
/// curve relative to the parent would carry the twitch out to the foot; against the
/// steady reference the limb goes smoothly through the gap in the world. A parent that
/// turns by more than `MAX_STEADY_TURN` over the gap (a fast spin) keeps the curve
/// relative to itself: the reference would be ambiguous.
enum Basis {
    Parent,
    Steady {
        parent: usize,
        /// The parent's world rotation at the gap's start.
        start: DQuat,
        /// Its turn over the gap, as a rotation vector.
        turn: DVec3,
    },
}

/// The largest turn of a limb's parent over a repaired gap for the limb's curve to follow
/// a steady reference (radians, summed frame to frame).
const MAX_STEADY_TURN: f64 = 2.6;

impl Basis {
    /// The reference for a limb's top joint whose kept parent is `parent`, from the gap's
    /// frames (its two good ends included).
    fn steady(plan: &FkPlan, gap: impl Iterator<Item = Vec<f64>>, parent: usize) -> Basis {
        let turns: Vec<DQuat> = gap.map(|v| plan.world_rotation(&v, parent)).collect();
        let (Some(&start), Some(&end)) = (turns.first(), turns.last()) else {
            return Basis::Parent;
        };
        let path: f64 = turns.windows(2).map(|w| w[0].angle_between(w[1])).sum();
        if path >= MAX_STEADY_TURN {
            return Basis::Parent;
        }
        let d = start.inverse() * end;
        let d = if d.w < 0.0 { -d } else { d };
        Basis::Steady {
            parent,
            start,
            turn: d.to_scaled_axis(),
        }
    }

    /// The reference at `x` (0 at the gap's start, 1 at its end, beyond for the ends' fits).
    fn reference(start: DQuat, turn: DVec3, x: f64) -> DQuat {
        start * DQuat::from_scaled_axis(turn * x)
    }

    /// Joint `j`'s rotation in frame `values` (at `x`), measured against this basis.
    fn rotation(&self, plan: &FkPlan, values: &[f64], j: usize, x: f64) -> DQuat {
        let local = plan.local(values, j).1;
        match *self {
            Basis::Parent => local,
            Basis::Steady {
                parent,
                start,
                turn,
            } => {
                Self::reference(start, turn, x).inverse()
                    * plan.world_rotation(values, parent)
                    * local
            }
        }
    }

    /// Back from this basis to the joint's local rotation in frame `values` (at `x`),
    /// whose parent is as captured.
    fn local(&self, plan: &FkPlan, values: &[f64], x: f64, q: DQuat) -> DQuat {
        match *self {
            Basis::Parent => q,
            Basis::Steady {
                parent,
                start,
                turn,
            } => {
                plan.world_rotation(values, parent).inverse() * Self::reference(start, turn, x) * q
            }
        }
    }
}

/// Distances (in frames, from `end` outwards, `step(end, i)` being the frame `i` away)
/// of up to `k` good frames for an end's fit: `end` itself and then those `good` says, no
/// further than `4k`; where fewer than three are found, the nearest frames whatever
/// they hold.
fn fit_frames(
    end: usize,
    k: usize,
    good: impl Fn(usize) -> bool,
    step: impl Fn(usize, usize) -> Option<usize>,
) -> Vec<f64> {
    let mut xs = vec![0.0];
    for i in 1..=4 * k {
        if xs.len() == k {
            break;
        }
        match step(end, i) {
            Some(f) if good(f) => xs.push(i as f64),
            Some(_) => {}
            None => break,
        }
    }
    if xs.len() < 3 {
        xs = (0..k)
            .map_while(|i| step(end, i).map(|_| i as f64))
            .collect();
    }
    xs
}

/// The six quintic Hermite basis weights at `s ∈ [0, 1]`: value, first and second
/// derivative at each end (docs/motion-features.md).
#[derive(Debug, Clone, Copy)]
struct QuinticHermite([f64; 6]);

impl QuinticHermite {
    fn at(s: f64) -> Self {
        let (s2, s3) = (s * s, s * s * s);
        let (s4, s5) = (s3 * s, s3 * s2);
        QuinticHermite([
            1.0 - 10.0 * s3 + 15.0 * s4 - 6.0 * s5,
            s - 6.0 * s3 + 8.0 * s4 - 3.0 * s5,
            0.5 * s2 - 1.5 * s3 + 1.5 * s4 - 0.5 * s5,
            0.5 * s3 - s4 + 0.5 * s5,
            -4.0 * s3 + 7.0 * s4 - 3.0 * s5,
            10.0 * s3 - 15.0 * s4 + 6.0 * s5,
        ])
    }

    /// The curve from end `a` to end `b` over `h` frames (derivatives per frame, in the
    /// direction of increasing frames).
    fn curve(&self, a: &End, b: &End, h: f64) -> DVec3 {
        let w = &self.0;
        a.value * w[0]
            + a.velocity * (h * w[1])
            + a.acceleration * (h * h * w[2])
            + b.acceleration * (h * h * w[3])
            + b.velocity * (h * w[4])
            + b.value * w[5]
    }
}

/// Seconds of good motion each side of a repair whose quadratic fit gives that end's
/// velocity and acceleration.
const END_FIT_S: f64 = 0.1;

/// One end of a repaired stretch: the good frame's value, velocity and acceleration.
#[derive(Debug, Clone, Copy)]
struct End {
    value: DVec3,
    velocity: DVec3,
    acceleration: DVec3,
}

impl End {
    /// The same end seen from the other side: a fit over frames `a, a−1, …` measures its
    /// velocity towards earlier frames.
    fn backward(self) -> End {
        End {
            velocity: -self.velocity,
            ..self
        }
    }
}

/// Least-squares quadratic `c0 + c1·x + c2·x²` through samples at the given `x ≥ 0`
/// (frames moving away from the gap, `x = 0` the end): the weights that give `c1` and
/// `2·c2` from them. Fewer than three samples fit a line (one: a constant).
struct EndFit {
    velocity: Vec<f64>,
    acceleration: Vec<f64>,
}

impl EndFit {
    fn new(xs: &[f64]) -> Self {
        let k = xs.len();
        if k < 3 {
            // A line through two samples, or nothing to fit.
            let velocity = if k == 2 {
                let d = xs[1] - xs[0];
                vec![-1.0 / d, 1.0 / d]
            } else {
                vec![0.0; k]
            };
            return EndFit {
                velocity,
                acceleration: vec![0.0; k],
            };
        }
        let basis = |x: f64| DVec3::new(1.0, x, x * x);
        let mut m = glam::DMat3::ZERO;
        for &x in xs {
            let v = basis(x);
            m += glam::DMat3::from_cols(v * v.x, v * v.y, v * v.z);
        }
        let inv = m.inverse();
        let (velocity, acceleration) = xs
            .iter()
            .map(|&x| {
                let c = inv * basis(x);
                (c.y, 2.0 * c.z)
            })
            .unzip();
        EndFit {
            velocity,
            acceleration,
        }
    }

    /// The end at the first sample: its own value, the fit's derivatives.
    fn end(&self, samples: &[DVec3]) -> End {
        let dot = |w: &[f64]| samples.iter().zip(w).map(|(p, w)| *p * *w).sum::<DVec3>();
        End {
            value: samples[0],
            velocity: dot(&self.velocity),
            acceleration: dot(&self.acceleration),
        }
    }
}

/// Find and repair every glitch of `clip` (plus the `known` inclusive ranges, e.g. from a
/// library manifest), returning what was replaced. `points` are the clip's joint positions
/// before the repair; `joints` the points `A(t)` sums (the body's key points).
pub fn repair_clip(
    clip: &mut Clip,
    points: &[Vec<DVec3>],
    first: usize,
    known: &[(usize, usize)],
    unit_m: f64,
    joints: &[usize],
) -> Vec<Repair> {
    let fps = clip.fps();
    // Flips first, limb by limb: the position detector below then sees the repaired limbs.
    let flips = repair_flips(clip, points, first, joints);
    let repaired;
    let points = if flips.is_empty() {
        points
    } else {
        repaired = super::fk::clip_points_m(clip, unit_m);
        &repaired[..]
    };
    let mut found = detect(points, joints, fps, first);
    for &(s, e) in known {
        let covered = |r: &Repair| r.start <= e && r.end >= s;
        if !found.iter().chain(&flips).any(covered) {
            found.push(Repair {
                start: s,
                end: e,
                peak_ratio: 0.0,
                flip: None,
            });
        }
    }
    found.sort_by_key(|r| r.start);
    // Detected stretches are widened by `MARGIN_S` each side: the frames next to a jump are
    // often shaken too, and where the pose jumps and stays (a step, as in CMU 60_15 at
    // frame 733, rather than a jump and back) the curve needs room to spread the step.
    let margin_frames = (MARGIN_S * fps).round() as usize;
    let detected: Vec<(usize, usize)> = found
        .iter()
        .filter(|r| r.peak_ratio > 0.0)
        .map(|r| {
            (
                r.start.saturating_sub(margin_frames).max(1),
                r.end + margin_frames,
            )
        })
        .collect();
    // Detected stretches a margin apart or less are one repair: a curve ending on a few
    // good frames squeezed between two repairs takes its velocity and acceleration from
    // them, and the jolt where the curves meet shows in a dance. Known ranges are repaired
    // as given (joined only where they touch), and every end's fit skips the frames of the
    // other repairs.
    let mut spans = merge_spans(detected, margin_frames);
    spans.extend(
        found
            .iter()
            .filter(|r| r.peak_ratio <= 0.0)
            .map(|r| (r.start.max(1), r.end)),
    );
    let spans = merge_spans(spans, 0);
    for &(s, e) in &spans {
        repair(clip, s, e, &spans);
    }
    // A repair can leave a smaller step at its edges: look again, a few times.
    for _ in 0..REPASSES {
        let again = detect(&super::fk::clip_points_m(clip, unit_m), joints, fps, first);
        if again.is_empty() {
            break;
        }
        let spans: Vec<(usize, usize)> = again
            .iter()
            .map(|r| (r.start.saturating_sub(1).max(1), r.end + 1))
            .collect();
        for &(s, e) in &spans {
            repair(clip, s, e, &spans);
        }
        found.extend(again);
    }
    found.extend(flips);
    found.sort_by_key(|r| (r.start, r.end));
    found
}

/// Find and repair the rotation flips of `clip` (`motion::flip`) on the limbs they happen
/// in; `points` are the clip's positions before, `joints` the key points.
fn repair_flips(
    clip: &mut Clip,
    points: &[Vec<DVec3>],
    first: usize,
    joints: &[usize],
) -> Vec<Repair> {
    use super::flip;
    let stretches = flip::find(clip, &flip::movers(clip, joints), first);
    if stretches.is_empty() {
        return Vec::new();
    }
    // Steps first, where `motion::pole` can spread them: the curves of the other
    // stretches then fit their ends on the spread motion.
    let stretches: Vec<flip::LimbStretch> = stretches
        .into_iter()
        .map(|s| match s.step {
            true => match super::pole::spread(clip, s.limb, s.start) {
                Some((start, end)) => flip::LimbStretch { start, end, ..s },
                None => s,
            },
            false => s,
        })
        .collect();
    let spans: Vec<(usize, usize)> = stretches.iter().map(|s| (s.start, s.end)).collect();
    for s in stretches.iter().filter(|s| !s.step || s.start == s.end) {
        let mask = flip::limb_mask(clip, s.limb);
        repair_joints(clip, s.start, s.end, &spans, Some(&mask));
    }
    // Reported like a detected glitch: how far the key points jumped, on the same scale.
    let a = relative_acceleration(points, joints);
    let scale = percentile(a[first.min(a.len())..].to_vec(), 0.95).max(f64::MIN_POSITIVE);
    stretches
        .iter()
        .map(|s| {
            let around = s.start.saturating_sub(1)..(s.end + 2).min(a.len());
            let peak = a[around].iter().fold(0.0f64, |m, v| m.max(*v)) / scale;
            Repair {
                start: s.start,
                end: s.end,
                // Positive, as for any detected repair, even where no key point moved.
                peak_ratio: peak.max(f64::MIN_POSITIVE),
                flip: Some(flip::Flip {
                    joint: clip.skeleton.joints[s.limb].name.clone(),
                    degrees: s.degrees,
                    spread: s.step && s.start < s.end,
                }),
            }
        })
        .collect()
}

/// Inclusive spans sorted by start, with those at most `gap` frames apart joined.
pub fn merge_spans(mut spans: Vec<(usize, usize)>, gap: usize) -> Vec<(usize, usize)> {
    spans.sort_unstable();
    let mut out: Vec<(usize, usize)> = Vec::with_capacity(spans.len());
    for (s, e) in spans {
        match out.last_mut() {
            Some(last) if s <= last.1 + gap + 1 => last.1 = last.1.max(e),
            _ => out.push((s, e)),
        }
    }
    out
}

/// Time added on each side of a detected glitch before it is repaired, s.
pub const MARGIN_S: f64 = 0.1;

/// Detection passes after the first repair.
const REPASSES: usize = 2;

#[cfg(test)]
mod tests {
    use super::*;

    fn track(n: usize, f: impl Fn(usize) -> Vec<DVec3>) -> Vec<Vec<DVec3>> {
        (0..n).map(f).collect()
    }

    /// An end fitted over 7 frames at `x`, going in `dir`.
    fn side(p: &dyn Fn(f64) -> DVec3, x: f64, dir: f64) -> End {
        let samples: Vec<DVec3> = (0..7).map(|i| p(x + dir * i as f64)).collect();
        let xs: Vec<f64> = (0..7).map(|i| i as f64).collect();
        EndFit::new(&xs).end(&samples)
    }

    #[test]
    fn the_quintic_curve_reproduces_a_quadratic_through_the_gap() {
        // A least-squares quadratic fit is exact on a quadratic, and so is a quintic Hermite
        // curve with exact ends: the repair of a uniformly accelerated motion is that motion.
        let p = |f: f64| DVec3::new(0.3 + 0.02 * f - 0.004 * f * f, 1.0 - 0.01 * f, 0.5 * f * f);
        let (a, b) = (10.0, 17.0);
        let h = b - a;
        for f in 10..=17 {
            let w = QuinticHermite::at((f as f64 - a) / h);
            let got = w.curve(&side(&p, a, -1.0).backward(), &side(&p, b, 1.0), h);
            assert!(
                (got - p(f as f64)).length() < 1e-9,
                "frame {f}: {got} vs {}",
                p(f as f64)
            );
        }
        // A cubic is not reproduced (the ends' accelerations differ from a quadratic's),
        // so the check above is not trivially true of any curve.
        let c = |f: f64| DVec3::splat(0.001 * f * f * f);
        let w = QuinticHermite::at(2.0 / h);
        let got = w.curve(&side(&c, a, -1.0).backward(), &side(&c, b, 1.0), h);
        assert!((got - c(12.0)).length() > 1e-6);
    }

    #[test]
    fn an_end_fit_skips_frames_being_repaired() {
        let good = |f: usize| f != 8 && f != 12;
        let back = fit_frames(10, 4, good, |f, i| f.checked_sub(i));
        assert_eq!(back, vec![0.0, 1.0, 3.0, 4.0]);
        let fwd = fit_frames(10, 4, good, |f, i| (f + i < 13).then_some(f + i));
        // Frames 11 and 12 only: 12 is bad, so too few good frames; the nearest are used.
        assert_eq!(fwd, vec![0.0, 1.0, 2.0]);
        // On a quadratic, a fit over uneven frames is still exact.
        let xs = [0.0, 1.0, 3.0, 4.0];
        let p = |x: f64| DVec3::splat(2.0 - 0.5 * x + 0.25 * x * x);
        let samples: Vec<DVec3> = xs.iter().map(|&x| p(x)).collect();
        let e = EndFit::new(&xs).end(&samples);
        assert!((e.velocity - DVec3::splat(-0.5)).length() < 1e-9, "{e:?}");
        assert!(
            (e.acceleration - DVec3::splat(0.5)).length() < 1e-9,
            "{e:?}"
        );
    }

    #[test]
    fn spans_a_margin_apart_are_one_repair() {
        let spans = vec![(20, 22), (1, 5), (8, 10), (4, 6)];
        assert_eq!(merge_spans(spans.clone(), 2), vec![(1, 10), (20, 22)]);
        assert_eq!(merge_spans(spans, 0), vec![(1, 6), (8, 10), (20, 22)]);
    }

    #[test]
    fn a_one_frame_jump_is_found_and_smooth_fast_motion_is_not() {
        let fps = 60.0;
        let smooth = |t: usize| {
            let x = t as f64 / fps;
            vec![
                DVec3::new(0.2 * x, 1.0, 0.0),
                DVec3::new(0.2 * x + 0.3 * (3.0 * x).sin(), 1.4, 0.1 * (5.0 * x).cos()),
                DVec3::new(0.2 * x - 0.3, 0.5 + 0.2 * (4.0 * x).sin(), 0.0),
            ]
        };
        let clean = track(600, smooth);
        assert!(detect(&clean, &[0, 1, 2], fps, 0).is_empty());
        let mut bad = clean.clone();
        bad[300][1].y += 0.4; // the arm jumps for one frame
        let found = detect(&bad, &[0, 1, 2], fps, 0);
        assert_eq!(found.len(), 1, "{found:?}");
        assert!(found[0].start <= 300 && found[0].end >= 300 && found[0].end - found[0].start <= 2);
        assert!(found[0].peak_ratio > SPIKE_RATIO);
        // Two displaced frames are one glitch of two frames.
        let mut bad2 = clean.clone();
        bad2[200][2].x += 0.3;
        bad2[201][2].x += 0.3;
        let found = detect(&bad2, &[0, 1, 2], fps, 0);
        assert_eq!(found.len(), 1, "{found:?}");
        assert!(found[0].start <= 200 && found[0].end >= 201 && found[0].end - found[0].start <= 3);
    }
}
