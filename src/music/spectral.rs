//! Short-time spectra (one real-FFT plan per size), Slaney mel filters and dB.

use std::sync::Arc;

use realfft::{num_complex::Complex, RealFftPlanner, RealToComplex};

/// Frame `t` is centred on sample `t * hop` (the signal is zero-padded by n_fft/2).
pub fn frame_count(len: usize, hop: usize) -> usize {
    1 + len / hop
}

/// Periodic Hann window (as scipy's `get_window("hann", n)`).
pub fn hann(n: usize) -> Vec<f32> {
    (0..n)
        .map(|i| 0.5 - 0.5 * (2.0 * std::f64::consts::PI * i as f64 / n as f64).cos() as f32)
        .collect()
}

/// Runs `f(frame_index, complex_spectrum)` for every centred frame.
pub struct Stft {
    n_fft: usize,
    hop: usize,
    window: Vec<f32>,
    plan: Arc<dyn RealToComplex<f32>>,
}

impl Stft {
    pub fn new(n_fft: usize, hop: usize) -> Self {
        let plan = RealFftPlanner::<f32>::new().plan_fft_forward(n_fft);
        Stft {
            n_fft,
            hop,
            window: hann(n_fft),
            plan,
        }
    }

    pub fn bins(&self) -> usize {
        self.n_fft / 2 + 1
    }

    pub fn for_each(&self, y: &[f32], mut f: impl FnMut(usize, &[C32])) {
        let n = self.n_fft;
        let half = (n / 2) as isize;
        let mut input = self.plan.make_input_vec();
        let mut spec = self.plan.make_output_vec();
        let mut scratch = self.plan.make_scratch_vec();
        for t in 0..frame_count(y.len(), self.hop) {
            let start = (t * self.hop) as isize - half;
            if start >= 0 && start as usize + n <= y.len() {
                // Interior frame: a plain product the compiler vectorises.
                let s = start as usize;
                for ((v, x), w) in input.iter_mut().zip(&y[s..s + n]).zip(&self.window) {
                    *v = x * w;
                }
            } else {
                for (k, v) in input.iter_mut().enumerate() {
                    let i = start + k as isize;
                    *v = if i >= 0 && (i as usize) < y.len() {
                        y[i as usize] * self.window[k]
                    } else {
                        0.0
                    };
                }
            }
            // Lengths are fixed by the plan, so this cannot fail.
            let _ = self
                .plan
                .process_with_scratch(&mut input, &mut spec, &mut scratch);
            f(t, &spec);
        }
    }
}

fn hz_to_mel(f: f64) -> f64 {
    // Slaney: linear below 1 kHz, logarithmic above.
    let f_sp = 200.0 / 3.0;
    let min_log_hz = 1000.0;
    let min_log_mel = min_log_hz / f_sp;
    let logstep = (6.4f64).ln() / 27.0;
    if f >= min_log_hz {
        min_log_mel + (f / min_log_hz).ln() / logstep
    } else {
        f / f_sp
    }
}

fn mel_to_hz(m: f64) -> f64 {
    let f_sp = 200.0 / 3.0;
    let min_log_hz = 1000.0;
    let min_log_mel = min_log_hz / f_sp;
    let logstep = (6.4f64).ln() / 27.0;
    if m >= min_log_mel {
        min_log_hz * (logstep * (m - min_log_mel)).exp()
    } else {
        f_sp * m
    }
}

/// The `n_mels + 2` band edges (Hz) of [`MelBank::new`], evenly spaced on the mel scale
/// from 0 to `sr/2` (librosa's `mel_frequencies(n_mels + 2, 0, sr/2)`): band `i` rises
/// from edge `i`, peaks at edge `i + 1` and falls to edge `i + 2`.
fn mel_edges_hz(sr: f64, n_mels: usize) -> Vec<f64> {
    let (lo, hi) = (hz_to_mel(0.0), hz_to_mel(sr / 2.0));
    (0..n_mels + 2)
        .map(|i| mel_to_hz(lo + (hi - lo) * i as f64 / (n_mels + 1) as f64))
        .collect()
}

/// Centre frequencies (Hz) of the `n_mels` bands of [`MelBank::new`].
pub fn mel_centres_hz(sr: f64, n_mels: usize) -> Vec<f64> {
    let edges = mel_edges_hz(sr, n_mels);
    edges[1..=n_mels].to_vec()
}

/// Sparse triangular mel filter bank with Slaney area normalisation.
pub struct MelBank {
    /// Per band: first bin and weights.
    bands: Vec<(usize, Vec<f32>)>,
}

impl MelBank {
    pub fn new(sr: f64, n_fft: usize, n_mels: usize) -> Self {
        let bins = n_fft / 2 + 1;
        let mel_f = mel_edges_hz(sr, n_mels);
        let fft_f: Vec<f64> = (0..bins).map(|k| k as f64 * sr / n_fft as f64).collect();
        let bands = (0..n_mels)
            .map(|i| {
                let (a, b, c) = (mel_f[i], mel_f[i + 1], mel_f[i + 2]);
                let enorm = 2.0 / (c - a);
                let w: Vec<(usize, f32)> = fft_f
                    .iter()
                    .enumerate()
                    .filter_map(|(k, &f)| {
                        let v = ((f - a) / (b - a)).min((c - f) / (c - b)).max(0.0) * enorm;
                        (v > 0.0).then_some((k, v as f32))
                    })
                    .collect();
                let first = w.first().map(|x| x.0).unwrap_or(0);
                let mut dense = Vec::new();
                for (k, v) in w {
                    dense.resize(k - first, 0.0);
                    dense.push(v);
                }
                (first, dense)
            })
            .collect();
        MelBank { bands }
    }

