//! Music: decode any common audio, track the beats, cut 16-beat segments and
//! describe each with the 30 features of Tzanetakis & Cook (2002).
//!
//! Segments: 16 beats each, in order. The first segment starts at 0 s (the lead-in
//! before the first beat belongs to it); each segment ends where the next one's first
//! beat is; the last segment ends at the end of the song. A trailing part of fewer
//! than 16 beats becomes a final, shorter segment (`beat_count` < 16).

use std::path::Path;

use serde::{Deserialize, Serialize};

pub mod beats;
pub mod decode;
mod error;
pub mod features;
pub mod onset;
pub mod resample;
pub mod sound;
pub mod spectral;
mod stats;
pub mod tempo;

pub use error::MusicError;
pub use stats::{corpus_stats, FeatureStats};

/// Analysis sample rate in Hz.
pub const SAMPLE_RATE: u32 = 22_050;
/// Beats per segment, as in the paper.
pub const BEATS_PER_SEGMENT: usize = 16;
/// How much later than the sound the onset envelope shows an onset, taken off when beat
/// frames become seconds. The envelope follows librosa, which shifts it by
/// `lag + n_fft / (2·hop)` = 3 frames although its frames are already centred; a beat then
/// sits 22 ms after a click in silence, 45 ms after a kick in noise, and on the bundled
/// tracks 23 ms (median) after Essentia's and 37 ms after madmom's beats. One onset frame
/// (23 ms) is taken off (docs/music-analysis.md, "Time base").
pub const ONSET_LATENCY_S: f64 = onset::HOP as f64 / SAMPLE_RATE as f64;
/// Fewer tracked beats than this means no usable beat.
const MIN_BEATS: usize = 4;
/// Mean onset strength (dB of mel flux per frame) below which nothing changes: a steady
/// tone or drone has ~0.003, music ~1.
const MIN_MEAN_ONSET_DB: f32 = 0.05;
/// Tempogram peak (mean normalised autocorrelation) below which no pulse repeats: the
/// music is still danced, on the beats the tracker chose, and the analysis says the pulse
/// is weak ([`MusicAnalysis::weak_pulse`]). On the bundled tracks and their excerpts the
/// peak is 0.28-0.92; notes at random intervals of 0.1-2 s give 0.02-0.05.
pub const WEAK_PULSE_STRENGTH: f64 = 0.1;
/// Peak level below which the music counts as silent (−80 dBFS).
const SILENCE_PEAK: f32 = 1e-4;

/// What the rest of the pipeline needs from a song (also the JSON of `analyze-music`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MusicAnalysis {
    pub duration_s: f64,
    /// Analysis sample rate in Hz.
    pub sample_rate: u32,
    pub tempo_bpm: f64,
    pub beats_s: Vec<f64>,
    /// Beat-envelope strength at each beat ([`beat_envelope`]) over the song's 90th
    /// percentile of them, clamped to `[0, 1]`: how strongly the music marks the beat.
    #[serde(default)]
    pub beat_strengths: Vec<f64>,
    /// Beats added before the first and after the last tracked one, continuing the
    /// tracked beat to the song's ends (`beats::extend_to_ends`).
    #[serde(default)]
    pub beats_continued: [usize; 2],
    /// `[start, end]`, seconds: from the first to the last moment the music sounds
    /// (`sound::sounding_frames`). Before and after it the file is silent; no beat is
    /// continued there and the dance holds still (`synthesis::rest`). `None` in analyses
    /// stored before it was measured.
    #[serde(default)]
    pub sounding_s: Option<[f64; 2]>,
    /// `[start, end]`, seconds, of every silence inside the song of at least
    /// `sound::MIN_PAUSE_S` (a stop or a break): the beat goes on through it, the dance
    /// holds still (`synthesis::rest`). Empty in analyses stored before it was measured.
    #[serde(default)]
    pub pauses_s: Vec<[f64; 2]>,
    /// How strongly a tempo repeats: the tempogram's peak (mean normalised
    /// autocorrelation of the onset envelope at the chosen lag). `None` in analyses
    /// stored before it was kept.
    #[serde(default)]
    pub pulse_strength: Option<f64>,
    /// Stretches of the song at another tempo than `tempo_bpm`, where the beats follow
    /// theirs (`tempo::sections`); empty for a steady song, and in analyses stored before
    /// they were found.
    #[serde(default)]
    pub tempo_sections: Vec<TempoSection>,
    pub feature_names: Vec<String>,
    pub segments: Vec<MusicSegment>,
}

