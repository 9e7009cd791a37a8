//! Motion accents: the instants where the body pauses or turns, which a viewer sees as
//! "the beat" of a movement.
//!
//! An accent is a strict local minimum of the summed joint speed
//! `e(t) = Σ_j ‖p_j(t) − p_j(t−1)‖ · fps` over a window of ±1/6 s: the motion beats of
//! AIST++ (Li et al. 2021, `argrelextrema(order = 10)` at 60 fps) and of Kim, Park & Shin
//! (2003), moments of direction change. Each accent carries a weight in `[0, 1]`: how far
//! the speed dips below its local mean, so a real pause counts more than a ripple. The time
//! warp pins accents to music beats (`synthesis::align`), so that the written dance shows
//! its accents on the beat.

use glam::DVec3;
use serde::{Deserialize, Serialize};

/// Half width of the minimum's window: ±10 frames at 60 fps, the AIST++ order.
pub const WINDOW_S: f64 = 10.0 / 60.0;
/// Half width of the local mean the dip is measured against.
pub const MEAN_WINDOW_S: f64 = 0.25;
/// The narrowest window a clip's stored accents are found with: what the clip shows
/// played at a third of its speed ([`Accent::shows_at`]).
pub const MIN_WINDOW_S: f64 = WINDOW_S / 3.0;
/// [`Accent::reach`] is counted up to this far (and is this for accents stored without
/// one: shown at every speed, as before reaches were kept).
pub const MAX_REACH_S: f64 = 1.0;

/// One accent of a clip.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Accent {
    /// Clip frame of the speed minimum, refined to a fraction of a frame.
    pub frame: f64,
    /// Depth of the dip, `1 − e(min) / mean_local(e)`, clamped to `[0, 1]`.
    pub weight: f64,
    /// Clip seconds on either side within which every other frame is faster: the widest
    /// window the minimum is strict in, at most [`MAX_REACH_S`].
    #[serde(default = "max_reach")]
    pub reach: f64,
}

fn max_reach() -> f64 {
    MAX_REACH_S
}

impl Accent {
    /// Whether a viewer sees this accent when its clip plays at `speed` (1 = its own
    /// pace): the written dance's minima are strict within ±[`WINDOW_S`] of *dance*
    /// time, which is `speed · WINDOW_S` of the clip. Played slowly, a clip shows minima
    /// that at its own pace lie in a deeper neighbour's window (93_04 at 0.7×: 16 where
    /// it has 11); played fast, it hides some. Half a frame of slack for the sampling.
    pub fn shows_at(&self, speed: f64, fps: f64) -> bool {
        self.reach + 0.5 / fps >= speed * WINDOW_S
    }
}

/// Of a clip's stored accents, those it shows at its own pace (the others show only when
/// it is played slower).
pub fn own_pace(accents: &[Accent], fps: f64) -> Vec<Accent> {
    accents
        .iter()
        .copied()
        .filter(|a| a.shows_at(1.0, fps))
        .collect()
}

/// Summed speed of the given points (m/s): entry t is the motion from t−1 to t, entry 0
/// copies entry 1.
pub fn summed_speed(points: &[Vec<DVec3>], count: usize, fps: f64) -> Vec<f64> {
    let n = points.len();
    let mut e = vec![0.0; n];
    for t in 1..n {
        e[t] = points[t][..count]
            .iter()
            .zip(&points[t - 1][..count])
            .map(|(a, b)| a.distance(*b))
            .sum::<f64>()
            * fps;
    }
    if n > 1 {
        e[0] = e[1];
    }
    e
}

/// Indices `i` with `e[i] < e[j]` for all `0 < |i − j| ≤ order`, the window clipped at
/// the ends (scipy's `argrelextrema(np.less, mode='clip')`).
pub fn strict_minima(e: &[f64], order: usize) -> Vec<usize> {
    (0..e.len())
        .filter(|&i| {
            let lo = i.saturating_sub(order);
            let hi = (i + order).min(e.len().saturating_sub(1));
            (lo..=hi).all(|j| j == i || e[i] < e[j])
        })
        .collect()
}

