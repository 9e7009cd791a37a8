//! Objective measures of a dance against its music, as the field reports them
//! (a user study cannot run here). Formulas: docs/evaluation.md.

pub mod beats;
pub mod feet;
pub mod seams;
pub mod structure;

pub use beats::{bas_aist, bas_bailando, motion_beats_aist, BeatScores};
pub use feet::{foot_skating, FootSkating};
pub use seams::seam_jump_ratio;
pub use structure::{structure_score, StructureScore};

use glam::DVec3;

/// Summed joint speed per frame (m/s): `e(t) = Σ_j ‖p_j(t) − p_j(t−1)‖ · fps`, with
/// `e(0) = e(1)` so the envelope has one value per frame.
pub fn kinetic_envelope(positions: &[Vec<DVec3>], fps: f64) -> Vec<f64> {
    let joints = positions.first().map_or(0, Vec::len);
    crate::motion::accents::summed_speed(positions, joints, fps)
}

use serde::Serialize;

use crate::motion::body::BodyMap;
use crate::motion::{Clip, MotionError};
use crate::music::MusicAnalysis;

/// Every measure of one dance against its music.
#[derive(Debug, Clone, Serialize)]
pub struct Evaluation {
    pub duration_s: f64,
    pub fps: f64,
    pub music_tempo_bpm: f64,
    pub music_beats: usize,
    #[serde(flatten)]
    pub beats: BeatScores,
    /// Pearson r between the upper triangles of the music and motion SSMs, both
    /// over the music's 16-beat segments (features z-scored within the dance for
    /// motion, against the music corpus for music).
    pub ssm_correlation: Option<f64>,
    /// The same on descriptors matching never uses (`structure`), with its Mantel
    /// p-value; `None` without the audio or with fewer than 3 segments.
    pub structure: Option<StructureScore>,
    /// Pearson r over music segments between the music's mean RMS and the dance's mean
    /// joint speed; `None` with fewer than 3 segments.
    pub energy_correlation: Option<f64>,
    /// The same over the whole 16-beat segments only: a song's shorter last segment holds
    /// its fade-out or the silence after it, where a dance that stops with the music is
    /// one point far from the others that can decide r alone.
    pub energy_correlation_full: Option<f64>,
    /// The same at the bar: Pearson r over the 4-beat bars of the whole 16-beat segments
    /// (each split in four) between the music's RMS over the bar (from the audio) and the
    /// dance's mean joint speed; `None` without the audio or with fewer than 6 bars.
    /// Matching chooses a window per segment, so this shows how far the dance follows
    /// loudness inside a segment too.
    pub energy_correlation_bars: Option<f64>,
    /// How much the dance's energy rises and falls: the coefficient of variation (standard
    /// deviation over mean) of its mean joint speed over the whole 16-beat segments;
    /// `None` with fewer than 3.
    pub energy_variation: Option<f64>,
    /// Largest summed root-relative joint jerk of any frame over its 95th percentile.
    pub jerk_ratio: f64,
    /// Largest joint-velocity jump at a seam over the largest one elsewhere.
    pub seam_jump_ratio: Option<f64>,
    pub foot_skating: FootSkating,
    /// Metres per file unit used for the distance thresholds.
    pub unit_m: f64,
}

/// Metres per unit for evaluation: the file's real unit when known, else a
/// standard 1.7 m body height.
pub fn evaluation_unit(clip: &Clip) -> Result<f64, MotionError> {
    let scale = crate::motion::units::unit_m(clip)?;
    Ok(scale.known_unit_m.unwrap_or(scale.unit_m))
}

