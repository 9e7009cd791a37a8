//! How many of a window's accents the warp can put on a music beat (docs/matching.md,
//! "Accents on the beat").
//!
//! The time warp pins accents (speed minima of the whole body, `motion::accents`) to
//! music beats, at most one per beat, and it can pin only those that sit near a beat of
//! the window's own motion-beat grid: an accent halfway between two beats has no beat to
//! land on, and the beat-alignment score counts it as a miss. A window whose speed minima
//! mostly fall between its beats therefore dances off the beat however it is warped.

use super::{MotionGraph, Node};
use crate::motion::analysis::SNAP_TOLERANCE;
use crate::motion::Accent;

/// Music beats per matching segment: a window of `beats` motion beats plays
/// `SEGMENT_BEATS / beats` music beats per motion beat (2 at half time, ½ at double).
pub const SEGMENT_BEATS: f64 = 16.0;

/// Share of a window's accents within [`SNAP_TOLERANCE`] music-beat periods of a point
/// where a music beat will fall: `n_on / n` over the accents inside its units' beat
/// spans. A music beat falls every `beats / SEGMENT_BEATS` motion beats, so at half time
/// an accent halfway between two motion beats lands on a music beat too, and at double
/// time only every other motion beat has one. 1 when the window has no accent (nothing
/// will be missed). `accents_of` gives a clip's accents by clip index, in frame order (as
/// `motion::accents` finds them).
pub fn on_beat_share<'a>(
    graph: &MotionGraph,
    node: &Node,
    accents_of: impl Fn(usize) -> &'a [Accent],
) -> f64 {
    // Motion beats between two music beats.
    let step = node.beats.max(1) as f64 / SEGMENT_BEATS;
    let (mut on, mut all) = (0usize, 0usize);
    for &u in &node.units {
        let Some(unit) = graph.units.get(u) else {
            continue;
        };
        let bf = &unit.beat_frames;
        if bf.len() < 2 {
            continue;
        }
        let (first, last) = (bf[0], bf[bf.len() - 1]);
        let accents = accents_of(unit.clip);
        let from = accents.partition_point(|a| a.frame < first);
        for a in accents[from..].iter().take_while(|a| a.frame < last) {
            let k = bf.partition_point(|&b| b <= a.frame).clamp(1, bf.len() - 1);
            let period = bf[k] - bf[k - 1];
            if period <= 0.0 {
                continue;
            }
            // Phase in motion beats from the unit's first beat, then in music beats.
            let x = ((k - 1) as f64 + (a.frame - bf[k - 1]) / period) / step;
            all += 1;
            if (x - x.round()).abs() <= SNAP_TOLERANCE {
                on += 1;
            }
        }
    }
    if all == 0 {
        1.0
    } else {
        on as f64 / all as f64
    }
}

/// [`on_beat_share`] for every node of the graph.
pub fn on_beat_shares<'a>(
    graph: &MotionGraph,
    accents_of: impl Fn(usize) -> &'a [Accent] + Copy,
) -> Vec<f64> {
    graph
        .nodes
        .iter()
        .map(|n| on_beat_share(graph, n, accents_of))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::graph::Unit;

    fn accent(frame: f64) -> Accent {
        Accent { frame, weight: 1.0 }
    }

    /// One clip, units of 4 beats 10 frames apart, and one window of `beats` over them.
    fn graph(units: usize, beats: usize) -> MotionGraph {
        let units: Vec<Unit> = (0..units)
            .map(|u| {
                let f0 = 40.0 * u as f64;
                Unit {
                    segment_id: u as i64,
                    clip: 0,
                    first_beat: 4 * u,
                    start_frame: f0 as usize,
                    end_frame: f0 as usize + 40,
                    beat_frames: (0..5).map(|k| f0 + 10.0 * k as f64).collect(),
                }
            })
            .collect();
        let node = Node {
            window_id: 0,
            units: (0..units.len()).collect(),
            beats,
            style: None,
            duration_s: 1.0,
            features: vec![],
            prefix_features: vec![],
        };
        MotionGraph {
            unit_fps: vec![30.0; units.len()],
            units,
            nodes: vec![node],
            ..Default::default()
        }
    }

    #[test]
    fn accents_on_beats_count_and_accents_between_them_do_not() {
        // Beats at 0, 10, 20, 30 (40 ends the unit). On: 10 and 21.5 (0.15 of a beat
        // late). Off: 15 (half a beat) and 33 (0.3 of a beat).
        let acc = [accent(10.0), accent(15.0), accent(21.5), accent(33.0)];
        let g = graph(4, 16);
        assert_eq!(on_beat_share(&g, &g.nodes[0], |_| &acc[..]), 0.5);
    }

    #[test]
    fn half_time_counts_half_beats_and_double_time_only_every_other_beat() {
        let acc = [accent(10.0), accent(15.0), accent(20.0)];
        // Half time (8 motion beats on 16 music beats): frame 15 is a music beat too.
        let half = graph(2, 8);
        assert_eq!(on_beat_share(&half, &half.nodes[0], |_| &acc[..]), 1.0);
        // Double time (32 on 16): only even motion beats (0, 20, 40) are music beats.
        let double = graph(8, 32);
        let share = on_beat_share(&double, &double.nodes[0], |_| &acc[..]);
        assert!((share - 1.0 / 3.0).abs() < 1e-12, "{share}");
    }

    #[test]
    fn accents_outside_the_units_are_not_counted_and_none_is_no_miss() {
        let g = graph(1, 16);
        let outside = [accent(-5.0), accent(40.0), accent(55.0)];
        assert_eq!(on_beat_share(&g, &g.nodes[0], |_| &outside[..]), 1.0);
        let shares = on_beat_shares(&g, |_| &[][..]);
        assert_eq!(shares, vec![1.0]);
    }
}
