//! Beats and tempo against librosa's `beat_track` (reference stored as JSON fixtures).

mod music_common;
use music_common::*;

use dancegraph::music::{self, Limits};

fn analyse(name: &str) -> music::MusicAnalysis {
    music::analyze_bytes(&read(name), &Limits::default()).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// The analysis's tempo is within `rel` (a fraction) of `bpm`.
fn assert_tempo_near(a: &music::MusicAnalysis, bpm: f64, rel: f64, what: &str) {
    assert!(
        (a.tempo_bpm - bpm).abs() < rel * bpm,
        "{what}: {} vs {bpm} BPM",
        a.tempo_bpm
    );
}

/// Where librosa finds beats, ours are its beats: given librosa's tempo, the tracker on our
/// beat envelope finds librosa's beats. Compared over librosa's span only: it trims weak
/// beats at either end (and stops where the pulse does), while our beat envelope, with its
/// low-band term, can still hold the beat there (`crossroads_12s`: librosa's 14 beats cover
/// 6 s of the 12).
#[test]
fn clip_beats_match_librosa() {
    let reference = reference("librosa_clips.json");
    let fr = music::onset_frame_rate();
    for r in &reference.tracks {
        let y = music::decode_mono(&read(&r.file), &Limits::default()).unwrap();
        let bt = music::track_beats(&y);
        let period = 60.0 / r.tempo_bpm;
        let (first, last) = (r.beats_s[0], *r.beats_s.last().unwrap());
        let ours: Vec<f64> = music::beats::track(&bt.beat_envelope, r.tempo_bpm, fr)
            .iter()
            .map(|&f| f as f64 / fr - music::ONSET_LATENCY_S)
            .filter(|&b| b > first - 0.5 * period && b < last + 0.5 * period)
            .collect();
        let f = f_measure(&ours, &r.beats_s);
        assert!(f >= 0.9, "{}: F = {f:.3}", r.file);
    }
}

/// The tempo of each clip, against librosa's where the trackers agree. `crossroads_12s`
/// they read at 3:2 of each other: librosa 136, madmom 133, Essentia 90 (its beats 0.67 s
/// apart), and ours 90, the same reading as on the whole song (where Essentia says 90.6 and
/// madmom 133): the beat's family wins there (docs/music-analysis.md, "Tempo: peaks between
/// lags, and the beat's family").
#[test]
fn clip_tempi() {
    let reference = reference("librosa_clips.json");
    for r in &reference.tracks {
        let a = analyse(&r.file);
        let expected = if r.file == "crossroads_12s.ogg" {
            90.0
        } else {
            r.tempo_bpm
        };
        assert_tempo_near(&a, expected, 0.04, &r.file);
    }
}

#[test]
fn segments_cover_the_whole_song_in_16_beat_steps() {
    let a = analyse("race1_12s.ogg");
    assert!(a.beats_s.len() >= 16, "{} beats", a.beats_s.len());
    assert_eq!(a.segments[0].start_s, 0.0);
    assert_eq!(a.segments.last().unwrap().end_s, a.duration_s);
    let mut next_beat = 0;
    for (i, s) in a.segments.iter().enumerate() {
        assert_eq!(s.first_beat, next_beat);
        let last = i + 1 == a.segments.len();
        assert!(
            s.beat_count == 16 || (last && s.beat_count < 16),
            "segment {i}: {} beats",
            s.beat_count
        );
        if i > 0 {
            assert_eq!(s.start_s, a.beats_s[s.first_beat]);
            assert_eq!(a.segments[i - 1].end_s, s.start_s);
        }
        assert_eq!(s.features.len(), 30);
        assert!(s.features.iter().all(|v| v.is_finite()));
        next_beat += s.beat_count;
    }
    assert_eq!(next_beat, a.beats_s.len());
    assert_eq!(a.feature_names.len(), 30);
    assert_eq!(a.sample_rate, 22_050);
}

#[test]
fn click_track_at_120_bpm() {
    let sr = 22_050usize;
    let mut y = vec![0f32; sr * 12];
    for k in 0..24 {
        let at = k * sr / 2 + sr / 4;
        for i in 0..200 {
            y[at + i] = 0.8 * (-(i as f32) / 40.0).exp() * if i % 2 == 0 { 1.0 } else { -1.0 };
        }
    }
    let a = music::analyze_samples(&y).unwrap();
    // The beat period, 21.5 onset frames, falls between whole lags (117.5 and 123.0 BPM):
    // the tempogram's peak refined between them is within 1 %.
    assert_tempo_near(&a, 120.0, 0.01, "clicks");
    let expected: Vec<f64> = (0..24).map(|k| k as f64 * 0.5 + 0.25).collect();
    let f = f_measure(&a.beats_s, &expected);
    assert!(f > 0.9, "F = {f}, beats {:?}", a.beats_s);
}

/// A song at 140 BPM (madmom 139.5, Essentia 140.0 on this clip) whose beat period, 18.4
/// onset frames, falls between two whole lags (18: 143.6 BPM, 19: 136.0): each of them
/// holds only part of the tempogram's peak, and librosa's best whole lag is a slower
/// level, 92.3 BPM (lag 28, two thirds of the tempo). The refined peak reads it at 140.
#[test]
fn a_fast_song_between_two_lags_is_read_at_its_tempo() {
    let a = analyse("brokenlight_30s.ogg");
    assert_tempo_near(&a, 139.8, 0.02, "brokenlight_30s");
    let [before, after] = a.beats_continued;
    let tracked = &a.beats_s[before..a.beats_s.len() - after];
    let mut iv: Vec<f64> = tracked.windows(2).map(|w| w[1] - w[0]).collect();
    iv.sort_by(f64::total_cmp);
    let median = iv[iv.len() / 2];
    assert!(
        (60.0 / median - 139.8).abs() < 0.04 * 139.8,
        "beats at {:.1} BPM",
        60.0 / median
    );
}

/// A song at 140 BPM (madmom 141.2, Essentia 141.1 on this clip) that syncopates on
/// sixteenths: its tempogram peaks as high at five sixteenths (112 BPM) as at the beat, and
/// that peak alone wins (112.8 BPM before the family choice). The beat's multiples are
/// periods of the music and five sixteenths' double is not, so the beat's family wins.
#[test]
fn a_syncopated_song_is_read_at_its_beat_not_at_five_sixteenths() {
    let a = analyse("chaos-fog_30s.ogg");
    assert_tempo_near(&a, 141.1, 0.03, "chaos-fog_30s");
}

/// A fixed, dependency-free uniform noise in [0, 1) (xorshift), so synthetic tracks are
/// the same on every run.
fn xorshift(mut seed: u64) -> impl FnMut() -> f64 {
    move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Median signed distance (s) from each tracked beat to the nearest of `onsets`.
fn median_offset(a: &music::MusicAnalysis, onsets: &[f64]) -> f64 {
    let [before, after] = a.beats_continued;
    let mut d: Vec<f64> = a.beats_s[before..a.beats_s.len() - after]
        .iter()
        .map(|&b| {
            let near = onsets
                .iter()
                .copied()
                .min_by(|x, y| (x - b).abs().total_cmp(&(y - b).abs()))
                .unwrap();
            b - near
        })
        .collect();
    d.sort_by(f64::total_cmp);
    d[d.len() / 2]
}

/// The beats' time base: a beat sits on the sound, not where the onset envelope shows it.
/// Clicks in silence: within half an onset frame (11.6 ms) of the clicks; kick drums in
/// noise, where the envelope rises later: at most one onset frame (23.2 ms) after them.
/// (Before the latency correction, music::ONSET_LATENCY_S: +22 ms and +45 ms.)
#[test]
fn beats_sit_on_the_onsets_of_clicks_and_of_kicks_in_noise() {
    let sr = 22_050usize;
    // A beat period of exactly 22 onset frames, so the tracker's whole-frame tempo does
    // not drift against it.
    let period = 22.0 * 512.0 / sr as f64;
    let onsets: Vec<f64> = (0..70).map(|k| 1.0 + k as f64 * period).collect();
    let mut uniform = xorshift(7);
    let mut noise = || 2.0 * uniform() - 1.0;
    let len = sr * 38;
    let mut clicks = vec![0f32; len];
    let mut kicks: Vec<f32> = (0..len).map(|_| (0.1 * noise()) as f32).collect();
    for &t in &onsets {
        let at = (t * sr as f64).round() as usize;
        for i in 0..(0.15 * sr as f64) as usize {
            let s = i as f64 / sr as f64;
            clicks[at + i] += (0.8 * noise() * (-s / 0.005).exp()) as f32;
            let f = 50.0 + 100.0 * (-s / 0.02).exp();
            kicks[at + i] +=
                (0.8 * (2.0 * std::f64::consts::PI * f * s).sin() * (-s / 0.08).exp()) as f32;
        }
    }
    let frame = 512.0 / sr as f64;
    let c = median_offset(&music::analyze_samples(&clicks).unwrap(), &onsets);
    assert!(
        c.abs() <= 0.5 * frame,
        "clicks: beats {:+.1} ms off",
        c * 1e3
    );
    let k = median_offset(&music::analyze_samples(&kicks).unwrap(), &onsets);
    assert!(
        (-0.5 * frame..=1.0 * frame + 1e-3).contains(&k),
        "kicks in noise: beats {:+.1} ms off",
        k * 1e3
    );
}

/// Four on the floor with an open hi-hat on every off-beat, as much dance music has it:
/// the beat is the kick drum. The median flux over the mel bands (librosa's envelope) is
/// louder at the broadband hi-hat and puts every beat on it (F 0.00 against the kicks);
/// the low-band term of the beat envelope puts them back on the kicks. At 120 BPM, which
/// is not a whole number of onset frames, so the tracker must follow a period it cannot
/// hold exactly.
#[test]
fn four_on_the_floor_with_off_beat_hi_hats_is_tracked_on_the_kicks() {
    let sr = 22_050usize;
    let period = 0.5;
    let kicks: Vec<f64> = (0..100).map(|k| 0.5 + k as f64 * period).collect();
    let mut uniform = xorshift(11);
    let mut noise = || 2.0 * uniform() - 1.0;
    let len = sr * 52;
    let mut y: Vec<f32> = (0..len).map(|_| (0.01 * noise()) as f32).collect();
    for (k, &t) in kicks.iter().enumerate() {
        add_kick(&mut y, sr, t, if k % 2 == 0 { 1.0 } else { 0.7 });
        add_hat(&mut y, sr, t + 0.5 * period, 0.3, &mut noise);
    }
    let a = music::analyze_samples(&y).unwrap();
    let on = f_measure(&a.beats_s, &kicks);
    let hats: Vec<f64> = kicks.iter().map(|t| t + 0.5 * period).collect();
    let off = f_measure(&a.beats_s, &hats);
    assert!(
        on >= 0.9,
        "F against the kicks {on:.2}, against the hi-hats {off:.2}"
    );
    assert!(off <= 0.1, "F against the hi-hats {off:.2}");
}

/// A two-step breakbeat (kick on the beat and on the "and" of the second, snare on the
/// second and fourth, hi-hats on every sixteenth), as drum and bass and breakbeat have it,
/// at eight tempi from 70 to 175 BPM: its autocorrelation peaks at 3 sixteenths and at 1.5
/// beats as well as at the beat. The tempo is read at the beat or an octave of it on at
/// least 6 of the 8 (7 when this was written: 85 BPM is read at 113, 4:3, where the hi-hats
/// make every multiple of a sixteenth a period). The best whole lag, without the beat's
/// family, read 3 of 8 (92, 112, 152, 129 and 118 BPM at 70, 85, 115, 160 and 175;
/// docs/music-analysis.md, "Tempo: peaks between lags, and the beat's family").
#[test]
fn a_breakbeat_is_read_at_its_beat_or_an_octave_at_any_tempo() {
    let sr = 22_050usize;
    let mut uniform = xorshift(7);
    let mut noise = move || 2.0 * uniform() - 1.0;
    let mut wrong = Vec::new();
    for bpm in [70.0, 85.0, 100.0, 115.0, 130.0, 145.0, 160.0, 175.0] {
        let beat = 60.0 / bpm;
        let len = sr * 30;
        let mut y = vec![0f32; len + sr];
        let mut add = |t: f64, kind: u8, noise: &mut dyn FnMut() -> f64| {
            let at = (t * sr as f64).round() as usize;
            let mut prev = 0.0;
            let n = (match kind {
                0 => 0.15,
                1 => 0.12,
                _ => 0.04,
            } * sr as f64) as usize;
            for i in 0..n {
                let s = i as f64 / sr as f64;
                let v = match kind {
                    // Kick: a falling sine.
                    0 => {
                        let f = 50.0 + 80.0 * (-s * 30.0).exp();
                        (2.0 * std::f64::consts::PI * f * s).sin() * (-s * 25.0).exp()
                    }
                    // Snare: noise and a 190 Hz tone.
                    1 => {
                        0.6 * noise() * (-s * 30.0).exp()
                            + 0.3
                                * (2.0 * std::f64::consts::PI * 190.0 * s).sin()
                                * (-s * 20.0).exp()
                    }
                    // Hi-hat: differenced (high-passed) noise.
                    _ => {
                        let x = noise();
                        let d = x - prev;
                        prev = x;
                        0.25 * d * (-s * 90.0).exp()
                    }
                };
                y[at + i] += (v / 4.0) as f32;
            }
        };
        let beats = (30.0 / beat) as usize;
        for k in 0..beats {
            let t = k as f64 * beat;
            match k % 4 {
                0 => add(t, 0, &mut noise),
                1 => {
                    add(t, 1, &mut noise);
                    add(t + beat / 2.0, 0, &mut noise);
                }
                3 => add(t, 1, &mut noise),
                _ => {}
            }
            for s in 0..4 {
                add(t + s as f64 * beat / 4.0, 2, &mut noise);
            }
        }
        y.truncate(len);
        let a = music::analyze_samples(&y).unwrap();
        let ok = [0.5, 1.0, 2.0]
            .iter()
            .any(|m| (a.tempo_bpm / (m * bpm) - 1.0).abs() < 0.04);
        if !ok {
            wrong.push((bpm, a.tempo_bpm));
        }
    }
    assert!(wrong.len() <= 2, "(true, read) BPM: {wrong:?}");
}

/// Music without a bass line keeps librosa's beats: high clicks on a steady 120 BPM over a
/// low rumble that comes and goes at random (a sine of 50–110 Hz in bursts, about six a
/// second). The low band then holds only the rumble, which does not pulse at the tempo,
/// so the beat envelope leaves it out (`music::beat_envelope`'s gate: 0.03 here); counted
/// at full weight it pulls beats off the clicks (F 0.79).
#[test]
fn a_low_rumble_off_the_beat_does_not_move_the_beats() {
    let sr = 22_050usize;
    let clicks: Vec<f64> = (0..100).map(|k| 0.5 + k as f64 * 0.5).collect();
    let mut uniform = xorshift(23);
    let len = sr * 52;
    let mut y = vec![0f32; len];
    for &t in &clicks {
        // A burst at the Nyquist frequency: all its energy far above the low band.
        let at = (t * sr as f64).round() as usize;
        for i in 0..200 {
            y[at + i] += 0.6 * (-(i as f32) / 40.0).exp() * if i % 2 == 0 { 1.0 } else { -1.0 };
        }
    }
    let mut t = 0.0;
    while t < 51.0 {
        t += -uniform().max(1e-9).ln() / 6.0;
        let (f, gain, at) = (
            50.0 + 60.0 * uniform(),
            0.5 + 1.0 * uniform(),
            (t * sr as f64) as usize,
        );
        for i in 0..(0.25 * sr as f64) as usize {
            if at + i >= len {
                break;
            }
            let s = i as f64 / sr as f64;
            y[at + i] +=
                (gain * (2.0 * std::f64::consts::PI * f * s).sin() * (-s * 12.0).exp()) as f32;
        }
    }
    let a = music::analyze_samples(&y).unwrap();
    let f = f_measure(&a.beats_s, &clicks);
    assert!(
        f >= 0.95,
        "F against the clicks {f:.2} at {:.1} BPM",
        a.tempo_bpm
    );
}

/// Full-corpus accuracy table (needs the original tracks): set DANCEGRAPH_MUSIC_DIR to a
/// folder with the tracks named in `librosa_tracks.json` (searched recursively).
/// With DANCEGRAPH_WRITE_STATS=1 it also rewrites data/music-corpus-stats.json.
#[test]
#[ignore]
fn corpus_accuracy_table() {
    let Ok(dir) = std::env::var("DANCEGRAPH_MUSIC_DIR") else {
        panic!("set DANCEGRAPH_MUSIC_DIR");
    };
    let mut files = Vec::new();
    let mut stack = vec![std::path::PathBuf::from(dir)];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else {
                files.push(p);
            }
        }
    }
    let reference = reference("librosa_tracks.json");
    let mut rows = Vec::new();
    let mut good = 0;
    println!(
        "| Track | librosa BPM | ours BPM | tempo error | beats (librosa / ours) | F (±70 ms) |"
    );
    println!("|---|---|---|---|---|---|");
    for r in &reference.tracks {
        let path = files
            .iter()
            .find(|p| {
                p.file_name().is_some_and(|n| n == r.file.as_str())
                    && !p.to_string_lossy().contains("converted")
            })
            .unwrap_or_else(|| panic!("{} not found", r.file));
        let a = music::analyze_file(path, &Limits::default()).unwrap();
        let [before, after] = a.beats_continued;
        let f = f_measure(&a.beats_s[before..a.beats_s.len() - after], &r.beats_s);
        let ratio = a.tempo_bpm / r.tempo_bpm;
        let err = (ratio - 1.0).abs();
        let octave = [0.5, 2.0].iter().any(|o| (ratio / o - 1.0).abs() < 0.04);
        let note = if err < 0.04 {
            format!("{:+.1} %", 100.0 * (ratio - 1.0))
        } else if octave {
            format!("octave ×{ratio:.2}")
        } else {
            format!("{:+.1} %", 100.0 * (ratio - 1.0))
        };
        if f >= 0.9 && (err < 0.04 || octave) {
            good += 1;
        }
        println!(
            "| {} | {:.1} | {:.1} | {} | {} / {} | {:.3} |",
            r.file,
            r.tempo_bpm,
            a.tempo_bpm,
            note,
            r.beats_s.len(),
            a.beats_s.len(),
            f
        );
        rows.extend(a.segments.iter().map(|s| s.features.clone()));
    }
    println!(
        "{good} of {} tracks with F >= 0.9 and tempo within 4 % or an octave",
        reference.tracks.len()
    );
    if std::env::var("DANCEGRAPH_WRITE_STATS").is_ok() {
        let stats = music::FeatureStats::from_segments(&rows, reference.tracks.len());
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("data/music-corpus-stats.json");
        std::fs::write(path, serde_json::to_string_pretty(&stats).unwrap() + "\n").unwrap();
    }
    assert!(good * 2 > reference.tracks.len(), "most tracks must match");
}

