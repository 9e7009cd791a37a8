//! Opus for symphonia, which demuxes it (Ogg, WebM/Matroska) but ships no decoder: a
//! [`Decoder`] over the pure-Rust `opus-rs` (a port of libopus), and the codec registry
//! every decode uses ([`codecs`]).
//!
//! The stream's `OpusHead` (RFC 7845 §5.1) is applied here: its pre-skip (the encoder's
//! look-ahead, decoded samples that precede the first real one, 6.5 ms typically; §4.2),
//! which symphonia 0.5's Ogg reader records but does not mark as the packets' trim, is
//! dropped so beats keep their time, and its output gain is applied. The trims a reader
//! does mark are dropped too, as symphonia's own decoders do, and count towards the
//! pre-skip. Surround streams (several Opus streams per packet, mapped to up to 8
//! channels) decode through the multistream decoder; every count in the header is
//! bounded before a decoder or buffer is made from it.

use std::sync::OnceLock;

use opus_rs::multistream::{ChannelMappingTable, MultistreamDecoder};
use symphonia::core::audio::{
    AsAudioBufferRef, AudioBuffer, AudioBufferRef, Channels, Signal, SignalSpec,
};
use symphonia::core::codecs::{
    CodecDescriptor, CodecParameters, CodecRegistry, Decoder, DecoderOptions, FinalizeResult,
    CODEC_TYPE_OPUS,
};
use symphonia::core::errors::{decode_error, unsupported_error, Error, Result};
use symphonia::core::formats::Packet;
use symphonia::core::support_codec;

/// Opus always decodes at 48 kHz (RFC 7845 §5.1: the input rate in the header is only
/// informative).
const RATE: u32 = 48_000;
/// The longest packet: 120 ms (RFC 6716 §3.2.5).
const MAX_PACKET_SAMPLES: usize = RATE as usize * 120 / 1000;
/// The most channels a stream may map (RFC 7845's surround layouts, family 1).
pub const MAX_CHANNELS: usize = 8;

/// The codecs symphonia enables, and Opus.
pub fn codecs() -> &'static CodecRegistry {
    static REGISTRY: OnceLock<CodecRegistry> = OnceLock::new();
    REGISTRY.get_or_init(|| {
        let mut registry = CodecRegistry::new();
        symphonia::default::register_enabled_codecs(&mut registry);
        registry.register_all::<OpusDecoder>();
        registry
    })
}

/// What the decoder needs of an `OpusHead`.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Head {
    pub channels: usize,
    pub pre_skip: usize,
    /// Linear output gain.
    pub gain: f32,
    /// The channel mapping table (`None`: family 0, one stream of one or two channels).
    pub table: Option<ChannelMappingTable>,
}

/// Reads an `OpusHead` packet: `OpusHead`, version, channels, pre-skip (LE u16), input
/// rate (LE u32), gain (LE i16, Q7.8 dB), mapping family, and for families other than 0
/// the stream count, the coupled count and one mapping byte per channel. `None` for a
/// head that is cut short or inconsistent: no channel, more than [`MAX_CHANNELS`], more
/// coupled streams than streams, more streams than channels, or a mapping to a channel
/// no stream decodes.
pub(crate) fn parse_head(b: &[u8]) -> Option<Head> {
    if b.len() < 19 || &b[..8] != b"OpusHead" || b[8] >> 4 != 0 {
        return None;
    }
    let channels = usize::from(b[9]);
    if channels == 0 || channels > MAX_CHANNELS {
        return None;
    }
    let pre_skip = usize::from(u16::from_le_bytes([b[10], b[11]]));
    let gain_db = f32::from(i16::from_le_bytes([b[16], b[17]])) / 256.0;
    let table = match b[18] {
        0 if channels <= 2 => None,
        0 => return None,
        family => {
            let t = ChannelMappingTable::parse(family, b[9], &b[19..])?;
            let (streams, coupled) = (usize::from(t.stream_count), usize::from(t.coupled_count));
            let decoded = streams + coupled;
            let mapped = t
                .mapping
                .iter()
                .all(|&m| m == 255 || usize::from(m) < decoded);
            if streams == 0 || coupled > streams || streams > channels || !mapped {
                return None;
            }
            Some(t)
        }
    };
    Some(Head {
        channels,
        pre_skip,
        gain: 10f32.powf(gain_db / 20.0),
        table,
    })
}

enum Inner {
    Single(Box<opus_rs::OpusDecoder>),
    Multi(Box<MultistreamDecoder>),
}

pub struct OpusDecoder {
    params: CodecParameters,
    head: Head,
    inner: Inner,
    /// Interleaved output of one packet.
    pcm: Vec<f32>,
    buf: AudioBuffer<f32>,
    /// Pre-skip samples still to drop.
    skip: usize,
}

impl OpusDecoder {
    fn make(head: &Head) -> std::result::Result<Inner, &'static str> {
        Ok(match &head.table {
            None => Inner::Single(Box::new(opus_rs::OpusDecoder::new(
                RATE as i32,
                head.channels,
            )?)),
            Some(t) => Inner::Multi(Box::new(MultistreamDecoder::new(RATE as i32, t.clone())?)),
        })
    }
}

