//! Global tempo: mean autocorrelation tempogram (8 s Hann windows, each normalised to
//! its peak) weighted by a log-normal prior at 120 BPM with one octave of spread; its
//! peaks refined to fractional lags, the beat's family chosen by the peaks' multiples and
//! the octave within it by the prior.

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
    let none = TempoEstimate {
        bpm: 0.0,
        strength: 0.0,
    };
    let tempogram = Tempogram::new(frame_rate);
    let Some(tg) = tempogram.of(onset, STEP) else {
        return none;
    };
    match best_peak(&tg, &tempogram.overlap, frame_rate) {
        Some(peak) => TempoEstimate {
            bpm: 60.0 * frame_rate / peak.lag,
            strength: peak.height,
        },
        None => none,
    }
}

/// The autocorrelation tempogram's analysis window and FFT plans, made once per song and
/// shared by the song's tempo and every local one ([`sections`]).
struct Tempogram {
    win: usize,
    window: Vec<f32>,
    /// The window's overlap with itself at each lag ([`window_overlap`]).
    overlap: Vec<f64>,
    fwd: std::sync::Arc<dyn realfft::RealToComplex<f32>>,
    inv: std::sync::Arc<dyn realfft::ComplexToReal<f32>>,
}

impl Tempogram {
    fn new(frame_rate: f64) -> Tempogram {
        let win = (AC_SIZE_S * frame_rate).floor() as usize;
        let window = super::spectral::hann(win);
        let nfft = (2 * win).next_power_of_two();
        let mut planner = RealFftPlanner::<f32>::new();
        Tempogram {
            win,
            overlap: window_overlap(&window),
            window,
            fwd: planner.plan_fft_forward(nfft),
            inv: planner.plan_fft_inverse(nfft),
        }
    }

    /// The mean autocorrelation tempogram of `onset` over windows `step` frames apart
    /// (lags 0 to the window's length, each window normalised to its peak); `None` when
    /// no window fits.
    fn of(&self, onset: &[f32], step: usize) -> Option<Vec<f64>> {
        let (win, fwd, inv) = (self.win, &self.fwd, &self.inv);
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
        let mut buf = fwd.make_input_vec();
        let mut spec = fwd.make_output_vec();
        let mut scratch =
            vec![Default::default(); fwd.get_scratch_len().max(inv.get_scratch_len())];
        let mut acc = vec![0f64; win];
        let mut count = 0usize;
        let mut t = 0;
        while t < n && t + win <= padded.len() {
            for ((b, p), w) in buf.iter_mut().zip(&padded[t..t + win]).zip(&self.window) {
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
            t += step.max(1);
        }
        (count > 0).then(|| acc.iter().map(|a| a / count as f64).collect())
    }
}

/// `x` at a fractional index, linear between its neighbours; `None` past its end.
fn at(x: &[f64], lag: f64) -> Option<f64> {
    let i = lag.floor() as usize;
    let f = lag - i as f64;
    (i + 1 < x.len()).then(|| (1.0 - f) * x[i] + f * x[i + 1])
}

/// Seconds of music each local tempo is read from, and between their starts.
const SECTION_WINDOW_S: f64 = 16.0;
const SECTION_HOP_S: f64 = 4.0;
/// A local tempo is another tempo when, brought to the song's octave, it differs from
/// the song's by more than this factor ...
const SECTION_MIN_RATIO: f64 = 1.08;
/// ... and its tempogram peak is this many times the tempogram at the song's period
/// there (at its half, single or double lag): the song's period has gone from the music,
/// not merely lost to a syncopation.
const SECTION_DOMINANCE: f64 = 1.5;
/// Consecutive windows that must agree (within 4 %) on the other tempo: 24 s of music.
const SECTION_MIN_WINDOWS: usize = 3;
const SECTION_AGREEMENT: f64 = 1.04;
/// The local tempograms average every 16th window (0.37 s apart), not every 4th as the
/// song's: 40 windows read a 16 s stretch's tempo as well, at a quarter of the cost.
const SECTION_STEP: usize = 16;

/// A stretch of the song played at another tempo than the song's: onset frames
/// `start..end` and its tempo, brought to within half an octave of the song's.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Section {
    pub start: usize,
    pub end: usize,
    pub bpm: f64,
}

