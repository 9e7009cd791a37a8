//! Beat Alignment Score in its two published versions.
//!
//! AIST++/FACT (Li et al. 2021): motion beats are local minima of the summed
//! joint speed (`argrelextrema`, order 10 at 60 fps); BAS is the mean over
//! motion beats of `exp(−d²/2σ²)`, d the distance to the nearest music beat,
//! σ = 3 frames at 60 fps (0.05 s).
//! Bailando (Siyao et al. 2022): the envelope is Gaussian-smoothed (σ = 5
//! frames at 60 fps), beats are order-1 minima, and the mean runs over the
//! *music* beats instead.
//!
//! Where a motion beat is stamped: the speed `e(t)` is the motion of the frame step
//! `t−1 → t`. FACT's code (`velocity[1:] = joints[1:] − joints[:-1]`) stamps a minimum at
//! the step's end, frame t; Bailando's and EDGE's (`np.diff`, entry i the step
//! `i → i+1`) at its start, frame t−1. At 30 fps the two stampings are 33 ms apart, which
//! moves a score by as much as a real change of the dance does, so both are reported:
//! [`bas_aist`] at the end (FACT), [`BeatScores::bas_aist_early`] at the start, and
//! [`bas_bailando`] at the start, as Bailando's own code does.

use serde::Serialize;

/// σ of both scores: 3 frames at 60 fps.
pub const SIGMA_S: f64 = 3.0 / 60.0;

pub use crate::motion::accents::strict_minima as local_minima;

/// AIST++ motion beats in seconds: order 10 frames at 60 fps, scaled to `fps`.
pub fn motion_beats_aist(envelope: &[f64], fps: f64) -> Vec<f64> {
    let order = ((10.0 * fps / 60.0).round() as usize).max(1);
    local_minima(envelope, order)
        .into_iter()
        .map(|i| i as f64 / fps)
        .collect()
}

fn nearest_distance(t: f64, sorted: &[f64]) -> f64 {
    let i = sorted.partition_point(|&b| b < t);
    let mut d = f64::INFINITY;
    if i < sorted.len() {
        d = d.min((sorted[i] - t).abs());
    }
    if i > 0 {
        d = d.min((t - sorted[i - 1]).abs());
    }
    d
}

fn score(from: &[f64], to: &[f64]) -> f64 {
    if from.is_empty() || to.is_empty() {
        return 0.0;
    }
    from.iter()
        .map(|&t| {
            let d = nearest_distance(t, to);
            (-d * d / (2.0 * SIGMA_S * SIGMA_S)).exp()
        })
        .sum::<f64>()
        / from.len() as f64
}

/// [`motion_beats_aist`] stamped at the start of their frame step, one frame earlier, as
/// Bailando's and EDGE's code stamp motion beats.
pub fn motion_beats_aist_early(envelope: &[f64], fps: f64) -> Vec<f64> {
    motion_beats_aist(envelope, fps)
        .into_iter()
        .map(|t| (t - 1.0 / fps).max(0.0))
        .collect()
}

/// AIST++/FACT BAS: mean over motion beats.
pub fn bas_aist(motion_beats_s: &[f64], music_beats_s: &[f64]) -> f64 {
    score(motion_beats_s, music_beats_s)
}

fn gaussian_smooth(e: &[f64], sigma: f64) -> Vec<f64> {
    let radius = (4.0 * sigma).ceil() as isize;
    let kernel: Vec<f64> = (-radius..=radius)
        .map(|k| (-(k * k) as f64 / (2.0 * sigma * sigma)).exp())
        .collect();
    let n = e.len() as isize;
    (0..n)
        .map(|i| {
            let (mut acc, mut w) = (0.0, 0.0);
            for (k, kw) in (-radius..=radius).zip(&kernel) {
                // Mirror at the ends, like scipy's default 'reflect' mode.
                let mut j = i + k;
                if j < 0 {
                    j = -j - 1;
                }
                if j >= n {
                    j = 2 * n - j - 1;
                }
                let j = j.clamp(0, n - 1) as usize;
                acc += kw * e[j];
                w += kw;
            }
            acc / w
        })
        .collect()
}

/// Bailando BAS: mean over music beats of the distance to the nearest motion
/// beat of the smoothed envelope (σ = 5 frames at 60 fps), motion beats stamped at the
/// start of their frame step as Bailando's code does (entry t of `envelope` is the step
/// `t−1 → t`).
pub fn bas_bailando(envelope: &[f64], fps: f64, music_beats_s: &[f64]) -> f64 {
    if envelope.is_empty() {
        return 0.0;
    }
    let smooth = gaussian_smooth(envelope, 5.0 * fps / 60.0);
    let beats: Vec<f64> = local_minima(&smooth, 1)
        .into_iter()
        .map(|i| (i as f64 - 1.0).max(0.0) / fps)
        .collect();
    score(music_beats_s, &beats)
}

/// Phase shifts over one median beat period used for the chance level.
pub const CHANCE_SHIFTS: usize = 24;

