//! Decoding with symphonia, probed by content; mixed down to mono as it goes.
//!
//! Everything a header says (sample rate, channels, length) is untrusted: it is
//! bounded before anything is allocated, and no buffer is sized from it. The
//! decoded samples grow with what actually decodes, within a memory budget.

use std::io::Cursor;

use symphonia::core::audio::{AudioBufferRef, SampleBuffer, SignalSpec};
use symphonia::core::codecs::{self, CodecParameters, CodecType, Decoder, DecoderOptions};
use symphonia::core::conv::FromSample;
use symphonia::core::errors::Error as SymError;
use symphonia::core::formats::{FormatOptions, FormatReader, Track};
use symphonia::core::io::MediaSourceStream;
use symphonia::core::meta::MetadataOptions;
use symphonia::core::probe::Hint;
use symphonia::core::sample::Sample;

use super::{Limits, MusicError};

mod mp4;
mod opus;
mod split;

use opus::codecs;

/// Mono samples at the file's own rate.
#[derive(Debug, Clone)]
pub struct Decoded {
    pub samples: Vec<f32>,
    pub sample_rate: u32,
    pub channels: usize,
    /// The stream ended before its declared length but enough was decodable.
    pub truncated: bool,
}

/// Below this share of the declared length a cut-off file is refused.
const MIN_TRUNCATED_SHARE: f64 = 0.5;
/// Sample rates accepted: telephone speech to the highest studio rate. Outside
/// them a file is hostile or broken, and the resampler's filter would be huge.
pub const MIN_SAMPLE_RATE: u32 = 8_000;
pub const MAX_SAMPLE_RATE: u32 = 384_000;
/// Memory for the decoded mono samples of one job: 20 minutes at 96 kHz fit.
pub const DECODE_BUDGET_BYTES: usize = 512 << 20;
/// Damaged packets tolerated before the first good one.
const MAX_BAD_PACKETS_FIRST: usize = 64;

pub fn decode(bytes: &[u8], limits: &Limits) -> Result<Decoded, MusicError> {
    check_riff_header(bytes, limits)?;
    // symphonia asserts on some crafted headers (a zero time base, ...): such a
    // file is broken, not a reason to take the worker down.
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        decode_checked(bytes, limits, Some(split::MIN_SPLIT_S))
    }))
    .map_err(|_| MusicError::DecodeFailed("the decoder crashed on this file".into()))?
}

/// [`decode`] without the panic guard; a Vorbis or MP3 stream of at least `split_from_s`
/// seconds is decoded in two halves when it can be (`None`: always in one pass).
fn decode_checked(
    bytes: &[u8],
    limits: &Limits,
    split_from_s: Option<f64>,
) -> Result<Decoded, MusicError> {
    if bytes.is_empty() {
        return Err(MusicError::Empty);
    }
    if bytes.len() > limits.max_bytes {
        return Err(MusicError::TooLarge {
            bytes: bytes.len(),
            limit: limits.max_bytes,
        });
    }
    let (mut format, track) = open(bytes)?;
    let declared_s = check_header(&track.codec_params, limits)?;
    let mut decoder = codecs()
        .make(&track.codec_params, &DecoderOptions::default())
        .map_err(|e| match e {
            SymError::Unsupported(_) => {
                MusicError::UnsupportedFormat(codec_name(track.codec_params.codec))
            }
            other => MusicError::DecodeFailed(other.to_string()),
        })?;
    // A long Vorbis or MP3 stream decodes as two halves on two cores when it can
    // (`split`, which reads the first half with this reader); otherwise, and on anything
    // unusual, in one pass from a fresh reader.
    if let Some(mid) = split_from_s.and_then(|s| split::middle(&track, s)) {
        if let Some(mono) = split::decode(bytes, format, &track, mid, limits) {
            let end = End {
                cut_short: ogg_cut_short(bytes),
                ..End::default()
            };
            return finish(mono, declared_s, end);
        }
        format = open(bytes)?.0;
    }
    let mut mono = Mono::new(limits);
    let mut end = decode_packets(
        format.as_mut(),
        decoder.as_mut(),
        track.id,
        &mut mono,
        limits,
    )?;
    if [codecs::CODEC_TYPE_AAC, codecs::CODEC_TYPE_ALAC].contains(&track.codec_params.codec) {
        if let Some(edit) = mp4::sound_edit(bytes) {
            mono.apply(edit);
        }
    }
    end.cut_short = ogg_cut_short(bytes);
    finish(mono, declared_s, end)
}

