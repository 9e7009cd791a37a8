//! Motion beats: moments when the body changes direction, i.e. local minima of joint speed
//! (Kim, Park & Shin 2003; AIST++ uses minima of summed joint speed), regularised into a steady
//! beat like a music beat tracker (Ellis 2007): tempo from the autocorrelation of a "dip"
//! envelope with a log-normal tempo prior, then dynamic programming.

use super::MotionError;
use glam::DVec3;

/// Tempo search range (motion beats per minute).
pub const MIN_BPM: f64 = 60.0;
pub const MAX_BPM: f64 = 200.0;
/// Slowest periodicity searched; tempi found below [`MIN_BPM`] are doubled.
pub const SEARCH_MIN_BPM: f64 = 40.0;
/// Centre of the tempo prior and its spread in octaves.
pub const PRIOR_BPM: f64 = 110.0;
pub const PRIOR_OCTAVES: f64 = 1.0;
/// DP tightness (Ellis 2007; librosa's default).
pub const TIGHTNESS: f64 = 100.0;
/// The pulse is read at twice the tempo when the points halfway between the beats hold
/// at least this share as many accents as the beats do ([`doubles`]).
pub const DOUBLE_EVIDENCE: f64 = 0.75;

#[derive(Debug, Clone, PartialEq)]
pub struct BeatTrack {
    pub tempo_bpm: f64,
    /// Beat period in frames.
    pub period_frames: f64,
    /// Beat times in (fractional) frames of the clip.
    pub beat_frames: Vec<f64>,
}

/// Mean speed of the given points per frame (m/s); entry t is the speed from t-1 to t,
/// entry 0 copies entry 1.
pub fn speed_envelope(points: &[Vec<DVec3>], key: &[usize], fps: f64) -> Vec<f64> {
    let n = points.len();
    let mut e = vec![0.0; n];
    for t in 1..n {
        e[t] = key
            .iter()
            .map(|&i| points[t][i].distance(points[t - 1][i]))
            .sum::<f64>()
            * fps
            / key.len().max(1) as f64;
    }
    if n > 1 {
        e[0] = e[1];
    }
    e
}

fn gaussian_smooth(x: &[f64], sigma: f64) -> Vec<f64> {
    if sigma < 0.5 {
        return x.to_vec();
    }
    let r = (3.0 * sigma).ceil() as isize;
    let w: Vec<f64> = (-r..=r)
        .map(|k| (-0.5 * (k as f64 / sigma).powi(2)).exp())
        .collect();
    let n = x.len() as isize;
    (0..n)
        .map(|t| {
            let (mut s, mut ws) = (0.0, 0.0);
            for (j, k) in (-r..=r).enumerate() {
                let u = t + k;
                if (0..n).contains(&u) {
                    s += w[j] * x[u as usize];
                    ws += w[j];
                }
            }
            s / ws
        })
        .collect()
}

fn moving_mean(x: &[f64], half: usize) -> Vec<f64> {
    let n = x.len();
    let mut pre = vec![0.0; n + 1];
    for i in 0..n {
        pre[i + 1] = pre[i] + x[i];
    }
    (0..n)
        .map(|t| {
            let a = t.saturating_sub(half);
            let b = (t + half + 1).min(n);
            (pre[b] - pre[a]) / (b - a) as f64
        })
        .collect()
}

/// Beat strength per frame: how far the smoothed speed dips below its local (0.5 s) mean,
/// divided by its standard deviation. Peaks are speed minima.
pub fn dip_envelope(speed: &[f64], fps: f64) -> Vec<f64> {
    let s = gaussian_smooth(speed, 0.05 * fps);
    let m = moving_mean(&s, (0.25 * fps).round() as usize);
    let d: Vec<f64> = s.iter().zip(&m).map(|(a, b)| (b - a).max(0.0)).collect();
    let n = d.len().max(1) as f64;
    let mean = d.iter().sum::<f64>() / n;
    let sd = (d.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n).sqrt();
    if sd > 0.0 {
        d.iter().map(|v| v / sd).collect()
    } else {
        d
    }
}

