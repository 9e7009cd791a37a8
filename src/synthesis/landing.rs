//! How much of a window's accents the time warp lands on the music's beats, measured by
//! warping the window as synthesis does (docs/matching.md, "Beat term").
//!
//! Matching's beat term needs, per window, the share of its accents that will miss the
//! beat. Counting the accents that sit near a point of the window's own motion-beat grid
//! does not say that: the warp (`align::fit`) pins accents wherever they are, within the
//! playback limits, and what it cannot pin depends on how the accents are spaced against
//! one another and on how fast the song plays the window. On the bundled salsa windows
//! the grid count and the share the warp lands are uncorrelated (r between −0.3 and +0.3,
//! clip by clip). So the share is measured on the warp itself, at the song's speed.

use super::align::{hit, nearest};
use super::compose::{build_runs, slots_of, DanceSegment, Source, SynthesisOptions};
use super::SpeedLimits;

/// Mean over the accents of window `node` of `exp(−d² / 2σ²)` (σ = [`SIGMA_S`](super::align::SIGMA_S), the
/// kernel of the AIST++ beat-alignment score), `d` from the music time the warp shows the
/// accent at to the nearest music beat, when the window plays one 16-beat segment of
/// `segment_s` seconds on a steady beat, warped and cut into runs as `synthesize` does
/// within `limits`. 1 for a window without accents (nothing misses); 0 for a node the
/// graph cannot play or a segment that is not a positive length.
pub fn landed_share(src: &Source<'_>, node: usize, segment_s: f64, limits: SpeedLimits) -> f64 {
    if node >= src.graph.nodes.len() || !(segment_s.is_finite() && segment_s > 0.0) {
        return 0.0;
    }
    let segment = [DanceSegment {
        node,
        beats_s: (0..=16).map(|i| segment_s * i as f64 / 16.0).collect(),
        strengths: vec![1.0; 17],
    }];
    let opts = SynthesisOptions {
        limits,
        ..Default::default()
    };
    let Ok(slots) = slots_of(src, &segment) else {
        return 0.0;
    };
    let Ok(runs) = build_runs(src, &segment, &slots, &opts) else {
        return 0.0;
    };
    let beats = &segment[0].beats_s;
    let (mut sum, mut count) = (0.0, 0usize);
    // The accents each run shows at the speed it plays at, as `fit` pinned them.
    for run in &runs {
        for a in &run.accents {
            sum += hit(nearest(run.warp.time_at(a.frame), beats));
            count += 1;
        }
    }
    if count == 0 {
        1.0
    } else {
        sum / count as f64
    }
}