/// Every measure; `audio` (mono samples at the analysis rate) adds the structure
/// measure on descriptors matching does not use.
pub fn evaluate(
    music: &MusicAnalysis,
    audio: Option<&[f32]>,
    clip: &Clip,
    seams_s: &[f64],
) -> Result<Evaluation, MotionError> {
    let fps = clip.fps();
    // One FK pass: body-normalised points for the features, real metres (by
    // rescaling them) for the distance thresholds.
    let scale = crate::motion::units::unit_m(clip)?;
    let unit_m = scale.known_unit_m.unwrap_or(scale.unit_m);
    let feature_points = crate::motion::fk::clip_points_m(clip, scale.unit_m);
    let ratio = unit_m / scale.unit_m;
    let points: Vec<Vec<DVec3>> = feature_points
        .iter()
        .map(|f| f.iter().map(|p| *p * ratio).collect())
        .collect();
    let joints = clip.skeleton.joints.len();
    let joint_positions: Vec<Vec<DVec3>> = points.iter().map(|p| p[..joints].to_vec()).collect();
    let envelope = kinetic_envelope(&joint_positions, fps);
    let body = BodyMap::find(&clip.skeleton)?;
    let foot_skating = foot_skating(&points, fps, [body.left.ankle, body.right.ankle]);
    let (music_rows, motion_rows) = paired_segment_features(music, clip, &feature_points);
    let structure = audio.and_then(|y| {
        let m = structure::music_descriptors(y, music);
        let d = structure::motion_descriptors(&joint_positions, &body, fps, music);
        structure_score(&m, &d, 0).map(|s| StructureScore {
            music_agreement: structure::music_agreement(&m, music),
            motion_agreement: structure::motion_agreement(&d, &motion_rows),
            ..s
        })
    });
    Ok(Evaluation {
        duration_s: clip.duration_s(),
        fps,
        music_tempo_bpm: music.tempo_bpm,
        music_beats: music.beats_s.len(),
        beats: BeatScores::compute(&envelope, fps, &music.beats_s),
        ssm_correlation: ssm_correlation(&music_rows, &motion_rows),
        structure,
        energy_correlation: energy_correlation(music, &envelope, joints, fps, false),
        energy_correlation_full: energy_correlation(music, &envelope, joints, fps, true),
        energy_variation: energy_variation(music, &envelope, joints, fps),
        energy_correlation_bars: audio
            .and_then(|y| energy_correlation_bars(music, y, &envelope, joints, fps)),
        jerk_ratio: jerk_ratio(&joint_positions, fps),
        seam_jump_ratio: seam_jump_ratio(&joint_positions, fps, seams_s),
        foot_skating,
        unit_m,
    })
}

/// The dance's 37 motion features over each music segment's time span, paired
/// with that segment's music features; segments too short to describe are left out.
pub fn paired_segment_features(
    music: &MusicAnalysis,
    clip: &Clip,
    points: &[Vec<DVec3>],
) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
    let fps = clip.fps();
    let mut music_rows = Vec::new();
    let mut motion_rows = Vec::new();
    for s in &music.segments {
        let a = ((s.start_s * fps).round() as usize).min(points.len());
        let b = ((s.end_s * fps).round() as usize).min(points.len());
        if let Ok(f) = crate::motion::segment_features(&points[a..b], &clip.skeleton, fps) {
            music_rows.push(s.features.clone());
            motion_rows.push(f);
        }
    }
    (music_rows, motion_rows)
}

/// Body-normalised joint and End Site positions, as the motion features expect.
pub fn feature_points(clip: &Clip) -> Result<Vec<Vec<DVec3>>, MotionError> {
    let scale = crate::motion::units::unit_m(clip)?;
    Ok(crate::motion::fk::clip_points_m(clip, scale.unit_m))
}

/// [`Evaluation::ssm_correlation`] over the [`paired_segment_features`] rows.
fn ssm_correlation(music_rows: &[Vec<f64>], motion_rows: &[Vec<f64>]) -> Option<f64> {
    if music_rows.len() < 3 {
        return None;
    }
    let stats = crate::music::corpus_stats();
    let music_z =
        crate::matching::normalize::normalise_music(music_rows, &stats.mean, &stats.std).ok()?;
    let a = crate::matching::ssm(&music_z);
    let b = structure::feature_ssm(motion_rows)?;
    Some(crate::matching::ssm_correlation(&a, &b))
}

/// Per music segment (only the whole 16-beat ones when `full_only`): its mean RMS (linear)
/// and the dance's mean joint speed over it (`envelope` / joint count).
fn segment_energy(
    music: &MusicAnalysis,
    envelope: &[f64],
    joints: usize,
    fps: f64,
    full_only: bool,
) -> (Vec<f64>, Vec<f64>) {
    let mut loud = Vec::new();
    let mut speed = Vec::new();
    let whole = |s: &&crate::music::MusicSegment| {
        !full_only || s.beat_count == crate::music::BEATS_PER_SEGMENT
    };
    for s in music.segments.iter().filter(whole) {
        let a = ((s.start_s * fps).round() as usize).min(envelope.len());
        let b = ((s.end_s * fps).round() as usize).min(envelope.len());
        if b > a {
            loud.push(10f64.powf(s.energy.loudness_db / 20.0));
            speed.push(envelope[a..b].iter().sum::<f64>() / (b - a) as f64 / joints.max(1) as f64);
        }
    }
    (loud, speed)
}

