//! The 37 motion features of a segment (Kim et al. 2009): 9 dynamic and 28 postural.
//! Definitions, units and choices are documented in docs/motion-features.md.
//!
//! Input positions are in body-normalised metres (see [`super::units`]), so the features do not
//! depend on body size; rates are per second over a fixed ~30 Hz sampling, so they do not
//! depend on the frame rate.

use super::body::BodyMap;
use super::{MotionError, Skeleton};
use glam::DVec3;

pub const FEATURE_COUNT: usize = 37;

const NAMES: [&str; FEATURE_COUNT] = [
    "velocity_mean",
    "velocity_var",
    "velocity_range",
    "acceleration_mean",
    "acceleration_var",
    "acceleration_range",
    "direction_change_mean",
    "direction_change_var",
    "direction_change_range",
    "span_mean",
    "span_var",
    "span_range",
    "density",
    "density_var",
    "density_range",
    "arm_left_vertical_mean",
    "arm_left_vertical_var",
    "arm_left_vertical_range",
    "arm_left_horizontal_mean",
    "arm_left_horizontal_var",
    "arm_left_horizontal_range",
    "arm_left_sagittal_mean",
    "arm_left_sagittal_var",
    "arm_left_sagittal_range",
    "arm_right_vertical_mean",
    "arm_right_vertical_var",
    "arm_right_vertical_range",
    "arm_right_horizontal_mean",
    "arm_right_horizontal_var",
    "arm_right_horizontal_range",
    "arm_right_sagittal_mean",
    "arm_right_sagittal_var",
    "arm_right_sagittal_range",
    "footsteps",
    "balance_mean",
    "balance_var",
    "balance_range",
];

pub fn feature_names() -> [&'static str; FEATURE_COUNT] {
    NAMES
}

/// Sampling rate of the feature computation.
pub const FEATURE_RATE_HZ: f64 = 30.0;
/// Joints slower than this (m/s) have no defined direction (Eq. 3 skips them).
pub const DIRECTION_MIN_SPEED: f64 = 0.1;
/// A foot is in contact when its lowest point is this close to the segment's ground (m) ...
pub const CONTACT_HEIGHT: f64 = 0.06;
/// ... and it moves horizontally slower than this (m/s).
pub const CONTACT_SPEED: f64 = 0.5;
/// A new contact counts as a step after at least this long in the air (s).
pub const MIN_SWING_S: f64 = 0.1;
/// Floor on the density denominator per joint (m), so near-still frames stay finite.
pub const DENSITY_EPS: f64 = 0.01;

/// Frame stride for ~[`FEATURE_RATE_HZ`] sampling at `fps`.
pub fn stride(fps: f64) -> usize {
    ((fps / FEATURE_RATE_HZ).round() as usize).max(1)
}

/// mean, population variance, range
fn stats(x: &[f64]) -> [f64; 3] {
    if x.is_empty() {
        return [0.0; 3];
    }
    let n = x.len() as f64;
    let m = x.iter().sum::<f64>() / n;
    let v = x.iter().map(|a| (a - m) * (a - m)).sum::<f64>() / n;
    let lo = x.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = x.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    [m, v, hi - lo]
}

/// Body frame at one instant: origin at the pelvis, `lateral` to the body's left (from the hip
/// line, horizontal), `up` = +Y, `forward` = lateral × up.
struct BodyFrame {
    origin: DVec3,
    lateral: DVec3,
    forward: DVec3,
}

impl BodyFrame {
    fn new(p: &[DVec3], b: &BodyMap) -> Self {
        let flat = |v: DVec3| DVec3::new(v.x, 0.0, v.z);
        let mut lat = flat(p[b.left.hip] - p[b.right.hip]);
        if lat.length() < 1e-9 {
            lat = flat(p[b.left.shoulder] - p[b.right.shoulder]);
        }
        let lateral = lat.try_normalize().unwrap_or(DVec3::X);
        BodyFrame {
            origin: p[b.pelvis],
            lateral,
            forward: lateral.cross(DVec3::Y),
        }
    }

    /// (lateral, up, forward) coordinates of `q`.
    fn local(&self, q: DVec3) -> DVec3 {
        let d = q - self.origin;
        DVec3::new(d.dot(self.lateral), d.y, d.dot(self.forward))
    }
}

