//! Structure measured on descriptors that matching never sees (docs/evaluation.md).
//!
//! Matching makes the 37 motion features repeat where the 30 music features repeat. This
//! checks the same claim with other eyes: per music segment, 7 motion descriptors from the
//! written dance and 18 music descriptors from the audio, each z-scored within the song,
//! their self-similarity matrices (RMS difference of the z-scored vectors), the Pearson r
//! of the matrices' upper triangles, and a Mantel permutation test of that r (the dance's
//! segments shuffled, rows and columns together).

use glam::DVec3;
use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::matching::{ssm, ssm_correlation};
use crate::motion::body::BodyMap;
use crate::music::spectral::{power_to_db, MelBank, Stft};
use crate::music::MusicAnalysis;

/// Log-mel bands of the music descriptors.
pub const MEL_BANDS: usize = 16;
/// Permutations of the Mantel test.
pub const PERMUTATIONS: usize = 999;

pub const MOTION_DESCRIPTORS: [&str; 7] = [
    "speed_mean",
    "speed_std",
    "acceleration_mean",
    "hand_height",
    "hand_reach",
    "root_speed",
    "bounding_volume",
];

#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct StructureScore {
    /// Pearson r between the music's and the dance's descriptor SSMs.
    pub r: f64,
    /// Mantel one-sided p-value: share of shuffles with r at least as high.
    pub mantel_p: f64,
    pub segments: usize,
    /// Pearson r between this measure's music SSM and the one matching aims at (the 30
    /// music features, corpus z-scores): how far the two descriptions of the song agree
    /// on where it repeats. Where they disagree, a dance that follows matching's music
    /// SSM cannot score high here.
    pub music_agreement: Option<f64>,
    /// Pearson r between this measure's motion SSM and the SSM of the dance's 37 motion
    /// features (z-scored within the dance): how far the two descriptions of the dance
    /// agree on where it repeats.
    pub motion_agreement: Option<f64>,
}

/// [`StructureScore::motion_agreement`]: the descriptor SSM of the dance against the SSM
/// of its 37 features per segment; `None` unless every segment has both.
pub fn motion_agreement(descriptors: &[Vec<f64>], features: &[Vec<f64>]) -> Option<f64> {
    if descriptors.len() != features.len() || features.len() < 3 {
        return None;
    }
    Some(ssm_correlation(
        &ssm(&zscore_columns(descriptors)),
        &feature_ssm(features)?,
    ))
}

/// The SSM of a dance's 37 motion features per segment, z-scored within the dance.
pub fn feature_ssm(features: &[Vec<f64>]) -> Option<Vec<f64>> {
    let stats = crate::matching::normalize::FeatureStats::from_rows(features).ok()?;
    Some(ssm(&stats.normalise_rows(features).ok()?))
}

/// [`StructureScore::music_agreement`]: the descriptor SSM of the music against the SSM of
/// the 30 matching features, z-scored with the music corpus' statistics as matching does.
pub fn music_agreement(descriptors: &[Vec<f64>], music: &MusicAnalysis) -> Option<f64> {
    let features: Vec<Vec<f64>> = music.segments.iter().map(|s| s.features.clone()).collect();
    let s = descriptors.len().min(features.len());
    if s < 3 {
        return None;
    }
    let stats = crate::music::corpus_stats();
    let z = crate::matching::normalize::normalise_music(&features[..s], &stats.mean, &stats.std)
        .ok()?;
    Some(ssm_correlation(
        &ssm(&zscore_columns(&descriptors[..s])),
        &ssm(&z),
    ))
}