/// The stretches of a song whose tempo is not the song's `bpm` (docs/music-analysis.md,
/// "Tempo: sections"). Every 4 s the tempo of the next 16 s is estimated as the song's
/// is; a window reads another tempo when that tempo, brought to the song's octave, is
/// more than 8 % off and its peak is 1.5 times the tempogram at the song's period. Three
/// windows in a row that agree within 4 % make a section, from a hop before the first
/// one's centre to a hop after the last one's (to the song's ends where they reach
/// them). A steady song has none, and is tracked exactly as before.
pub fn sections(onset: &[f32], frame_rate: f64, bpm: f64) -> Vec<Section> {
    let win = (SECTION_WINDOW_S * frame_rate) as usize;
    let hop = (SECTION_HOP_S * frame_rate) as usize;
    let n = onset.len();
    if bpm <= 0.0 || hop == 0 || n < win + SECTION_MIN_WINDOWS * hop {
        return Vec::new();
    }
    let song_lag = 60.0 * frame_rate / bpm;
    let tempogram = Tempogram::new(frame_rate);
    let starts: Vec<usize> = (0..=n - win).step_by(hop).collect();
    // Per window: the other tempo it reads, if it reads one.
    let other: Vec<Option<f64>> = starts
        .iter()
        .map(|&s| {
            let tg = tempogram.of(&onset[s..s + win], SECTION_STEP)?;
            let peak = best_peak(&tg, &tempogram.overlap, frame_rate)?;
            let local = 60.0 * frame_rate / peak.lag;
            let folded = local * 2f64.powf((bpm / local).log2().round());
            let song_height = [0.5, 1.0, 2.0]
                .iter()
                .filter_map(|m| at(&tg, m * song_lag))
                .fold(0.0, f64::max);
            let off = (folded / bpm).ln().abs() > SECTION_MIN_RATIO.ln();
            (off && peak.height > SECTION_DOMINANCE * song_height.max(0.0)).then_some(folded)
        })
        .collect();
    let mut out = Vec::new();
    let mut k = 0;
    while k < other.len() {
        let Some(first) = other[k] else {
            k += 1;
            continue;
        };
        let mut run = vec![first];
        let mut j = k + 1;
        while let Some(Some(b)) = other.get(j) {
            if (b / first).ln().abs() > SECTION_AGREEMENT.ln() {
                break;
            }
            run.push(*b);
            j += 1;
        }
        if run.len() >= SECTION_MIN_WINDOWS {
            run.sort_by(f64::total_cmp);
            let centre = |i: usize| starts[i] + win / 2;
            let start = if k == 0 {
                0
            } else {
                centre(k).saturating_sub(hop)
            };
            let end = if j == other.len() {
                n
            } else {
                (centre(j - 1) + hop).min(n)
            };
            out.push(Section {
                start,
                end,
                bpm: run[run.len() / 2],
            });
        }
        k = j;
    }
    out
}

/// A tempogram peak: its lag in frames (fractional) and its height.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Peak {
    lag: f64,
    height: f64,
}

/// The tempo's peak: every local maximum of the tempogram refined to a fractional lag
/// (the parabola through it and its two neighbours), then the *family* of the beat chosen
/// by how well each peak's multiples are periods too, then the octave within the family by
/// the prior.
///
/// Why refine before choosing, not librosa's best whole-frame lag: at 43 frames per second
/// one frame of lag is 5–8 % of tempo above 130 BPM (lag 18 is 143.6 BPM, lag 19 is 136.0),
/// so the peak of a song at 140 BPM falls between two lags and each holds only part of it.
/// Such a tempo then loses to a slower metrical level whose peak happens to sit on a whole
/// lag (a song at 140 read at 92, two thirds of it).
///
/// Why the family: music that syncopates on sixteenths (3 + 3 + 2, common in electronic
/// music) has autocorrelation peaks at 3 and 5 sixteenths as high as at the beat's 4, and
/// one of those can win alone (a song at 140 read at 112, five sixteenths). But a beat
/// period's multiples are periods of the music too, while five sixteenths' double (ten) is
/// not: [`family_score`] averages the peak with the tempogram at 2 and 4 times its lag.
/// That favours faster levels (all their multiples are periods), so the octave is then
/// chosen as before, by [`score`], among the peaks at ½, 1 and 2 times the family's lag.
fn best_peak(tg: &[f64], overlap: &[f64], frame_rate: f64) -> Option<Peak> {
    let peaks: Vec<Peak> = refined_peaks(tg)
        .filter(|p| in_range(p, frame_rate))
        .collect();
    let family = best_by(peaks.iter().copied(), |p| {
        let lag = p.lag;
        let height = family_score(tg, overlap, p);
        score(&Peak { lag, height }, frame_rate)
    });
    let Some(family) = family else {
        // A tempogram without an interior maximum (a monotone one): the best whole lag.
        return best_whole_lag(tg, frame_rate);
    };
    let octaves = peaks.iter().copied().filter(|p| {
        [0.5, 1.0, 2.0]
            .iter()
            .any(|m| (p.lag / (m * family.lag) - 1.0).abs() < OCTAVE_TOLERANCE)
    });
    best_scoring(octaves, frame_rate)
}

