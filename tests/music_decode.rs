//! Decoding of every supported format from real clips, and every kind of bad input.

mod music_common;
use music_common::*;

use dancegraph::music::{self, decode, Limits, MusicError};

fn decoded(name: &str) -> decode::Decoded {
    decode::decode(&read(name), &Limits::default()).unwrap_or_else(|e| panic!("{name}: {e}"))
}

#[test]
fn decodes_every_listed_format() {
    for (name, sr, ch, secs) in [
        ("race1_12s_s16.wav", 22_050, 1, 12.0),
        ("race1_2s_u8.wav", 22_050, 1, 2.0),
        ("race1_2s_s24le.wav", 22_050, 1, 2.0),
        ("race1_2s_s32le.wav", 22_050, 1, 2.0),
        ("race1_2s_f32le.wav", 22_050, 1, 2.0),
        ("race1_12s.flac", 22_050, 1, 12.0),
        ("race1_12s.mp3", 44_100, 2, 12.0),
        ("race1_12s.ogg", 44_100, 2, 12.0),
        ("race1_12s_aac.m4a", 44_100, 2, 12.0),
        ("race1_2s_alac.m4a", 22_050, 1, 2.0),
        ("race1_12s.opus", 48_000, 2, 12.0),
        ("race1_2s.opus", 48_000, 2, 2.0),
        ("race1_1s_5.1.opus", 48_000, 6, 1.0),
        ("race1_2s.webm", 48_000, 2, 2.0),
    ] {
        let d = decoded(name);
        assert_eq!(d.sample_rate, sr, "{name}");
        assert_eq!(d.channels, ch, "{name}");
        let dur = d.samples.len() as f64 / sr as f64;
        // Gapless: MP3's delay and padding, AAC's priming and Opus's pre-skip are dropped;
        // symphonia's Matroska reader marks no end padding (up to one 20 ms Opus frame).
        let tol = if name.ends_with(".webm") { 0.025 } else { 0.01 };
        assert!((dur - secs).abs() < tol, "{name}: {dur} s");
        assert!(!d.truncated, "{name}");
        let rms = (d.samples.iter().map(|v| (*v as f64).powi(2)).sum::<f64>()
            / d.samples.len() as f64)
            .sqrt();
        assert!(rms > 0.01 && rms < 1.0, "{name}: rms {rms}");
    }
}

#[test]
fn all_pcm_depths_give_the_same_samples() {
    // Float WAV may exceed full scale where the integer ones clip.
    let reference: Vec<f32> = decoded("race1_2s_f32le.wav")
        .samples
        .iter()
        .map(|v| v.clamp(-1.0, 1.0))
        .collect();
    for (name, tol) in [
        ("race1_2s_s32le.wav", 1e-6),
        ("race1_2s_s24le.wav", 1e-5),
        ("race1_2s_u8.wav", 0.02),
    ] {
        let d = decoded(name).samples;
        assert_eq!(d.len(), reference.len(), "{name}");
        let err = d
            .iter()
            .zip(&reference)
            .map(|(a, b)| (a - b).abs())
            .fold(0f32, f32::max);
        assert!(err < tol, "{name}: max error {err}");
    }
}

#[test]
fn probes_by_content_not_extension() {
    // The bytes of an Ogg file under any name: analyze_file must not care.
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("song.wav");
    std::fs::write(&p, read("race1_12s.ogg")).unwrap();
    let a = music::analyze_file(&p, &Limits::default()).unwrap();
    assert!((a.duration_s - 12.0).abs() < 0.1);
}

fn err(bytes: &[u8], limits: &Limits) -> MusicError {
    music::analyze_bytes(bytes, limits).expect_err("must be refused")
}

#[test]
fn empty_file() {
    assert_eq!(err(&[], &Limits::default()).code(), "empty");
}

