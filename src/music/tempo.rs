//! Global tempo: mean autocorrelation tempogram (8 s Hann windows, each normalised to
//! its peak) weighted by a log-normal prior at 120 BPM with one octave of spread; the
//! best peak is refined to a fractional lag.

use realfft::RealFftPlanner;

/// Autocorrelation window in seconds.
const AC_SIZE_S: f64 = 8.0;
const START_BPM: f64 = 120.0;
const STD_OCTAVES: f64 = 1.0;
const MAX_BPM: f64 = 320.0;
/// Tempogram frames are averaged; every STEP-th one is enough for the mean.
const STEP: usize = 4;

pub struct TempoEstimate {
    pub bpm: f64,
    /// Mean normalised autocorrelation at the chosen lag (0 = no periodicity).
    pub strength: f64,
}

pub fn estimate(onset: &[f32], frame_rate: f64) -> TempoEstimate {
    let win = (AC_SIZE_S * frame_rate).floor() as usize;
    let n = onset.len();
    let half = win / 2;
    // Linear ramp from 0 at both ends, as librosa pads the envelope.
    let padded: Vec<f32> = {
        let mut p = Vec::with_capacity(n + 2 * half);
        let first = onset.first().copied().unwrap_or(0.0);
        let last = onset.last().copied().unwrap_or(0.0);
        p.extend((0..half).map(|i| first * i as f32 / half as f32));
        p.extend_from_slice(onset);
        p.extend((0..half).map(|i| last * (half - i) as f32 / half as f32));
        p
    };
    let window = super::spectral::hann(win);
    let nfft = (2 * win).next_power_of_two();
    let mut planner = RealFftPlanner::<f32>::new();
    let fwd = planner.plan_fft_forward(nfft);
    let inv = planner.plan_fft_inverse(nfft);
    let mut buf = fwd.make_input_vec();
    let mut spec = fwd.make_output_vec();
    let mut scratch = vec![Default::default(); fwd.get_scratch_len().max(inv.get_scratch_len())];
    let mut acc = vec![0f64; win];
    let mut count = 0usize;
    let mut t = 0;
    while t < n && t + win <= padded.len() {
        for ((b, p), w) in buf.iter_mut().zip(&padded[t..t + win]).zip(&window) {
            *b = p * w;
        }
        buf[win..].fill(0.0);
        let _ = fwd.process_with_scratch(&mut buf, &mut spec, &mut scratch);
        for c in spec.iter_mut() {
            *c = realfft::num_complex::Complex::new(c.norm_sqr(), 0.0);
        }
        let _ = inv.process_with_scratch(&mut spec, &mut buf, &mut scratch);
        let peak = buf[..win].iter().fold(0f32, |m, v| m.max(v.abs()));
        if peak > 1e-12 {
            for (a, v) in acc.iter_mut().zip(&buf[..win]) {
                *a += (*v / peak) as f64;
            }
        }
        count += 1;
        t += STEP;
    }
    if count == 0 {
        return TempoEstimate {
            bpm: 0.0,
            strength: 0.0,
        };
    }
    let tg: Vec<f64> = acc.iter().map(|a| a / count as f64).collect();
    match best_peak(&tg, frame_rate) {
        Some(peak) => TempoEstimate {
            bpm: 60.0 * frame_rate / peak.lag,
            strength: peak.height,
        },
        None => TempoEstimate {
            bpm: 0.0,
            strength: 0.0,
        },
    }
}

/// A tempogram peak: its lag in frames (fractional) and its height.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Peak {
    lag: f64,
    height: f64,
}

