//! From a library's clips and units to its graph: pose windows and unit edges
//! (natural successors and Kovar transitions), the windows matching compares with music,
//! their 37 features, and the components every walk stays in.

use glam::{DQuat, DVec3};
use rayon::prelude::*;

use super::build::{build, largest_scc, BuiltEdge, GraphParams, NodeInput};
use super::windows::{enumerate, Link};
use super::{Edge, FloorAlignment, MotionGraph, Node, Unit};
use crate::motion::body::BodyMap;
use crate::motion::features::{features_with_map, FEATURE_RATE_HZ};
use crate::motion::fk::FkPlan;
use crate::motion::{MotionError, Skeleton, StoredClip};

/// Units per window: 32 motion beats (danced at double time, on slow music), 16 (on the
/// beat) and 8 (at half time, on fast music).
pub const WINDOW_UNITS: [usize; 3] = [8, 4, 2];
/// Longest over shortest unit of one window, at most.
pub const MAX_TEMPO_RATIO: f64 = 1.25;

/// One window as built.
#[derive(Debug, Clone)]
pub struct WindowBuilt {
    /// Indices into the units given to [`assemble`].
    pub units: Vec<usize>,
    pub beats: usize,
    pub style: Option<String>,
    pub duration_s: f64,
    pub features: Vec<f64>,
    /// Features of the first k units, k = 1 .. units − 1 ([`Node::prefix_features`]).
    pub prefix_features: Vec<Vec<f64>>,
    /// In the largest strongly connected component of the window graph.
    pub in_graph: bool,
}

#[derive(Debug, Clone)]
pub struct Assembled {
    /// Unit edges between units of the unit graph's largest component.
    pub unit_edges: Vec<BuiltEdge>,
    pub unit_in_component: Vec<bool>,
    pub windows: Vec<WindowBuilt>,
}

/// Every clip's joints and End Sites in body-normalised metres, frame by frame.
fn clip_points(plan: &FkPlan, clip: &StoredClip, unit_m: f64) -> Vec<Vec<DVec3>> {
    let mut rot: Vec<DQuat> = Vec::new();
    (0..clip.frame_count)
        .map(|f| plan.pose_points(clip.frame(f), unit_m, &mut rot))
        .collect()
}

/// Joint positions over a window of `params.window_s` centred on `frame`.
fn pose_window(
    points: &[Vec<DVec3>],
    joints: usize,
    fps: f64,
    frame: f64,
    params: &GraphParams,
) -> Vec<[f64; 3]> {
    let n = params.window_samples.max(1);
    let half = params.window_s * 0.5 * fps;
    let mut out = Vec::with_capacity(n * joints);
    for k in 0..n {
        let t = if n == 1 {
            0.0
        } else {
            -half + 2.0 * half * k as f64 / (n - 1) as f64
        };
        let f = (frame + t).round().clamp(0.0, (points.len() - 1) as f64) as usize;
        out.extend(points[f][..joints].iter().map(|p| [p.x, p.y, p.z]));
    }
    out
}

/// The point at fractional frame `f` (linear between frames).
fn point_at(points: &[Vec<DVec3>], f: f64, out: &mut Vec<DVec3>) {
    let last = points.len() - 1;
    let f = f.clamp(0.0, last as f64);
    let i = (f.floor() as usize).min(last);
    let j = (i + 1).min(last);
    let w = f - i as f64;
    out.clear();
    out.extend(points[i].iter().zip(&points[j]).map(|(a, b)| a.lerp(*b, w)));
}

