//! Dynamic-programming beat tracker (Ellis 2007), with librosa's choices for the
//! local score and the trimming of weak beats at either end, run twice: around the
//! global period, then tightly around the local period the first pass found.

use std::ops::RangeInclusive;

const TIGHTNESS: f64 = 100.0;
/// Tightness of the second pass, around the local period.
const HOLD_TIGHTNESS: f64 = 400.0;
/// Intervals either side of a beat whose interquartile mean is its local period.
const LOCAL_INTERVALS: usize = 8;

/// The beat period of `bpm` in onset frames (at least one). Fractional: the tempo is
/// estimated between whole lags (`tempo.rs`), and the tracker's transition cost is
/// centred on it.
pub fn period_frames(bpm: f64, frame_rate: f64) -> f64 {
    (frame_rate * 60.0 / bpm).max(1.0)
}

/// Beat frames for an onset envelope and a tempo.
///
/// Two passes of the same dynamic programme. The first (librosa's) holds every
/// interval near the global period with a loose tightness, so it follows a tempo that
/// drifts or ramps. The second holds each interval near the *local* period of the
/// first pass's beats (the mean interval around it) with a tight one: the
/// tempo may still change as the first pass found it changing, but the phase no
/// longer slides onto off-beats that are louder for a few bars (docs/music-analysis.md,
/// "The beat's phase: held through louder off-beats").
pub fn track(onset: &[f32], bpm: f64, frame_rate: f64) -> Vec<usize> {
    track_sections(onset, bpm, frame_rate, &[])
}

/// [`track`] where stretches of the song are at another tempo (`tempo::sections`): the
/// first pass holds each interval near the period at its frame, the section's inside a
/// section and the song's elsewhere.
pub fn track_sections(
    onset: &[f32],
    bpm: f64,
    frame_rate: f64,
    sections: &[super::tempo::Section],
) -> Vec<usize> {
    let n = onset.len();
    if n < 3 || bpm <= 0.0 {
        return Vec::new();
    }
    let period = period_frames(bpm, frame_rate);
    let local = local_score(onset, period);
    let mut periods = vec![period; n];
    for s in sections {
        let p = period_frames(s.bpm, frame_rate);
        periods[s.start.min(n)..s.end.min(n)].fill(p);
    }
    let first = best_path(&local, &periods, TIGHTNESS);
    if first.len() < 2 * LOCAL_INTERVALS + 2 {
        return trim(&local, first);
    }
    let periods = local_periods(&first, n, period);
    trim(&local, best_path(&local, &periods, HOLD_TIGHTNESS))
}

/// The tracker's local score: the envelope divided by its standard deviation and
/// smoothed by a Gaussian of σ = period/32 frames (librosa).
fn local_score(onset: &[f32], period: f64) -> Vec<f64> {
    let n = onset.len();
    // Whole frames for the kernel's reach.
    let p = period.round() as usize;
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
    (0..n)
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
        .collect()
}