/// Accents of a speed envelope sampled at `fps`, ignoring frames before `first`: the
/// minima strict within ±[`WINDOW_S`], the clip's accents at its own pace.
pub fn accents(e: &[f64], fps: f64, first: usize) -> Vec<Accent> {
    accents_within(e, fps, first, WINDOW_S)
}

/// Frames to the nearest other frame of `e` no faster than `e[i]`, less one (the largest
/// `order` at which `i` is a strict minimum; the ends do not count), at most `cap`.
fn reach_frames(e: &[f64], i: usize, cap: usize) -> usize {
    (1..=cap)
        .find(|&k| (i >= k && e[i - k] <= e[i]) || (i + k < e.len() && e[i + k] <= e[i]))
        .map_or(cap, |k| k - 1)
}

/// The minima strict within ±`window_s` (at least one frame), each with its reach: what
/// the clip shows at every speed down to `window_s / WINDOW_S` ([`Accent::shows_at`]).
pub fn accents_within(e: &[f64], fps: f64, first: usize, window_s: f64) -> Vec<Accent> {
    let order = ((window_s * fps).round() as usize).max(1);
    let cap = ((MAX_REACH_S * fps).round() as usize).max(order);
    let half = ((MEAN_WINDOW_S * fps).round() as usize).max(1);
    let mut prefix = vec![0.0; e.len() + 1];
    for (i, v) in e.iter().enumerate() {
        prefix[i + 1] = prefix[i] + v;
    }
    strict_minima(e, order)
        .into_iter()
        .filter(|&i| i >= first && i > 0 && i + 1 < e.len())
        .map(|i| {
            let (a, b) = (i.saturating_sub(half), (i + half + 1).min(e.len()));
            let mean = (prefix[b] - prefix[a]) / (b - a) as f64;
            let weight = if mean > 0.0 {
                (1.0 - e[i] / mean).clamp(0.0, 1.0)
            } else {
                0.0
            };
            // Sub-frame position of the minimum: vertex of the parabola through the
            // neighbours (a strict minimum, so the curvature is positive).
            let (l, c, r) = (e[i - 1], e[i], e[i + 1]);
            let den = l - 2.0 * c + r;
            let shift = if den > 1e-12 {
                (0.5 * (l - r) / den).clamp(-0.5, 0.5)
            } else {
                0.0
            };
            Accent {
                frame: i as f64 + shift,
                weight,
                reach: reach_frames(e, i, cap) as f64 / fps,
            }
        })
        .collect()
}