#[test]
fn beats_continue_to_both_ends_of_the_song_at_the_tracked_period() {
    let mut continued = 0;
    for name in ["crossroads_12s.ogg", "race1_12s.ogg"] {
        let a = analyse(name);
        continued += a.beats_continued[0] + a.beats_continued[1];
        let b = &a.beats_s;
        let period = 60.0 / a.tempo_bpm;
        let [before, after] = a.beats_continued;
        assert!(
            b[0] >= 0.0 && b[0] < period * 1.1,
            "{name}: first beat {}",
            b[0]
        );
        let last = *b.last().unwrap();
        assert!(
            last <= a.duration_s && a.duration_s - last < period * 1.1,
            "{name}: last {last}"
        );
        // Added beats keep the tracked beat's spacing (snapped within ±8 % of it).
        let added = (0..before).chain(b.len() - after - 1..b.len() - 1);
        for i in added {
            let gap = b[i + 1] - b[i];
            assert!(
                (gap / period - 1.0).abs() < 0.2,
                "{name}: beat {i} gap {gap} vs {period}"
            );
        }
    }
    // The tracker stops short of the ends on these clips, so beats were added.
    assert!(continued > 0);
}

/// A file that begins and ends in silence (an encoder's padding, the room after a
/// fade-out): the music sounds between the two, the beats are continued to its ends but
/// not into the silence, and within it they are the unpadded song's beats.
#[test]
fn beats_stop_where_the_music_does_and_not_at_the_files_ends() {
    let sr = music::SAMPLE_RATE as f64;
    let y = music::decode_mono(&read("race1_12s.ogg"), &Limits::default()).unwrap();
    let plain = music::analyze_samples(&y).unwrap();
    let (lead, tail) = (4.0, 3.0);
    let mut padded = vec![0f32; (lead * sr) as usize];
    padded.extend_from_slice(&y);
    padded.extend(std::iter::repeat_n(0f32, (tail * sr) as usize));
    let a = music::analyze_samples(&padded).unwrap();
    let music_end = lead + y.len() as f64 / sr;
    let [start, end] = a.sounding_s.expect("measured");
    assert!((start - lead).abs() < 0.1, "sounds from {start}");
    assert!(
        (end - music_end).abs() < 0.1,
        "sounds to {end}, music ends at {music_end}"
    );
    let (first, last) = (a.beats_s[0], *a.beats_s.last().unwrap());
    let period = 60.0 / a.tempo_bpm;
    assert!(
        first >= start - 0.05 && first < start + 1.1 * period,
        "first beat {first}"
    );
    assert!(
        last <= end + 0.05 && last > end - 1.1 * period,
        "last beat {last}"
    );
    // The plain clip sounds from edge to edge: its beats reach both ends, as before.
    let [p0, p1] = plain.sounding_s.expect("measured");
    assert!(p0 < 0.05 && plain.duration_s - p1 < 0.05, "{p0}..{p1}");
    let shifted: Vec<f64> = plain.beats_s.iter().map(|b| b + lead).collect();
    let f = f_measure(&a.beats_s, &shifted);
    assert!(f > 0.9, "F = {f} against the unpadded song's beats");
}