/// Every positive local maximum of the tempogram (not its ends), refined by [`refine`].
fn refined_peaks(tg: &[f64]) -> impl Iterator<Item = Peak> + '_ {
    (2..tg.len().saturating_sub(1))
        .filter(|&l| tg[l] > 0.0 && tg[l] >= tg[l - 1] && tg[l] >= tg[l + 1])
        .map(|l| refine(tg[l - 1], tg[l], tg[l + 1], l))
}

/// How far from ½, 1 or 2 times the family's lag a peak may lie to be one of its octaves.
const OCTAVE_TOLERANCE: f64 = 0.06;
/// The multiples of a candidate lag that [`family_score`] reads: half a bar and a bar of 4/4,
/// and, in any metre, periods of the music when the lag is its beat.
const FAMILY_MULTIPLES: [f64; 2] = [2.0, 4.0];

/// Mean of the peak's height and the tempogram at 2 and 4 times its lag, each divided by
/// the analysis window's own overlap at that lag: a windowed autocorrelation shrinks with
/// lag by how little of the window still overlaps itself, which would otherwise count a
/// slow candidate's far multiples as weak. Multiples beyond half the window (where the
/// overlap is down to 1/6) count 0: too little overlaps there to read.
fn family_score(tg: &[f64], overlap: &[f64], p: &Peak) -> f64 {
    let limit = overlap.len() as f64 / 2.0;
    let unbiased = |lag: f64, height: f64| match at(overlap, lag) {
        Some(w) if lag <= limit && w > 0.0 => height / w,
        _ => 0.0,
    };
    let own = unbiased(p.lag, p.height);
    let multiples: f64 = FAMILY_MULTIPLES
        .iter()
        .map(|k| at(tg, k * p.lag).map_or(0.0, |h| unbiased(k * p.lag, h)))
        .sum();
    (own + multiples) / (1 + FAMILY_MULTIPLES.len()) as f64
}

/// The window's autocorrelation over its energy, lag 0 to its length: what a periodic
/// signal's normalised windowed autocorrelation is scaled by at each lag.
fn window_overlap(window: &[f32]) -> Vec<f64> {
    let energy: f64 = window.iter().map(|&w| (w as f64).powi(2)).sum();
    (0..window.len())
        .map(|l| {
            window
                .iter()
                .zip(&window[l..])
                .map(|(&a, &b)| a as f64 * b as f64)
                .sum::<f64>()
                / energy.max(1e-30)
        })
        .collect()
}

fn in_range(p: &Peak, frame_rate: f64) -> bool {
    p.lag > 0.0 && 60.0 * frame_rate / p.lag < MAX_BPM
}

/// `ln(1 + 10⁶·height)` + the log-normal prior on the peak's tempo.
fn score(p: &Peak, frame_rate: f64) -> f64 {
    let bpm = 60.0 * frame_rate / p.lag;
    let prior = -0.5 * ((bpm.log2() - START_BPM.log2()) / STD_OCTAVES).powi(2);
    (1e6 * p.height.max(0.0)).ln_1p() + prior
}

/// librosa's choice: the best whole-frame lag under the prior.
fn best_whole_lag(tg: &[f64], frame_rate: f64) -> Option<Peak> {
    let whole = (1..tg.len()).map(|l| Peak {
        lag: l as f64,
        height: tg[l],
    });
    best_scoring(whole, frame_rate)
}

/// The candidate below `MAX_BPM` with the best [`score`]; the first of equals.
fn best_scoring(candidates: impl Iterator<Item = Peak>, frame_rate: f64) -> Option<Peak> {
    best_by(candidates.filter(|p| in_range(p, frame_rate)), |p| {
        score(p, frame_rate)
    })
}

