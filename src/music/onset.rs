//! Onset strength: spectral flux of a log-power mel spectrogram (librosa's
//! `onset_strength` defaults: n_fft 2048, hop 512, 128 bands, lag 1; the median over bands, as librosa's `beat_track` takes it).
//! Beside it, the same flux averaged over the bands below [`LOW_BAND_HZ`] (kick drum and
//! bass), which the beat tracker adds to find the beat's phase (docs/music-analysis.md).

use super::spectral::{power_to_db, MelBank, Stft};

pub const N_FFT: usize = 2048;
pub const HOP: usize = 512;
pub const N_MELS: usize = 128;

/// Mel bands whose centre lies below this frequency make the low-band flux.
pub const LOW_BAND_HZ: f64 = 200.0;

/// Onset envelope, one value per frame of `HOP` samples (frame t centred at t·HOP).
pub fn onset_envelope(y: &[f32], sr: f64) -> Vec<f32> {
    onset_envelopes(y, sr).median
}

/// The two envelopes one mel spectrogram gives, on the same frames and delay.
pub struct Envelopes {
    /// Median over all bands of the rectified flux (librosa's `beat_track` envelope).
    pub median: Vec<f32>,
    /// Mean over the bands centred below [`LOW_BAND_HZ`].
    pub low: Vec<f32>,
}

/// Both envelopes of `y`.
pub fn onset_envelopes(y: &[f32], sr: f64) -> Envelopes {
    let stft = Stft::new(N_FFT, HOP);
    let mel = MelBank::new(sr, N_FFT, N_MELS);
    let nm = mel.len();
    let n = super::spectral::frame_count(y.len(), HOP);
    let mut s = vec![0f32; n * nm];
    let mut power = vec![0f32; stft.bins()];
    stft.for_each(y, |t, spec| {
        for (p, c) in power.iter_mut().zip(spec) {
            *p = c.norm_sqr();
        }
        mel.apply(&power, &mut s[t * nm..(t + 1) * nm]);
    });
    power_to_db(&mut s);
    let low_bands = super::spectral::mel_centres_hz(sr, N_MELS)
        .iter()
        .take_while(|&&f| f < LOW_BAND_HZ)
        .count();
    flux_from_db(&s, nm, low_bands)
}

/// Half-wave rectified first difference of each band: its median over all bands and its
/// mean over bands `0..low_bands`, in one pass; delayed by lag + n_fft/(2·hop) frames as
/// librosa does for centred frames.
pub fn flux_from_db(s: &[f32], nm: usize, low_bands: usize) -> Envelopes {
    let n = s.len() / nm;
    let pad = 1 + N_FFT / (2 * HOP);
    let low_bands = low_bands.min(nm);
    let mut median_env = vec![0f32; n];
    let mut low_env = vec![0f32; n];
    let mut d = vec![0f32; nm];
    for t in 1..n {
        let (a, b) = (&s[(t - 1) * nm..t * nm], &s[t * nm..(t + 1) * nm]);
        for ((d, a), b) in d.iter_mut().zip(a).zip(b) {
            *d = (b - a).max(0.0);
        }
        if t - 1 + pad < n {
            // The low bands' mean before the median reorders `d`.
            if low_bands > 0 {
                low_env[t - 1 + pad] = d[..low_bands].iter().sum::<f32>() / low_bands as f32;
            }
            median_env[t - 1 + pad] = median(&mut d);
        }
    }
    Envelopes {
        median: median_env,
        low: low_env,
    }
}

fn median(v: &mut [f32]) -> f32 {
    let m = v.len() / 2;
    let (_, hi, _) = v.select_nth_unstable_by(m, f32::total_cmp);
    let hi = *hi;
    if v.len() % 2 == 1 {
        hi
    } else {
        // The lower middle is the largest of the lower half.
        let lo = v[..m].iter().copied().fold(f32::MIN, f32::max);
        0.5 * (lo + hi)
    }
}