/// A WAV's `fmt ` chunk, read before symphonia sees the file: its rate and
/// channel count are bounded here because the reader builds time bases and
/// buffers from them. Other containers are checked from their codec parameters.
fn check_riff_header(bytes: &[u8], limits: &Limits) -> Result<(), MusicError> {
    if bytes.len() < 12 || &bytes[..4] != b"RIFF" || &bytes[8..12] != b"WAVE" {
        return Ok(());
    }
    let mut off = 12usize;
    // A handful of chunks precede `fmt ` in real files; sizes are untrusted.
    for _ in 0..64 {
        let Some(head) = bytes.get(off..off + 8) else {
            return Ok(());
        };
        let size = u32::from_le_bytes([head[4], head[5], head[6], head[7]]) as usize;
        if &head[..4] == b"fmt " {
            let Some(fmt) = bytes.get(off + 8..off + 16) else {
                return Ok(());
            };
            let channels = u16::from_le_bytes([fmt[2], fmt[3]]) as usize;
            let rate = u32::from_le_bytes([fmt[4], fmt[5], fmt[6], fmt[7]]);
            check_channels(channels, limits.max_channels)?;
            return check_rate(rate);
        }
        off = match off.checked_add(8 + size + (size & 1)) {
            Some(next) => next,
            None => return Ok(()),
        };
    }
    Ok(())
}

/// Probe the container by its content and pick the first audio track.
///
/// Gapless: the reader marks the samples an encoder adds before the first real one (an
/// MP3's delay in its LAME tag, an Ogg stream's pre-skip) and after the last, and the
/// decoders drop them, as players and other analysers (ffmpeg, libsndfile) do. Kept, they
/// would put every beat of an MP3 about 25 ms late against the song as it is played.
fn open(bytes: &[u8]) -> Result<(Box<dyn FormatReader>, Track), MusicError> {
    let mss = MediaSourceStream::new(Box::new(Cursor::new(bytes.to_vec())), Default::default());
    let options = FormatOptions {
        enable_gapless: true,
        ..FormatOptions::default()
    };
    let probed = symphonia::default::get_probe()
        .format(&Hint::new(), mss, &options, &MetadataOptions::default())
        .map_err(|_| sniff_unsupported(bytes).unwrap_or(MusicError::NotAudio))?;
    let track = probed
        .format
        .tracks()
        .iter()
        .find(|t| t.codec_params.codec != codecs::CODEC_TYPE_NULL)
        .ok_or(MusicError::NotAudio)?
        .clone();
    Ok((probed.format, track))
}

/// Bound what the header declares; returns the declared duration, if any.
fn check_header(params: &CodecParameters, limits: &Limits) -> Result<Option<f64>, MusicError> {
    let channels = params.channels.map(|c| c.count()).unwrap_or(0);
    check_channels(channels, limits.max_channels)?;
    if let Some(rate) = params.sample_rate {
        check_rate(rate)?;
    }
    let declared_s = match (params.n_frames, params.sample_rate) {
        (Some(n), Some(sr)) => Some(n as f64 / sr as f64),
        _ => None,
    };
    if let Some(d) = declared_s.filter(|d| *d > limits.max_duration_s) {
        return Err(MusicError::TooLong {
            duration_s: d,
            limit_s: limits.max_duration_s,
        });
    }
    Ok(declared_s)
}