/// Beat period (frames) from the autocorrelation of `o`, weighted by the tempo prior.
pub fn estimate_period(o: &[f64], fps: f64) -> Option<f64> {
    let lo = (fps * 60.0 / MAX_BPM).floor().max(1.0) as usize;
    let hi = (fps * 60.0 / SEARCH_MIN_BPM).ceil() as usize;
    if o.len() < 2 * hi + 2 {
        return None;
    }
    let mean = o.iter().sum::<f64>() / o.len() as f64;
    let c: Vec<f64> = o.iter().map(|v| v - mean).collect();
    let ac = |l: usize| -> f64 {
        c[..c.len() - l]
            .iter()
            .zip(&c[l..])
            .map(|(a, b)| a * b)
            .sum::<f64>()
            / (c.len() - l) as f64
    };
    let lags: Vec<usize> = (lo.saturating_sub(1)..=hi + 1).collect();
    let r: Vec<f64> = lags.iter().map(|&l| ac(l)).collect();
    let prior = |l: f64| {
        let bpm = fps * 60.0 / l;
        (-0.5 * ((bpm / PRIOR_BPM).log2() / PRIOR_OCTAVES).powi(2)).exp()
    };
    let mut best: Option<(usize, f64)> = None;
    for k in 1..lags.len() - 1 {
        let is_peak = r[k] >= r[k - 1] && r[k] >= r[k + 1] && r[k] > 0.0;
        let l = lags[k];
        if !is_peak || l < lo || l > hi {
            continue;
        }
        let score = r[k] * prior(l as f64);
        if best.is_none_or(|(_, s)| score > s) {
            best = Some((k, score));
        }
    }
    if best.is_none() {
        // No clear peak: the best positive correlation still gives the period.
        for k in 1..lags.len() - 1 {
            let l = lags[k];
            if r[k] > 0.0 && (lo..=hi).contains(&l) {
                let score = r[k] * prior(l as f64);
                if best.is_none_or(|(_, s)| score > s) {
                    best = Some((k, score));
                }
            }
        }
    }
    let (k, _) = best?;
    // Parabolic refinement of the peak lag.
    let (a, b, cc) = (r[k - 1], r[k], r[k + 1]);
    let den = a - 2.0 * b + cc;
    let shift = if den.abs() > 1e-12 {
        (0.5 * (a - cc) / den).clamp(-0.5, 0.5)
    } else {
        0.0
    };
    let mut period = lags[k] as f64 + shift;
    // Slow, broad movement: count its half period, so the beat stays in the dance range.
    while fps * 60.0 / period < MIN_BPM {
        period /= 2.0;
    }
    Some(period)
}

/// Ellis (2007) dynamic programming: beats on peaks of `o`, spaced close to `period`.
pub fn dp_beats(o: &[f64], period: f64) -> Vec<usize> {
    let n = o.len();
    if n == 0 {
        return Vec::new();
    }
    let mut score = vec![0.0; n];
    let mut back: Vec<Option<usize>> = vec![None; n];
    let lo = (period / 2.0).round().max(1.0) as usize;
    let hi = (2.0 * period).round() as usize;
    for t in 0..n {
        let mut best: Option<(usize, f64)> = None;
        #[allow(clippy::needless_range_loop)] // a lag into the scores kept so far
        for tau in t.saturating_sub(hi)..=t.saturating_sub(lo) {
            if tau >= t {
                break;
            }
            let pen = TIGHTNESS * ((t - tau) as f64 / period).ln().powi(2);
            let s = score[tau] - pen;
            if best.is_none_or(|(_, b)| s > b) {
                best = Some((tau, s));
            }
        }
        match best {
            Some((tau, s)) if s > 0.0 => {
                score[t] = o[t] + s;
                back[t] = Some(tau);
            }
            _ => score[t] = o[t],
        }
    }
    // End on the best score within the last period.
    let start = n.saturating_sub(period.ceil() as usize);
    let mut t = (start..n)
        .max_by(|a, b| score[*a].total_cmp(&score[*b]))
        .unwrap_or(n - 1);
    let mut beats = vec![t];
    while let Some(p) = back[t] {
        beats.push(p);
        t = p;
    }
    beats.reverse();
    beats
}

/// Beats of a clip from its speed envelope. Frames before `first` and inside `avoid`
/// (inclusive ranges) are ignored: the envelope is bridged across them.
pub fn track(
    speed: &[f64],
    fps: f64,
    first: usize,
    avoid: &[(usize, usize)],
) -> Result<BeatTrack, MotionError> {
    track_accented(speed, fps, first, avoid, &[], 0.0)
}

/// [`track`], then the octave check on the clip's accents (`accent_frames`, clip frames in
/// order; `tolerance` in beat periods, [`doubles`]): when it calls for twice the tempo,
/// the points halfway between the beats become beats too (the analysis then snaps every
/// beat onto a nearby accent, `accents::snap_beats`).
pub fn track_accented(
    speed: &[f64],
    fps: f64,
    first: usize,
    avoid: &[(usize, usize)],
    accent_frames: &[f64],
    tolerance: f64,
) -> Result<BeatTrack, MotionError> {
    let n = speed.len();
    if first >= n {
        return Err(MotionError::TooShort {
            what: format!("trim of {first} frames leaves nothing of {n}"),
        });
    }
    let mut e = speed[first..].to_vec();
    for &(a, b) in avoid {
        // Bridge a little beyond the range: the jump shows in the speed of its neighbours.
        let a = a.saturating_sub(1).max(first) - first;
        let b = (b + 2).saturating_sub(first).min(e.len() - 1);
        if a >= b || a >= e.len() {
            continue;
        }
        let (ya, yb) = (e[a.saturating_sub(1)], e[(b + 1).min(e.len() - 1)]);
        for (k, v) in e[a..=b].iter_mut().enumerate() {
            *v = ya + (yb - ya) * (k + 1) as f64 / (b - a + 2) as f64;
        }
    }
    let o = dip_envelope(&e, fps);
    let period = estimate_period(&o, fps).ok_or_else(|| MotionError::TooShort {
        what: format!(
            "{:.1} s of motion without a steady motion beat ({MIN_BPM}-{MAX_BPM} BPM)",
            e.len() as f64 / fps
        ),
    })?;
    let refine = |beats: Vec<usize>| -> Vec<f64> {
        beats
            .iter()
            .map(|&t| {
                // Sub-frame peak position by a parabola through the neighbours.
                let mut x = t as f64;
                if t > 0 && t + 1 < o.len() {
                    let (a, b, c) = (o[t - 1], o[t], o[t + 1]);
                    let den = a - 2.0 * b + c;
                    if b >= a && b >= c && den.abs() > 1e-12 {
                        x += (0.5 * (a - c) / den).clamp(-0.5, 0.5);
                    }
                }
                x + first as f64
            })
            .collect()
    };
    let mut period = period;
    let mut beat_frames = refine(dp_beats(&o, period));
    if doubles(&beat_frames, 60.0 * fps / period, accent_frames, tolerance) {
        period *= 0.5;
        let last = beat_frames[beat_frames.len() - 1];
        beat_frames = beat_frames
            .windows(2)
            .flat_map(|w| [w[0], 0.5 * (w[0] + w[1])])
            .chain([last])
            .collect();
    }
    Ok(BeatTrack {
        tempo_bpm: 60.0 * fps / period,
        period_frames: period,
        beat_frames,
    })
}

