//! Putting the chosen segments end to end on the music's time line.

use serde::Serialize;

use super::footlock::{lock_feet, FootLockOptions};
use super::pose::{blend_weight, Pose};
use super::timewarp::Warp;
use crate::graph::FloorAlignment;
use crate::motion::fk::FkPlan;
use crate::store::Library;

/// One segment of the dance as matching chose it.
#[derive(Debug, Clone, PartialEq)]
pub struct DanceSegment {
    /// Node of the motion graph.
    pub node: usize,
    /// Music times of the segment's beat boundaries (its beats, then where the next segment starts).
    pub beats_s: Vec<f64>,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Placement {
    pub music_start_s: f64,
    pub music_end_s: f64,
    pub node: usize,
    pub clip: String,
    pub clip_start_s: f64,
    pub clip_end_s: f64,
    /// Mean playback speed (clip seconds per music second).
    pub speed: f64,
}

/// The synthesised dance: channel values per frame on the library skeleton.
#[derive(Debug, Clone)]
pub struct Dance {
    pub fps: f64,
    pub channel_count: usize,
    /// `frames * channel_count` values, frame-major.
    pub values: Vec<f64>,
    pub seams_s: Vec<f64>,
    pub placements: Vec<Placement>,
}

impl Dance {
    pub fn frame_count(&self) -> usize {
        self.values.len() / self.channel_count.max(1)
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct SynthesisOptions {
    /// Length of the blend window at a transition, seconds (Kovar et al.: about 1/3 s).
    pub blend_s: f64,
    /// Pin planted feet after synthesis (`None`: leave the feet as blended).
    pub foot_lock: Option<FootLockOptions>,
    /// Checked once per output frame.
    pub cancel: crate::cancel::Cancel,
}

impl Default for SynthesisOptions {
    fn default() -> Self {
        Self {
            blend_s: 1.0 / 3.0,
            foot_lock: Some(FootLockOptions::default()),
            cancel: Default::default(),
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum SynthesisError {
    #[error("the path has no segments")]
    Empty,
    #[error("the path goes from node {0} to node {1}, which the graph does not join")]
    NoEdge(usize, usize),
    #[error("output frame rate must be between 1 and 240 fps, got {0}")]
    BadFps(f64),
    #[error(transparent)]
    Cancelled(#[from] crate::cancel::Cancelled),
}

/// Lay `segments` on the time line `[0, duration_s]` at `fps`.
pub fn synthesize(
    library: &Library,
    segments: &[DanceSegment],
    duration_s: f64,
    fps: f64,
    opts: &SynthesisOptions,
) -> Result<Dance, SynthesisError> {
    if segments.is_empty() {
        return Err(SynthesisError::Empty);
    }
    if !(1.0..=240.0).contains(&fps) {
        return Err(SynthesisError::BadFps(fps));
    }
    let graph = &library.graph;
    let plan = FkPlan::new(&library.skeleton);
    let warps: Vec<Warp> = segments
        .iter()
        .map(|s| Warp {
            beats_s: s.beats_s.clone(),
            beat_frames: graph.nodes[s.node].beat_frames.clone(),
        })
        .collect();
    let clip_of = |k: usize| &library.clips[graph.nodes[segments[k].node].clip];

    // Where each segment stands on the floor, and whether it continues its clip.
    let mut placed = Vec::with_capacity(segments.len());
    let mut natural = vec![true; segments.len()];
    let start = Pose::sample(&plan, clip_of(0), warps[0].frame_at(0.0)).translations[0];
    placed.push(FloorAlignment {
        theta: 0.0,
        dx: -start.x * library.unit_m,
        dz: -start.z * library.unit_m,
    });
    for k in 1..segments.len() {
        let (a, b) = (segments[k - 1].node, segments[k].node);
        let edge = graph.edges[a]
            .iter()
            .find(|e| e.to == b)
            .ok_or(SynthesisError::NoEdge(a, b))?;
        natural[k] = edge.natural;
        let t = FloorAlignment {
            theta: edge.theta,
            dx: edge.dx,
            dz: edge.dz,
        };
        placed.push(placed[k - 1].compose(&t));
    }
    let seams: Vec<f64> = segments.iter().skip(1).map(|s| s.beats_s[0]).collect();

    let frames = (duration_s * fps).floor() as usize + 1;
    let channel_count = library.skeleton.channel_count();
    let mut values = Vec::with_capacity(frames * channel_count);
    let pose_of = |k: usize, t: f64| {
        let mut p = Pose::sample(&plan, clip_of(k), warps[k].frame_at(t));
        p.place(&placed[k], library.unit_m);
        p
    };
    for i in 0..frames {
        opts.cancel.check()?;
        let t = i as f64 / fps;
        let k = seams.partition_point(|&s| s <= t);
        let mut pose = pose_of(k, t);
        // Blend across the nearest transition seam, if t is inside its window.
        for seam in [k, k + 1] {
            if seam == 0 || seam >= segments.len() || natural[seam] {
                continue;
            }
            let s = seams[seam - 1];
            let half = half_window(opts.blend_s, &segments[seam - 1], &segments[seam]);
            if (t - s).abs() < half {
                let before = pose_of(seam - 1, t);
                let after = if seam == k {
                    pose.clone()
                } else {
                    pose_of(seam, t)
                };
                let u = (t - (s - half)) / (2.0 * half);
                pose = before.blend(&after, blend_weight(u));
            }
        }
        pose.to_channels(&library.skeleton, &mut values);
    }
    if let Some(fl) = &opts.foot_lock {
        // Contacts are physical: real metres (the body's real height), not the
        // height-normalised unit the features use.
        let real = library.unit_m * library.height_m / crate::motion::units::STANDARD_HEIGHT_M;
        let unit = if real.is_finite() && real > 0.0 {
            real
        } else {
            library.unit_m
        };
        lock_feet(&library.skeleton, unit, fps, &mut values, fl);
    }

    let placements = segments
        .iter()
        .enumerate()
        .map(|(k, s)| {
            let clip = clip_of(k);
            let music_start_s = if k == 0 { 0.0 } else { s.beats_s[0] };
            let music_end_s = seams.get(k).copied().unwrap_or(duration_s);
            let speeds = warps[k].speeds(clip.fps);
            Placement {
                music_start_s,
                music_end_s,
                node: s.node,
                clip: clip.name.clone(),
                clip_start_s: warps[k].frame_at(music_start_s).max(0.0) / clip.fps,
                clip_end_s: warps[k].frame_at(music_end_s).max(0.0) / clip.fps,
                speed: if speeds.is_empty() {
                    1.0
                } else {
                    speeds.iter().sum::<f64>() / speeds.len() as f64
                },
            }
        })
        .collect();
    Ok(Dance {
        fps,
        channel_count,
        values,
        seams_s: seams,
        placements,
    })
}

/// Half the blend window, never more than half of either neighbouring segment.
fn half_window(blend_s: f64, a: &DanceSegment, b: &DanceSegment) -> f64 {
    let span =
        |s: &DanceSegment| s.beats_s.last().unwrap_or(&0.0) - s.beats_s.first().unwrap_or(&0.0);
    (blend_s * 0.5)
        .min(span(a) * 0.5)
        .min(span(b) * 0.5)
        .max(1e-6)
}