/// The candidate with the highest `key`; the first of equals.
fn best_by(candidates: impl Iterator<Item = Peak>, key: impl Fn(&Peak) -> f64) -> Option<Peak> {
    candidates
        .map(|p| (key(&p), p))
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

    const FR: f64 = 43.066;

    fn overlap() -> Vec<f64> {
        window_overlap(&crate::music::spectral::hann(344))
    }

    /// A tempogram as a windowed autocorrelation shows it: a peak of height `h` at every
    /// lag of `peaks` (`(lag, h)`), each scaled by the window's overlap at its lag.
    fn tempogram(peaks: &[(f64, f64)]) -> Vec<f64> {
        let ov = overlap();
        let bump = |x: f64, c: f64| (1.0 - ((x - c) / 1.6).powi(2)).max(0.0);
        (0..344)
            .map(|l| {
                let x = l as f64;
                peaks
                    .iter()
                    .map(|&(c, h)| h * ov[c.round() as usize] * bump(x, c))
                    .sum()
            })
            .collect()
    }

    /// A beat of period `lag` with all its multiples up to the window's length.
    fn beat(lag: f64, h: f64) -> Vec<(f64, f64)> {
        (1..)
            .map(|k| (k as f64 * lag, h))
            .take_while(|&(l, _)| l < 340.0)
            .collect()
    }

    /// A beat between lags (18.5, 140 BPM), and a peak as high at 1.5 beats sitting on a
    /// whole lag (28, 92 BPM): whole lags see the beat's peak lower and pick 92 BPM;
    /// refined, the beat wins.
    #[test]
    fn a_fast_tempo_between_lags_is_not_lost_to_a_slower_level_on_a_whole_lag() {
        let mut peaks = beat(18.5, 0.5);
        peaks.push((28.0, 0.5));
        let tg = tempogram(&peaks);
        let whole = best_whole_lag(&tg, FR).unwrap();
        assert_eq!(whole.lag, 28.0, "whole lags pick the slow level");
        let p = best_peak(&tg, &overlap(), FR).unwrap();
        assert!((p.lag - 18.5).abs() < 0.05, "{p:?}");
        let bpm = 60.0 * FR / p.lag;
        assert!((bpm - 139.7).abs() < 0.5, "{bpm}");
    }

    /// A beat at lag 18.5 (140 BPM) and a higher peak at five sixteenths of it (23.1,
    /// 112 BPM) whose double is no period: the family of the beat wins, though its own peak
    /// alone scores lower.
    #[test]
    fn a_syncopation_peak_loses_to_the_beat_whose_multiples_are_periods() {
        let mut peaks = beat(18.5, 0.5);
        peaks.push((23.1, 0.6));
        let tg = tempogram(&peaks);
        let alone = best_scoring(refined_peaks(&tg), FR).unwrap();
        assert!((alone.lag - 23.1).abs() < 0.05, "peaks alone: {alone:?}");
        let p = best_peak(&tg, &overlap(), FR).unwrap();
        assert!((p.lag - 18.5).abs() < 0.05, "{p:?}");
    }

    /// The family may be a faster level than the song's beat (its multiples are all
    /// periods); the octave is still the prior's: a slow song (70 BPM, lag 36.9) whose beat
    /// peak is much higher than its half-beat's keeps its slow tempo.
    #[test]
    fn the_octave_within_the_family_is_chosen_by_the_prior() {
        let mut peaks = beat(36.9, 0.8);
        peaks.push((18.45, 0.3));
        let tg = tempogram(&peaks);
        let p = best_peak(&tg, &overlap(), FR).unwrap();
        assert!((p.lag - 36.9).abs() < 0.05, "{p:?}");
        // A beat at 140 whose every multiple is as strong reads at 140, not at half of it.
        let p = best_peak(&tempogram(&beat(18.45, 0.5)), &overlap(), FR).unwrap();
        assert!((p.lag - 18.45).abs() < 0.05, "{p:?}");
    }

    #[test]
    fn the_window_overlap_falls_from_one_to_zero() {
        let o = overlap();
        assert!((o[0] - 1.0).abs() < 1e-9);
        assert!(o.windows(2).all(|w| w[1] <= w[0] + 1e-12));
        assert!(o[343] < 1e-3 && o[172] < 0.2 && o[172] > 0.1, "{}", o[172]);
    }
}