/// Adds a kick drum (a falling sine) at `t` seconds.
fn add_kick(y: &mut [f32], sr: usize, t: f64, gain: f64) {
    let at = (t * sr as f64).round() as usize;
    for i in 0..((0.15 * sr as f64) as usize).min(y.len().saturating_sub(at)) {
        let s = i as f64 / sr as f64;
        let f = 60.0 + 100.0 * (-s * 30.0).exp();
        y[at + i] += (gain * (2.0 * std::f64::consts::PI * f * s).sin() * (-s * 20.0).exp()) as f32;
    }
}

/// Adds an open hi-hat (a burst of noise) at `t` seconds.
fn add_hat(y: &mut [f32], sr: usize, t: f64, gain: f64, noise: &mut dyn FnMut() -> f64) {
    let at = (t * sr as f64).round() as usize;
    for i in 0..((0.04 * sr as f64) as usize).min(y.len().saturating_sub(at)) {
        y[at + i] += (gain * noise() * (-(i as f64) / sr as f64 * 80.0).exp()) as f32;
    }
}

/// Beat times of a tempo curve `bpm(t)` from `t0` to `end_s`: where the integral of
/// `bpm / 60` passes each whole number.
fn beats_of(bpm: impl Fn(f64) -> f64, t0: f64, end_s: f64) -> Vec<f64> {
    let (dt, mut phase, mut t) = (1e-4, 0.0, t0);
    let mut beats = vec![t0];
    while t < end_s {
        let next = phase + bpm(t) / 60.0 * dt;
        if next.floor() > phase.floor() {
            beats.push(t + dt * (next.floor() - phase) / (next - phase));
        }
        phase = next;
        t += dt;
    }
    beats
}

