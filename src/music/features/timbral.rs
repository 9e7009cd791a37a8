//! Frame-wise timbral descriptors on ~23 ms windows (512 samples at 22 050 Hz):
//! spectral centroid, 85 % rolloff, flux, zero-crossing rate, RMS and MFCC 1–5.

use crate::music::spectral::{dot, frame_count, power_to_db, sum, MelBank, Stft};

pub const N_FFT: usize = 512;
pub const HOP: usize = 512;
/// Mel bands for the MFCC (128 would leave empty bands at this FFT size).
pub const N_MELS: usize = 40;
pub const N_MFCC: usize = 5;
pub const ROLL_PERCENT: f32 = 0.85;

/// One value per analysis frame; frame t is centred on sample t·HOP.
#[derive(Debug, Clone, Default)]
pub struct TimbralFrames {
    pub centroid: Vec<f32>,
    pub rolloff: Vec<f32>,
    pub flux: Vec<f32>,
    pub zcr: Vec<f32>,
    pub rms: Vec<f32>,
    /// `mfcc[k][t]`: coefficient k+1 (c0, the loudness term, is left out).
    pub mfcc: [Vec<f32>; N_MFCC],
}

pub fn frames(y: &[f32], sr: f64) -> TimbralFrames {
    let n = frame_count(y.len(), HOP);
    let stft = Stft::new(N_FFT, HOP);
    let bins = stft.bins();
    let freqs: Vec<f32> = (0..bins)
        .map(|k| (k as f64 * sr / N_FFT as f64) as f32)
        .collect();
    let mel = MelBank::new(sr, N_FFT, N_MELS);
    let mut out = TimbralFrames {
        centroid: Vec::with_capacity(n),
        rolloff: Vec::with_capacity(n),
        flux: Vec::with_capacity(n),
        ..Default::default()
    };
    let mut melspec = vec![0f32; n * N_MELS];
    let mut prev = vec![0f32; bins];
    let mut have_prev = false;
    let mut mag = vec![0f32; bins];
    let mut power = vec![0f32; bins];
    let mut diff = vec![0f32; bins];
    stft.for_each(y, |t, spec| {
        for ((m, p), c) in mag.iter_mut().zip(power.iter_mut()).zip(spec) {
            *p = c.norm_sqr();
            *m = p.sqrt();
        }
        let total = sum(&mag);
        if total > 1e-12 {
            out.centroid.push(dot(&mag, &freqs) / total);
            let th = ROLL_PERCENT * total;
            let mut c = 0f32;
            let mut roll = freqs[bins - 1];
            for (m, f) in mag.iter().zip(&freqs) {
                c += m;
                if c >= th {
                    roll = *f;
                    break;
                }
            }
            out.rolloff.push(roll);
        } else {
            out.centroid.push(0.0);
            out.rolloff.push(0.0);
        }
        // Flux between successive spectra scaled to unit energy.
        let norm = dot(&mag, &mag).sqrt();
        let inv = if norm > 1e-12 { 1.0 / norm } else { 0.0 };
        for ((d, p), m) in diff.iter_mut().zip(prev.iter_mut()).zip(&mag) {
            let q = m * inv;
            *d = (q - *p) * (q - *p);
            *p = q;
        }
        out.flux.push(if have_prev { sum(&diff) } else { 0.0 });
        have_prev = true;
        mel.apply(&power, &mut melspec[t * N_MELS..(t + 1) * N_MELS]);
    });
    power_to_db(&mut melspec);
    let dct = dct_rows(N_MELS, N_MFCC);
    for (coeffs, basis) in out.mfcc.iter_mut().zip(&dct).take(N_MFCC) {
        *coeffs = melspec
            .chunks_exact(N_MELS)
            .map(|row| dot(row, basis))
            .collect();
    }
    // Zero crossings and RMS over the same centred frames (edge-padded, like librosa).
    let half = (N_FFT / 2) as isize;
    let at = |i: isize| -> f32 {
        if y.is_empty() {
            0.0
        } else {
            y[i.clamp(0, y.len() as isize - 1) as usize]
        }
    };
    let mut edge = vec![0f32; N_FFT];
    out.zcr.reserve(n);
    out.rms.reserve(n);
    for t in 0..n {
        let start = (t * HOP) as isize - half;
        let frame: &[f32] = if start >= 0 && start as usize + N_FFT <= y.len() {
            &y[start as usize..start as usize + N_FFT]
        } else {
            for (k, v) in edge.iter_mut().enumerate() {
                *v = at(start + k as isize);
            }
            &edge
        };
        let crossings = frame
            .windows(2)
            .filter(|w| (w[0] < -1e-10) != (w[1] < -1e-10))
            .count();
        let energy: f64 = frame.iter().map(|&v| (v as f64) * (v as f64)).sum();
        out.zcr.push(crossings as f32 / N_FFT as f32);
        out.rms.push((energy / N_FFT as f64).sqrt() as f32);
    }
    out
}

/// Orthonormal DCT-II rows 1..=k over n inputs.
fn dct_rows(n: usize, k: usize) -> Vec<Vec<f32>> {
    let scale = (2.0 / n as f64).sqrt();
    (1..=k)
        .map(|q| {
            (0..n)
                .map(|i| {
                    (scale
                        * (std::f64::consts::PI * q as f64 * (2 * i + 1) as f64 / (2 * n) as f64)
                            .cos()) as f32
                })
                .collect()
        })
        .collect()
}

/// The 19 timbral features over frames `[a, b)`.
pub fn summarise(f: &TimbralFrames, a: usize, b: usize, out: &mut Vec<f64>) {
    let b = b.min(f.centroid.len());
    let a = a.min(b);
    for series in [&f.centroid, &f.rolloff, &f.flux, &f.zcr] {
        let (m, v) = mean_var(&series[a..b]);
        out.push(m);
        out.push(v);
    }
    let rms = &f.rms[a..b];
    let (mean_rms, _) = mean_var(rms);
    let low = if rms.is_empty() {
        0.0
    } else {
        rms.iter().filter(|&&r| (r as f64) < mean_rms).count() as f64 / rms.len() as f64
    };
    out.push(low);
    for c in &f.mfcc {
        let (m, v) = mean_var(&c[a..b]);
        out.push(m);
        out.push(v);
    }
}

/// Mean and population variance.
pub fn mean_var(x: &[f32]) -> (f64, f64) {
    if x.is_empty() {
        return (0.0, 0.0);
    }
    let n = x.len() as f64;
    let m = x.iter().map(|&v| v as f64).sum::<f64>() / n;
    let v = x.iter().map(|&v| (v as f64 - m).powi(2)).sum::<f64>() / n;
    (m, v)
}