impl Decoder for OpusDecoder {
    fn try_new(params: &CodecParameters, _options: &DecoderOptions) -> Result<Self> {
        let Some(head) = params.extra_data.as_deref().and_then(parse_head) else {
            return unsupported_error("opus: no valid OpusHead");
        };
        let inner = Self::make(&head).map_err(|_| Error::Unsupported("opus: stream layout"))?;
        // Channel positions do not matter to a mono mix-down; only their count does.
        let channels = params
            .channels
            .filter(|c| c.count() == head.channels)
            .unwrap_or_else(|| Channels::from_bits_truncate((1u32 << head.channels) - 1));
        Ok(OpusDecoder {
            params: params.clone(),
            inner,
            pcm: vec![0.0; MAX_PACKET_SAMPLES * head.channels],
            buf: AudioBuffer::new(MAX_PACKET_SAMPLES as u64, SignalSpec::new(RATE, channels)),
            skip: head.pre_skip,
            head,
        })
    }

    fn supported_codecs() -> &'static [CodecDescriptor] {
        &[support_codec!(CODEC_TYPE_OPUS, "opus", "Opus")]
    }

    fn reset(&mut self) {
        // A fresh decoder: the state of the packets before a seek must not leak past it.
        if let Ok(inner) = Self::make(&self.head) {
            self.inner = inner;
        }
    }

    fn codec_params(&self) -> &CodecParameters {
        &self.params
    }

    fn decode(&mut self, packet: &Packet) -> Result<AudioBufferRef<'_>> {
        // An empty packet is a lost one (RFC 6716 §3.1): nothing to analyse.
        if packet.data.is_empty() {
            return decode_error("opus: empty packet");
        }
        let decoded = match &mut self.inner {
            Inner::Single(d) => d.decode(&packet.data, MAX_PACKET_SAMPLES, &mut self.pcm),
            Inner::Multi(d) => d.decode(&packet.data, MAX_PACKET_SAMPLES, &mut self.pcm),
        };
        let Ok(n) = decoded else {
            return decode_error("opus: invalid packet");
        };
        let n = n.min(MAX_PACKET_SAMPLES);
        let ch = self.head.channels;
        self.buf.clear();
        self.buf.render_reserved(Some(n));
        for c in 0..ch {
            let plane = self.buf.chan_mut(c);
            for (i, v) in plane.iter_mut().enumerate() {
                *v = self.pcm[i * ch + c] * self.head.gain;
            }
        }
        let marked = packet.trim_start() as usize;
        self.skip = self.skip.saturating_sub(marked);
        let more = self.skip.min(n.saturating_sub(marked));
        self.skip -= more;
        self.buf.trim(marked + more, packet.trim_end() as usize);
        Ok(self.buf.as_audio_buffer_ref())
    }

    fn finalize(&mut self) -> FinalizeResult {
        FinalizeResult::default()
    }

    fn last_decoded(&self) -> AudioBufferRef<'_> {
        self.buf.as_audio_buffer_ref()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn head(channels: u8, pre_skip: u16, gain: i16, family: u8, rest: &[u8]) -> Vec<u8> {
        let mut b = b"OpusHead".to_vec();
        b.push(1);
        b.push(channels);
        b.extend(pre_skip.to_le_bytes());
        b.extend(48_000u32.to_le_bytes());
        b.extend(gain.to_le_bytes());
        b.push(family);
        b.extend(rest);
        b
    }

    #[test]
    fn reads_a_stereo_head() {
        let h = parse_head(&head(2, 312, 0, 0, &[])).unwrap();
        assert_eq!((h.channels, h.pre_skip), (2, 312));
        assert_eq!(h.table, None);
        assert_eq!(h.gain, 1.0);
    }

    #[test]
    fn reads_the_gain_in_q7_8_decibels() {
        // -6.0 dB is -1536 in Q7.8.
        let h = parse_head(&head(1, 0, -1536, 0, &[])).unwrap();
        assert!((h.gain - 0.501).abs() < 1e-3, "{}", h.gain);
    }

    #[test]
    fn reads_a_surround_mapping_table() {
        // 5.1: four streams, two of them coupled (RFC 7845 §5.1.1.2).
        let h = parse_head(&head(6, 312, 0, 1, &[4, 2, 0, 4, 1, 2, 3, 5])).unwrap();
        let t = h.table.unwrap();
        assert_eq!((t.stream_count, t.coupled_count), (4, 2));
        assert_eq!(t.mapping, vec![0, 4, 1, 2, 3, 5]);
    }

    #[test]
    fn refuses_broken_heads() {
        assert_eq!(parse_head(b"OpusHead"), None);
        assert_eq!(parse_head(&head(0, 0, 0, 1, &[1, 0])), None, "no channel");
        assert_eq!(
            parse_head(&head(3, 0, 0, 0, &[])),
            None,
            "family 0 is 1-2 channels"
        );
        assert_eq!(
            parse_head(&head(9, 0, 0, 255, &[9, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8])),
            None
        );
        // A table shorter than the channel count.
        assert_eq!(parse_head(&head(6, 0, 0, 1, &[4, 2, 0, 4])), None);
        // 200 streams for 2 channels: no decoder is made per stream a header claims.
        assert_eq!(parse_head(&head(2, 0, 0, 1, &[200, 0, 0, 1])), None);
        // More coupled streams than streams; a channel mapped past the decoded ones.
        assert_eq!(parse_head(&head(2, 0, 0, 1, &[1, 2, 0, 1])), None);
        assert_eq!(parse_head(&head(2, 0, 0, 1, &[1, 1, 0, 7])), None);
        let mut v2 = head(2, 0, 0, 0, &[]);
        v2[8] = 0x10;
        assert_eq!(parse_head(&v2), None, "an incompatible major version");
    }
}