/// A window's points at [`FEATURE_RATE_HZ`], each unit placed on the floor by the edges
/// before it, as a dance at the clips' own tempo would show them; its duration; and, for
/// each unit but the last, how many samples its end keeps (those up to and including its
/// last beat: the same samples a window ending with that unit has).
fn window_points(
    path: &[usize],
    via: &[FloorAlignment],
    units: &[Unit],
    clips: &[StoredClip],
    points: &[Vec<Vec<DVec3>>],
) -> (Vec<Vec<DVec3>>, f64, Vec<usize>) {
    let dt = 1.0 / FEATURE_RATE_HZ;
    let mut out = Vec::new();
    let mut ends = Vec::with_capacity(path.len().saturating_sub(1));
    let mut place = FloorAlignment::IDENTITY;
    let mut duration = 0.0;
    let mut buf = Vec::new();
    for (k, &u) in path.iter().enumerate() {
        if k > 0 {
            place = place.compose(&via[k - 1]);
        }
        let unit = &units[u];
        let fps = clips[unit.clip].fps;
        let (a, b) = unit.span();
        let len = (b - a) / fps;
        // Sample times relative to the window start, so consecutive units tile it.
        let mut t = (duration / dt).ceil() * dt;
        if k > 0 {
            // A sample on the boundary itself is the end of the units before it too.
            ends.push(out.len() + usize::from(t <= duration + 1e-9));
        }
        let last = k + 1 == path.len();
        while t < duration + len || (last && t <= duration + len + 1e-9) {
            point_at(&points[unit.clip], a + (t - duration) * fps, &mut buf);
            out.push(
                buf.iter()
                    .map(|p| DVec3::from(place.apply([p.x, p.y, p.z])))
                    .collect(),
            );
            t += dt;
        }
        duration += len;
    }
    (out, duration, ends)
}

/// One window of the unit path `path` (joined by the alignments `via`): its beats, style,
/// duration, features and the features of its prefixes.
fn build_window(
    path: &[usize],
    via: &[FloorAlignment],
    units: &[Unit],
    clips: &[StoredClip],
    points: &[Vec<Vec<DVec3>>],
    body: &BodyMap,
    style: &[Option<&str>],
) -> Result<WindowBuilt, MotionError> {
    let (pts, duration_s, ends) = window_points(path, via, units, clips, points);
    let features = features_with_map(&pts, body, FEATURE_RATE_HZ)?;
    // A prefix too short for the features is left empty (the whole window's stand in
    // for it).
    let prefix_features = ends
        .iter()
        .map(|&end| {
            features_with_map(&pts[..end.min(pts.len())], body, FEATURE_RATE_HZ).unwrap_or_default()
        })
        .collect();
    let first = style[path[0]];
    Ok(WindowBuilt {
        units: path.to_vec(),
        beats: path
            .iter()
            .map(|&u| units[u].beat_frames.len().saturating_sub(1))
            .sum(),
        style: path
            .iter()
            .all(|&u| style[u] == first)
            .then(|| first.map(str::to_string))
            .flatten(),
        duration_s,
        features,
        prefix_features,
        in_graph: false,
    })
}