fn check_channels(channels: usize, limit: usize) -> Result<(), MusicError> {
    if channels > limit {
        return Err(MusicError::TooManyChannels { channels, limit });
    }
    Ok(())
}

fn check_rate(rate: u32) -> Result<(), MusicError> {
    if (MIN_SAMPLE_RATE..=MAX_SAMPLE_RATE).contains(&rate) {
        Ok(())
    } else {
        Err(MusicError::BadSampleRate {
            rate: rate.into(),
            min: MIN_SAMPLE_RATE,
            max: MAX_SAMPLE_RATE,
        })
    }
}

/// How the packet loop ended.
#[derive(Debug, Default)]
struct End {
    /// The stream broke off with a read error (not a clean end of file).
    io_error: bool,
    /// The container shows it was cut (an Ogg stream without its last page).
    cut_short: bool,
    bad_packets: usize,
}

fn decode_packets(
    format: &mut dyn FormatReader,
    decoder: &mut dyn Decoder,
    track_id: u32,
    mono: &mut Mono,
    limits: &Limits,
) -> Result<End, MusicError> {
    let mut end = End::default();
    let mut good_packets = 0usize;
    let mut sbuf: Option<SampleBuffer<f32>> = None;
    loop {
        limits.cancel.check()?;
        let packet = match format.next_packet() {
            Ok(p) => p,
            Err(SymError::IoError(e)) => {
                // End of stream is an UnexpectedEof; truncation is judged by length.
                end.io_error = e.kind() != std::io::ErrorKind::UnexpectedEof;
                return Ok(end);
            }
            Err(SymError::ResetRequired) => return Ok(end),
            Err(SymError::DecodeError(_)) => {
                end.bad_packets += 1;
                if end.bad_packets > MAX_BAD_PACKETS_FIRST && good_packets == 0 {
                    return Err(MusicError::DecodeFailed(
                        "no packet could be demuxed".into(),
                    ));
                }
                continue;
            }
            Err(e) if good_packets == 0 => return Err(MusicError::DecodeFailed(e.to_string())),
            Err(_) => return Ok(end),
        };
        if packet.track_id() != track_id {
            continue;
        }
        let buf = match decoder.decode(&packet) {
            Ok(b) => b,
            Err(SymError::DecodeError(_)) => {
                // A damaged packet: skip it, as players do.
                end.bad_packets += 1;
                continue;
            }
            Err(SymError::IoError(_)) => return Ok(end),
            Err(e) => return Err(MusicError::DecodeFailed(e.to_string())),
        };
        good_packets += 1;
        mono.push(buf, &mut sbuf)?;
    }
}

/// The mono mix-down, growing within the duration limit and the memory budget.
struct Mono {
    samples: Vec<f32>,
    sample_rate: u32,
    channels: usize,
    max_channels: usize,
    max_duration_s: f64,
    /// Bytes these samples may take (`DECODE_BUDGET_BYTES`; each half of a split decode
    /// gets a share).
    budget_bytes: usize,
}

impl Mono {
    fn new(limits: &Limits) -> Mono {
        Mono {
            samples: Vec::new(),
            sample_rate: 0,
            channels: 0,
            max_channels: limits.max_channels,
            max_duration_s: limits.max_duration_s,
            budget_bytes: DECODE_BUDGET_BYTES,
        }
    }

    /// Samples allowed at the current rate.
    fn cap(&self) -> usize {
        let by_duration = self.max_duration_s * self.sample_rate as f64;
        (by_duration as usize).min(self.budget_bytes / std::mem::size_of::<f32>())
    }

