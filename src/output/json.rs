//! JSON v2 (`schemas/dance-v2.schema.json`, docs/output-formats.md): data an engine can
//! use without a BVH interpreter. Per frame and joint, the local rotation as a unit
//! quaternion `[x, y, z, w]` and the world position in metres; the root's translation;
//! parents as indices; metres, +Y up, +Z forward.

use glam::{DQuat, DVec3};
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

/// Frames per parallel piece: a few hundred frames are ~0.5 MB of text, enough
/// to outweigh a task's cost, and a 5-minute dance still splits into dozens.
const FRAMES_PER_PIECE: usize = 256;

/// A run of frames, posed: local rotations and world positions, frame-major.
struct Piece {
    rotations: Vec<DQuat>,
    positions: Vec<DVec3>,
    /// Whether [`continuous`] negates each rotation, decided within the piece.
    flips: Vec<bool>,
}

/// `{"root":[..],"rotations":[[..],..],"positions":[[..],..]}` of every frame.
///
/// Posing and formatting are this writer's time, and every frame can be done on
/// its own but for one thing: each quaternion's sign follows the previous
/// frame's choice ([`continuous`]). That choice chains multiplicatively (negate
/// the previous pick and the next one negates too), so pieces of frames are
/// posed and their signs chosen in parallel as if each piece started afresh;
/// then, piece by piece, a joint whose first pick disagrees with the end of the
/// piece before has its signs in that piece inverted; then the pieces are
/// formatted in parallel and joined in order. The result is the one a single
/// pass from first frame to last gives.
fn push_frames(out: &mut Text, figure: &Figure, dance: &Dance) {
    use rayon::prelude::*;
    let joints = figure.skeleton.joints.len();
    let frames = dance.frame_count();
    let starts: Vec<usize> = (0..frames).step_by(FRAMES_PER_PIECE).collect();
    let mut pieces: Vec<Piece> = starts
        .par_iter()
        .map(|&start| pose_piece(figure, dance, start, (start + FRAMES_PER_PIECE).min(frames)))
        .collect();
    for k in 1..pieces.len() {
        let (before, after) = pieces.split_at_mut(k);
        let (prev, piece) = (&before[k - 1], &mut after[0]);
        let last = prev.rotations.len() - joints;
        for j in 0..joints {
            let end = prev.rotations[last + j];
            let end = if prev.flips[last + j] { -end } else { end };
            let q = piece.rotations[j];
            if (continuous(q, Some(end)) != q) != piece.flips[j] {
                for f in piece.flips.iter_mut().skip(j).step_by(joints) {
                    *f = !*f;
                }
            }
        }
    }
    let texts: Vec<Vec<u8>> = pieces
        .par_iter()
        .map(|piece| format_piece(piece, joints))
        .collect();
    out.reserve(texts.iter().map(|t| t.len() + 1).sum::<usize>() + 2);
    out.byte(b'[');
    for (i, text) in texts.iter().enumerate() {
        if i > 0 {
            out.byte(b',');
        }
        out.bytes(text);
    }
    out.byte(b']');
}

fn pose_piece(figure: &Figure, dance: &Dance, start: usize, end: usize) -> Piece {
    let joints = figure.skeleton.joints.len();
    let n = (end - start) * joints;
    let mut piece = Piece {
        rotations: Vec::with_capacity(n),
        positions: Vec::with_capacity(n),
        flips: Vec::with_capacity(n),
    };
    let mut previous: Vec<Option<DQuat>> = vec![None; joints];
    let mut poses = Poses::over(figure, dance, start..end);
    while let Some(p) = poses.next_pose() {
        for (q, prev) in p.local_rotations.iter().zip(previous.iter_mut()) {
            let chosen = continuous(*q, *prev);
            piece.flips.push(chosen != *q);
            *prev = Some(chosen);
        }
        piece.rotations.extend_from_slice(&p.local_rotations);
        piece.positions.extend_from_slice(&p.world_positions);
    }
    piece
}

fn format_piece(piece: &Piece, joints: usize) -> Vec<u8> {
    let frames = piece.rotations.len() / joints.max(1);
    // About 60 bytes a joint and frame: a quaternion, a position and punctuation.
    let mut out = Text::from(Vec::with_capacity(frames * (joints * 60 + 40)));
    for f in 0..frames {
        if f > 0 {
            out.byte(b',');
        }
        let range = f * joints..(f + 1) * joints;
        let root = piece
            .positions
            .get(range.start)
            .copied()
            .unwrap_or_default();
        out.bytes(b"{\"root\":");
        out.array::<POSITION_DECIMALS>(&root.to_array());
        out.bytes(b",\"rotations\":[");
        let rotations = piece.rotations[range.clone()].iter();
        for (j, (q, &flip)) in rotations.zip(&piece.flips[range.clone()]).enumerate() {
            let q = if flip { -*q } else { *q };
            if j > 0 {
                out.byte(b',');
            }
            out.array::<ROTATION_DECIMALS>(&q.to_array());
        }
        out.bytes(b"],\"positions\":[");
        for (j, v) in piece.positions[range].iter().enumerate() {
            if j > 0 {
                out.byte(b',');
            }
            out.array::<POSITION_DECIMALS>(&v.to_array());
        }
        out.bytes(b"]}");
    }
    out.into_vec()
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
