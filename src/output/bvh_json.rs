//! The JSON output format (docs/output-formats.md).

use serde_json::{json, Value};

use super::Dance;
use crate::motion::Skeleton;

fn round6(v: f64) -> f64 {
    let r = (v * 1e6).round() / 1e6;
    if r == 0.0 {
        0.0
    } else {
        r
    }
}

pub fn skeleton_json(skel: &Skeleton) -> Value {
    let joints: Vec<Value> = skel
        .joints
        .iter()
        .map(|j| {
            json!({
                "name": j.name,
                "parent": j.parent.map(|p| skel.joints[p].name.clone()),
                "offset": j.offset,
                "channels": j.channels,
                "end_site": j.end_site,
            })
        })
        .collect();
    json!({ "joints": joints })
}

pub fn write_json(skel: &Skeleton, dance: &Dance, beats_s: &[f64]) -> String {
    let frames: Vec<Vec<f64>> = dance
        .values
        .chunks_exact(dance.channel_count.max(1))
        .map(|row| row.iter().map(|v| round6(*v)).collect())
        .collect();
    let doc = json!({
        "fps": dance.fps,
        "frame_count": frames.len(),
        "skeleton": skeleton_json(skel),
        "frames": frames,
        "beats_s": beats_s,
        "seams_s": dance.seams_s,
        "segments": dance.placements,
    });
    doc.to_string()
}