    /// Make room for `extra` more samples, or refuse them as too long. Growth
    /// doubles as `Vec` does, but never past the cap.
    fn reserve(&mut self, extra: usize) -> Result<(), MusicError> {
        let cap = self.cap();
        let need = self.samples.len().saturating_add(extra);
        if need > cap {
            let rate = self.sample_rate.max(1) as f64;
            return Err(MusicError::TooLong {
                duration_s: need as f64 / rate,
                limit_s: cap as f64 / rate,
            });
        }
        if need > self.samples.capacity() {
            let target = need.max(self.samples.capacity() * 2).max(1 << 16).min(cap);
            self.samples.reserve_exact(target - self.samples.len());
        }
        Ok(())
    }

    fn set_spec(&mut self, spec: &SignalSpec) -> Result<usize, MusicError> {
        let ch = spec.channels.count();
        check_channels(ch, self.max_channels)?;
        check_rate(spec.rate)?;
        self.channels = ch;
        self.sample_rate = spec.rate;
        Ok(ch)
    }

    /// Append the mono mix of `planes` (one per channel, `ch` of them): the mean of the
    /// channels, summed in channel order.
    fn mix<S: Sample>(&mut self, planes: &[&[S]], ch: usize)
    where
        f32: FromSample<S>,
    {
        let start = self.samples.len();
        self.samples
            .extend(planes[0].iter().map(|&v| f32::from_sample(v)));
        if ch > 1 {
            let scale = 1.0 / ch as f32;
            let mixed = &mut self.samples[start..];
            for p in &planes[1..] {
                for (m, &v) in mixed.iter_mut().zip(p.iter()) {
                    *m += f32::from_sample(v);
                }
            }
            mixed.iter_mut().for_each(|m| *m *= scale);
        }
    }

    /// Keep what an MP4 edit plays: drop its skipped samples at the start and what
    /// follows the samples it keeps (never more than was decoded).
    fn apply(&mut self, edit: mp4::Edit) {
        let (rate, len) = (u128::from(self.sample_rate), self.samples.len() as u128);
        let scale =
            |n: u64| (u128::from(n) * rate / u128::from(edit.timescale.max(1))).min(len) as usize;
        let skip = scale(edit.skip);
        self.samples.drain(..skip);
        if let Some(keep) = edit.keep.map(scale) {
            self.samples.truncate(keep);
        }
    }

    fn push(
        &mut self,
        buf: AudioBufferRef<'_>,
        sbuf: &mut Option<SampleBuffer<f32>>,
    ) -> Result<(), MusicError> {
        let spec = *buf.spec();
        if spec.channels.count() == 0 || buf.frames() == 0 {
            return Ok(());
        }
        let ch = self.set_spec(&spec)?;
        self.reserve(buf.frames())?;
        // Planes of the common sample formats (float from Vorbis, AAC and MP3; 16-, 24-
        // and 32-bit integers from WAV and FLAC) are mixed straight from the decoder's
        // buffer, each sample converted as symphonia converts it.
        match &buf {
            AudioBufferRef::F32(b) => {
                self.mix(b.planes().planes(), ch);
                return Ok(());
            }
            AudioBufferRef::S16(b) => {
                self.mix(b.planes().planes(), ch);
                return Ok(());
            }
            AudioBufferRef::S24(b) => {
                self.mix(b.planes().planes(), ch);
                return Ok(());
            }
            AudioBufferRef::S32(b) => {
                self.mix(b.planes().planes(), ch);
                return Ok(());
            }
            _ => {}
        }
        // The decoder's own buffer capacity, already bounded by the codec.
        let need = buf.capacity() as u64;
        let sb = match sbuf {
            Some(sb) if sb.capacity() as u64 >= need * ch as u64 => sb,
            _ => sbuf.insert(SampleBuffer::<f32>::new(need, spec)),
        };
        sb.copy_interleaved_ref(buf);
        let inter = sb.samples();
        if ch == 1 {
            self.samples.extend_from_slice(inter);
        } else {
            let scale = 1.0 / ch as f32;
            self.samples.extend(
                inter
                    .chunks_exact(ch)
                    .map(|f| f.iter().sum::<f32>() * scale),
            );
        }
        Ok(())
    }
}

