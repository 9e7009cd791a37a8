//! Energy inside a segment: the dance follows the music's loudness from bar to bar, not
//! only from segment to segment (docs/matching.md, "Energy inside a segment").
//!
//! Matching puts one window on each 16-beat segment, and the correlation pairs compare a
//! segment's mean loudness with the window's mean speed. Inside the segment the music
//! still rises and falls from bar to bar (a build-up, a break, a drum fill), and a window
//! whose speed rises where the music falls shows the opposite. So each segment's four bars
//! and each window's four parts get a *profile*: their log loudness or log speed minus
//! the mean over the four, in units of what the song's segments (or the song's windows)
//! spread over. The search then adds the mean absolute difference of the two profiles, like
//! one more correlation pair with slope 1 on z-scores.

use crate::graph::MotionGraph;

/// Parts of a segment a profile has: its bars of 4 beats.
pub const PARTS: usize = 4;
/// A profile: each part's deviation from the mean over the parts, in song units.
pub type Profile = [f64; PARTS];
/// Least spread of the music's bar loudness the profiles are scaled by (dB): a song
/// whose bars differ by less is flat within its segments, and a window whose speed holds
/// steady follows it best; without a floor its noise would be scaled up to targets.
pub const MUSIC_FLOOR_DB: f64 = 1.0;

/// Index of `velocity_mean` among the 37 motion features.
const VELOCITY_MEAN: usize = 0;

/// A segment's bar loudness (dB) as deviations from its mean; `None` unless it has
/// [`PARTS`] bars.
pub fn music_profile(bars_db: &[f64]) -> Option<Profile> {
    let bars: Profile = bars_db.try_into().ok()?;
    if bars.iter().any(|v| !v.is_finite()) {
        return None;
    }
    Some(centred(bars))
}

/// A window's speed in each part of the segment it plays on, as log deviations from its
/// mean: unit k's mean speed `u_k` from the features of its first k units (each a mean over
/// their frames, so `u_k = (D_k m_k − D_{k−1} m_{k−1}) / d_k` with `d` the units' clip
/// seconds and `D` their sums), times `d_k`, since every unit of a window plays in an
/// equal share of the segment and so at a speed in proportion to its length. Units map to
/// parts in order (two per part at double time, one unit over two parts at half time).
/// `None` when the window's first units have no features or a unit's speed is not
/// positive.
pub fn window_profile(graph: &MotionGraph, node: usize) -> Option<Profile> {
    let n = graph.nodes.get(node)?;
    let units = n.units.len();
    if units == 0 {
        return None;
    }
    let mean_of = |k: usize| -> Option<f64> {
        let f = if k == units {
            &n.features
        } else {
            n.prefix_features.get(k - 1)?
        };
        f.get(VELOCITY_MEAN).copied().filter(|v| v.is_finite())
    };
    let mut rendered = Vec::with_capacity(units);
    let (mut before, mut total) = (0.0, 0.0);
    for k in 1..=units {
        let d = graph.unit_seconds(n.units[k - 1]);
        if !(d.is_finite() && d > 0.0) {
            return None;
        }
        let m = mean_of(k)?;
        let u = ((total + d) * m - before) / d;
        if !(u.is_finite() && u > 0.0) {
            return None;
        }
        rendered.push((u * d).ln());
        total += d;
        before = total * m;
    }
    let parts: Profile = std::array::from_fn(|j| {
        if units >= PARTS {
            let (a, b) = (j * units / PARTS, (j + 1) * units / PARTS);
            rendered[a..b].iter().sum::<f64>() / (b - a) as f64
        } else {
            rendered[j * units / PARTS]
        }
    });
    Some(centred(parts))
}

fn centred(x: Profile) -> Profile {
    let mean = x.iter().sum::<f64>() / PARTS as f64;
    x.map(|v| v - mean)
}

/// Scale `profiles` by the root mean square of all their parts, at least `floor` (`0`:
/// none); returns the scale used.
pub fn normalise(profiles: &mut [Option<Profile>], floor: f64) -> f64 {
    let (sum, count) = profiles.iter().flatten().fold((0.0, 0usize), |(s, c), p| {
        (s + p.iter().map(|v| v * v).sum::<f64>(), c + PARTS)
    });
    let rms = if count == 0 {
        0.0
    } else {
        (sum / count as f64).sqrt()
    };
    let scale = rms.max(floor);
    if scale > 0.0 {
        for p in profiles.iter_mut().flatten() {
            *p = p.map(|v| v / scale);
        }
    }
    scale
}

/// Mean absolute difference between a segment's and a window's profile; a window without
/// one counts as holding its speed steady.
pub fn distance(music: &Profile, window: Option<&Profile>) -> f64 {
    let flat = [0.0; PARTS];
    let w = window.unwrap_or(&flat);
    music.iter().zip(w).map(|(a, b)| (a - b).abs()).sum::<f64>() / PARTS as f64
}