/// A stretch of the song at another tempo (seconds, and its tempo in BPM, brought to
/// within half an octave of the song's).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TempoSection {
    pub start_s: f64,
    pub end_s: f64,
    pub bpm: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MusicSegment {
    pub start_s: f64,
    pub end_s: f64,
    /// Index into `beats_s` of the segment's first beat.
    pub first_beat: usize,
    /// Beats in the segment: 16, fewer only for the trailing part of the song.
    pub beat_count: usize,
    /// The 30 features, in the order of `feature_names`.
    pub features: Vec<f64>,
    /// Loudness and onset density of the segment (not among the 30; used for energy).
    #[serde(default)]
    pub energy: SegmentEnergy,
    /// Mean frame RMS in dB over each of its bars of [`BAR_BEATS`] beats, in order; empty
    /// for a segment shorter than 16 beats. How loudness moves inside the segment.
    #[serde(default)]
    pub bar_loudness_db: Vec<f64>,
}

/// Beats per bar of [`MusicSegment::bar_loudness_db`].
pub const BAR_BEATS: usize = 4;

/// How loud and how busy a segment is.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct SegmentEnergy {
    /// Mean of the frame RMS (512-sample frames), in dB full scale.
    pub loudness_db: f64,
    /// Mean onset strength (dB of mel flux per frame).
    pub onset_mean: f64,
}

/// Energy descriptor names, in the order [`SegmentEnergy::to_vec`] gives them.
pub const ENERGY_NAMES: [&str; 2] = ["loudness_db", "onset_mean"];

impl SegmentEnergy {
    pub fn to_vec(self) -> Vec<f64> {
        vec![self.loudness_db, self.onset_mean]
    }
}

/// Caps checked before (and while) decoding.
#[derive(Debug, Clone, PartialEq)]
pub struct Limits {
    pub max_bytes: usize,
    pub max_duration_s: f64,
    pub max_channels: usize,
    /// Checked once per decoded packet.
    pub cancel: crate::cancel::Cancel,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_bytes: 64 << 20,
            max_duration_s: 20.0 * 60.0,
            max_channels: 8,
            cancel: Default::default(),
        }
    }
}

pub fn feature_names() -> [&'static str; 30] {
    features::FEATURE_NAMES
}

/// The music side of the correlation model: the 30 features, then [`ENERGY_NAMES`].
pub fn correlate_names() -> Vec<&'static str> {
    features::FEATURE_NAMES
        .iter()
        .chain(ENERGY_NAMES.iter())
        .copied()
        .collect()
}

/// Decode, resample, track beats, cut segments and compute their features.
/// CPU-bound and synchronous; decoder panics on crafted input become errors.
pub fn analyze_bytes(bytes: &[u8], limits: &Limits) -> Result<MusicAnalysis, MusicError> {
    analyze_bytes_noting(bytes, limits).map(|(a, _)| a)
}

/// [`analyze_bytes`], also saying whether the audio ended before its declared length
/// (the decodable part was analysed).
pub fn analyze_bytes_noting(
    bytes: &[u8],
    limits: &Limits,
) -> Result<(MusicAnalysis, bool), MusicError> {
    let (mono, truncated) = decode_mono_noting(bytes, limits)?;
    Ok((analyze_samples(&mono)?, truncated))
}

/// Decode and resample to mono at [`SAMPLE_RATE`]; decoder panics on crafted input
/// become errors.
pub fn decode_mono(bytes: &[u8], limits: &Limits) -> Result<Vec<f32>, MusicError> {
    decode_mono_noting(bytes, limits).map(|(m, _)| m)
}

/// [`decode_mono`], also saying whether the audio ended early.
fn decode_mono_noting(bytes: &[u8], limits: &Limits) -> Result<(Vec<f32>, bool), MusicError> {
    let decoded = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        decode::decode(bytes, limits)
    }))
    .map_err(|_| MusicError::DecodeFailed("the decoder crashed on this file".into()))??;
    limits.cancel.check()?;
    let mono = resample::resample(&decoded.samples, decoded.sample_rate, SAMPLE_RATE)?;
    drop(decoded.samples);
    limits.cancel.check()?;
    Ok((mono, decoded.truncated))
}

pub fn analyze_file(path: &Path, limits: &Limits) -> Result<MusicAnalysis, MusicError> {
    let io = |e: std::io::Error| MusicError::DecodeFailed(format!("{}: {e}", path.display()));
    let len = std::fs::metadata(path).map_err(io)?.len();
    if len > limits.max_bytes as u64 {
        return Err(MusicError::TooLarge {
            bytes: len as usize,
            limit: limits.max_bytes,
        });
    }
    analyze_bytes(&std::fs::read(path).map_err(io)?, limits)
}

