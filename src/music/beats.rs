//! Dynamic-programming beat tracker (Ellis 2007), with librosa's choices for the
//! local score, the last beat and the trimming of weak beats at either end.

use std::ops::RangeInclusive;

const TIGHTNESS: f64 = 100.0;

/// The beat period of `bpm` in onset frames (at least one). Fractional: the tempo is
/// estimated between whole lags (`tempo.rs`), and the tracker's transition cost is
/// centred on it.
pub fn period_frames(bpm: f64, frame_rate: f64) -> f64 {
    (frame_rate * 60.0 / bpm).max(1.0)
}

/// Beat frames for an onset envelope and a tempo.
pub fn track(onset: &[f32], bpm: f64, frame_rate: f64) -> Vec<usize> {
    let n = onset.len();
    if n < 3 || bpm <= 0.0 {
        return Vec::new();
    }
    let period = period_frames(bpm, frame_rate);
    // Whole frames for the kernel's reach and the search window.
    let p = period.round() as usize;
    // Normalise by the standard deviation, then smooth with a narrow Gaussian.
    let mean = onset.iter().map(|&v| v as f64).sum::<f64>() / n as f64;
    let var = onset
        .iter()
        .map(|&v| (v as f64 - mean).powi(2))
        .sum::<f64>()
        / (n - 1) as f64;
    let sd = var.sqrt() + 1e-30;
    let kernel: Vec<f64> = (-(p as isize)..=p as isize)
        .map(|i| (-0.5 * (i as f64 * 32.0 / period).powi(2)).exp())
        .collect();
    let local: Vec<f64> = (0..n)
        .map(|t| {
            let mut s = 0.0;
            for (j, k) in kernel.iter().enumerate() {
                let i = t as isize + j as isize - p as isize;
                if i >= 0 && (i as usize) < n {
                    s += k * onset[i as usize] as f64 / sd;
                }
            }
            s
        })
        .collect();
    let max_local = local.iter().cloned().fold(f64::MIN, f64::max);
    let thresh = 0.01 * max_local;
    let mut cum = vec![0f64; n];
    let mut back = vec![-1isize; n];
    cum[0] = local[0];
    let mut first_beat = true;
    let lo_off = (period / 2.0).round() as usize;
    let log_p = period.ln();
    for i in 1..n {
        let mut best = f64::NEG_INFINITY;
        let mut loc: isize = -1;
        let far = i as isize - 2 * p as isize;
        let mut l = i as isize - lo_off as isize;
        while l >= far.max(0) {
            let d = (i as isize - l) as f64;
            let s = cum[l as usize] - TIGHTNESS * (d.ln() - log_p).powi(2);
            if s > best {
                best = s;
                loc = l;
            }
            l -= 1;
        }
        cum[i] = local[i] + if loc >= 0 { best } else { 0.0 };
        if first_beat && local[i] < thresh {
            back[i] = -1;
        } else {
            back[i] = loc;
            first_beat = false;
        }
    }
    // Last beat: the last local maximum of the cumulative score above half their median.
    let maxima: Vec<usize> = (0..n)
        .filter(|&i| {
            // Edge-padded comparison, as librosa's localmax: frame 0 is never a maximum.
            let l = if i > 0 { cum[i - 1] } else { cum[0] };
            let r = if i + 1 < n {
                cum[i + 1]
            } else {
                f64::NEG_INFINITY
            };
            cum[i] > l && cum[i] >= r
        })
        .collect();
    if maxima.is_empty() {
        return Vec::new();
    }
    let mut vals: Vec<f64> = maxima.iter().map(|&i| cum[i]).collect();
    vals.sort_by(|a, b| a.total_cmp(b));
    let med = median_sorted(&vals);
    let Some(&last) = maxima.iter().rev().find(|&&i| cum[i] >= 0.5 * med) else {
        return Vec::new();
    };
    let mut beats = vec![last];
    while let Some(&b) = beats.last() {
        if back[b] < 0 {
            break;
        }
        beats.push(back[b] as usize);
    }
    beats.reverse();
    trim(&local, beats)
}

