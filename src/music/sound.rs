//! Where the music sounds: the span between the first and the last frame that is not
//! silence. Files often begin or end in silence (an encoder's padding, a pause before the
//! first note, the room after a fade-out); no beat lives there, and a dancer waits for the
//! music and stops with it (`synthesis::rest`).

/// A frame is silent when its RMS lies this far below the song's loud level, the 95th
/// percentile of its frame RMS: at −40 dB a sound is barely audible next to the song.
pub const SILENCE_BELOW_DB: f64 = 40.0;

/// Which quantile of the frame RMS is the song's loud level.
const LOUD_QUANTILE: f64 = 0.95;

/// First and last frame of `rms` (frame RMS, linear) that are not silent, or `None` when
/// every frame is (or there are none). Frames in between may be silent: a pause inside a
/// song is part of it.
pub fn sounding_frames(rms: &[f32]) -> Option<(usize, usize)> {
    let mut sorted: Vec<f32> = rms.iter().copied().filter(|v| v.is_finite()).collect();
    if sorted.is_empty() {
        return None;
    }
    sorted.sort_by(f32::total_cmp);
    let loud = sorted[((sorted.len() - 1) as f64 * LOUD_QUANTILE).round() as usize] as f64;
    if loud <= 0.0 {
        return None;
    }
    let floor = (loud * 10f64.powf(-SILENCE_BELOW_DB / 20.0)) as f32;
    let first = rms.iter().position(|&v| v > floor)?;
    let last = rms.iter().rposition(|&v| v > floor)?;
    Some((first, last))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_span_runs_from_the_first_to_the_last_audible_frame() {
        let mut rms = vec![0.0f32; 10];
        rms.extend(std::iter::repeat(0.3).take(50));
        rms.extend([0.0; 5]);
        // A pause inside the song stays inside the span.
        rms.extend(std::iter::repeat(0.3).take(20));
        // A fade-out: audible down to 40 dB below the loud level, silent beyond.
        rms.extend([0.03, 0.004, 0.0025, 0.001]);
        rms.extend([0.0; 30]);
        assert_eq!(sounding_frames(&rms), Some((10, 86)));
    }

    #[test]
    fn a_quiet_song_is_measured_against_its_own_loudness() {
        // The whole song at −60 dBFS with a hiss 50 dB under it: the hiss is silence.
        let mut rms = vec![3e-6f32; 8];
        rms.extend(std::iter::repeat(1e-3).take(40));
        rms.extend([3e-6; 8]);
        assert_eq!(sounding_frames(&rms), Some((8, 47)));
    }

    #[test]
    fn nothing_sounds_in_silence_or_in_no_frames() {
        assert_eq!(sounding_frames(&[0.0; 20]), None);
        assert_eq!(sounding_frames(&[]), None);
    }
}