/// [`analyze_bytes`] on tokio's blocking pool, for callers on the async runtime.
pub async fn analyze_bytes_async(
    bytes: Vec<u8>,
    limits: Limits,
) -> Result<MusicAnalysis, MusicError> {
    tokio::task::spawn_blocking(move || analyze_bytes(&bytes, &limits))
        .await
        .map_err(|e| MusicError::DecodeFailed(format!("analysis task failed: {e}")))?
}

/// Onset envelope, tempo and beat frames of mono audio at [`SAMPLE_RATE`].
pub struct BeatTrack {
    /// librosa's onset envelope (median flux over the mel bands): tempo, rhythm features,
    /// the segment energy.
    pub onset: Vec<f32>,
    /// What the beats are tracked, continued and weighed on ([`beat_envelope`]).
    pub beat_envelope: Vec<f32>,
    pub tempo_bpm: f64,
    /// Mean normalised autocorrelation at the tempo lag.
    pub pulse_strength: f64,
    pub beat_frames: Vec<usize>,
    /// The stretches tracked at their own tempo.
    pub sections: Vec<tempo::Section>,
}

/// How much the low-band flux counts against the median flux in [`beat_envelope`], each
/// in units of its own standard deviation, when the low band pulses at the tempo as
/// strongly as the median envelope does.
pub const LOW_BAND_WEIGHT: f32 = 3.0;

pub fn onset_frame_rate() -> f64 {
    SAMPLE_RATE as f64 / onset::HOP as f64
}