/// The 37 features (in [`feature_names`] order) of the frames `points_m`, which are joint
/// positions (and optionally End Sites after them, as [`super::fk::clip_points_m`] gives) in
/// body-normalised metres at `fps` frames per second.
pub fn segment_features(
    points_m: &[Vec<DVec3>],
    skel: &Skeleton,
    fps: f64,
) -> Result<Vec<f64>, MotionError> {
    let body = BodyMap::find(skel)?;
    let n = skel.joints.len();
    let body = match points_m.first().map(Vec::len) {
        Some(len) if len == n => body.joints_only(skel),
        _ => body,
    };
    let ok_len = n + skel.joints.iter().filter(|j| j.end_site.is_some()).count();
    if points_m.iter().any(|f| f.len() != n && f.len() != ok_len) {
        return Err(MotionError::BadOptions(format!(
            "each frame needs {n} joint positions (or {ok_len} with End Sites)"
        )));
    }
    if !(fps.is_finite() && fps > 0.0) {
        return Err(MotionError::BadOptions(format!("bad frame rate {fps}")));
    }
    features_with_map(points_m, &body, fps)
}

/// [`segment_features`] with the body map already found.
pub fn features_with_map(
    points_m: &[Vec<DVec3>],
    body: &BodyMap,
    fps: f64,
) -> Result<Vec<f64>, MotionError> {
    let s = stride(fps);
    let frames: Vec<&Vec<DVec3>> = points_m.iter().step_by(s).collect();
    let dt = s as f64 / fps;
    let t = frames.len();
    if t < 4 {
        return Err(MotionError::TooShort {
            what: format!(
                "{} frames give {t} samples at {FEATURE_RATE_HZ} Hz, 4 needed",
                points_m.len()
            ),
        });
    }
    let key = body.key_points();
    let mut out = Vec::with_capacity(FEATURE_COUNT);
    dynamic(&frames, &key, dt, &mut out);
    span_and_density(&frames, body, &key, dt, &mut out);
    arm_shape(&frames, body, &mut out);
    out.push(footsteps(&frames, body, dt) as f64);
    out.extend(stats(&balance(&frames, body, &key)));
    debug_assert_eq!(out.len(), FEATURE_COUNT);
    Ok(out)
}

/// Velocity, acceleration and direction change of the key points (9 features): per-joint
/// displacement between samples, in the world.
fn dynamic(frames: &[&Vec<DVec3>], key: &[usize], dt: f64, out: &mut Vec<f64>) {
    let t = frames.len();
    let k = key.len() as f64;
    let speed = |a: usize, i: usize| frames[a + 1][i].distance(frames[a][i]) / dt;
    let vel: Vec<f64> = (0..t - 1)
        .map(|a| key.iter().map(|&i| speed(a, i)).sum::<f64>() / k)
        .collect();
    let acc: Vec<f64> = (0..t - 2)
        .map(|a| {
            key.iter()
                .map(|&i| (speed(a + 1, i) - speed(a, i)).abs() / dt)
                .sum::<f64>()
                / k
        })
        .collect();
    let dir: Vec<f64> = (0..t - 2)
        .map(|a| {
            key.iter()
                .filter(|&&i| {
                    speed(a, i) > DIRECTION_MIN_SPEED && speed(a + 1, i) > DIRECTION_MIN_SPEED
                })
                .map(|&i| {
                    let d0 = frames[a + 1][i] - frames[a][i];
                    let d1 = frames[a + 2][i] - frames[a + 1][i];
                    d0.angle_between(d1) / dt
                })
                .sum::<f64>()
                / k
        })
        .collect();
    out.extend(stats(&vel));
    out.extend(stats(&acc));
    out.extend(stats(&dir));
}

/// Span of the body (mean, variance, range) and density (overall, variance, range), in the
/// body frame (6 features).
fn span_and_density(
    frames: &[&Vec<DVec3>],
    body: &BodyMap,
    key: &[usize],
    dt: f64,
    out: &mut Vec<f64>,
) {
    let t = frames.len();
    let local: Vec<Vec<DVec3>> = frames
        .iter()
        .map(|p| {
            let f = BodyFrame::new(p, body);
            key.iter().map(|&i| f.local(p[i])).collect()
        })
        .collect();
    let span_joints = 1..key.len(); // key[0] is the pelvis (root), excluded as in Eq. 4-5
    let m = (key.len() - 1) as f64;
    let centre: Vec<DVec3> = span_joints
        .clone()
        .map(|i| local.iter().map(|f| f[i]).sum::<DVec3>() / t as f64)
        .collect();
    let spread = |a: usize| -> f64 {
        span_joints
            .clone()
            .map(|i| local[a][i].distance(centre[i - 1]))
            .sum()
    };
    let moved = |a: usize| -> f64 {
        span_joints
            .clone()
            .map(|i| local[a + 1][i].distance(local[a][i]) / dt)
            .sum()
    };
    let span: Vec<f64> = (0..t).map(|a| spread(a) / m).collect();
    out.extend(stats(&span));
    let floor = DENSITY_EPS * m;
    let (num, den): (f64, f64) =
        (0..t - 1).fold((0.0, 0.0), |(n, d), a| (n + moved(a), d + spread(a)));
    out.push(num / den.max(floor * (t - 1) as f64));
    let rho: Vec<f64> = (0..t - 1)
        .map(|a| moved(a) / spread(a).max(floor))
        .collect();
    let [_, rv, rr] = stats(&rho);
    out.extend([rv, rr]);
}