/// Snap each beat to the accent nearest to it when one lies within `tolerance` frames,
/// keeping the beats strictly increasing. Segment and unit boundaries then sit on real
/// accents wherever the motion has one.
pub fn snap_beats(beats: &[f64], accents: &[Accent], tolerance: f64) -> Vec<f64> {
    let mut out: Vec<f64> = Vec::with_capacity(beats.len());
    for &b in beats {
        let i = accents.partition_point(|a| a.frame < b);
        let nearest = [i.checked_sub(1), Some(i)]
            .into_iter()
            .flatten()
            .filter_map(|k| accents.get(k))
            .min_by(|x, y| (x.frame - b).abs().total_cmp(&(y.frame - b).abs()));
        let mut v = match nearest {
            Some(a) if (a.frame - b).abs() <= tolerance => a.frame,
            _ => b,
        };
        if let Some(&prev) = out.last() {
            if v <= prev {
                v = if b > prev { b } else { prev + 1e-3 };
            }
        }
        out.push(v);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn minima_are_strict_within_the_window() {
        let e = [3.0, 1.0, 2.0, 0.5, 2.0, 2.0, 1.0, 1.0, 3.0];
        assert_eq!(strict_minima(&e, 1), vec![1, 3]);
        assert_eq!(strict_minima(&e, 2), vec![3]);
    }

    #[test]
    fn accents_sit_on_the_dips_of_a_periodic_speed() {
        let fps = 60.0;
        // Speed dips every 0.5 s, at frames 15, 45, 75, ...; one shallow ripple at 0.25 s
        // would be below the window and is not an accent.
        let e: Vec<f64> = (0..600)
            .map(|i| 1.0 - 0.9 * (2.0 * std::f64::consts::PI * (i as f64 - 15.0) / 30.0).cos())
            .collect();
        let a = accents(&e, fps, 0);
        assert_eq!(a.len(), 20, "{a:?}");
        for (k, acc) in a.iter().enumerate() {
            assert!((acc.frame - (15.0 + 30.0 * k as f64)).abs() < 1e-6);
            assert!(
                acc.weight > 0.8,
                "a deep dip weighs close to 1: {}",
                acc.weight
            );
        }
        // Frames before `first` have no accent.
        assert_eq!(accents(&e, fps, 100).len(), 17);
    }

    /// A clip played slowly shows the minima that a deeper neighbour's window hides at
    /// its own pace; played fast it hides some: each accent's reach says which.
    #[test]
    fn what_a_clip_shows_depends_on_its_speed() {
        let fps = 60.0;
        // Deep dips every 0.5 s and a shallow one 12 frames after each, which a deeper
        // frame 10 frames away keeps from being strict within ±10 (reach 9 frames).
        let e: Vec<f64> = (0..600)
            .map(|i| {
                let ph = (i % 30) as f64;
                2.0 - 1.5 * (-((ph - 15.0) / 3.0).powi(2)).exp()
                    - 0.8 * (-((ph - 27.0) / 2.0).powi(2)).exp()
            })
            .collect();
        let all = accents_within(&e, fps, 0, MIN_WINDOW_S);
        let own = accents(&e, fps, 0);
        let shown = |speed: f64| all.iter().filter(|a| a.shows_at(speed, fps)).count();
        // At its own pace the deep dips alone, as `accents` finds them.
        assert_eq!(own.len(), 20, "{own:?}");
        assert_eq!(shown(1.0), own.len());
        // Played at 0.7x the shallow dips are strict minima of the dance too (±10 frames
        // of dance are ±7 of the clip); at 1.5x the deep ones still show.
        assert_eq!(shown(0.7), 40);
        assert_eq!(shown(1.5), 20);
        let shallow = all.iter().find(|a| (a.frame - 27.0).abs() < 0.5).unwrap();
        assert!((shallow.reach - 9.0 / fps).abs() < 1e-9, "{shallow:?}");
        // Every accent `accents` finds reaches at least the window.
        assert!(own.iter().all(|a| a.reach + 1e-9 >= WINDOW_S));
    }

    /// Accents stored before reaches were kept (a database ingested earlier) read back
    /// with the widest reach, so they show at every speed, as they were pinned then.
    #[test]
    fn accents_stored_without_a_reach_show_at_every_speed() {
        let a: Accent = serde_json::from_str(r#"{"frame": 12.5, "weight": 0.7}"#).unwrap();
        assert_eq!(a.reach, MAX_REACH_S);
        assert!([0.34, 1.0, 1.5, 5.0].iter().all(|&v| a.shows_at(v, 60.0)));
        let stored = serde_json::to_string(&a).unwrap();
        assert_eq!(serde_json::from_str::<Accent>(&stored).unwrap(), a);
    }

    #[test]
    fn snapping_moves_beats_onto_near_accents_only() {
        let acc = [
            Accent {
                frame: 10.4,
                weight: 1.0,
                reach: MAX_REACH_S,
            },
            Accent {
                frame: 33.0,
                weight: 1.0,
                reach: MAX_REACH_S,
            },
        ];
        let s = snap_beats(&[10.0, 20.0, 30.0], &acc, 4.0);
        assert_eq!(s, vec![10.4, 20.0, 33.0]);
    }
}