#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct BeatScores {
    pub bas_aist: f64,
    /// Chance level: the mean BAS with every music beat shifted by k/24 of the median
    /// beat period, k = 0..23 (a dance with no relation to the beat scores about this).
    pub bas_aist_chance: f64,
    /// `bas_aist − bas_aist_chance`.
    pub bas_aist_excess: f64,
    /// Worst case for a dance on the beat: music beats shifted by half a period.
    pub bas_aist_worst_case: f64,
    /// The AIST++ score with motion beats stamped at the start of their frame step
    /// ([`motion_beats_aist_early`]), its chance level the same way, and the excess.
    pub bas_aist_early: f64,
    pub bas_aist_early_chance: f64,
    pub bas_aist_early_excess: f64,
    pub bas_bailando: f64,
    pub bas_bailando_chance: f64,
    pub bas_bailando_excess: f64,
    pub bas_bailando_worst_case: f64,
    /// Mean resultant length of the motion beats' phases in the music's beat cycle:
    /// 0 = spread uniformly, 1 = every accent at the same phase.
    pub phase_concentration: f64,
    /// Mean phase of the motion beats, in beats (0 = on the beat, 0.5 = halfway).
    pub mean_phase: f64,
    pub motion_beats: usize,
}

impl BeatScores {
    pub fn compute(envelope: &[f64], fps: f64, music_beats_s: &[f64]) -> BeatScores {
        let motion = motion_beats_aist(envelope, fps);
        let period = median_period(music_beats_s);
        let shifted =
            |k: f64| -> Vec<f64> { music_beats_s.iter().map(|b| b + k * period).collect() };
        let chance = |f: &dyn Fn(&[f64]) -> f64| -> f64 {
            (0..CHANCE_SHIFTS)
                .map(|k| f(&shifted(k as f64 / CHANCE_SHIFTS as f64)))
                .sum::<f64>()
                / CHANCE_SHIFTS as f64
        };
        let aist = |m: &[f64]| bas_aist(&motion, m);
        let early_beats = motion_beats_aist_early(envelope, fps);
        let early = |m: &[f64]| bas_aist(&early_beats, m);
        let bailando = |m: &[f64]| bas_bailando(envelope, fps, m);
        let (bas_aist_v, bas_bailando_v) = (aist(music_beats_s), bailando(music_beats_s));
        let (aist_chance, bailando_chance) = (chance(&aist), chance(&bailando));
        let (early_v, early_chance) = (early(music_beats_s), chance(&early));
        let (concentration, mean_phase) = phase_statistics(&motion, music_beats_s);
        BeatScores {
            bas_aist: bas_aist_v,
            bas_aist_chance: aist_chance,
            bas_aist_excess: bas_aist_v - aist_chance,
            bas_aist_worst_case: aist(&shifted(0.5)),
            bas_aist_early: early_v,
            bas_aist_early_chance: early_chance,
            bas_aist_early_excess: early_v - early_chance,
            bas_bailando: bas_bailando_v,
            bas_bailando_chance: bailando_chance,
            bas_bailando_excess: bas_bailando_v - bailando_chance,
            bas_bailando_worst_case: bailando(&shifted(0.5)),
            phase_concentration: concentration,
            mean_phase,
            motion_beats: motion.len(),
        }
    }
}

/// Median interval between consecutive beats (0 with fewer than two).
pub fn median_period(beats: &[f64]) -> f64 {
    let mut periods: Vec<f64> = beats.windows(2).map(|w| w[1] - w[0]).collect();
    if periods.is_empty() {
        return 0.0;
    }
    periods.sort_by(f64::total_cmp);
    periods[periods.len() / 2]
}

/// Phase of each motion beat inside the music beat interval that holds it,
/// `φ = 2π (t − b_i) / (b_{i+1} − b_i)`; returns the mean resultant length
/// `|mean e^{iφ}|` and the mean phase in beats (in `[0, 1)`). Motion beats outside
/// the music's first and last beat are left out.
pub fn phase_statistics(motion_s: &[f64], music_beats_s: &[f64]) -> (f64, f64) {
    let (mut c, mut s, mut n) = (0.0, 0.0, 0usize);
    for &t in motion_s {
        let i = music_beats_s.partition_point(|&b| b <= t);
        if i == 0 || i >= music_beats_s.len() {
            continue;
        }
        let (a, b) = (music_beats_s[i - 1], music_beats_s[i]);
        if b <= a {
            continue;
        }
        let phi = std::f64::consts::TAU * (t - a) / (b - a);
        c += phi.cos();
        s += phi.sin();
        n += 1;
    }
    if n == 0 {
        return (0.0, 0.0);
    }
    let (c, s) = (c / n as f64, s / n as f64);
    let mean = s.atan2(c).rem_euclid(std::f64::consts::TAU) / std::f64::consts::TAU;
    ((c * c + s * s).sqrt(), mean)
}

