//! A long Vorbis or MP3 stream decoded as two halves side by side.
//!
//! Decoding is the largest single cost of a request for a long song (0.35–0.45 s of about
//! 0.9 s for a 5-minute Ogg Vorbis file) and a codec decodes on one core. Both codecs carry
//! little from one packet to the next — Vorbis the previous block's overlap, MP3 its bit
//! reservoir and filterbank overlap, at most two frames — so a decoder started a little
//! before the middle of the stream gives, from the middle on, exactly the samples the
//! one-pass decode gives. The second half is decoded from a seek to a quarter second
//! before the middle while the first half is decoded from the start; where they meet, a
//! tenth of a second that both decoded must agree bit for bit, or the halves are thrown
//! away and the file is decoded in one pass. So are they on anything unusual: a damaged
//! packet, a failed seek, a stream that ends before its declared middle, a change of rate
//! or channels, a half that outgrows a quarter of the memory budget (so the halves and the
//! joined samples never hold more than the budget at once). The one-pass decode then
//! reports what it finds, as it always did. Other codecs (AAC keeps state far longer: its halves differ for seconds
//! after a seek; FLAC and PCM decode an order of magnitude faster) take the one pass.

use symphonia::core::audio::SampleBuffer;
use symphonia::core::codecs::{self, DecoderOptions};
use symphonia::core::errors::Error as SymError;
use symphonia::core::formats::{FormatReader, SeekMode, SeekTo, Track};

use super::{open, Limits, Mono, DECODE_BUDGET_BYTES};

/// Shorter streams are decoded in one pass: the second reader's set-up would eat the gain.
pub const MIN_SPLIT_S: f64 = 60.0;
/// The second half's decoder starts this long before the middle.
const WARM_UP_S: f64 = 0.25;
/// Each half may take this share of the decode budget: the two halves and the joined
/// samples together then stay within it (a longer stream takes the one pass).
const HALF_BUDGET_SHARE: usize = 4;
/// Samples after the middle both halves must decode and agree on bit for bit (the first
/// half decodes twice this past the middle: the second half's first packet there may
/// start up to a packet after it).
const OVERLAP_S: f64 = 0.1;

/// One half: its mono samples and, per packet that gave samples, its timestamp and where
/// its samples start.
struct Half {
    mono: Mono,
    packets: Vec<(u64, usize)>,
}

impl Half {
    /// Where the samples of the packet stamped `ts` start.
    fn start_of(&self, ts: u64) -> Option<usize> {
        self.packets
            .binary_search_by_key(&ts, |p| p.0)
            .ok()
            .map(|i| self.packets[i].1)
    }
}

/// Whether `track` can be decoded in two halves and lasts at least `min_s` seconds;
/// returns the middle's timestamp.
pub fn middle(track: &Track, min_s: f64) -> Option<u64> {
    let p = &track.codec_params;
    if p.codec != codecs::CODEC_TYPE_VORBIS && p.codec != codecs::CODEC_TYPE_MP3 {
        return None;
    }
    let rate = p.sample_rate.filter(|&r| r > 0)?;
    let tb = p.time_base?;
    // Timestamps in samples, as both readers stamp them.
    if tb.numer != 1 || tb.denom != rate {
        return None;
    }
    let frames = p.n_frames?;
    (frames as f64 / rate as f64 >= min_s && frames >= 2).then_some(frames / 2)
}

/// The whole stream's mono samples, decoded in two halves around `mid` (from
/// [`middle`]), the first read with `first_reader`; or `None` to decode it in one pass
/// (see the module's comment).
pub fn decode(
    bytes: &[u8],
    first_reader: Box<dyn FormatReader>,
    track: &Track,
    mid: u64,
    limits: &Limits,
) -> Option<Mono> {
    let rate = track.codec_params.sample_rate? as f64;
    let warm = (WARM_UP_S * rate) as u64;
    let overlap = (OVERLAP_S * rate) as u64;
    let (first, second) = rayon::join(
        || decode_half(first_reader, track, None, Some(mid + 2 * overlap), limits),
        || {
            let (reader, _) = open(bytes).ok()?;
            decode_half(reader, track, Some(mid.saturating_sub(warm)), None, limits)
        },
    );
    join(first?, second?, mid, overlap as usize)
}