/// Ellis (2007): `C(t) = L(t) + max_{τ ∈ [t − 2p, t − p/2]} (C(τ) − T·(ln(t − τ) − ln p)²)`
/// with `p = periods[t]` (fractional in the cost, whole frames for the window), back-tracked
/// from the last local maximum of `C` above half their median. Until the local score first
/// reaches 1 % of its maximum, frames link to no predecessor; within two periods of the
/// start a frame may also begin the path (its predecessor term floored at 0, and then no
/// link back).
fn best_path(local: &[f64], periods: &[f64], tightness: f64) -> Vec<usize> {
    let n = local.len();
    let max_local = local.iter().cloned().fold(f64::MIN, f64::max);
    let thresh = 0.01 * max_local;
    let mut cum = vec![0f64; n];
    let mut back = vec![-1isize; n];
    cum[0] = local[0];
    let mut first_beat = true;
    for i in 1..n {
        let period = periods[i];
        let (lo_off, far_off) = ((period / 2.0).round() as isize, 2 * period.round() as isize);
        let log_p = period.ln();
        let mut best = f64::NEG_INFINITY;
        let mut loc: isize = -1;
        let far = i as isize - far_off;
        let mut l = i as isize - lo_off;
        while l >= far.max(0) {
            let d = (i as isize - l) as f64;
            let s = cum[l as usize] - tightness * (d.ln() - log_p).powi(2);
            if s > best {
                best = s;
                loc = l;
            }
            l -= 1;
        }
        // Within two periods of the start a beat may be the first: a path need not
        // pay to link it to an onset at the very start (a cut, a count-in click).
        let fresh = if far < 0 { 0.0 } else { f64::NEG_INFINITY };
        let linked = loc >= 0 && best >= fresh;
        cum[i] = local[i] + if linked { best } else { 0.0 };
        if first_beat && local[i] < thresh {
            back[i] = -1;
        } else {
            back[i] = if linked { loc } else { -1 };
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
    beats
}

/// The local beat period at every frame: at each beat, the interquartile mean of the
/// intervals between the beats `LOCAL_INTERVALS` either side of it (the middle half of
/// them, sorted); linear between beats, held before the first and after the last, and
/// kept within a factor 1.5 of the global `period` (the window of the programme). It
/// passes a sustained change of tempo and not the few short or long intervals with which
/// a path slides onto another phase; unlike the median it is not held to whole frames
/// (beats are whole frames, so the intervals of 139.5 BPM are 18 or 19 and their median
/// 18, a drift of half a frame a beat at this tightness).
fn local_periods(beats: &[usize], n: usize, period: f64) -> Vec<f64> {
    let iv: Vec<f64> = beats.windows(2).map(|w| (w[1] - w[0]) as f64).collect();
    let at_beat: Vec<f64> = (0..beats.len())
        .map(|k| {
            let lo = k.saturating_sub(LOCAL_INTERVALS);
            let hi = (k + LOCAL_INTERVALS).min(iv.len());
            let mut w: Vec<f64> = iv[lo..hi].to_vec();
            w.sort_by(f64::total_cmp);
            let q = w.len() / 4;
            let mid = &w[q..w.len() - q];
            (mid.iter().sum::<f64>() / mid.len() as f64).clamp(period / 1.5, period * 1.5)
        })
        .collect();
    let mut out = vec![at_beat[0]; n];
    for (k, w) in beats.windows(2).enumerate() {
        let (a, b) = (w[0], w[1]);
        for (t, o) in out.iter_mut().enumerate().take(b).skip(a) {
            let u = (t - a) as f64 / (b - a) as f64;
            *o = at_beat[k] + u * (at_beat[k + 1] - at_beat[k]);
        }
    }
    let last = *beats.last().unwrap_or(&0);
    for o in out.iter_mut().skip(last) {
        *o = *at_beat.last().unwrap_or(&period);
    }
    out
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

#[cfg(test)]
mod tests {
    use super::*;

    /// A local score with a loud first frame (a cut mid-bar) and then a steady pulse every
    /// 20 frames from frame 12 on.
    fn cut_then_pulse() -> Vec<f64> {
        let mut local = vec![0.05; 400];
        local[0] = 5.0;
        for t in (12..400).step_by(20) {
            local[t] = 1.0;
        }
        local
    }

    /// The pulse's first beat begins the path: linking it back to the loud frame 0, 12
    /// frames before it, would cost `400·ln²(12/20)` ≈ 104, and the path neither pays that
    /// nor keeps frame 0 as a beat it did not pay for.
    #[test]
    fn a_beat_within_two_periods_of_the_start_may_begin_the_path() {
        let local = cut_then_pulse();
        let beats = best_path(&local, &vec![20.0; local.len()], HOLD_TIGHTNESS);
        let expected: Vec<usize> = (12..400).step_by(20).collect();
        assert_eq!(beats, expected);
    }

    /// The local period passes a steady tempo through exactly, fractional: intervals of 18
    /// and 19 frames in turn give 18.5, where their median would be a whole frame.
    #[test]
    fn the_local_period_is_the_mean_of_the_middle_intervals() {
        let mut beats = vec![0usize];
        for k in 0..40 {
            let last = *beats.last().unwrap();
            beats.push(last + if k % 2 == 0 { 18 } else { 19 });
        }
        let n = *beats.last().unwrap() + 1;
        let p = local_periods(&beats, n, 18.5);
        let mid = beats[20];
        assert!((p[mid] - 18.5).abs() < 1e-9, "{}", p[mid]);
        // A slide of three short intervals in the middle does not move it by much.
        let mut slid = beats.clone();
        for b in slid.iter_mut().skip(20).take(3).enumerate() {
            *b.1 -= 4 * (b.0 + 1);
        }
        for b in slid.iter_mut().skip(23) {
            *b -= 12;
        }
        let q = local_periods(&slid, n, 18.5);
        assert!((q[slid[21]] - 18.5).abs() < 0.5, "{}", q[slid[21]]);
    }
}
