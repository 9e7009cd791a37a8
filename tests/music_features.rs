//! The 30 features: timbral ones against librosa on real music, rhythm and pitch on
//! synthetic signals with a known answer, and agreement across formats.

mod music_common;
use music_common::*;

use dancegraph::music::{self, features, Limits};

fn mono_22k(name: &str) -> Vec<f32> {
    let d = music::decode::decode(&read(name), &Limits::default()).unwrap();
    music::resample::resample(&d.samples, d.sample_rate, music::SAMPLE_RATE).unwrap()
}

/// Median of |a − b| / scale over frames.
fn median_rel_err(ours: &[f32], theirs: &[f64], scale: f64) -> f64 {
    let mut e: Vec<f64> = ours
        .iter()
        .zip(theirs)
        .map(|(a, b)| (*a as f64 - b).abs() / scale)
        .collect();
    e.sort_by(|a, b| a.total_cmp(b));
    e[e.len() / 2]
}

#[test]
fn timbral_frames_match_librosa() {
    // The WAV clip is already mono at 22 050 Hz: no resampler between us and librosa.
    let r = reference("librosa_clips.json");
    let r = r
        .tracks
        .iter()
        .find(|t| t.file == "race1_12s_s16.wav")
        .unwrap();
    let y = mono_22k("race1_12s_s16.wav");
    let f = features::timbral::frames(&y, music::SAMPLE_RATE as f64);
    assert_eq!(f.centroid.len(), r.centroid.len());
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    // Tolerances: 1 % of the mean for centroid, one FFT bin (43 Hz) for rolloff,
    // 1e-3 for ZCR and 0.5 dB-units for the MFCC.
    let c = median_rel_err(&f.centroid, &r.centroid, mean(&r.centroid));
    assert!(c < 0.01, "centroid {c}");
    let ro = median_rel_err(&f.rolloff, &r.rolloff, 43.07);
    assert!(ro <= 1.0, "rolloff {ro} bins");
    let z = median_rel_err(&f.zcr, &r.zcr, 1.0);
    assert!(z < 1e-3, "zcr {z}");
    for k in 0..5 {
        let m = median_rel_err(&f.mfcc[k], &r.mfcc1_5[k], 1.0);
        assert!(m < 0.5, "mfcc{} median abs error {m}", k + 1);
    }
}

#[test]
fn low_energy_and_flux_on_known_signals() {
    // Loud for a quarter of the time, quiet otherwise: 3/4 of the windows are below the mean RMS.
    let sr = music::SAMPLE_RATE as usize;
    let y: Vec<f32> = (0..sr * 4)
        .map(|i| {
            let a = if i < sr { 0.9 } else { 0.05 };
            a * (2.0 * std::f32::consts::PI * 300.0 * i as f32 / sr as f32).sin()
        })
        .collect();
    let f = features::timbral::frames(&y, sr as f64);
    let mut out = Vec::new();
    features::timbral::summarise(&f, 0, f.centroid.len(), &mut out);
    assert_eq!(out.len(), 19);
    assert!((out[8] - 0.75).abs() < 0.03, "low energy {}", out[8]);
    // A steady tone: centroid near 300 Hz, tiny flux except at the level change.
    let mid = &f.centroid[5..f.centroid.len() / 5];
    assert!(mid.iter().all(|c| (c - 300.0).abs() < 60.0), "{mid:?}");
    assert!(f.flux[10] < 1e-3);
}

#[test]
fn beat_histogram_of_a_120_bpm_click_track() {
    let sr = music::SAMPLE_RATE as usize;
    let mut y = vec![0f32; sr * 10];
    for k in 0..20 {
        let at = k * sr / 2;
        for i in 0..150 {
            y[at + i] += 0.7 * (-(i as f32) / 30.0).exp() * if i % 2 == 0 { 1.0 } else { -1.0 };
        }
    }
    let onset = music::onset::onset_envelope(&y, sr as f64);
    let mut out = Vec::new();
    features::rhythm::features(&onset, music::onset_frame_rate(), &mut out);
    let [a0, a1, ra, p1, p2, sum] = out[..] else {
        panic!()
    };
    assert!((p1 - 120.0).abs() <= 3.0, "P1 {p1}");
    // The second peak is a sub-multiple of the beat (60 or 40 BPM).
    assert!(
        (p2 - 60.0).abs() <= 2.0 || (p2 - 40.0).abs() <= 2.0,
        "P2 {p2}"
    );
    assert!(a0 > a1 && a1 > 0.0 && (ra - a1 / a0).abs() < 1e-12);
    assert!(sum > 0.0 && sum < 1.0);
    // Noise has no strong periodicity: a much weaker histogram.
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let noise: Vec<f32> = (0..sr * 10).map(|_| rng.gen_range(-0.3..0.3)).collect();
    let mut n = Vec::new();
    features::rhythm::features(
        &music::onset::onset_envelope(&noise, sr as f64),
        music::onset_frame_rate(),
        &mut n,
    );
    assert!(n[5] < 0.5 * sum, "noise SUM {} vs clicks {sum}", n[5]);
}

fn tone(freqs: &[f64], secs: f64) -> Vec<f32> {
    let sr = music::SAMPLE_RATE as f64;
    (0..(secs * sr) as usize)
        .map(|i| {
            let t = i as f64 / sr;
            let mut v = 0.0;
            for f in freqs {
                // A few harmonics, as real instruments have.
                for h in 1..=4 {
                    v += (2.0 * std::f64::consts::PI * f * h as f64 * t).sin() / (h * h) as f64;
                }
            }
            (0.2 * v) as f32
        })
        .collect()
}