#[test]
fn random_bytes_are_not_audio() {
    use rand::{RngCore, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    for len in [1usize, 100, 10_000, 200_000] {
        let mut b = vec![0u8; len];
        rng.fill_bytes(&mut b);
        let e = err(&b, &Limits::default());
        assert_eq!(e.code(), "not_audio", "{len} bytes: {e}");
    }
}

#[test]
fn garbage_after_a_valid_header_is_an_error_not_a_panic() {
    use rand::{RngCore, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
    for name in [
        "race1_12s.ogg",
        "race1_12s.mp3",
        "race1_12s.flac",
        "race1_12s_aac.m4a",
        "race1_12s.opus",
    ] {
        let mut b = read(name);
        let keep = 200.min(b.len());
        rng.fill_bytes(&mut b[keep..]);
        // Any clear error (or a result) is fine; a panic is not.
        let r = music::analyze_bytes(&b, &Limits::default());
        if let Err(e) = r {
            assert!(!e.to_string().is_empty());
        }
    }
}

#[test]
fn truncated_file() {
    let full = read("race1_12s_s16.wav");
    let cut = &full[..full.len() / 4];
    let e = err(cut, &Limits::default());
    assert_eq!(e.code(), "truncated", "{e}");
    // Most of the file present: analyse what is there.
    let most = &full[..full.len() * 9 / 10];
    let a = music::analyze_bytes(most, &Limits::default()).unwrap();
    assert!((a.duration_s - 10.8).abs() < 0.1, "{}", a.duration_s);
    let d = decode::decode(most, &Limits::default()).unwrap();
    assert!(d.truncated);
}

/// Opus, decoded by this service's own symphonia decoder (`music/decode/opus.rs`), lines
/// up with the PCM of the same cut: the encoder's pre-skip (312 samples at 48 kHz, 143 at
/// the analysis rate) is dropped, and the beats come out where the WAV's do.
#[test]
fn opus_lines_up_with_the_pcm_of_the_same_clip() {
    let opus = music::decode_mono(&read("race1_12s.opus"), &Limits::default()).unwrap();
    let wav = music::decode_mono(&read("race1_12s_s16.wav"), &Limits::default()).unwrap();
    let n = opus.len().min(wav.len()) - 400;
    let dot = |lag: usize| -> f64 {
        let a = &opus[200..200 + n - 200];
        let b = &wav[lag..lag + n - 200];
        let ab: f64 = a
            .iter()
            .zip(b)
            .map(|(x, y)| f64::from(*x) * f64::from(*y))
            .sum();
        let aa: f64 = a.iter().map(|x| f64::from(*x).powi(2)).sum();
        let bb: f64 = b.iter().map(|y| f64::from(*y).powi(2)).sum();
        ab / (aa * bb).sqrt()
    };
    // Lags of -200..=200 samples of the WAV against the Opus.
    let (lag, r) = (0..=400)
        .map(|l| (l as i64 - 200, dot(l)))
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap();
    assert!(
        lag.abs() <= 1,
        "the Opus is {lag} samples off the WAV (r {r:.3})"
    );
    assert!(r > 0.95, "correlation with the WAV {r:.3}");

    let a = music::analyze_bytes(&read("race1_12s.opus"), &Limits::default()).unwrap();
    let w = music::analyze_bytes(&read("race1_12s_s16.wav"), &Limits::default()).unwrap();
    assert!(
        (a.duration_s - w.duration_s).abs() < 0.05,
        "{} {}",
        a.duration_s,
        w.duration_s
    );
    assert!(
        (a.tempo_bpm / w.tempo_bpm - 1.0).abs() < 0.01,
        "{} {}",
        a.tempo_bpm,
        w.tempo_bpm
    );
    assert_eq!(a.beats_s.len(), w.beats_s.len());
    // A lossy codec may move a beat by one onset frame, as Vorbis and MP3 of this cut do;
    // a delay left in would move them all.
    let frame = dancegraph::music::onset::HOP as f64 / f64::from(music::SAMPLE_RATE);
    let offs: Vec<f64> = a
        .beats_s
        .iter()
        .zip(&w.beats_s)
        .map(|(x, y)| (x - y).abs())
        .collect();
    let same = offs.iter().filter(|&&d| d < 1e-3).count();
    assert!(
        offs.iter().all(|&d| d <= frame + 1e-9),
        "beats apart by {offs:?}"
    );
    assert!(
        same * 10 >= offs.len() * 9,
        "{same} of {} beats where the WAV's are",
        offs.len()
    );
}

/// An MP3's encoder delay (its LAME tag) and an M4A's AAC priming (its edit list) are
/// dropped, as players drop them: kept, they put the beats about 25 ms late. The cut's
/// beats come out where the WAV's do, and so does its length.
#[test]
fn mp3_and_aac_keep_their_beats_where_the_pcm_has_them() {
    let w = music::analyze_bytes(&read("race1_12s_s16.wav"), &Limits::default()).unwrap();
    for name in ["race1_12s.mp3", "race1_12s_aac.m4a"] {
        let a = music::analyze_bytes(&read(name), &Limits::default()).unwrap();
        assert_eq!(a.beats_s.len(), w.beats_s.len(), "{name}");
        let mean: f64 = a
            .beats_s
            .iter()
            .zip(&w.beats_s)
            .map(|(x, y)| x - y)
            .sum::<f64>()
            / a.beats_s.len() as f64;
        assert!(
            mean.abs() < 0.005,
            "{name}: beats {:.1} ms off on average",
            mean * 1e3
        );
        assert!(
            (a.duration_s - w.duration_s).abs() < 0.01,
            "{name}: {} s",
            a.duration_s
        );
    }
}

#[test]
fn silence() {
    let wav = wav_i16(&vec![0.0; 22_050 * 5], 22_050);
    assert_eq!(err(&wav, &Limits::default()).code(), "silence");
}

#[test]
fn steady_tone_has_no_beat() {
    let sr = 22_050;
    let tone: Vec<f32> = (0..sr * 8)
        .map(|i| 0.5 * (2.0 * std::f32::consts::PI * 440.0 * i as f32 / sr as f32).sin())
        .collect();
    let e = err(&wav_i16(&tone, sr as u32), &Limits::default());
    assert_eq!(e.code(), "no_beat", "{e}");
    assert_eq!(e.to_string(), "no beat found in the music");
}

/// Notes at random intervals keep no tempo: the analysis still gives beats to dance to
/// and says the pulse is weak. The same notes jittered by ±15 % around 90 BPM keep one.
#[test]
fn music_without_a_steady_beat_is_analysed_and_flagged() {
    let sr = 22_050;
    let free = notes(&scattered_onsets(3, 0.5, 60.0, 0.1, 2.0), 60.0, sr);
    let a = music::analyze_bytes(&wav_i16(&free, sr), &Limits::default())
        .expect("free-time notes are danced");
    let strength = a.pulse_strength.expect("measured");
    assert!(a.weak_pulse(), "pulse strength {strength}");
    assert!(
        a.beats_s.len() >= 16 && !a.segments.is_empty(),
        "{} beats",
        a.beats_s.len()
    );

    let period = 60.0 / 90.0;
    // Each note off its grid by up to 15 % of the period (the golden angle scatters them).
    let kept: Vec<f64> = (0..88)
        .map(|k| 0.5 + period * (k as f64 + 0.15 * (k as f64 * 2.399_963).sin()))
        .collect();
    let steady = notes(&kept, 60.0, sr);
    let b = music::analyze_bytes(&wav_i16(&steady, sr), &Limits::default()).unwrap();
    assert!(!b.weak_pulse(), "pulse strength {:?}", b.pulse_strength);
}

#[test]
fn caps_on_size_duration_and_channels() {
    let ogg = read("race1_12s.ogg");
    let small = Limits {
        max_bytes: 1000,
        ..Limits::default()
    };
    assert_eq!(err(&ogg, &small).code(), "too_large");
    let short = Limits {
        max_duration_s: 5.0,
        ..Limits::default()
    };
    for name in [
        "race1_12s.ogg",
        "race1_12s.mp3",
        "race1_12s_s16.wav",
        "race1_12s_aac.m4a",
    ] {
        assert_eq!(err(&read(name), &short).code(), "too_long", "{name}");
    }
    let mono = Limits {
        max_channels: 1,
        ..Limits::default()
    };
    assert_eq!(err(&ogg, &mono).code(), "too_many_channels");
}

#[test]
fn error_codes_are_snake_case_and_distinct() {
    let all = [
        MusicError::Empty,
        MusicError::TooLarge { bytes: 1, limit: 0 },
        MusicError::TooLong {
            duration_s: 1.0,
            limit_s: 0.0,
        },
        MusicError::TooManyChannels {
            channels: 9,
            limit: 8,
        },
        MusicError::UnsupportedFormat("Opus".into()),
        MusicError::NotAudio,
        MusicError::Truncated {
            decoded_s: 1.0,
            declared_s: 2.0,
        },
        MusicError::DecodeFailed("x".into()),
        MusicError::Silence,
        MusicError::NoBeat,
    ];
    let codes: std::collections::BTreeSet<_> = all.iter().map(|e| e.code()).collect();
    assert_eq!(codes.len(), all.len());
    assert!(codes
        .iter()
        .all(|c| c.chars().all(|ch| ch.is_ascii_lowercase() || ch == '_')));
}

/// A stereo 16-bit WAV is mixed to the mean of its two channels, each sample scaled as
/// symphonia scales 16-bit integers (`v / 32768`).
#[test]
fn a_stereo_integer_file_is_mixed_to_the_mean_of_its_channels() {
    let (rate, n) = (22_050u32, 22_050usize);
    let left = |i: usize| ((i % 200) as i32 * 300 - 30_000) as i16;
    let right = |i: usize| (((i * 7) % 300) as i32 * 200 - 29_000) as i16;
    let interleaved: Vec<i16> = (0..n).flat_map(|i| [left(i), right(i)]).collect();
    let wav = pcm16_wav(&interleaved, rate, 2);
    let d = decode::decode(&wav, &Limits::default()).unwrap();
    assert_eq!((d.sample_rate, d.channels, d.samples.len()), (rate, 2, n));
    for (i, &v) in d.samples.iter().enumerate() {
        let expected = (left(i) as f32 / 32768.0 + right(i) as f32 / 32768.0) * 0.5;
        assert!(
            (v - expected).abs() < 1e-7,
            "sample {i}: {v} against {expected}"
        );
    }
}
