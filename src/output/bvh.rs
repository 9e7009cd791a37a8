//! Writing BVH: the figure's hierarchy and the dance's frames, with six
//! decimals (the `bvh_anim` writer keeps two, which visibly quantises motion).

use std::fmt::Write;

use crate::motion::{Channel, Skeleton};

fn channel_name(c: Channel) -> &'static str {
    match c {
        Channel::Xposition => "Xposition",
        Channel::Yposition => "Yposition",
        Channel::Zposition => "Zposition",
        Channel::Xrotation => "Xrotation",
        Channel::Yrotation => "Yrotation",
        Channel::Zrotation => "Zrotation",
    }
}

fn write_joint(out: &mut String, skel: &Skeleton, children: &[Vec<usize>], j: usize, depth: usize) {
    let pad = "\t".repeat(depth);
    let joint = &skel.joints[j];
    let kind = if joint.parent.is_none() {
        "ROOT"
    } else {
        "JOINT"
    };
    let [x, y, z] = joint.offset;
    let _ = writeln!(
        out,
        "{pad}{kind} {}\n{pad}{{\n{pad}\tOFFSET {x:.6} {y:.6} {z:.6}",
        joint.name
    );
    let names: Vec<&str> = joint.channels.iter().map(|c| channel_name(*c)).collect();
    let _ = writeln!(out, "{pad}\tCHANNELS {} {}", names.len(), names.join(" "));
    for &c in &children[j] {
        write_joint(out, skel, children, c, depth + 1);
    }
    if let Some([x, y, z]) = joint.end_site {
        let _ = writeln!(
            out,
            "{pad}\tEnd Site\n{pad}\t{{\n{pad}\t\tOFFSET {x:.6} {y:.6} {z:.6}\n{pad}\t}}"
        );
    }
    let _ = writeln!(out, "{pad}}}");
}

/// BVH text for `values` (frame-major, in the skeleton's channel layout).
pub fn write_bvh(skel: &Skeleton, fps: f64, values: &[f64]) -> String {
    let mut children = vec![Vec::new(); skel.joints.len()];
    for (i, j) in skel.joints.iter().enumerate() {
        if let Some(p) = j.parent {
            children[p].push(i);
        }
    }
    let channels = skel.channel_count().max(1);
    let frames = values.len() / channels;
    let mut out = String::with_capacity(4096);
    out.push_str("HIERARCHY\n");
    for (i, j) in skel.joints.iter().enumerate() {
        if j.parent.is_none() {
            write_joint(&mut out, skel, &children, i, 0);
        }
    }
    let _ = writeln!(
        out,
        "MOTION\nFrames: {frames}\nFrame Time: {:.8}",
        1.0 / fps
    );
    let mut text = super::decimal::Text::from(out.into_bytes());
    // About 10 bytes a value (sign, digits, point, six decimals, separator).
    text.reserve(values.len() * 10);
    for row in values.chunks_exact(channels) {
        for (k, v) in row.iter().enumerate() {
            if k > 0 {
                text.byte(b' ');
            }
            // Six decimals, and never "-0.000000".
            text.fixed::<6>(*v, false);
        }
        text.byte(b'\n');
    }
    String::from_utf8(text.into_vec()).expect("BVH text is ASCII numbers and the hierarchy's names")
}