/// Build the unit graph, the windows and their features. `units[i].clip` indexes `clips`;
/// `styles[c]` is clip `c`'s style.
pub fn assemble(
    skeleton: &Skeleton,
    unit_m: f64,
    clips: &[StoredClip],
    units: &[Unit],
    params: &GraphParams,
) -> Result<Assembled, MotionError> {
    let plan = FkPlan::new(skeleton);
    let body = BodyMap::find(skeleton)?;
    let joints = skeleton.joints.len();
    let points: Vec<Vec<Vec<DVec3>>> = clips
        .par_iter()
        .map(|c| clip_points(&plan, c, unit_m))
        .collect();
    let mut groups: Vec<Option<&str>> = clips.iter().map(|c| c.style.as_deref()).collect();
    groups.sort_unstable();
    groups.dedup();
    let inputs: Vec<NodeInput> = units
        .iter()
        .map(|u| {
            let (a, b) = u.span();
            let fps = clips[u.clip].fps;
            NodeInput {
                clip: u.clip,
                group: groups
                    .binary_search(&clips[u.clip].style.as_deref())
                    .unwrap_or(0),
                first_beat: u.first_beat,
                beat_count: u.beat_frames.len().saturating_sub(1),
                start_window: pose_window(&points[u.clip], joints, fps, a, params),
                end_window: pose_window(&points[u.clip], joints, fps, b, params),
            }
        })
        .collect();
    let built = build(&inputs, params);
    let style: Vec<Option<&str>> = units
        .iter()
        .map(|u| clips[u.clip].style.as_deref())
        .collect();
    // Units of the largest component, and of each style's own largest component, so
    // that a style whose clips have no way into the others' still takes part.
    let all_pairs: Vec<(usize, usize)> = built.edges.iter().map(|e| (e.from, e.to)).collect();
    let usable = with_style_components(&built.in_component, &style, &all_pairs);
    let unit_edges: Vec<BuiltEdge> = built
        .edges
        .iter()
        .filter(|e| usable[e.from] && usable[e.to])
        .copied()
        .collect();
    let mut links: Vec<Vec<Link>> = vec![Vec::new(); units.len()];
    let mut alignment = std::collections::HashMap::new();
    for e in &unit_edges {
        links[e.from].push(Link {
            to: e.to,
            natural: e.natural,
            cost: e.cost,
        });
        alignment.insert((e.from, e.to), e.alignment);
    }
    let mut paths = Vec::new();
    let seconds = |u: usize| {
        let (a, b) = units[u].span();
        (b - a) / clips[units[u].clip].fps
    };
    for len in WINDOW_UNITS {
        // Every unit of a window gets the same share of a music segment's beats, so
        // units of very different tempi cannot share a window.
        paths.extend(
            enumerate(&links, &style, &usable, len)
                .into_iter()
                .filter(|p| {
                    let (lo, hi) = p.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &u| {
                        (lo.min(seconds(u)), hi.max(seconds(u)))
                    });
                    hi <= MAX_TEMPO_RATIO * lo
                }),
        );
    }
    let mut windows: Vec<WindowBuilt> = paths
        .par_iter()
        .map(|path| {
            let via: Vec<FloorAlignment> =
                path.windows(2).map(|w| alignment[&(w[0], w[1])]).collect();
            build_window(path, &via, units, clips, &points, &body, &style)
        })
        .collect::<Result<_, MotionError>>()?;

    // The window graph's largest component.
    let unit_edge_lists = edge_lists(units.len(), &unit_edges);
    let nodes: Vec<Node> = windows
        .iter()
        .map(|w| Node {
            window_id: 0,
            units: w.units.clone(),
            beats: w.beats,
            style: None,
            duration_s: w.duration_s,
            features: Vec::new(),
            prefix_features: Vec::new(),
        })
        .collect();
    let node_edges = MotionGraph::derive_edges(units.len(), &unit_edge_lists, &nodes);
    let pairs: Vec<(usize, usize)> = node_edges
        .iter()
        .enumerate()
        .flat_map(|(a, es)| es.iter().map(move |e| (a, e.to)))
        .collect();
    let window_style: Vec<Option<&str>> = windows.iter().map(|w| w.style.as_deref()).collect();
    let keep = with_style_components(&largest_scc(nodes.len(), &pairs), &window_style, &pairs);
    for (w, k) in windows.iter_mut().zip(keep) {
        w.in_graph = k;
    }
    Ok(Assembled {
        unit_edges,
        unit_in_component: usable,
        windows,
    })
}

/// `inside` plus, for every style, the largest strongly connected component of the
/// members of that style (edges between two of them only).
fn with_style_components(
    inside: &[bool],
    style: &[Option<&str>],
    pairs: &[(usize, usize)],
) -> Vec<bool> {
    let mut out = inside.to_vec();
    let mut styles: Vec<&str> = style.iter().flatten().copied().collect();
    styles.sort_unstable();
    styles.dedup();
    for s in styles {
        let own: Vec<(usize, usize)> = pairs
            .iter()
            .copied()
            .filter(|&(a, b)| style[a] == Some(s) && style[b] == Some(s))
            .collect();
        for (o, k) in out.iter_mut().zip(largest_scc(style.len(), &own)) {
            *o |= k;
        }
    }
    out
}

/// Unit edges grouped by source, as the loaded graph holds them.
pub fn edge_lists(units: usize, edges: &[BuiltEdge]) -> Vec<Vec<Edge>> {
    let mut out = vec![Vec::new(); units];
    for e in edges {
        out[e.from].push(Edge {
            to: e.to,
            natural: e.natural,
            cost: e.cost,
            theta: e.alignment.theta,
            dx: e.alignment.dx,
            dz: e.alignment.dz,
        });
    }
    out
}