/// Pearson r over the music segments (only the whole 16-beat ones when `full_only`)
/// between the mean RMS (linear) and the dance's mean joint speed.
pub fn energy_correlation(
    music: &MusicAnalysis,
    envelope: &[f64],
    joints: usize,
    fps: f64,
    full_only: bool,
) -> Option<f64> {
    let (loud, speed) = segment_energy(music, envelope, joints, fps, full_only);
    crate::matching::correlation::pearson(&loud, &speed)
}

/// Beats per bar for [`energy_correlation_bars`].
const BAR_BEATS: usize = 4;

/// [`Evaluation::energy_correlation_bars`]: `samples` mono at the analysis rate.
pub fn energy_correlation_bars(
    music: &MusicAnalysis,
    samples: &[f32],
    envelope: &[f64],
    joints: usize,
    fps: f64,
) -> Option<f64> {
    let sr = music.sample_rate as f64;
    let (mut loud, mut speed) = (Vec::new(), Vec::new());
    for seg in music
        .segments
        .iter()
        .filter(|s| s.beat_count == crate::music::BEATS_PER_SEGMENT)
    {
        for bar in 0..crate::music::BEATS_PER_SEGMENT / BAR_BEATS {
            let first = seg.first_beat + bar * BAR_BEATS;
            let (Some(&t0), Some(&t1)) = (
                music.beats_s.get(first),
                music.beats_s.get(first + BAR_BEATS),
            ) else {
                continue;
            };
            let (a, b) = (
                ((t0 * sr) as usize).min(samples.len()),
                ((t1 * sr) as usize).min(samples.len()),
            );
            let (fa, fb) = (
                ((t0 * fps).round() as usize).min(envelope.len()),
                ((t1 * fps).round() as usize).min(envelope.len()),
            );
            if b <= a || fb <= fa {
                continue;
            }
            let ms = samples[a..b]
                .iter()
                .map(|&v| (v as f64).powi(2))
                .sum::<f64>()
                / (b - a) as f64;
            loud.push(ms.sqrt());
            speed.push(
                envelope[fa..fb].iter().sum::<f64>() / (fb - fa) as f64 / joints.max(1) as f64,
            );
        }
    }
    if loud.len() < 6 {
        return None;
    }
    crate::matching::correlation::pearson(&loud, &speed)
}

