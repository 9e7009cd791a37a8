// Shared helpers for the music tests (included with `mod`, not a test target itself).
#![allow(dead_code)]

use std::path::PathBuf;

pub fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/music")
        .join(name)
}

pub fn read(name: &str) -> Vec<u8> {
    std::fs::read(fixture(name)).expect("fixture present")
}

/// A mono 16-bit PCM WAV file in memory.
pub fn wav_i16(samples: &[f32], sr: u32) -> Vec<u8> {
    let pcm: Vec<i16> = samples
        .iter()
        .map(|s| (s.clamp(-1.0, 1.0) * 32767.0) as i16)
        .collect();
    pcm16_wav(&pcm, sr, 1)
}

/// A 16-bit PCM WAV file in memory of `channels` interleaved channels.
pub fn pcm16_wav(samples: &[i16], sr: u32, channels: u16) -> Vec<u8> {
    let data_len = (samples.len() * 2) as u32;
    let block = 2 * channels;
    let mut v = Vec::with_capacity(44 + data_len as usize);
    v.extend_from_slice(b"RIFF");
    v.extend_from_slice(&(36 + data_len).to_le_bytes());
    v.extend_from_slice(b"WAVEfmt ");
    v.extend_from_slice(&16u32.to_le_bytes());
    v.extend_from_slice(&1u16.to_le_bytes());
    v.extend_from_slice(&channels.to_le_bytes());
    v.extend_from_slice(&sr.to_le_bytes());
    v.extend_from_slice(&(sr * block as u32).to_le_bytes());
    v.extend_from_slice(&block.to_le_bytes());
    v.extend_from_slice(&16u16.to_le_bytes());
    v.extend_from_slice(b"data");
    v.extend_from_slice(&data_len.to_le_bytes());
    for s in samples {
        v.extend_from_slice(&s.to_le_bytes());
    }
    v
}

#[derive(serde::Deserialize)]
pub struct Reference {
    pub tracks: Vec<RefTrack>,
}

#[derive(serde::Deserialize)]
pub struct RefTrack {
    pub file: String,
    pub tempo_bpm: f64,
    pub beats_s: Vec<f64>,
    #[serde(default)]
    pub centroid: Vec<f64>,
    #[serde(default)]
    pub rolloff: Vec<f64>,
    #[serde(default)]
    pub zcr: Vec<f64>,
    #[serde(default)]
    pub mfcc1_5: Vec<Vec<f64>>,
}

pub fn reference(name: &str) -> Reference {
    serde_json::from_slice(&read(name)).expect("reference JSON")
}

/// Beat F-measure with a ±70 ms window (each reference beat matched at most once).
pub fn f_measure(est: &[f64], reference: &[f64]) -> f64 {
    if est.is_empty() || reference.is_empty() {
        return 0.0;
    }
    let mut used = vec![false; reference.len()];
    let mut hits = 0usize;
    for &e in est {
        let best = reference
            .iter()
            .enumerate()
            .filter(|(i, r)| !used[*i] && (e - **r).abs() <= 0.07)
            .min_by(|a, b| (e - a.1).abs().total_cmp(&(e - b.1).abs()));
        if let Some((i, _)) = best {
            used[i] = true;
            hits += 1;
        }
    }
    let p = hits as f64 / est.len() as f64;
    let r = hits as f64 / reference.len() as f64;
    if p + r == 0.0 {
        0.0
    } else {
        2.0 * p * r / (p + r)
    }
}

/// Onsets from `start` to `secs` whose gaps are drawn uniformly from `[lo, hi)` seconds by
/// a fixed linear congruential generator: with a wide range no tempo repeats.
pub fn scattered_onsets(seed: u64, start: f64, secs: f64, lo: f64, hi: f64) -> Vec<f64> {
    let mut state = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    let mut uniform = move || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut out = Vec::new();
    let mut t = start;
    while t < secs {
        out.push(t);
        t += lo + (hi - lo) * uniform();
    }
    out
}

/// Plucked notes (a partial and its octave, decaying over about a second) at `onsets`,
/// their pitches walking a two-octave scale, `secs` long at `sr`.
pub fn notes(onsets: &[f64], secs: f64, sr: u32) -> Vec<f32> {
    let n = (secs * sr as f64) as usize;
    let mut y = vec![0f32; n];
    for (k, &t0) in onsets.iter().enumerate() {
        let f = 220.0 * 2f64.powf(((k * 7) % 25) as f64 / 12.0);
        let s = (t0 * sr as f64) as usize;
        for i in 0..(1.5 * sr as f64) as usize {
            let Some(v) = y.get_mut(s + i) else { break };
            let t = i as f64 / sr as f64;
            let w = std::f64::consts::TAU * f * t;
            *v += (0.3 * (-3.0 * t).exp() * (w.sin() + 0.5 * (2.0 * w).sin())) as f32;
        }
    }
    y
}