/// Kicks on `kicks` (each with `kick_gain(t)`) and an open hi-hat halfway between each two
/// (`hat_gain(t)`), over faint noise: four on the floor, as dance music has it.
fn four_on_the_floor(
    kicks: &[f64],
    kick_gain: impl Fn(f64) -> f64,
    hat_gain: impl Fn(f64) -> f64,
    seed: u64,
) -> Vec<f32> {
    let sr = 22_050usize;
    let mut uniform = xorshift(seed);
    let mut noise = move || 2.0 * uniform() - 1.0;
    let len = ((kicks.last().unwrap() + 2.0) * sr as f64) as usize;
    let mut y: Vec<f32> = (0..len).map(|_| (0.01 * noise()) as f32).collect();
    for w in kicks.windows(2) {
        add_kick(&mut y, sr, w[0], kick_gain(w[0]));
        let half = 0.5 * (w[0] + w[1]);
        add_hat(&mut y, sr, half, hat_gain(half), &mut noise);
    }
    y
}

/// A tempo that changes is followed: kicks with off-beat hi-hats whose tempo ramps over a
/// minute from 128 to 100 BPM (a DJ's transition, a band slowing down), and one that sways
/// ±8 % around 120 every 15 s (rubato). The second, tight pass of the tracker holds each
/// beat near the local period of the first pass's beats, not the song's global one: held
/// as tightly near the global period, it followed these at F 0.77 and 0.79
/// (docs/music-analysis.md, "The beat's phase: held through louder off-beats").
#[test]
fn a_tempo_that_ramps_or_sways_is_followed() {
    // A tempo curve: BPM at each time (s).
    type Tempo = fn(f64) -> f64;
    let cases: [(&str, Tempo); 2] = [
        ("128 to 100 BPM", |t| {
            128.0 - 28.0 * (t / 60.0).clamp(0.0, 1.0)
        }),
        ("120 BPM swaying 8 % every 15 s", |t| {
            120.0 * (1.0 + 0.08 * (2.0 * std::f64::consts::PI * t / 15.0).sin())
        }),
    ];
    let mut failed = Vec::new();
    for (what, bpm) in &cases {
        let kicks = beats_of(*bpm, 0.5, 60.5);
        let y = four_on_the_floor(&kicks, |_| 1.0, |_| 0.3, 11);
        let a = music::analyze_samples(&y).unwrap();
        let f = f_measure(&a.beats_s, &kicks[..kicks.len() - 1]);
        if f < 0.9 {
            failed.push(format!("{what}: F {f:.2}"));
        }
    }
    assert!(failed.is_empty(), "{failed:?}");
}