/// `median/σ(median) + g · LOW_BAND_WEIGHT · low/σ(low)`: the median over the mel bands,
/// as librosa tracks on, follows broadband sounds (hi-hats, snares) and can put the beat
/// on an off-beat hi-hat over a kick drum on the beat; the low bands (kick drum, bass)
/// mark which phase the beat is on (Goto 2001). Music without a bass line has only noise
/// there, so the low term counts for `g = clamp(r_low / r_median, 0, 1)`, `r` each
/// envelope's autocorrelation at the beat period `period` (frames), normalised by its
/// variance: how much the envelope pulses at the tempo. A term whose σ is 0 adds nothing.
pub fn beat_envelope(median: &[f32], low: &[f32], period: usize) -> Vec<f32> {
    let n = median.len().min(low.len());
    let (median, low) = (&median[..n], &low[..n]);
    // 1/σ and the normalised autocorrelation at `period`; (0, 0) for a constant envelope.
    let shape = |x: &[f32]| {
        let mean = x.iter().map(|&v| v as f64).sum::<f64>() / n.max(1) as f64;
        let var = x.iter().map(|&v| (v as f64 - mean).powi(2)).sum::<f64>();
        if var <= 0.0 {
            return (0.0, 0.0);
        }
        let lagged = if period > 0 && period < n {
            x.iter()
                .zip(&x[period..])
                .map(|(&a, &b)| (a as f64 - mean) * (b as f64 - mean))
                .sum::<f64>()
                / var
        } else {
            0.0
        };
        ((n as f64 / var).sqrt(), lagged)
    };
    let ((a, r_med), (b, r_low)) = (shape(median), shape(low));
    let gate = if r_med > 0.0 {
        (r_low / r_med).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let b = b * gate * LOW_BAND_WEIGHT as f64;
    median
        .iter()
        .zip(low)
        .map(|(&m, &l)| (a * m as f64 + b * l as f64) as f32)
        .collect()
}

pub fn track_beats(y: &[f32]) -> BeatTrack {
    let fr = onset_frame_rate();
    let env = onset::onset_envelopes(y, SAMPLE_RATE as f64);
    let est = tempo::estimate(&env.median, fr);
    let period = beats::period_frames(est.bpm.max(1e-9), fr).round() as usize;
    let beat_envelope = beat_envelope(&env.median, &env.low, period);
    let (beat_frames, sections) = if env.median.iter().any(|&v| v > 0.0) {
        let sections = tempo::sections(&env.median, fr, est.bpm);
        let beats = beats::track_sections(&beat_envelope, est.bpm, fr, &sections);
        (beats, sections)
    } else {
        (Vec::new(), Vec::new())
    };
    BeatTrack {
        onset: env.median,
        beat_envelope,
        tempo_bpm: est.bpm,
        pulse_strength: est.strength,
        beat_frames,
        sections,
    }
}

/// Full analysis of mono audio at [`SAMPLE_RATE`].
pub fn analyze_samples(y: &[f32]) -> Result<MusicAnalysis, MusicError> {
    let sr = SAMPLE_RATE as f64;
    if y.iter().fold(0f32, |m, v| m.max(v.abs())) < SILENCE_PEAK {
        return Err(MusicError::Silence);
    }
    let duration_s = y.len() as f64 / sr;
    // Beats and frame features are independent: two cores halve the analysis, one core
    // (RAYON_NUM_THREADS=1, or a busy pool) runs them in turn at no extra cost.
    let (bt, (timbral, pitch)) = rayon::join(
        || track_beats(y),
        || {
            (
                features::timbral::frames(y, sr),
                features::pitch::frames(y, sr),
            )
        },
    );
    let mean_onset = bt.onset.iter().sum::<f32>() / bt.onset.len().max(1) as f32;
    // A weak pulse (rubato, free time) is still danced; too few beats or an envelope that
    // never moves (a steady tone, a drone) is not music to dance to.
    if bt.beat_frames.len() < MIN_BEATS || mean_onset < MIN_MEAN_ONSET_DB {
        return Err(MusicError::NoBeat);
    }
    let fr = onset_frame_rate();
    let hop_s = onset::HOP as f64 / sr;
    // Frame RMS and the onset envelope share the 512-sample hop: one index for both.
    let last_frame = bt.beat_envelope.len().saturating_sub(1);
    let (first_sound, last_sound) = sound::sounding_frames(&timbral.rms).unwrap_or((0, last_frame));
    let (beat_frames, before, after) =
        beats::extend_to_ends(&bt.beat_frames, &bt.beat_envelope, first_sound..=last_sound);
    let beats_s: Vec<f64> = beat_frames
        .iter()
        // Beats are at least a period apart, so only the first can fall below 0.
        .map(|&f| (f as f64 / fr - ONSET_LATENCY_S).max(0.0))
        .collect();
    let mut segments = Vec::new();
    let mut first = 0;
    while first < beats_s.len() {
        let count = BEATS_PER_SEGMENT.min(beats_s.len() - first);
        let start_s = if first == 0 { 0.0 } else { beats_s[first] };
        let end_s = beats_s.get(first + count).copied().unwrap_or(duration_s);
        let mut f = Vec::with_capacity(30);
        // Onset and timbral frames share the 512-sample hop, centred on t·hop.
        let frame = |s: f64| ((s * sr / onset::HOP as f64).ceil() as usize).min(bt.onset.len());
        let (a, b) = (frame(start_s), frame(end_s));
        features::timbral::summarise(&timbral, a, b, &mut f);
        features::rhythm::features(&bt.onset[a..b.max(a)], fr, &mut f);
        let centre = features::pitch::FRAME as f64 * features::pitch::DECIMATE as f64 / 2.0;
        let pframe = |s: f64| ((s * sr - centre) / pitch.hop_in as f64).ceil().max(0.0) as usize;
        features::pitch::features(&pitch, pframe(start_s), pframe(end_s), &mut f);
        debug_assert_eq!(f.len(), 30);
        let energy = segment_energy(&timbral.rms, &bt.onset, a, b);
        let bar_loudness_db = if count == BEATS_PER_SEGMENT {
            (0..BEATS_PER_SEGMENT / BAR_BEATS)
                .map(|k| {
                    let t = |i: usize| beats_s.get(first + i).copied().unwrap_or(end_s);
                    let (fa, fb) = (frame(t(k * BAR_BEATS)), frame(t((k + 1) * BAR_BEATS)));
                    segment_energy(&timbral.rms, &bt.onset, fa, fb).loudness_db
                })
                .collect()
        } else {
            Vec::new()
        };
        for v in f.iter_mut() {
            if !v.is_finite() {
                *v = 0.0;
            }
        }
        segments.push(MusicSegment {
            start_s,
            end_s,
            first_beat: first,
            beat_count: count,
            features: f,
            energy,
            bar_loudness_db,
        });
        first += count;
    }
    Ok(MusicAnalysis {
        duration_s,
        sample_rate: SAMPLE_RATE,
        tempo_bpm: bt.tempo_bpm,
        beat_strengths: beat_strengths(&bt.beat_envelope, &beat_frames),
        beats_continued: [before, after],
        sounding_s: Some([
            (first_sound as f64 * hop_s).min(duration_s),
            (last_sound as f64 * hop_s).min(duration_s),
        ]),
        pauses_s: sound::pauses(&timbral.rms, (sound::MIN_PAUSE_S / hop_s).ceil() as usize)
            .into_iter()
            .map(|(a, b)| {
                [
                    (a as f64 * hop_s).min(duration_s),
                    (b as f64 * hop_s).min(duration_s),
                ]
            })
            .collect(),
        beats_s,
        pulse_strength: Some(bt.pulse_strength),
        tempo_sections: bt
            .sections
            .iter()
            .map(|x| TempoSection {
                start_s: (x.start as f64 / fr).min(duration_s),
                end_s: (x.end as f64 / fr).min(duration_s),
                bpm: x.bpm,
            })
            .collect(),
        feature_names: feature_names().iter().map(|s| s.to_string()).collect(),
        segments,
    })
}

impl MusicAnalysis {
    /// The music has no steady beat (its pulse strength is below
    /// [`WEAK_PULSE_STRENGTH`]): the beats are the tracker's best guess at a tempo the
    /// music does not keep.
    pub fn weak_pulse(&self) -> bool {
        self.pulse_strength.is_some_and(|p| p < WEAK_PULSE_STRENGTH)
    }
}

/// Mean RMS (dB) and mean onset strength over frames `[a, b)`.
fn segment_energy(rms: &[f32], onset: &[f32], a: usize, b: usize) -> SegmentEnergy {
    let mean = |x: &[f32]| {
        let (a, b) = (a.min(x.len()), b.min(x.len()));
        if b > a {
            x[a..b].iter().map(|&v| v as f64).sum::<f64>() / (b - a) as f64
        } else {
            0.0
        }
    };
    SegmentEnergy {
        loudness_db: 20.0 * mean(rms).max(1e-5).log10(),
        onset_mean: mean(onset),
    }
}

/// Onset strength at each beat (the envelope's maximum within ±2 frames, ±46 ms), over
/// the 90th percentile of those values, clamped to `[0, 1]`.
pub fn beat_strengths(onset: &[f32], beats: &[usize]) -> Vec<f64> {
    let raw: Vec<f64> = beats
        .iter()
        .map(|&f| {
            let (a, b) = (f.saturating_sub(2), (f + 3).min(onset.len()));
            onset[a.min(b)..b].iter().fold(0f32, |m, &v| m.max(v)) as f64
        })
        .collect();
    let mut sorted = raw.clone();
    sorted.sort_by(f64::total_cmp);
    let p90 = sorted
        .get(((sorted.len().max(1) - 1) as f64 * 0.9).round() as usize)
        .copied()
        .unwrap_or(0.0);
    raw.iter()
        .map(|v| if p90 > 0.0 { (v / p90).min(1.0) } else { 1.0 })
        .collect()
}

#[cfg(test)]
mod beat_envelope_tests {
    use super::*;

    /// A pulse every `period` frames, `phase` frames in.
    fn pulses(n: usize, period: usize, phase: usize) -> Vec<f32> {
        (0..n)
            .map(|t| if t % period == phase { 1.0 } else { 0.0 })
            .collect()
    }

    #[test]
    fn the_low_band_counts_as_far_as_it_pulses_at_the_tempo() {
        let (n, p) = (2000, 20);
        let median = pulses(n, p, 10);
        let kick = pulses(n, p, 0);
        // A low band on the beat, pulsing as regularly as the median: full weight, so the
        // kick's frames outweigh the median's.
        let b = beat_envelope(&median, &kick, p);
        assert!(b[0] > 1.5 * b[10], "{} against {}", b[0], b[10]);
        // Irregular low-band bursts (a fixed pseudo-random pattern, not at the period):
        // the gate leaves the median's frames on top.
        let mut x = 7u32;
        let rumble: Vec<f32> = (0..n)
            .map(|_| {
                x = x.wrapping_mul(1_103_515_245).wrapping_add(12_345);
                if (x >> 16).is_multiple_of(17) {
                    1.0
                } else {
                    0.0
                }
            })
            .collect();
        let b = beat_envelope(&median, &rumble, p);
        let on_median = (0..n)
            .filter(|t| t % p == 10)
            .map(|t| b[t])
            .fold(f32::MAX, f32::min);
        let on_rumble = (0..n)
            .filter(|&t| rumble[t] > 0.0 && t % p != 10)
            .map(|t| b[t])
            .fold(0f32, f32::max);
        assert!(
            on_median > 2.0 * on_rumble,
            "{on_median} against {on_rumble}"
        );
        // A silent low band adds nothing.
        let b = beat_envelope(&median, &vec![0.0; n], p);
        assert!(b
            .iter()
            .zip(&median)
            .all(|(x, m)| (x == &0.0) == (m == &0.0)));
    }
}
