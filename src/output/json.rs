//! JSON v2 (`schemas/dance-v2.schema.json`, docs/output-formats.md): data an engine can
//! use without a BVH interpreter. Per frame and joint, the local rotation as a unit
//! quaternion `[x, y, z, w]` and the world position in metres; the root's translation;
//! parents as indices; metres, +Y up, +Z forward.

use glam::DQuat;
use serde::Serialize;

use super::decimal::{object_with_tail, Text};
use super::{Figure, Poses, Timeline};
use crate::synthesis::{Dance, Placement};

pub const SCHEMA_VERSION: u32 = 2;

/// Decimals kept: 1e-6 on a unit quaternion is ~2e-4 degrees; 1e-4 m is 0.1 mm.
const ROTATION_DECIMALS: u32 = 6;
const POSITION_DECIMALS: u32 = 4;

#[derive(Serialize)]
struct Document<'a> {
    schema_version: u32,
    unit: &'static str,
    up: &'static str,
    forward: &'static str,
    fps: f64,
    frame_count: usize,
    duration_s: f64,
    skeleton: SkeletonV2,
    beats_s: &'a [f64],
    seams_s: &'a [f64],
    segments: &'a [Placement],
}

#[derive(Serialize)]
struct SkeletonV2 {
    joints: Vec<JointV2>,
}

#[derive(Serialize)]
struct JointV2 {
    name: String,
    parent: Option<usize>,
    /// Translation from the parent in the rest pose, metres.
    offset: [f64; 3],
    rest_rotation: [f64; 4],
}

fn round(v: f64, decimals: u32) -> f64 {
    let k = 10f64.powi(decimals as i32);
    let r = (v * k).round() / k;
    // No "-0" in the file.
    if r == 0.0 {
        0.0
    } else {
        r
    }
}

fn quat(q: DQuat) -> [f64; 4] {
    [q.x, q.y, q.z, q.w].map(|c| round(c, ROTATION_DECIMALS))
}

fn vec3(v: glam::DVec3) -> [f64; 3] {
    [v.x, v.y, v.z].map(|c| round(c, POSITION_DECIMALS))
}

/// `q` or `-q` (the same rotation), whichever is nearer `previous`, so consumers that
/// interpolate component-wise never take the long way round.
pub fn continuous(q: DQuat, previous: Option<DQuat>) -> DQuat {
    let reference = previous.unwrap_or(DQuat::IDENTITY);
    if q.dot(reference) < 0.0 {
        -q
    } else {
        q
    }
}

/// `{"root":[..],"rotations":[[..],..],"positions":[[..],..]}` of every frame.
fn push_frames(out: &mut Text, figure: &Figure, dance: &Dance) {
    let joints = figure.skeleton.joints.len();
    let mut previous: Vec<Option<DQuat>> = vec![None; joints];
    let mut poses = Poses::new(figure, dance);
    // About 60 bytes a joint and frame: a quaternion, a position and punctuation.
    out.reserve(dance.frame_count() * (joints * 60 + 40));
    out.byte(b'[');
    let mut first = true;
    while let Some(p) = poses.next_pose() {
        if !first {
            out.byte(b',');
        }
        first = false;
        let root = p.world_positions.first().copied().unwrap_or_default();
        out.bytes(b"{\"root\":");
        out.array::<POSITION_DECIMALS>(&root.to_array());
        out.bytes(b",\"rotations\":[");
        for (j, (q, prev)) in p
            .local_rotations
            .iter()
            .zip(previous.iter_mut())
            .enumerate()
        {
            let q = continuous(*q, *prev);
            *prev = Some(q);
            if j > 0 {
                out.byte(b',');
            }
            out.array::<ROTATION_DECIMALS>(&q.to_array());
        }
        out.bytes(b"],\"positions\":[");
        for (j, v) in p.world_positions.iter().enumerate() {
            if j > 0 {
                out.byte(b',');
            }
            out.array::<POSITION_DECIMALS>(&v.to_array());
        }
        out.bytes(b"]}");
    }
    out.byte(b']');
}

pub fn write_json_v2(figure: &Figure, dance: &Dance, timeline: &Timeline<'_>) -> Vec<u8> {
    let skel = &figure.skeleton;
    let joints = skel
        .joints
        .iter()
        .zip(&figure.rest)
        .map(|(j, rest)| JointV2 {
            name: j.name.clone(),
            parent: j.parent,
            offset: vec3(glam::DVec3::from(j.offset) * figure.unit_m),
            rest_rotation: quat(continuous(*rest, None)),
        })
        .collect();
    let head = Document {
        schema_version: SCHEMA_VERSION,
        unit: "m",
        up: "+Y",
        forward: "+Z",
        fps: dance.fps,
        frame_count: dance.frame_count(),
        duration_s: timeline.duration_s,
        skeleton: SkeletonV2 { joints },
        beats_s: timeline.beats_s,
        seams_s: &dance.seams_s,
        segments: &dance.placements,
    };
    object_with_tail(&head, "frames", |out| push_frames(out, figure, dance))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn continuity_flips_to_the_nearer_sign() {
        let a = DQuat::from_rotation_y(3.0);
        let b = -DQuat::from_rotation_y(3.1);
        let c = continuous(b, Some(a));
        assert!(c.dot(a) > 0.0);
        assert!(c.abs_diff_eq(-b, 1e-12));
        assert_eq!(continuous(DQuat::IDENTITY, None), DQuat::IDENTITY);
        assert_eq!(round(-0.00000001, 6), 0.0);
        assert!(round(-0.0, 6).is_sign_positive());
    }
}