/// The beat keeps its phase through bars where the off-beats are louder than the beat:
/// four on the floor at 120 BPM for a minute, where from 20 to 32 s the kicks fall to a
/// twentieth and the off-beat hi-hats grow from 0.3 to 0.8. One pass at librosa's
/// tightness slides onto the hi-hats for those bars (F 0.00: a few intervals a fraction
/// short cost it less than the hi-hats add); the second pass, tight around the local
/// period, stays on the kicks (F 1.00).
#[test]
fn the_beat_holds_its_phase_through_bars_of_louder_off_beats() {
    let kicks = beats_of(|_| 120.0, 0.5, 60.5);
    let quiet = |t: f64| (20.0..32.0).contains(&t);
    let y = four_on_the_floor(
        &kicks,
        |t| if quiet(t) { 0.05 } else { 1.0 },
        |t| if quiet(t) { 0.8 } else { 0.3 },
        13,
    );
    let a = music::analyze_samples(&y).unwrap();
    let on: Vec<f64> = kicks.iter().copied().filter(|t| quiet(*t)).collect();
    let f = f_measure(
        &a.beats_s
            .iter()
            .copied()
            .filter(|t| quiet(*t))
            .collect::<Vec<_>>(),
        &on,
    );
    assert!(f >= 0.9, "F against the kicks from 20 to 32 s: {f:.2}");
}