fn median_sorted(v: &[f64]) -> f64 {
    let m = v.len() / 2;
    if v.len() % 2 == 1 {
        v[m]
    } else {
        0.5 * (v[m - 1] + v[m])
    }
}

/// Drops weak beats at the start and end (librosa 0.11): the threshold is half the RMS
/// of the Hann-smoothed local score at the beats; beats before the first and after the
/// last frame whose local score exceeds it are removed.
fn trim(local: &[f64], beats: Vec<usize>) -> Vec<usize> {
    if beats.is_empty() {
        return beats;
    }
    let w = [0.0, 0.5, 1.0, 0.5, 0.0];
    let at: Vec<f64> = beats.iter().map(|&b| local[b]).collect();
    let m = at.len();
    // Full convolution, dropping its first two values (librosa's slice).
    let smooth: Vec<f64> = (2..(m + 4).min(local.len() + 2))
        .map(|j| {
            (0..5)
                .filter_map(|k| {
                    let i = j as isize - k as isize;
                    (i >= 0 && (i as usize) < m).then(|| w[k] * at[i as usize])
                })
                .sum()
        })
        .collect();
    let rms = (smooth.iter().map(|v| v * v).sum::<f64>() / smooth.len().max(1) as f64).sqrt();
    let th = 0.5 * rms;
    let (Some(first), Some(last)) = (
        local.iter().position(|&v| v > th),
        local.iter().rposition(|&v| v > th),
    ) else {
        return Vec::new();
    };
    beats
        .into_iter()
        .filter(|&b| b >= first && b <= last)
        .collect()
}

/// Continue a tracked beat sequence to both ends of where the music sounds (onset frames
/// `sounding`, inclusive; `music::sound`), so that a dance keeps its beat through quiet or
/// beatless stretches (where the tracker, like librosa, stops) but not into the silence
/// before or after the music: each new beat is one local period (the median of the
/// nearest 8 intervals) from the last, moved onto the strongest onset within ±8 % of the
/// period when that onset is above the envelope's median, else left where the period puts
/// it. Returns the beats and how many were added before and after.
pub fn extend_to_ends(
    beats: &[usize],
    onset: &[f32],
    sounding: RangeInclusive<usize>,
) -> (Vec<usize>, usize, usize) {
    let n = onset.len();
    if beats.len() < 2 || n == 0 {
        return (beats.to_vec(), 0, 0);
    }
    let (lo, hi) = (*sounding.start(), (*sounding.end()).min(n - 1));
    let mut sorted: Vec<f32> = onset.to_vec();
    sorted.sort_by(f32::total_cmp);
    let floor = sorted[n / 2];
    let period = |bs: &[usize]| -> f64 {
        let mut iv: Vec<f64> = bs.windows(2).map(|w| (w[1] - w[0]) as f64).collect();
        iv.sort_by(f64::total_cmp);
        iv[iv.len() / 2]
    };
    let snap = |guess: f64, p: f64| -> Option<usize> {
        if guess < lo as f64 || guess > hi as f64 {
            return None;
        }
        let r = (0.08 * p).round().max(1.0) as isize;
        let g = guess.round() as isize;
        let best = (g - r..=g + r)
            .filter(|&i| i >= lo as isize && i <= hi as isize)
            .max_by(|&a, &b| onset[a as usize].total_cmp(&onset[b as usize]))?;
        Some(if onset[best as usize] > floor {
            best as usize
        } else {
            g as usize
        })
    };
    let mut out = beats.to_vec();
    let mut after = 0;
    loop {
        let k = out.len();
        let p = period(&out[k.saturating_sub(9)..]);
        match snap(out[k - 1] as f64 + p, p) {
            Some(b) if b > out[k - 1] => {
                out.push(b);
                after += 1;
            }
            _ => break,
        }
    }
    let mut before = 0;
    loop {
        let p = period(&out[..out.len().min(9)]);
        match snap(out[0] as f64 - p, p) {
            Some(b) if b < out[0] => {
                out.insert(0, b);
                before += 1;
            }
            _ => break,
        }
    }
    (out, before, after)
}