/// [`Evaluation::energy_variation`].
pub fn energy_variation(
    music: &MusicAnalysis,
    envelope: &[f64],
    joints: usize,
    fps: f64,
) -> Option<f64> {
    let (_, speed) = segment_energy(music, envelope, joints, fps, true);
    if speed.len() < 3 {
        return None;
    }
    let n = speed.len() as f64;
    let mean = speed.iter().sum::<f64>() / n;
    let sd = (speed.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    (mean > 0.0).then(|| sd / mean)
}

/// Per frame, the summed root-relative joint jerk `Σ_j ‖Δ³(p_j − p_root)‖ · fps³`;
/// returns its maximum over its 95th percentile (1 for a motion too short to tell).
pub fn jerk_ratio(positions: &[Vec<DVec3>], fps: f64) -> f64 {
    if positions.len() < 8 {
        return 1.0;
    }
    let rel = |t: usize, j: usize| positions[t][j] - positions[t][0];
    let joints = positions[0].len();
    let mut jerk: Vec<f64> = (3..positions.len())
        .map(|t| {
            (0..joints)
                .map(|j| {
                    (rel(t, j) - 3.0 * rel(t - 1, j) + 3.0 * rel(t - 2, j) - rel(t - 3, j)).length()
                })
                .sum::<f64>()
                * fps
                * fps
                * fps
        })
        .collect();
    let max = jerk.iter().cloned().fold(0.0, f64::max);
    jerk.sort_by(f64::total_cmp);
    let p95 = jerk[((jerk.len() - 1) as f64 * 0.95).round() as usize];
    if p95 > 0.0 {
        max / p95
    } else {
        1.0
    }
}

#[cfg(test)]
mod energy_tests {
    use super::*;
    use crate::music::{MusicSegment, SegmentEnergy};

    /// Segments of `beats` beats at 1 s per beat with these loudnesses (dB), one after
    /// the other from 0.
    fn song(parts: &[(usize, f64)]) -> MusicAnalysis {
        let mut start = 0.0;
        let mut first = 0;
        let segments = parts
            .iter()
            .map(|&(beats, db)| {
                let s = MusicSegment {
                    start_s: start,
                    end_s: start + beats as f64,
                    first_beat: first,
                    beat_count: beats,
                    features: vec![0.0; 30],
                    energy: SegmentEnergy {
                        loudness_db: db,
                        onset_mean: 0.0,
                    },
                    bar_loudness_db: Vec::new(),
                };
                start += beats as f64;
                first += beats;
                s
            })
            .collect();
        MusicAnalysis {
            duration_s: start,
            sample_rate: crate::music::SAMPLE_RATE,
            tempo_bpm: 60.0,
            beats_s: (0..first).map(|b| b as f64).collect(),
            beat_strengths: vec![1.0; first],
            beats_continued: [0, 0],
            sounding_s: None,
            pauses_s: Vec::new(),
            pulse_strength: None,
            tempo_sections: Vec::new(),
            feature_names: Vec::new(),
            segments,
        }
    }

    /// An envelope at 10 fps holding `speed[k]` (summed over 2 joints) over segment k.
    fn envelope(music: &MusicAnalysis, speed: &[f64]) -> Vec<f64> {
        music
            .segments
            .iter()
            .zip(speed)
            .flat_map(|(s, &v)| {
                std::iter::repeat_n(2.0 * v, ((s.end_s - s.start_s) * 10.0) as usize)
            })
            .collect()
    }

    #[test]
    fn bar_energy_r_follows_loudness_inside_the_segments() {
        // Three whole segments and a short tail, beats 1 s apart: 12 bars of 4 s whose
        // loudness rises and falls inside each segment, not between them.
        let m = song(&[(16, -20.0), (16, -20.0), (16, -20.0), (4, -20.0)]);
        let amp = |bar: usize| [0.1f32, 0.4, 0.2, 0.8][bar % 4];
        let sr = crate::music::SAMPLE_RATE as usize;
        let samples: Vec<f32> = (0..52 * sr)
            .map(|i| {
                let bar = i / (4 * sr);
                amp(bar) * (i as f32 * 0.05).sin()
            })
            .collect();
        // An envelope at 10 fps (2 joints): the dance's speed per bar.
        let per_bar = |follow: bool| -> Vec<f64> {
            (0..520)
                .map(|f| {
                    let a = amp(f / 40) as f64;
                    2.0 * if follow { 1.0 + a } else { 2.0 - a }
                })
                .collect()
        };
        let r = energy_correlation_bars(&m, &samples, &per_bar(true), 2, 10.0).unwrap();
        assert!(r > 0.99, "{r}");
        let r = energy_correlation_bars(&m, &samples, &per_bar(false), 2, 10.0).unwrap();
        assert!(r < -0.99, "{r}");
        // Every segment is as loud as the others: the 16-beat measure has nothing to see.
        assert_eq!(energy_correlation(&m, &per_bar(true), 2, 10.0, true), None);
        // Too few bars: no value.
        let short = song(&[(16, -20.0), (4, -20.0)]);
        assert_eq!(
            energy_correlation_bars(&short, &samples, &per_bar(true), 2, 10.0),
            None
        );
    }

    #[test]
    fn a_short_last_segment_counts_in_energy_r_but_not_over_whole_segments() {
        // Louder segments danced faster, but the fade-out at the end danced fastest.
        let m = song(&[
            (16, -30.0),
            (16, -20.0),
            (16, -10.0),
            (16, -25.0),
            (4, -60.0),
        ]);
        let e = envelope(&m, &[1.0, 2.0, 3.0, 1.5, 8.0]);
        let whole = energy_correlation(&m, &e, 2, 10.0, true).unwrap();
        let all = energy_correlation(&m, &e, 2, 10.0, false).unwrap();
        assert!(whole > 0.95, "{whole}");
        assert!(all < 0.0, "{all}");
    }

    #[test]
    fn energy_variation_is_the_spread_of_segment_speeds_over_their_mean() {
        let m = song(&[(16, -20.0), (16, -20.0), (16, -20.0), (3, -20.0)]);
        let flat = envelope(&m, &[2.0, 2.0, 2.0, 9.0]);
        assert_eq!(energy_variation(&m, &flat, 2, 10.0), Some(0.0));
        let varied = envelope(&m, &[1.0, 2.0, 3.0, 9.0]);
        // Mean 2, sample standard deviation 1; the short last segment is left out.
        let cv = energy_variation(&m, &varied, 2, 10.0).unwrap();
        assert!((cv - 0.5).abs() < 1e-12, "{cv}");
        assert_eq!(
            energy_variation(&song(&[(16, -20.0), (16, -20.0)]), &varied, 2, 10.0),
            None
        );
    }
}