/// A song whose tempo changes: 30 s at 140 BPM (Nexuiz) then 30 s at 125 (Extreme Tux
/// Racer), joined end to end. The song's tempo reads one of them, and the stretch at the
/// other tempo is a section (`tempo::sections`) tracked at its own period;
/// without it, the first pass holds that stretch to the song's period and its beats slide
/// across the bar. Each half's beats are compared with those the half gets alone.
#[test]
fn a_change_of_tempo_is_tracked_on_both_sides() {
    let part = |path: std::path::PathBuf| {
        music::decode_mono(&std::fs::read(path).unwrap(), &Limits::default()).unwrap()
    };
    let a = part(fixture("brokenlight_30s.ogg"));
    let b = part(fixture("../race1-jt_0-30s.ogg"));
    let sr = f64::from(music::SAMPLE_RATE);
    let split = a.len() as f64 / sr;
    let joined: Vec<f32> = a.iter().chain(&b).copied().collect();
    let alone = |y: &[f32], offset: f64| -> Vec<f64> {
        let bt = music::track_beats(y);
        bt.beat_frames
            .iter()
            .map(|&f| f as f64 / music::onset_frame_rate() + offset)
            .collect()
    };
    let (ra, rb) = (alone(&a, 0.0), alone(&b, split));
    let bt = music::track_beats(&joined);
    let fr = music::onset_frame_rate();
    let secs = |frames: &[usize]| -> Vec<f64> { frames.iter().map(|&f| f as f64 / fr).collect() };
    let halves = |beats: &[f64]| -> (f64, f64) {
        let first: Vec<f64> = beats.iter().copied().filter(|&t| t < split).collect();
        let second: Vec<f64> = beats.iter().copied().filter(|&t| t >= split).collect();
        (f_measure(&first, &ra), f_measure(&second, &rb))
    };
    let sections = music::tempo::sections(&bt.onset, fr, bt.tempo_bpm);
    assert_eq!(sections.len(), 1, "{sections:?} at {} BPM", bt.tempo_bpm);
    // The analysis reports it. The song's tempo is the second half's (125 BPM: the first
    // half's onsets pulse at it too); the section is the first half, at the tempo that
    // half has alone.
    let analysis = music::analyze_samples(&joined).unwrap();
    let (ta, tb) = (
        music::track_beats(&a).tempo_bpm,
        music::track_beats(&b).tempo_bpm,
    );
    assert!(
        (analysis.tempo_bpm / tb - 1.0).abs() < 0.03,
        "{} against {tb}",
        analysis.tempo_bpm
    );
    let [s] = analysis.tempo_sections[..] else {
        panic!("{:?}", analysis.tempo_sections)
    };
    assert_eq!(s.start_s, 0.0, "{s:?}");
    assert!((s.end_s - split).abs() < 8.0, "{s:?}: split at {split} s");
    assert!(
        (s.bpm / ta - 1.0).abs() < 0.03,
        "{s:?} against {ta} BPM alone"
    );
    let (f1, f2) = halves(&secs(&bt.beat_frames));
    assert!(
        f1 > 0.9 && f2 > 0.9,
        "F {f1:.2} / {f2:.2} at {} BPM",
        bt.tempo_bpm
    );
    // One period for the whole song, as before sections.
    let held = music::beats::track(&bt.beat_envelope, bt.tempo_bpm, fr);
    let (h1, h2) = halves(&secs(&held));
    assert!(h1.min(h2) < 0.6, "held to one period: F {h1:.2} / {h2:.2}");
}

/// A steady song has no section, so it is tracked exactly as with one period.
#[test]
fn a_steady_song_has_no_section() {
    for name in [
        "chaos-fog_30s.ogg",
        "domina_30s.ogg",
        "mirror_30s.ogg",
        "laboratory_30s.ogg",
    ] {
        let y = music::decode_mono(&read(name), &Limits::default()).unwrap();
        let bt = music::track_beats(&y);
        let fr = music::onset_frame_rate();
        let sections = music::tempo::sections(&bt.onset, fr, bt.tempo_bpm);
        assert!(sections.is_empty(), "{name}: {sections:?}");
        assert!(music::analyze_samples(&y)
            .unwrap()
            .tempo_sections
            .is_empty());
        assert_eq!(
            bt.beat_frames,
            music::beats::track(&bt.beat_envelope, bt.tempo_bpm, fr)
        );
    }
}