fn pitch_features(y: &[f32]) -> Vec<f64> {
    let p = features::pitch::frames(y, music::SAMPLE_RATE as f64);
    let mut out = Vec::new();
    features::pitch::features(&p, 0, p.votes.len(), &mut out);
    out
}

#[test]
fn pitch_histogram_of_a_single_note() {
    // A3 = 220 Hz = MIDI 57; pitch class A = 9, on the circle of fifths 7·9 mod 12 = 3.
    let out = pitch_features(&tone(&[220.0], 3.0));
    let [fa0, up0, fp0, _ipo1, sum] = out[..] else {
        panic!()
    };
    assert_eq!(up0, 57.0, "{out:?}");
    assert_eq!(fp0, 3.0);
    assert!(fa0 > 0.5 && sum > 0.0, "{out:?}");
}

#[test]
fn pitch_histogram_of_a_c_major_chord() {
    // C4, E4, G4: pitch classes 0, 4, 7, at circle-of-fifths bins 0, 4, 1.
    let out = pitch_features(&tone(&[261.63, 329.63, 392.0], 3.0));
    let [fa0, up0, fp0, ipo1, sum] = out[..] else {
        panic!()
    };
    let chord_bins = [0.0, 4.0, 1.0];
    assert!(chord_bins.contains(&fp0), "FP0 {fp0} ({out:?})");
    assert!([0.0, 4.0, 7.0].contains(&(up0 % 12.0)), "UP0 {up0}");
    // Two chord tones are one fifth (C–G) or a major third (C–E: 4 fifths) apart.
    assert!([1.0, 3.0, 4.0].contains(&ipo1), "IPO1 {ipo1}");
    assert!(fa0 < 0.9 && sum > 0.0);
}

#[test]
fn features_agree_across_formats() {
    let names = [
        "race1_12s_s16.wav",
        "race1_12s.flac",
        "race1_12s.ogg",
        "race1_12s.mp3",
        "race1_12s_aac.m4a",
        "race1_12s.opus",
    ];
    let all: Vec<music::MusicAnalysis> = names
        .iter()
        .map(|n| music::analyze_bytes(&read(n), &Limits::default()).unwrap())
        .collect();
    let stats = music::corpus_stats();
    let base = &all[0];
    for (name, a) in names.iter().zip(&all).skip(1) {
        assert!((a.tempo_bpm - base.tempo_bpm).abs() < 0.5, "{name}");
        let f = f_measure(&a.beats_s, &base.beats_s);
        assert!(f > 0.95, "{name}: F {f}");
        // First full segment in corpus z-units: the 19 timbral features, A0 and SUM. The
        // other peak-based ones (A1, RA, P2, pitch bins) jump when two peaks trade places.
        let za = stats.zscore(&a.segments[0].features);
        let zb = stats.zscore(&base.segments[0].features);
        for i in (0..19).chain([19, 24]) {
            assert!(
                (za[i] - zb[i]).abs() < 0.5,
                "{name}: {} differs: {} vs {}",
                music::feature_names()[i],
                za[i],
                zb[i]
            );
        }
    }
}

#[test]
fn feature_names_and_corpus_stats() {
    let names = music::feature_names();
    assert_eq!(names.len(), 30);
    let set: std::collections::BTreeSet<_> = names.iter().collect();
    assert_eq!(set.len(), 30);
    let s = music::corpus_stats();
    assert_eq!(
        s.feature_names,
        names.iter().map(|s| s.to_string()).collect::<Vec<_>>()
    );
    assert_eq!(s.mean.len(), 30);
    assert_eq!(s.tracks, 15);
    assert!(s.segments > 100);
    assert!(s.std.iter().all(|v| *v > 0.0 && v.is_finite()));
    let z = s.zscore(&s.mean);
    assert!(z.iter().all(|v| v.abs() < 1e-9));
}

/// The shared WAV and MP3 conversions against their Ogg originals (needs the original
/// tracks: set DANCEGRAPH_MUSIC_DIR to the folder holding `converted/`, `hyperrogue/` and
/// `extremetuxracer/`).
#[test]
#[ignore]
fn converted_copies_match_their_originals() {
    let dir = std::path::PathBuf::from(
        std::env::var("DANCEGRAPH_MUSIC_DIR").expect("set DANCEGRAPH_MUSIC_DIR"),
    );
    let stats = music::corpus_stats();
    for (copy, original) in [
        (
            "converted/hr3-crossroads.mp3",
            "hyperrogue/hr3-crossroads.ogg",
        ),
        (
            "converted/race1-jt_0-15s.wav",
            "extremetuxracer/race1-jt.ogg",
        ),
    ] {
        let a = music::analyze_file(&dir.join(copy), &Limits::default()).unwrap();
        let b = music::analyze_file(&dir.join(original), &Limits::default()).unwrap();
        assert!((a.tempo_bpm - b.tempo_bpm).abs() < 0.5, "{copy}");
        // Compare the full segments the copy has (the WAV is only the first 15 s).
        let n = a.segments.iter().filter(|s| s.beat_count == 16).count();
        assert!(n >= 1);
        for (sa, sb) in a.segments.iter().zip(&b.segments).take(n) {
            let (za, zb) = (stats.zscore(&sa.features), stats.zscore(&sb.features));
            let worst = (0..19).map(|i| (za[i] - zb[i]).abs()).fold(0.0, f64::max);
            println!(
                "{copy} segment {:.1}-{:.1} s: largest timbral difference {worst:.3} sd",
                sa.start_s, sa.end_s
            );
            assert!(worst < 0.5, "{copy}");
        }
    }
}