/// Per music segment: 16 log-mel band means (dB), mean RMS (dB) and mean onset strength,
/// from mono audio at the analysis rate.
pub fn music_descriptors(y: &[f32], music: &MusicAnalysis) -> Vec<Vec<f64>> {
    let sr = crate::music::SAMPLE_RATE as f64;
    let (n_fft, hop) = (2048, 512);
    let stft = Stft::new(n_fft, hop);
    let mel = MelBank::new(sr, n_fft, MEL_BANDS);
    let frames = crate::music::spectral::frame_count(y.len(), hop);
    let mut bands = vec![0f32; frames * MEL_BANDS];
    let mut power = vec![0f32; stft.bins()];
    let mut energy = vec![0f32; frames];
    stft.for_each(y, |t, spec| {
        for (p, c) in power.iter_mut().zip(spec) {
            *p = c.norm_sqr();
        }
        energy[t] = power.iter().sum::<f32>();
        mel.apply(&power, &mut bands[t * MEL_BANDS..(t + 1) * MEL_BANDS]);
    });
    power_to_db(&mut bands);
    let onset = crate::music::onset::onset_envelope(y, sr);
    let frame = |s: f64| ((s * sr / hop as f64).round() as usize).min(frames);
    music
        .segments
        .iter()
        .map(|seg| {
            let (a, b) = (
                frame(seg.start_s),
                frame(seg.end_s).max(frame(seg.start_s) + 1),
            );
            let b = b.min(frames);
            let n = (b - a).max(1) as f64;
            let mut row: Vec<f64> = (0..MEL_BANDS)
                .map(|k| (a..b).map(|t| bands[t * MEL_BANDS + k] as f64).sum::<f64>() / n)
                .collect();
            let mean_energy = (a..b).map(|t| energy[t] as f64).sum::<f64>() / n;
            row.push(10.0 * mean_energy.max(1e-12).log10());
            let ob = b.min(onset.len());
            let oa = a.min(ob);
            row.push(
                onset[oa..ob].iter().map(|&v| v as f64).sum::<f64>() / (ob - oa).max(1) as f64,
            );
            row
        })
        .collect()
}