    pub fn len(&self) -> usize {
        self.bands.len()
    }

    pub fn is_empty(&self) -> bool {
        self.bands.is_empty()
    }

    /// Mel bands from a power spectrum into `out`.
    pub fn apply(&self, power: &[f32], out: &mut [f32]) {
        for ((first, w), o) in self.bands.iter().zip(out.iter_mut()) {
            *o = dot(w, &power[*first..]);
        }
    }
}

/// librosa's `power_to_db(S, ref=1, amin=1e-10, top_db=80)` in place over a whole matrix.
pub fn power_to_db(s: &mut [f32]) {
    let mut max = f32::MIN;
    // 10·log10(v) = (10 / ln 10)·ln(v).
    let k = 10.0 * std::f32::consts::LOG10_E;
    for v in s.iter_mut() {
        *v = k * fast_ln(v.max(1e-10));
        max = max.max(*v);
    }
    let floor = max - 80.0;
    for v in s.iter_mut() {
        *v = v.max(floor);
    }
}

/// Complex spectrum bin.
pub type C32 = Complex<f32>;

/// Dot product over the shorter of `a` and `b`, in 8 independent lanes so it
/// vectorises (a single running f32 sum cannot be reordered by the compiler).
#[inline]
pub fn dot(a: &[f32], b: &[f32]) -> f32 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0f32; 8];
    let (ca, cb) = (a.chunks_exact(8), b.chunks_exact(8));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for k in 0..8 {
            acc[k] += x[k] * y[k];
        }
    }
    let mut s = ra.iter().zip(rb).map(|(x, y)| x * y).sum::<f32>();
    for v in acc {
        s += v;
    }
    s
}

/// Sum in 8 independent lanes (see [`dot`]).
#[inline]
pub fn sum(a: &[f32]) -> f32 {
    let mut acc = [0f32; 8];
    let c = a.chunks_exact(8);
    let mut s = c.remainder().iter().sum::<f32>();
    for x in c {
        for k in 0..8 {
            acc[k] += x[k];
        }
    }
    for v in acc {
        s += v;
    }
    s
}

/// Natural log of a positive normal `x`, to ~1e-7 relative: exponent from the bits, the
/// mantissa (folded into [√½, √2)) by the atanh series. Branch-free, so loops over it
/// vectorise; libm's `ln`/`powf` are a call per value and dominated the spectra loops.
#[inline(always)]
pub fn fast_ln(x: f32) -> f32 {
    let bits = x.to_bits() as i32;
    // Exponent relative to √½, so the mantissa lands in [√½, √2).
    let k = (bits - 0x3f35_04f3) >> 23;
    let m = f32::from_bits((bits - (k << 23)) as u32);
    let s = (m - 1.0) / (m + 1.0);
    let s2 = s * s;
    let series =
        s * (2.0 + s2 * (2.0 / 3.0 + s2 * (2.0 / 5.0 + s2 * (2.0 / 7.0 + s2 * (2.0 / 9.0)))));
    k as f32 * std::f32::consts::LN_2 + series
}

/// e^x for x in about [−87, 88], to ~2e-7 relative (Taylor series on a ±½·ln 2 remainder).
// The two parts of ln 2 are written out in full, as Cody and Waite give them.
#[allow(clippy::excessive_precision)]
#[inline(always)]
pub fn fast_exp(x: f32) -> f32 {
    let x = x.clamp(-87.0, 88.0);
    // Round to nearest by truncating x·log2(e) ± ½ (`round` is a libm call without SSE4.1).
    let t = x * std::f32::consts::LOG2_E;
    let n = (t + 0.5f32.copysign(t)) as i32 as f32;
    // ln 2 in two parts (Cody–Waite) keeps the remainder exact for large |n|.
    let r = (x - n * 0.693_145_751_953_125) - n * 1.428_606_765_330_187e-6;
    let p = 1.0
        + r * (1.0
            + r * (0.5
                + r * (1.0 / 6.0
                    + r * (1.0 / 24.0 + r * (1.0 / 120.0 + r * (1.0 / 720.0 + r / 5040.0))))));
    p * f32::from_bits(((n as i32 + 127) << 23) as u32)
}

/// `x^e` for x ≥ 0 (0 for x below 1e-30).
#[inline(always)]
pub fn fast_pow(x: f32, e: f32) -> f32 {
    if x < 1e-30 {
        0.0
    } else {
        fast_exp(e * fast_ln(x))
    }
}

#[cfg(test)]
mod fast_math_tests {
    use super::*;

    #[test]
    fn fast_ln_exp_pow_match_libm() {
        let mut x = 1e-20f32;
        while x < 1e20 {
            let rel = |a: f32, b: f32| ((a - b) / b).abs();
            assert!(
                (fast_ln(x) - x.ln()).abs() < 1e-5 * x.ln().abs().max(1.0),
                "ln {x}"
            );
            assert!(rel(fast_pow(x, 0.335), x.powf(0.335)) < 2e-6, "pow {x}");
            x *= 1.37;
        }
        for i in -800..800 {
            let v = i as f32 / 10.0;
            assert!(((fast_exp(v) - v.exp()) / v.exp()).abs() < 1e-6, "exp {v}");
        }
        assert_eq!(fast_pow(0.0, 0.335), 0.0);
    }
}