/// Profiles for the search: per music segment, and per local node of the song graph.
#[derive(Debug, Clone, Copy, Default)]
pub struct Profiles<'a> {
    pub music: &'a [Option<Profile>],
    pub nodes: &'a [Option<Profile>],
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::graph::{Node, Unit};

    /// A graph of one window whose units last `d` clip seconds at 30 fps with mean speeds
    /// `u`, its prefix features built from them as the analysis would.
    fn window(d: &[f64], u: &[f64]) -> MotionGraph {
        let mut g = MotionGraph::default();
        let mut start = 0.0;
        for &di in d {
            g.units.push(Unit {
                segment_id: 0,
                clip: 0,
                first_beat: 0,
                start_frame: start as usize,
                end_frame: (start + di * 30.0) as usize,
                beat_frames: vec![start, start + di * 30.0],
            });
            g.unit_fps.push(30.0);
            start += di * 30.0;
        }
        let mean_over = |k: usize| {
            let t: f64 = d[..k].iter().sum();
            d[..k].iter().zip(u).map(|(a, b)| a * b).sum::<f64>() / t
        };
        let row = |m: f64| {
            let mut f = vec![0.0; 37];
            f[VELOCITY_MEAN] = m;
            f
        };
        g.nodes.push(Node {
            window_id: 0,
            units: (0..d.len()).collect(),
            beats: 16,
            style: None,
            duration_s: d.iter().sum(),
            features: row(mean_over(d.len())),
            prefix_features: (1..d.len()).map(|k| row(mean_over(k))).collect(),
        });
        g.edges.push(vec![]);
        g
    }

    #[test]
    fn a_window_profile_recovers_each_units_rendered_speed() {
        // Equal units: the profile is the log of their speeds, centred.
        let g = window(&[2.0; 4], &[1.0, 2.0, 1.0, 4.0]);
        let p = window_profile(&g, 0).unwrap();
        let logs = [1f64, 2.0, 1.0, 4.0].map(f64::ln);
        let mean = logs.iter().sum::<f64>() / 4.0;
        for (a, b) in p.iter().zip(logs) {
            assert!((a - (b - mean)).abs() < 1e-9, "{p:?}");
        }
        // A unit twice as long plays twice as fast on its share of the segment.
        let g = window(&[1.0, 2.0, 1.0, 1.0], &[1.0; 4]);
        let p = window_profile(&g, 0).unwrap();
        assert!((p[1] - p[0] - 2f64.ln()).abs() < 1e-9, "{p:?}");
        assert!(p[0] == p[2] && p[2] == p[3]);
        // Eight units (double time): two per part.
        let g = window(&[1.0; 8], &[1.0, 1.0, 4.0, 4.0, 1.0, 1.0, 4.0, 4.0]);
        let p = window_profile(&g, 0).unwrap();
        assert!((p[1] - p[0] - 4f64.ln()).abs() < 1e-9 && (p[0] - p[2]).abs() < 1e-9);
        // Two units (half time): each over two parts.
        let g = window(&[1.0; 2], &[1.0, 3.0]);
        let p = window_profile(&g, 0).unwrap();
        assert!(p[0] == p[1] && p[2] == p[3] && (p[2] - p[0] - 3f64.ln()).abs() < 1e-9);
    }

    #[test]
    fn profiles_are_scaled_by_their_spread_and_a_flat_song_by_the_floor() {
        let loud = music_profile(&[-20.0, -14.0, -20.0, -14.0]).unwrap();
        assert_eq!(loud, [-3.0, 3.0, -3.0, 3.0]);
        let mut ps = vec![Some(loud), None];
        assert!((normalise(&mut ps, MUSIC_FLOOR_DB) - 3.0).abs() < 1e-12);
        assert_eq!(ps[0], Some([-1.0, 1.0, -1.0, 1.0]));
        // Bars within 0.2 dB: scaled by the floor, so the target stays near flat.
        let mut flat = vec![music_profile(&[-20.0, -19.8, -20.0, -19.8])];
        assert_eq!(normalise(&mut flat, MUSIC_FLOOR_DB), MUSIC_FLOOR_DB);
        assert!(flat[0].unwrap().iter().all(|v| v.abs() <= 0.1 + 1e-12));
        assert_eq!(music_profile(&[-20.0, -19.0]), None);
    }

    #[test]
    fn the_window_that_rises_with_the_music_is_nearest() {
        let music = [-1.0, 1.0, -1.0, 1.0];
        let with = [-1.0, 1.0, -1.0, 1.0];
        let against = [1.0, -1.0, 1.0, -1.0];
        assert_eq!(distance(&music, Some(&with)), 0.0);
        assert_eq!(distance(&music, Some(&against)), 2.0);
        assert_eq!(distance(&music, None), 1.0);
    }
}