/// Per music segment: the 7 [`MOTION_DESCRIPTORS`] of the dance (joint positions in
/// metres, y up; frames `[start·fps, end·fps)`).
pub fn motion_descriptors(
    joints: &[Vec<DVec3>],
    body: &BodyMap,
    fps: f64,
    music: &MusicAnalysis,
) -> Vec<Vec<f64>> {
    let n = joints.len();
    let mut lows: Vec<f64> = joints
        .iter()
        .map(|p| p.iter().map(|q| q.y).fold(f64::INFINITY, f64::min))
        .collect();
    lows.sort_by(f64::total_cmp);
    let ground = lows.get(n / 100).copied().unwrap_or(0.0);
    let speed = |t: usize| -> f64 {
        joints[t]
            .iter()
            .zip(&joints[t - 1])
            .map(|(a, b)| a.distance(*b))
            .sum::<f64>()
            * fps
    };
    let accel = |t: usize| -> f64 {
        (0..joints[t].len())
            .map(|j| (joints[t + 1][j] - 2.0 * joints[t][j] + joints[t - 1][j]).length())
            .sum::<f64>()
            * fps
            * fps
    };
    let hands = [body.left.wrist, body.right.wrist];
    music
        .segments
        .iter()
        .map(|seg| {
            let a = ((seg.start_s * fps).round() as usize).clamp(1, n.saturating_sub(2));
            let b = ((seg.end_s * fps).round() as usize).clamp(a + 1, n.saturating_sub(1));
            let frames: Vec<usize> = (a..b).collect();
            let k = frames.len().max(1) as f64;
            let mean = |f: &dyn Fn(usize) -> f64| frames.iter().map(|&t| f(t)).sum::<f64>() / k;
            let s_mean = mean(&speed);
            let s_std = (mean(&|t| (speed(t) - s_mean).powi(2))).sqrt();
            let root_xz = |t: usize| {
                let d = joints[t][body.pelvis] - joints[t - 1][body.pelvis];
                (d.x * d.x + d.z * d.z).sqrt() * fps
            };
            let volume = |t: usize| {
                let (mut lo, mut hi) =
                    (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
                for p in &joints[t] {
                    lo = lo.min(*p);
                    hi = hi.max(*p);
                }
                let e = hi - lo;
                e.x * e.y * e.z
            };
            vec![
                s_mean,
                s_std,
                mean(&accel),
                mean(&|t| hands.iter().map(|&h| joints[t][h].y - ground).sum::<f64>() / 2.0),
                mean(&|t| {
                    hands
                        .iter()
                        .map(|&h| joints[t][h].distance(joints[t][body.pelvis]))
                        .sum::<f64>()
                        / 2.0
                }),
                mean(&root_xz),
                mean(&volume),
            ]
        })
        .collect()
}

/// Columns z-scored within the rows (a constant column becomes 0).
fn zscore_columns(rows: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let n = rows.len().max(1) as f64;
    let dims = rows.first().map_or(0, Vec::len);
    let mean: Vec<f64> = (0..dims)
        .map(|k| rows.iter().map(|r| r[k]).sum::<f64>() / n)
        .collect();
    let std: Vec<f64> = (0..dims)
        .map(|k| (rows.iter().map(|r| (r[k] - mean[k]).powi(2)).sum::<f64>() / n).sqrt())
        .collect();
    rows.iter()
        .map(|r| {
            (0..dims)
                .map(|k| {
                    if std[k] > 1e-12 {
                        (r[k] - mean[k]) / std[k]
                    } else {
                        0.0
                    }
                })
                .collect()
        })
        .collect()
}

/// SSM correlation of two descriptor sets over the same segments, with the Mantel test.
/// `None` with fewer than 3 segments.
pub fn structure_score(
    music: &[Vec<f64>],
    motion: &[Vec<f64>],
    seed: u64,
) -> Option<StructureScore> {
    let s = music.len().min(motion.len());
    if s < 3 {
        return None;
    }
    let a = ssm(&zscore_columns(&music[..s]));
    let b = ssm(&zscore_columns(&motion[..s]));
    let r = ssm_correlation(&a, &b);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut order: Vec<usize> = (0..s).collect();
    let mut permuted = vec![0.0; s * s];
    let mut at_least = 0usize;
    for _ in 0..PERMUTATIONS {
        order.shuffle(&mut rng);
        for i in 0..s {
            for j in 0..s {
                permuted[i * s + j] = b[order[i] * s + order[j]];
            }
        }
        if ssm_correlation(&a, &permuted) >= r {
            at_least += 1;
        }
    }
    Some(StructureScore {
        r,
        mantel_p: (1 + at_least) as f64 / (1 + PERMUTATIONS) as f64,
        segments: s,
        music_agreement: None,
        motion_agreement: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mantel_finds_shared_structure_and_not_unrelated_one() {
        // Two descriptor sets that repeat in the same A B A B C pattern, and one that does
        // not follow it.
        let pattern = [
            0.0, 3.0, 0.1, 2.9, -2.0, 0.05, 3.1, -2.1, 0.0, 3.0, 0.1, -1.9,
        ];
        let music: Vec<Vec<f64>> = pattern.iter().map(|&v| vec![v, 2.0 * v + 1.0]).collect();
        let dance: Vec<Vec<f64>> = pattern.iter().map(|&v| vec![-v, v * 0.5, 7.0]).collect();
        let same = structure_score(&music, &dance, 1).unwrap();
        assert!(same.r > 0.9 && same.mantel_p < 0.01, "{same:?}");
        let other: Vec<Vec<f64>> = (0..pattern.len())
            .map(|i| vec![((i * 7919) % 13) as f64, ((i * 104729) % 11) as f64])
            .collect();
        let none = structure_score(&music, &other, 1).unwrap();
        assert!(none.mantel_p > 0.05, "{none:?}");
        assert!(structure_score(&music[..2], &dance[..2], 1).is_none());
    }
}