/// Octave check on the accents (docs/motion-features.md, "Motion beats and tempo"): the
/// tempo prior can settle on half the pulse of a fast dance (a Charleston stepping at
/// ~200 steps a minute read at ~100), which leaves every other step halfway between two
/// beats, where the warp cannot pin it. True when the points halfway between the
/// `beats` hold at least [`DOUBLE_EVIDENCE`] times as many accents (within `tolerance`
/// beat periods) as the beats do, and twice `tempo_bpm` is within [`MAX_BPM`].
pub fn doubles(beats: &[f64], tempo_bpm: f64, accent_frames: &[f64], tolerance: f64) -> bool {
    if beats.len() < 2 || 2.0 * tempo_bpm > MAX_BPM {
        return false;
    }
    let near = |x: f64, span: f64| {
        let i = accent_frames.partition_point(|&a| a < x - tolerance * span);
        accent_frames
            .get(i)
            .is_some_and(|&a| a <= x + tolerance * span)
    };
    let (mut on, mut between) = (0usize, 0usize);
    for w in beats.windows(2) {
        let span = w[1] - w[0];
        on += usize::from(near(w[0], span));
        between += usize::from(near(0.5 * (w[0] + w[1]), span));
    }
    on > 0 && between as f64 >= DOUBLE_EVIDENCE * on as f64
}

#[cfg(test)]
mod octave_tests {
    use super::*;

    const FPS: f64 = 120.0;

    /// Speed dipping every `dip` frames.
    fn speed(dip: f64, frames: usize) -> Vec<f64> {
        (0..frames)
            .map(|i| 1.0 - 0.8 * (2.0 * std::f64::consts::PI * i as f64 / dip).cos())
            .collect()
    }

    #[test]
    fn accents_halfway_between_the_beats_double_the_tempo() {
        let grid: Vec<f64> = (0..10).map(|i| 10.0 + 72.0 * i as f64).collect();
        let accents: Vec<f64> = (0..19).map(|i| 10.0 + 36.0 * i as f64 + 1.5).collect();
        assert!(doubles(&grid, 100.0, &accents, 0.2));
        // Accents on the beats with a few between: not the pulse.
        let mut few = grid.clone();
        few.extend([46.0, 190.0, 334.0]);
        few.sort_by(f64::total_cmp);
        assert!(!doubles(&grid, 100.0, &few, 0.2));
        // Every halfway point accented, but twice 120 BPM is past MAX_BPM.
        assert!(!doubles(&grid, 120.0, &accents, 0.2));
        assert!(!doubles(&grid, 100.0, &[], 0.2));
    }

    #[test]
    fn a_doubled_track_keeps_a_beat_on_every_dip() {
        // Dips every 36 frames at 120 fps (200 per minute); the prior at 110 BPM reads
        // half of that unless the accents say otherwise.
        let e = speed(36.0, 1200);
        let plain = track(&e, FPS, 0, &[]).unwrap();
        let dips: Vec<f64> = (1..33).map(|k| 36.0 * k as f64).collect();
        let t = track_accented(&e, FPS, 0, &[], &dips, 0.2).unwrap();
        assert!((plain.tempo_bpm - 100.0).abs() < 3.0, "{}", plain.tempo_bpm);
        assert!((t.tempo_bpm - 200.0).abs() < 3.0, "{}", t.tempo_bpm);
        assert!(t.beat_frames.len() > plain.beat_frames.len() * 3 / 2);
        for b in &t.beat_frames {
            let off = (b / 36.0 - (b / 36.0).round()).abs() * 36.0;
            assert!(off < 2.0, "beat {b} is {off} frames from a dip");
        }
    }
}