/// Decode from `seek` (or the start) until a packet stamped at or after `until` has been
/// decoded (or the end). `None` on anything but a clean run.
fn decode_half(
    mut reader: Box<dyn FormatReader>,
    track: &Track,
    seek: Option<u64>,
    until: Option<u64>,
    limits: &Limits,
) -> Option<Half> {
    let mut decoder = super::codecs()
        .make(&track.codec_params, &DecoderOptions::default())
        .ok()?;
    if let Some(ts) = seek {
        reader
            .seek(
                SeekMode::Accurate,
                SeekTo::TimeStamp {
                    ts,
                    track_id: track.id,
                },
            )
            .ok()?;
    }
    let mut half = Half {
        mono: Mono::new(limits),
        packets: Vec::new(),
    };
    half.mono.budget_bytes = DECODE_BUDGET_BYTES / HALF_BUDGET_SHARE;
    let mut sbuf: Option<SampleBuffer<f32>> = None;
    loop {
        limits.cancel.check().ok()?;
        let packet = match reader.next_packet() {
            Ok(p) => p,
            // The end of the stream; the first half must get past the middle first.
            Err(SymError::IoError(e)) if e.kind() == std::io::ErrorKind::UnexpectedEof => {
                return until.is_none().then_some(half);
            }
            Err(_) => return None,
        };
        if packet.track_id() != track.id {
            continue;
        }
        let buf = decoder.decode(&packet).ok()?;
        let start = half.mono.samples.len();
        half.mono.push(buf, &mut sbuf).ok()?;
        if half.mono.samples.len() > start {
            // Stamps rise packet by packet; one that does not is no stream to split.
            if half.packets.last().is_some_and(|p| p.0 >= packet.ts()) {
                return None;
            }
            half.packets.push((packet.ts(), start));
        }
        if until.is_some_and(|u| packet.ts() >= u) {
            return Some(half);
        }
    }
}

/// The first half up to the second's first packet at or after `mid`, then the second half
/// from there, if the `overlap` samples both decoded after that point agree bit for bit.
fn join(mut first: Half, second: Half, mid: u64, overlap: usize) -> Option<Mono> {
    if (first.mono.sample_rate, first.mono.channels)
        != (second.mono.sample_rate, second.mono.channels)
    {
        return None;
    }
    let &(cut_ts, b0) = second.packets.iter().find(|p| p.0 >= mid)?;
    let a0 = first.start_of(cut_ts)?;
    let (a, b) = (&first.mono.samples[a0..], &second.mono.samples[b0..]);
    if a.len() < overlap || b.len() < overlap {
        return None;
    }
    let same = a[..overlap]
        .iter()
        .zip(&b[..overlap])
        .all(|(x, y)| x.to_bits() == y.to_bits());
    if !same {
        return None;
    }
    // The whole stream within the one pass's budget; the halves took a quarter each,
    // so with the joined samples at most the budget is held at once.
    first.mono.samples.truncate(a0);
    first.mono.budget_bytes = DECODE_BUDGET_BYTES;
    if a0 + b.len() > first.mono.cap() {
        return None;
    }
    first.mono.samples.reserve_exact(b.len());
    first.mono.samples.extend_from_slice(b);
    Some(first.mono)
}

#[cfg(test)]
mod tests {
    use super::super::decode_checked;
    use super::*;
    use crate::music::MusicError;

    fn fixture(name: &str) -> Vec<u8> {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/music");
        std::fs::read(dir.join(name)).unwrap()
    }

    /// [`decode`] of a stream of at least `min_s` seconds, `None` when it is declined.
    fn halves(bytes: &[u8], limits: &Limits, min_s: f64) -> Option<Mono> {
        let (reader, track) = open(bytes).ok()?;
        let mid = middle(&track, min_s)?;
        decode(bytes, reader, &track, mid, limits)
    }

    fn same_bits(a: &[f32], b: &[f32]) -> bool {
        a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
    }

    #[test]
    fn the_halves_give_the_one_pass_samples_bit_for_bit() {
        let limits = Limits::default();
        for name in [
            "race1_12s.ogg",
            "crossroads_12s.ogg",
            "mirror_30s.ogg",
            "main_menu_60bpm.ogg",
            "race1_12s.mp3",
        ] {
            let bytes = fixture(name);
            assert!(
                halves(&bytes, &limits, 0.0).is_some(),
                "{name}: halves joined"
            );
            let one = decode_checked(&bytes, &limits, None).unwrap();
            let two = decode_checked(&bytes, &limits, Some(0.0)).unwrap();
            assert!(one.samples.len() > 100_000, "{name}");
            assert!(same_bits(&one.samples, &two.samples), "{name}");
            assert_eq!(
                (one.sample_rate, one.channels, one.truncated),
                (two.sample_rate, two.channels, two.truncated),
                "{name}"
            );
        }
    }

