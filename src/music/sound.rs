//! Where the music sounds: the span between the first and the last frame that is not
//! silence. Files often begin or end in silence (an encoder's padding, a pause before the
//! first note, the room after a fade-out); no beat lives there, and a dancer waits for the
//! music and stops with it (`synthesis::rest`). Inside the song, a long enough stretch of
//! silence is a *pause* (a stop, a break): the dancer holds still there too.

/// A frame is silent when its RMS lies this far below the song's loud level, the 95th
/// percentile of its frame RMS: at −40 dB a sound is barely audible next to the song.
pub const SILENCE_BELOW_DB: f64 = 40.0;

/// Which quantile of the frame RMS is the song's loud level.
const LOUD_QUANTILE: f64 = 0.95;

/// A silence inside the song is a pause when it lasts at least this long (seconds): about
/// a bar of four at 120–170 BPM, the shortest stop a dancer would freeze for. Shorter gaps
/// are rests inside a phrase, danced through.
pub const MIN_PAUSE_S: f64 = 1.5;

/// The RMS below which a frame is silent, or `None` when no frame sounds (or there are
/// none).
fn silence_floor(rms: &[f32]) -> Option<f32> {
    let mut sorted: Vec<f32> = rms.iter().copied().filter(|v| v.is_finite()).collect();
    if sorted.is_empty() {
        return None;
    }
    sorted.sort_by(f32::total_cmp);
    let loud = sorted[((sorted.len() - 1) as f64 * LOUD_QUANTILE).round() as usize] as f64;
    if loud <= 0.0 {
        return None;
    }
    Some((loud * 10f64.powf(-SILENCE_BELOW_DB / 20.0)) as f32)
}

/// First and last frame of `rms` (frame RMS, linear) that are not silent, or `None` when
/// every frame is (or there are none). Frames in between may be silent: a pause inside a
/// song is part of it ([`pauses`]).
pub fn sounding_frames(rms: &[f32]) -> Option<(usize, usize)> {
    span_above(rms, silence_floor(rms)?)
}

/// First and last frame above `floor`.
fn span_above(rms: &[f32], floor: f32) -> Option<(usize, usize)> {
    let first = rms.iter().position(|&v| v > floor)?;
    let last = rms.iter().rposition(|&v| v > floor)?;
    Some((first, last))
}

/// The pauses inside the song: maximal runs of silent frames between its first and last
/// sounding frame that are at least `min_frames` long, each as `(first silent frame, first
/// frame that sounds again)`. Silence before or after the music is not a pause.
pub fn pauses(rms: &[f32], min_frames: usize) -> Vec<(usize, usize)> {
    let Some((floor, (first, last))) =
        silence_floor(rms).and_then(|f| Some((f, span_above(rms, f)?)))
    else {
        return Vec::new();
    };
    let mut out = Vec::new();
    let mut start = None;
    for (i, &v) in rms.iter().enumerate().take(last + 1).skip(first) {
        // A frame that is not a number says nothing about silence: it ends a pause.
        let silent = v.is_finite() && v <= floor;
        match (silent, start) {
            (true, None) => start = Some(i),
            (false, Some(s)) => {
                if i - s >= min_frames.max(1) {
                    out.push((s, i));
                }
                start = None;
            }
            _ => {}
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_span_runs_from_the_first_to_the_last_audible_frame() {
        let mut rms = vec![0.0f32; 10];
        rms.extend(std::iter::repeat_n(0.3, 50));
        rms.extend([0.0; 5]);
        // A pause inside the song stays inside the span.
        rms.extend(std::iter::repeat_n(0.3, 20));
        // A fade-out: audible down to 40 dB below the loud level, silent beyond.
        rms.extend([0.03, 0.004, 0.0025, 0.001]);
        rms.extend([0.0; 30]);
        assert_eq!(sounding_frames(&rms), Some((10, 86)));
    }

    #[test]
    fn a_quiet_song_is_measured_against_its_own_loudness() {
        // The whole song at −60 dBFS with a hiss 50 dB under it: the hiss is silence.
        let mut rms = vec![3e-6f32; 8];
        rms.extend(std::iter::repeat_n(1e-3, 40));
        rms.extend([3e-6; 8]);
        assert_eq!(sounding_frames(&rms), Some((8, 47)));
    }

    #[test]
    fn nothing_sounds_in_silence_or_in_no_frames() {
        assert_eq!(sounding_frames(&[0.0; 20]), None);
        assert_eq!(sounding_frames(&[]), None);
        assert!(pauses(&[0.0; 20], 2).is_empty());
        assert!(pauses(&[], 2).is_empty());
    }

    #[test]
    fn a_long_silence_inside_the_song_is_a_pause_and_a_short_one_is_not() {
        let mut rms = vec![0.0f32; 10];
        rms.extend(std::iter::repeat_n(0.3, 40));
        // A short gap (4 frames), then a long one (12 frames) at −50 dB, then a quiet
        // passage at −30 dB, which is music, not silence.
        rms.extend([0.0; 4]);
        rms.extend(std::iter::repeat_n(0.3, 20));
        rms.extend([0.001; 12]);
        rms.extend(std::iter::repeat_n(0.3, 20));
        rms.extend([0.01; 12]);
        rms.extend(std::iter::repeat_n(0.3, 20));
        rms.extend([0.0; 30]);
        assert_eq!(pauses(&rms, 10), vec![(74, 86)]);
        assert_eq!(pauses(&rms, 4), vec![(50, 54), (74, 86)]);
        // Silence before and after the music is not a pause, however long.
        assert!(pauses(&rms, 13).is_empty());
    }
}