/// Arm shape: each hand relative to its shoulder, (vertical, outward, forward) in the
/// body frame, left then right (18 features).
fn arm_shape(frames: &[&Vec<DVec3>], body: &BodyMap, out: &mut Vec<f64>) {
    let t = frames.len();
    for (side, sign) in [(&body.left, 1.0), (&body.right, -1.0)] {
        let mut comps = [
            Vec::with_capacity(t),
            Vec::with_capacity(t),
            Vec::with_capacity(t),
        ];
        for p in frames {
            let f = BodyFrame::new(p, body);
            let w = f.local(p[side.wrist]) - f.local(p[side.shoulder]);
            comps[0].push(w.y);
            comps[1].push(sign * w.x);
            comps[2].push(w.z);
        }
        for c in &comps {
            out.extend(stats(c));
        }
    }
}

/// Footsteps: contact onsets after a swing of at least `MIN_SWING_S`, both feet.
fn footsteps(frames: &[&Vec<DVec3>], body: &BodyMap, dt: f64) -> usize {
    let t = frames.len();
    let lowest = |p: &[DVec3], l: &super::body::Limbs| {
        if p[l.toe].y < p[l.ankle].y {
            l.toe
        } else {
            l.ankle
        }
    };
    let ground = frames
        .iter()
        .flat_map(|p| {
            [
                body.left.ankle,
                body.left.toe,
                body.right.ankle,
                body.right.toe,
            ]
            .map(|i| p[i].y)
        })
        .fold(f64::INFINITY, f64::min);
    let min_swing = (MIN_SWING_S / dt).round().max(1.0) as usize;
    let mut steps = 0usize;
    for side in [&body.left, &body.right] {
        let contact: Vec<bool> = (0..t)
            .map(|a| {
                let i = lowest(frames[a], side);
                let near = frames[a][i].y - ground < CONTACT_HEIGHT;
                let b = if a + 1 < t { a + 1 } else { a - 1 };
                let d = frames[b][i] - frames[a][i];
                let hs = (d.x * d.x + d.z * d.z).sqrt() / dt;
                near && hs < CONTACT_SPEED
            })
            .collect();
        let mut air = 0usize;
        let mut seen_air = false;
        for c in contact {
            if c {
                if seen_air && air >= min_swing {
                    steps += 1;
                }
                air = 0;
                seen_air = false;
            } else {
                air += 1;
                seen_air = true;
            }
        }
    }
    steps
}

/// Balance per sample: ground distance from the body centre to the middle of the heels.
fn balance(frames: &[&Vec<DVec3>], body: &BodyMap, key: &[usize]) -> Vec<f64> {
    let k = key.len() as f64;
    frames
        .iter()
        .map(|p| {
            let c = key.iter().map(|&i| p[i]).sum::<DVec3>() / k;
            let h = (p[body.left.ankle] + p[body.right.ankle]) * 0.5;
            ((c.x - h.x).powi(2) + (c.z - h.z).powi(2)).sqrt()
        })
        .collect()
}

/// How each feature scales when the same motion plays `speed` times as fast (clip seconds
/// per second shown): rates scale with the speed (velocity, direction change, density),
/// accelerations with its square, variances with the square of their feature's scale;
/// postural features and the step count do not change. `exponent(i)` is that power.
pub fn speed_exponent(index: usize) -> i32 {
    match NAMES[index] {
        "velocity_mean"
        | "velocity_range"
        | "direction_change_mean"
        | "direction_change_range"
        | "density"
        | "density_range" => 1,
        "velocity_var"
        | "direction_change_var"
        | "density_var"
        | "acceleration_mean"
        | "acceleration_range" => 2,
        "acceleration_var" => 4,
        _ => 0,
    }
}

/// The 37 features of a motion as it looks played at `speed` (see [`speed_exponent`]).
pub fn rendered_at(features: &[f64; FEATURE_COUNT], speed: f64) -> [f64; FEATURE_COUNT] {
    std::array::from_fn(|i| features[i] * speed.powi(speed_exponent(i)))
}