    #[test]
    fn a_cut_file_decodes_as_in_one_pass() {
        let limits = Limits::default();
        // A cut Ogg file has no last page to read its length from: one pass.
        let ogg = fixture("mirror_30s.ogg");
        let cut = &ogg[..ogg.len() * 4 / 5];
        assert_eq!(middle(&open(cut).unwrap().1, 0.0), None);
        // An MP3 file declares its length (here from its Xing header). Cut after its
        // middle, the halves join and the shortfall shows as in one pass.
        let mp3 = fixture("race1_12s.mp3");
        let cut = &mp3[..mp3.len() * 4 / 5];
        assert!(middle(&open(cut).unwrap().1, 0.0).is_some());
        assert!(halves(cut, &limits, 0.0).is_some());
        let one = decode_checked(cut, &limits, None).unwrap();
        let two = decode_checked(cut, &limits, Some(0.0)).unwrap();
        assert!(one.truncated && two.truncated);
        assert!(same_bits(&one.samples, &two.samples));
        // Cut before its middle, the second half finds nothing to decode: one pass,
        // which refuses a file with less than half of its declared length.
        let cut = &mp3[..mp3.len() * 3 / 10];
        assert!(halves(cut, &limits, 0.0).is_none());
        let err = decode_checked(cut, &limits, Some(0.0)).unwrap_err();
        assert!(matches!(err, MusicError::Truncated { .. }), "{err:?}");
    }

    #[test]
    fn a_stream_over_the_duration_limit_is_refused_as_in_one_pass() {
        // 12 s against a limit of 8 s: each half (6 s) fits, the whole does not.
        let limits = Limits {
            max_duration_s: 8.0,
            ..Limits::default()
        };
        let bytes = fixture("race1_12s.ogg");
        assert!(halves(&bytes, &limits, 0.0).is_none());
        let err = decode_checked(&bytes, &limits, Some(0.0)).unwrap_err();
        assert!(matches!(err, MusicError::TooLong { .. }), "{err:?}");
    }

    #[test]
    fn other_codecs_and_short_streams_take_one_pass() {
        let track = |name: &str| open(&fixture(name)).unwrap().1;
        for name in ["race1_12s.flac", "race1_12s_aac.m4a", "race1_12s_s16.wav"] {
            assert_eq!(middle(&track(name), 0.0), None, "{name}");
        }
        let ogg = track("race1_12s.ogg");
        assert_eq!(middle(&ogg, MIN_SPLIT_S), None, "12 s is short");
        let frames = ogg.codec_params.n_frames.unwrap();
        assert_eq!(middle(&ogg, 0.0), Some(frames / 2));
    }

    fn half(samples: Vec<f32>, packets: Vec<(u64, usize)>) -> Half {
        let mut mono = Mono::new(&Limits::default());
        (mono.samples, mono.sample_rate, mono.channels) = (samples, 1000, 2);
        Half { mono, packets }
    }

    #[test]
    fn halves_join_only_where_they_agree() {
        // Packets of 10 samples; the first half decodes 0..60, the second 30..100 with
        // a warm-up packet (30..40) that differs, as after a seek.
        let signal: Vec<f32> = (0..100).map(|i| (i as f32 * 0.37).sin()).collect();
        let packets = |from: u64, to: u64, base: u64| {
            (from..to)
                .step_by(10)
                .map(|ts| (ts, (ts - base) as usize))
                .collect::<Vec<_>>()
        };
        let first = || half(signal[..60].to_vec(), packets(0, 60, 0));
        let mut tail = signal[30..].to_vec();
        tail[0] += 1.0;
        let second = half(tail.clone(), packets(30, 100, 30));
        let joined = join(first(), second, 40, 10).expect("they agree from 40 on");
        assert!(same_bits(&joined.samples, &signal));

        // One sample off inside the overlap: not joined.
        tail[15] += 1e-6;
        assert!(join(first(), half(tail, packets(30, 100, 30)), 40, 10).is_none());
        // The first half stops short of the overlap: not joined.
        let short = half(signal[..45].to_vec(), packets(0, 45, 0));
        let second = half(signal[30..].to_vec(), packets(30, 100, 30));
        assert!(join(short, second, 40, 10).is_none());
        // Another rate: not joined.
        let mut other = half(signal[30..].to_vec(), packets(30, 100, 30));
        other.mono.sample_rate = 2000;
        assert!(join(first(), other, 40, 10).is_none());
    }
}