/// The tempogram's peak that scores best under the tempo prior, each local maximum
/// refined to a fractional lag by the parabola through it and its two neighbours.
///
/// Why not librosa's best whole-frame lag: at 43 frames per second one frame of lag is
/// 5–8 % of tempo above 130 BPM (lag 18 is 143.6 BPM, lag 19 is 136.0), so the peak of a
/// song at 140 BPM falls between two lags and each holds only part of it. Such a tempo
/// then loses to a slower metrical level whose peak happens to sit on a whole lag (a song
/// at 140 read at 92, two thirds of it). The parabola restores the peak's height and
/// places its lag between frames.
fn best_peak(tg: &[f64], frame_rate: f64) -> Option<Peak> {
    let peaks = (2..tg.len().saturating_sub(1))
        .filter(|&l| tg[l] > 0.0 && tg[l] >= tg[l - 1] && tg[l] >= tg[l + 1])
        .map(|l| refine(tg[l - 1], tg[l], tg[l + 1], l));
    // A tempogram without an interior maximum (a monotone one): the best whole lag.
    best_scoring(peaks, frame_rate).or_else(|| best_whole_lag(tg, frame_rate))
}

/// librosa's choice: the best whole-frame lag under the prior.
fn best_whole_lag(tg: &[f64], frame_rate: f64) -> Option<Peak> {
    let whole = (1..tg.len()).map(|l| Peak {
        lag: l as f64,
        height: tg[l],
    });
    best_scoring(whole, frame_rate)
}

/// The candidate below `MAX_BPM` with the best `ln(1 + 10⁶·height)` + log-normal prior;
/// the first of equals.
fn best_scoring(candidates: impl Iterator<Item = Peak>, frame_rate: f64) -> Option<Peak> {
    candidates
        .filter(|p| p.lag > 0.0 && 60.0 * frame_rate / p.lag < MAX_BPM)
        .map(|p| {
            let bpm = 60.0 * frame_rate / p.lag;
            let prior = -0.5 * ((bpm.log2() - START_BPM.log2()) / STD_OCTAVES).powi(2);
            ((1e6 * p.height.max(0.0)).ln_1p() + prior, p)
        })
        .reduce(|best, c| if c.0 > best.0 { c } else { best })
        .map(|(_, p)| p)
}

/// The vertex of the parabola through `(l−1, a)`, `(l, b)`, `(l+1, c)`, with `b` the
/// largest; a flat top stays at `l`.
fn refine(a: f64, b: f64, c: f64, l: usize) -> Peak {
    let curvature = a - 2.0 * b + c;
    if curvature >= 0.0 {
        return Peak {
            lag: l as f64,
            height: b,
        };
    }
    let d = (0.5 * (a - c) / curvature).clamp(-0.5, 0.5);
    Peak {
        lag: l as f64 + d,
        height: b - 0.25 * (a - c) * d,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_peak_between_two_lags_is_placed_between_them() {
        // Samples of 1 − (x − 18.4)² at 17, 18, 19: the vertex is at 18.4, height 1.
        let f = |x: f64| 1.0 - (x - 18.4f64).powi(2);
        let p = refine(f(17.0), f(18.0), f(19.0), 18);
        assert!((p.lag - 18.4).abs() < 1e-9, "{p:?}");
        assert!((p.height - 1.0).abs() < 1e-9, "{p:?}");
        let flat = refine(0.5, 0.5, 0.5, 7);
        assert_eq!(flat.lag, 7.0);
    }

    /// Two peaks of equal true height, one on a whole lag (28, 92 BPM) and one between
    /// lags (18.5, 140 BPM): whole lags see the second one lower and pick 92 BPM; refined,
    /// the tempo near the prior's centre wins.
    #[test]
    fn a_fast_tempo_between_lags_is_not_lost_to_a_slower_level_on_a_whole_lag() {
        let fr = 43.066;
        let bump = |x: f64, c: f64| (1.0 - ((x - c) / 1.6).powi(2)).max(0.0);
        let tg: Vec<f64> = (0..60)
            .map(|l| 0.5 * bump(l as f64, 28.0) + 0.5 * bump(l as f64, 18.5))
            .collect();
        let whole = best_whole_lag(&tg, fr).unwrap();
        assert_eq!(whole.lag, 28.0, "whole lags pick the slow level");
        let p = best_peak(&tg, fr).unwrap();
        assert!((p.lag - 18.5).abs() < 0.05, "{p:?}");
        let bpm = 60.0 * fr / p.lag;
        assert!((bpm - 139.7).abs() < 0.5, "{bpm}");
    }
}
