//! The BVH-shaped JSON (`format=bvh-json`, docs/output-formats.md): the hierarchy with
//! parents by name and each frame's channel values, as BVH has them.

use serde_json::{json, Value};

use super::decimal::object_with_tail;
use super::Dance;
use crate::motion::Skeleton;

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
    let width = dance.channel_count.max(1);
    let head = json!({
        "fps": dance.fps,
        "frame_count": dance.values.len() / width,
        "skeleton": skeleton_json(skel),
        "beats_s": beats_s,
        "seams_s": dance.seams_s,
        "segments": dance.placements,
    });
    let doc = object_with_tail(&head, "frames", |out| {
        // About 9 bytes a value (trailing zeros dropped).
        out.reserve(dance.values.len() * 9);
        out.byte(b'[');
        for (i, row) in dance.values.chunks_exact(width).enumerate() {
            if i > 0 {
                out.byte(b',');
            }
            // Six decimals, as the BVH has them.
            out.array::<6>(row);
        }
        out.byte(b']');
    });
    String::from_utf8(doc).expect("JSON is UTF-8")
}