fn finish(mono: Mono, declared_s: Option<f64>, end: End) -> Result<Decoded, MusicError> {
    let Mono {
        mut samples,
        sample_rate,
        channels,
        ..
    } = mono;
    if samples.is_empty() || sample_rate == 0 {
        if let Some(d) = declared_s.filter(|d| *d > 0.0) {
            return Err(MusicError::Truncated {
                decoded_s: 0.0,
                declared_s: d,
            });
        }
        return Err(if end.bad_packets > 0 {
            MusicError::DecodeFailed("no audio could be decoded".into())
        } else {
            MusicError::NotAudio
        });
    }
    let decoded_s = samples.len() as f64 / sample_rate as f64;
    // Codec delay/padding makes small shortfalls normal; a real cut shows as a gap.
    let short_of_declared = declared_s.is_some_and(|d| decoded_s < d - 0.25f64.max(0.01 * d));
    let truncated = short_of_declared || end.io_error || end.cut_short;
    if truncated {
        let d = declared_s.unwrap_or(decoded_s);
        if decoded_s < MIN_TRUNCATED_SHARE * d {
            return Err(MusicError::Truncated {
                decoded_s,
                declared_s: d,
            });
        }
        tracing::warn!(
            decoded_s,
            declared_s = d,
            "truncated audio: analysing the decodable part"
        );
    }
    samples.shrink_to_fit();
    Ok(Decoded {
        samples,
        sample_rate,
        channels,
        truncated,
    })
}

/// An Ogg file ends with a complete page flagged end-of-stream; a file cut
/// anywhere else (the case an Ogg reader cannot tell from a short song, having no
/// declared length) does not.
pub fn ogg_cut_short(bytes: &[u8]) -> bool {
    if !bytes.starts_with(b"OggS") {
        return false;
    }
    // A page is at most 27 + 255 + 255 * 255 bytes: the last one starts in this tail.
    let tail_start = bytes.len().saturating_sub(27 + 255 + 255 * 255);
    let Some(at) = bytes[tail_start..]
        .windows(4)
        .rposition(|w| w == b"OggS")
        .map(|i| tail_start + i)
    else {
        return true;
    };
    let page = &bytes[at..];
    if page.len() < 27 {
        return true;
    }
    let segments = page[26] as usize;
    let Some(table) = page.get(27..27 + segments) else {
        return true;
    };
    let body: usize = table.iter().map(|&l| l as usize).sum();
    let complete = page.len() == 27 + segments + body;
    let end_of_stream = page[5] & 0x04 != 0;
    !(complete && end_of_stream)
}

fn codec_name(codec: CodecType) -> String {
    if codec == codecs::CODEC_TYPE_SPEEX {
        return "Speex".into();
    }
    match codecs().get_codec(codec) {
        Some(d) => d.long_name.to_string(),
        None => format!("codec {codec}"),
    }
}

/// Names well-known formats symphonia does not read, so the error can say which.
fn sniff_unsupported(bytes: &[u8]) -> Option<MusicError> {
    let head = &bytes[..bytes.len().min(4096)];
    let has = |pat: &[u8]| head.windows(pat.len()).any(|w| w == pat);
    let name = if head.starts_with(b"OggS") && has(b"Speex") {
        "Speex"
    } else if head.starts_with(b"MThd") {
        "MIDI"
    } else if head.starts_with(b"FORM") && head.len() >= 12 && &head[8..12] == b"AIFF" {
        "AIFF"
    } else if head.starts_with(b"#!AMR") {
        "AMR"
    } else if head.starts_with(b"MAC ") {
        "Monkey's Audio"
    } else if head.starts_with(b"wvpk") {
        "WavPack"
    } else if head.starts_with(&[0x30, 0x26, 0xB2, 0x75]) {
        "WMA/ASF"
    } else {
        return None;
    };
    Some(MusicError::UnsupportedFormat(name.into()))
}
