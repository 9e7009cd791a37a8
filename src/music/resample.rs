//! Rate conversion to the analysis rate with rubato's FFT resampler (fixed ratio).

use rubato::{FftFixedInOut, Resampler};

use super::MusicError;

/// Input chunk (rounded up by rubato to a whole number of rate-ratio periods). Around
/// 1k keeps the FFT sizes small and cache-resident; 4k was 1.7× slower for 48 kHz.
///
/// Each chunk's output depends on that chunk and on the resampler's state, which is what
/// the chunk before it left (rubato's FFT resampler overlap-adds one chunk's filter tail),
/// so a long input is resampled as two halves on two cores (`split`).
const CHUNK: usize = 1024;

/// Inputs of at least this many chunks are resampled as two halves side by side.
const MIN_SPLIT_CHUNKS: usize = 256;
/// Chunks the second half's resampler runs before its output is used: its filter state
/// then holds what the one-pass resampler's holds there.
const WARM_UP_CHUNKS: usize = 2;

/// `input` at `from` Hz resampled to `to` Hz; long inputs as two halves on two cores,
/// giving the one-pass output bit for bit (see [`split`]).
pub fn resample(input: &[f32], from: u32, to: u32) -> Result<Vec<f32>, MusicError> {
    resample_split_from(input, from, to, MIN_SPLIT_CHUNKS)
}

fn fail(e: impl std::fmt::Display) -> MusicError {
    MusicError::DecodeFailed(format!("resampling: {e}"))
}

fn resampler(from: u32, to: u32) -> Result<FftFixedInOut<f32>, MusicError> {
    FftFixedInOut::<f32>::new(from as usize, to as usize, CHUNK, 1).map_err(fail)
}

/// [`resample`], splitting inputs of at least `min_chunks` chunks.
fn resample_split_from(
    input: &[f32],
    from: u32,
    to: u32,
    min_chunks: usize,
) -> Result<Vec<f32>, MusicError> {
    if from == to || input.is_empty() {
        return Ok(input.to_vec());
    }
    let rs = resampler(from, to)?;
    let (chunk_out, delay) = (rs.output_frames_next(), rs.output_delay());
    let expected = (input.len() as f64 * to as f64 / from as f64).round() as usize;
    // Chunks until the delayed output is flushed: whole ones, then zero-padded ones.
    let chunks = (expected + delay).div_ceil(chunk_out);
    let halves = if chunks >= min_chunks.max(2 * WARM_UP_CHUNKS + 2) {
        split(input, from, to, chunks, chunk_out)?
    } else {
        None
    };
    let raw = match halves {
        Some(raw) => raw,
        None => run(rs, input, 0, chunks)?,
    };
    // The first `delay` outputs are the filter's latency.
    let end = (delay + expected).min(raw.len());
    Ok(raw[delay.min(end)..end].to_vec())
}

/// The raw outputs of chunks `first..last` of `input` (zero-padded past its end), from a
/// resampler that starts at chunk `first`.
fn run(
    mut rs: FftFixedInOut<f32>,
    input: &[f32],
    first: usize,
    last: usize,
) -> Result<Vec<f32>, MusicError> {
    let (chunk_in, chunk_out) = (rs.input_frames_next(), rs.output_frames_next());
    let mut out = Vec::with_capacity((last - first) * chunk_out);
    let mut obuf = vec![vec![0f32; chunk_out]];
    let mut tail = vec![0f32; chunk_in];
    for k in first..last {
        let pos = k * chunk_in;
        let frame: &[f32] = if pos + chunk_in <= input.len() {
            &input[pos..pos + chunk_in]
        } else {
            tail.fill(0.0);
            if pos < input.len() {
                tail[..input.len() - pos].copy_from_slice(&input[pos..]);
            }
            &tail
        };
        let (_, n_out) = rs
            .process_into_buffer(&[frame], &mut obuf, None)
            .map_err(fail)?;
        out.extend_from_slice(&obuf[0][..n_out]);
    }
    Ok(out)
}

/// Chunks `0..chunks` as two halves: the second half's resampler starts
/// `WARM_UP_CHUNKS` before the middle chunk `m`, and the first runs one chunk past it.
/// Each chunk's output depends only on the resampler's state, which after a warm-up is
/// the one-pass state; the middle chunk, which both compute, must agree bit for bit, or
/// `None` (the caller resamples in one pass).
fn split(
    input: &[f32],
    from: u32,
    to: u32,
    chunks: usize,
    chunk_out: usize,
) -> Result<Option<Vec<f32>>, MusicError> {
    let m = chunks / 2;
    let (first, second) = rayon::join(
        || run(resampler(from, to)?, input, 0, m + 1),
        || run(resampler(from, to)?, input, m - WARM_UP_CHUNKS, chunks),
    );
    let (mut first, second) = (first?, second?);
    let at = m * chunk_out;
    let from_second = WARM_UP_CHUNKS * chunk_out;
    let agree = first[at..]
        .iter()
        .zip(&second[from_second..from_second + chunk_out])
        .all(|(a, b)| a.to_bits() == b.to_bits());
    if !agree {
        return Ok(None);
    }
    first.truncate(at);
    first.extend_from_slice(&second[from_second..]);
    Ok(Some(first))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keeps_a_tone_and_its_timing() {
        let from = 44_100;
        let f = 440.0f32;
        let x: Vec<f32> = (0..from)
            .map(|i| (2.0 * std::f32::consts::PI * f * i as f32 / from as f32).sin())
            .collect();
        let y = resample(&x, from, 22_050).unwrap();
        assert_eq!(y.len(), 22_050);
        // Compare with the ideal tone at the new rate, away from the edges.
        let err = (2000..20000)
            .map(|i| {
                let t = i as f32 / 22_050.0;
                (y[i] - (2.0 * std::f32::consts::PI * f * t).sin()).abs()
            })
            .fold(0f32, f32::max);
        assert!(err < 0.02, "max error {err}");
    }

    #[test]
    fn halves_give_the_one_pass_output_bit_for_bit() {
        // Chirp with noise, 30 s, at the three common rates.
        let mut seed = 1u32;
        for from in [44_100u32, 48_000, 32_000] {
            let x: Vec<f32> = (0..from as usize * 30)
                .map(|i| {
                    seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                    let t = i as f32 / from as f32;
                    (t * t * 300.0).sin() * 0.5 + (seed >> 9) as f32 / (1u32 << 23) as f32 * 0.1
                })
                .collect();
            let one = resample_split_from(&x, from, 22_050, usize::MAX).unwrap();
            let two = resample_split_from(&x, from, 22_050, 0).unwrap();
            assert_eq!(
                one.len(),
                (x.len() as f64 * 22_050.0 / from as f64).round() as usize
            );
            assert_eq!(one.len(), two.len());
            assert!(
                one.iter()
                    .zip(&two)
                    .all(|(a, b)| a.to_bits() == b.to_bits()),
                "{from} Hz"
            );
        }
    }
}