/// Music beats moved by half the median period: the worst case for a dance on the beat.
pub fn shift_half_beat(beats: &[f64]) -> Vec<f64> {
    let half = median_period(beats) * 0.5;
    beats.iter().map(|b| b + half).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chance_is_the_mean_over_phases_and_phases_concentrate_on_the_beat() {
        let fps = 60.0;
        // Speed minima exactly on a 0.5 s beat.
        let e: Vec<f64> = (0..1800)
            .map(|i| 1.0 - (std::f64::consts::TAU * 2.0 * i as f64 / fps).cos())
            .collect();
        // Every minimum of the envelope (0 s … 29.5 s, and the one at the clip's last
        // frame) has a music beat.
        let music: Vec<f64> = (0..=60).map(|k| 0.5 * k as f64).collect();
        let s = BeatScores::compute(&e, fps, &music);
        assert!(s.bas_aist > 0.99, "{s:?}");
        assert!(s.phase_concentration > 0.99 && s.mean_phase.min(1.0 - s.mean_phase) < 0.01);
        // Uniform phase: E[exp(-d²/2σ²)] over d uniform in a 0.5 s cycle is
        // σ·sqrt(2π)/0.5 ≈ 0.2507 (the tails beyond ±0.25 s are negligible).
        let expected = SIGMA_S * (2.0 * std::f64::consts::PI).sqrt() / 0.5;
        assert!(
            (s.bas_aist_chance - expected).abs() < 0.01,
            "{}",
            s.bas_aist_chance
        );
        assert!(s.bas_aist_worst_case < 1e-4);
        // Half a beat late: concentrated, but at phase 0.5, and at the worst case.
        let late: Vec<f64> = music.iter().map(|b| b + 0.25).collect();
        let l = BeatScores::compute(&e, fps, &late);
        assert!(l.phase_concentration > 0.99 && (l.mean_phase - 0.5).abs() < 0.01);
        assert!(l.bas_aist < 1e-4 && l.bas_aist_excess < -0.2);
    }

    #[test]
    fn perfectly_aligned_beats_score_one_and_shifted_ones_low() {
        let music: Vec<f64> = (0..20).map(|i| 0.5 * i as f64).collect();
        assert!((bas_aist(&music, &music) - 1.0).abs() < 1e-12);
        // d = σ gives exp(-1/2).
        let off: Vec<f64> = music.iter().map(|t| t + SIGMA_S).collect();
        assert!((bas_aist(&off, &music) - (-0.5f64).exp()).abs() < 1e-9);
        let shifted = shift_half_beat(&music);
        // Half a beat (0.25 s = 5σ) away: exp(-12.5).
        assert!(bas_aist(&shifted, &music) < 1e-5);
    }

    /// `n` entries of a speed envelope at `fps` that dips to 0 twice a second, at entries
    /// 0, fps/2, fps, ...
    fn two_hertz_dips(n: usize, fps: f64) -> Vec<f64> {
        (0..n)
            .map(|i| 1.0 - (2.0 * std::f64::consts::PI * 2.0 * i as f64 / fps).cos())
            .collect()
    }

    #[test]
    fn bailando_finds_minima_of_a_periodic_envelope() {
        let fps = 60.0;
        // Speed minima every 0.5 s, at entries 0, 30, 60, ...: the frame steps ending
        // there, which Bailando's code stamps at the frame before.
        let e = two_hertz_dips(600, fps);
        let step = 1.0 / fps;
        let off: Vec<f64> = (1..19).map(|k| 0.125 + 0.5 * k as f64 - step).collect();
        let expected = (-(0.125f64).powi(2) / (2.0 * SIGMA_S * SIGMA_S)).exp();
        let s = bas_bailando(&e, fps, &off);
        assert!((s - expected).abs() < 1e-6, "{s} vs {expected}");
        let on: Vec<f64> = (1..19).map(|k| 0.5 * k as f64 - step).collect();
        assert!((bas_bailando(&e, fps, &on) - 1.0).abs() < 1e-9);
    }

    #[test]
    fn the_two_stampings_of_a_motion_beat_are_one_frame_apart() {
        let fps = 30.0;
        // The slowest frame step of every 0.5 s cycle ends at frames 15, 30, ... (entry t
        // of the envelope is the step t−1 → t).
        let e = two_hertz_dips(450, fps);
        let end = motion_beats_aist(&e, fps);
        let start = motion_beats_aist_early(&e, fps);
        assert_eq!(end.len(), start.len());
        assert!(end.len() > 20);
        for (a, b) in end.iter().zip(&start) {
            assert!((a - b - 1.0 / fps).abs() < 1e-12 || *b == 0.0, "{a} {b}");
        }
        // Music beats on the steps' ends: FACT's stamping scores 1, the start's is a
        // frame (33 ms) off every beat.
        let music: Vec<f64> = end.clone();
        let s = BeatScores::compute(&e, fps, &music);
        assert!((s.bas_aist - 1.0).abs() < 1e-9, "{s:?}");
        let d = 1.0 / fps;
        let one_frame = (-d * d / (2.0 * SIGMA_S * SIGMA_S)).exp();
        assert!((s.bas_aist_early - one_frame).abs() < 0.02, "{s:?}");
        assert!(s.bas_aist_early_excess < s.bas_aist_excess);
    }
}
