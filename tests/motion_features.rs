//! The 37 features on synthetic motions with hand-computed values, beats and segments on
//! synthetic and real clips.

use dancegraph::motion::analysis::SNAP_TOLERANCE;
use dancegraph::motion::beats::{speed_envelope, track};
use dancegraph::motion::{
    analyze, feature_names, load_file, segment_features, AnalysisOptions, Joint, Skeleton,
};
use glam::DVec3;
use std::path::PathBuf;

const NAMES: [&str; 18] = [
    "Hips",
    "Spine1",
    "Neck",
    "Head",
    "LeftArm",
    "LeftForeArm",
    "LeftHand",
    "RightArm",
    "RightForeArm",
    "RightHand",
    "LeftUpLeg",
    "LeftLeg",
    "LeftFoot",
    "LeftToeBase",
    "RightUpLeg",
    "RightLeg",
    "RightFoot",
    "RightToeBase",
];

fn skeleton() -> Skeleton {
    Skeleton {
        joints: NAMES
            .iter()
            .enumerate()
            .map(|(i, n)| Joint {
                name: n.to_string(),
                parent: if i == 0 { None } else { Some(0) },
                offset: [0.0; 3],
                channels: vec![],
                end_site: None,
            })
            .collect(),
    }
}

/// Standing pose in metres, facing +Z, left = +X.
fn pose() -> Vec<DVec3> {
    [
        (0.0, 1.0, 0.0),
        (0.0, 1.3, 0.0),
        (0.0, 1.5, 0.0),
        (0.0, 1.6, 0.0),
        (0.2, 1.45, 0.0),
        (0.2, 1.2, 0.0),
        (0.3, 0.95, 0.2), // left hand: (+0.1 out, -0.5 down, +0.2 forward) from the shoulder
        (-0.2, 1.45, 0.0),
        (-0.2, 1.2, 0.0),
        (-0.25, 1.75, -0.1), // right hand: (+0.05 out, +0.3 up, -0.1 back)
        (0.1, 1.0, 0.0),
        (0.1, 0.5, 0.0),
        (0.1, 0.1, 0.0),
        (0.1, 0.02, 0.1),
        (-0.1, 1.0, 0.0),
        (-0.1, 0.5, 0.0),
        (-0.1, 0.1, 0.0),
        (-0.1, 0.02, 0.1),
    ]
    .iter()
    .map(|&(x, y, z)| DVec3::new(x, y, z))
    .collect()
}

fn f(name: &str, feats: &[f64]) -> f64 {
    let i = feature_names().iter().position(|n| *n == name).unwrap();
    feats[i]
}

fn close(name: &str, feats: &[f64], want: f64) {
    let got = f(name, feats);
    assert!((got - want).abs() < 1e-6, "{name}: got {got}, want {want}");
}

#[test]
fn names_are_37_and_unique() {
    let n = feature_names();
    assert_eq!(n.len(), 37);
    let mut s = n.to_vec();
    s.sort();
    s.dedup();
    assert_eq!(s.len(), 37);
}

fn gliding(fps: f64, frames: usize) -> Vec<Vec<DVec3>> {
    (0..frames)
        .map(|t| {
            let dx = 1.5 * t as f64 / fps;
            pose()
                .into_iter()
                .map(|p| p + DVec3::new(dx, 0.0, 0.0))
                .collect()
        })
        .collect()
}

#[test]
fn rigid_glide_hand_computed() {
    let feats = segment_features(&gliding(30.0, 10), &skeleton(), 30.0).unwrap();
    assert_eq!(feats.len(), 37);
    close("velocity_mean", &feats, 1.5);
    close("velocity_var", &feats, 0.0);
    close("velocity_range", &feats, 0.0);
    close("acceleration_mean", &feats, 0.0);
    close("acceleration_range", &feats, 0.0);
    close("direction_change_mean", &feats, 0.0);
    close("span_mean", &feats, 0.0);
    close("span_range", &feats, 0.0);
    close("density", &feats, 0.0);
    close("density_range", &feats, 0.0);
    close("arm_left_vertical_mean", &feats, -0.5);
    close("arm_left_horizontal_mean", &feats, 0.1);
    close("arm_left_sagittal_mean", &feats, 0.2);
    close("arm_left_vertical_var", &feats, 0.0);
    close("arm_right_vertical_mean", &feats, 0.3);
    close("arm_right_horizontal_mean", &feats, 0.05);
    close("arm_right_sagittal_mean", &feats, -0.1);
    close("arm_right_sagittal_range", &feats, 0.0);
    // Feet slide at 1.5 m/s: no contact, no steps.
    close("footsteps", &feats, 0.0);
    // Centre of the 16 key points: x = (0.3 - 0.25)/16, z = (0.2 - 0.1 + 0.1 + 0.1)/16; heels at x = z = 0.
    close(
        "balance_mean",
        &feats,
        (0.05f64.powi(2) + 0.3f64.powi(2)).sqrt() / 16.0,
    );
    close("balance_var", &feats, 0.0);
}

#[test]
fn features_do_not_depend_on_frame_rate() {
    let a = segment_features(&gliding(30.0, 31), &skeleton(), 30.0).unwrap();
    let b = segment_features(&gliding(120.0, 121), &skeleton(), 120.0).unwrap();
    for (i, (x, y)) in a.iter().zip(&b).enumerate() {
        assert!((x - y).abs() < 1e-9, "{}: {x} vs {y}", feature_names()[i]);
    }
}

#[test]
fn zigzag_hand_hand_computed() {
    // The left hand alternates between +0 and +0.03 m in x each frame at 30 fps.
    let frames: Vec<Vec<DVec3>> = (0..10)
        .map(|t| {
            let mut p = pose();
            p[6].x += 0.03 * (t % 2) as f64;
            p
        })
        .collect();
    let feats = segment_features(&frames, &skeleton(), 30.0).unwrap();
    // One of 16 key points moves at 0.9 m/s.
    close("velocity_mean", &feats, 0.9 / 16.0);
    close("velocity_var", &feats, 0.0);
    close("acceleration_mean", &feats, 0.0);
    // It reverses every frame: pi per 1/30 s, averaged over 16 points.
    close(
        "direction_change_mean",
        &feats,
        std::f64::consts::PI * 30.0 / 16.0,
    );
    close("direction_change_var", &feats, 0.0);
    // Its mean is 0.015 m from both positions; 15 non-root key points.
    close("span_mean", &feats, 0.015 / 15.0);
    close("span_var", &feats, 0.0);
    // Density: 0.9 m/s over a floored spread of 0.01 m x 15 joints.
    close("density", &feats, 0.9 / 0.15);
    close("density_var", &feats, 0.0);
    close("arm_left_horizontal_mean", &feats, 0.115);
    close("arm_left_horizontal_var", &feats, 0.015 * 0.015);
    close("arm_left_horizontal_range", &feats, 0.03);
    close("arm_left_vertical_range", &feats, 0.0);
    // Feet planted the whole time: contact, but no new step.
    close("footsteps", &feats, 0.0);
    // The centre's x alternates between 0.05/16 and 0.08/16.
    let z: f64 = 0.3 / 16.0;
    let b = |x: f64| (x * x + z * z).sqrt();
    close(
        "balance_mean",
        &feats,
        (b(0.05 / 16.0) + b(0.08 / 16.0)) / 2.0,
    );
    close("balance_range", &feats, b(0.08 / 16.0) - b(0.05 / 16.0));
}

#[test]
fn accelerating_and_turning_hand_computed() {
    // The head moves +x at 0.3 m/s for 2 samples, then +z at 0.6 m/s: speeds 0.3,0.3,0.6,0.6.
    let mut head = DVec3::new(0.0, 1.6, 0.0);
    let mut frames = vec![];
    for t in 0..5 {
        let mut p = pose();
        p[3] = head;
        frames.push(p);
        head += if t < 2 {
            DVec3::new(0.01, 0.0, 0.0)
        } else {
            DVec3::new(0.0, 0.0, 0.02)
        };
    }
    let feats = segment_features(&frames, &skeleton(), 30.0).unwrap();
    let v = [0.3, 0.3, 0.6, 0.6].map(|x| x / 16.0);
    let mv = v.iter().sum::<f64>() / 4.0;
    close("velocity_mean", &feats, mv);
    close(
        "velocity_var",
        &feats,
        v.iter().map(|x| (x - mv).powi(2)).sum::<f64>() / 4.0,
    );
    close("velocity_range", &feats, 0.3 / 16.0);
    // Speed changes 0, 0.3, 0 m/s per 1/30 s.
    let a = [0.0, 9.0 / 16.0, 0.0];
    close("acceleration_mean", &feats, 3.0 / 16.0);
    close(
        "acceleration_var",
        &feats,
        a.iter().map(|x| (x - 3.0 / 16.0f64).powi(2)).sum::<f64>() / 3.0,
    );
    close("acceleration_range", &feats, 9.0 / 16.0);
    // One 90 degree turn in the middle step.
    let d = std::f64::consts::FRAC_PI_2 * 30.0 / 16.0;
    close("direction_change_mean", &feats, d / 3.0);
    close("direction_change_range", &feats, d);
}

#[test]
fn one_footstep_counted_short_hops_ignored() {
    let frames: Vec<Vec<DVec3>> = (0..40)
        .map(|t| {
            let mut p = pose();
            let lift = (10..20).contains(&t) || (30..32).contains(&t);
            if lift {
                p[12].y += 0.1;
                p[13].y += 0.1;
            }
            p
        })
        .collect();
    let feats = segment_features(&frames, &skeleton(), 30.0).unwrap();
    close("footsteps", &feats, 1.0);
}

#[test]
fn balance_follows_the_body_centre() {
    // The whole upper body leans 0.16 m forward over still feet.
    let frames: Vec<Vec<DVec3>> = (0..8)
        .map(|_| {
            let mut p = pose();
            for q in &mut p[1..10] {
                q.z += 0.16;
            }
            p
        })
        .collect();
    let feats = segment_features(&frames, &skeleton(), 30.0).unwrap();
    let x: f64 = 0.05 / 16.0;
    let z = (0.3 + 9.0 * 0.16) / 16.0;
    close("balance_mean", &feats, (x * x + z * z).sqrt());
}

#[test]
fn bad_feature_inputs_are_errors() {
    let e = segment_features(&gliding(30.0, 3), &skeleton(), 30.0).unwrap_err();
    assert_eq!(e.code(), "too_short");
    let mut sk = skeleton();
    sk.joints[3].name = "Skull".into();
    let e = segment_features(&gliding(30.0, 10), &sk, 30.0).unwrap_err();
    assert_eq!(e.code(), "missing_joints");
    assert!(e.to_string().contains("head"), "{e}");
}

#[test]
fn synthetic_oscillation_gives_its_tempo() {
    // A hand swinging at 1 Hz stops twice per cycle: motion beats at 120 BPM.
    let fps = 60.0;
    let frames: Vec<Vec<DVec3>> = (0..1200)
        .map(|t| {
            vec![DVec3::new(
                (2.0 * std::f64::consts::PI * t as f64 / fps).sin(),
                0.0,
                0.0,
            )]
        })
        .collect();
    let e = speed_envelope(&frames, &[0], fps);
    let b = track(&e, fps, 0, &[]).unwrap();
    assert!((b.tempo_bpm - 120.0).abs() < 2.0, "{}", b.tempo_bpm);
    let iv: Vec<f64> = b.beat_frames.windows(2).map(|w| w[1] - w[0]).collect();
    assert!(iv.iter().all(|d| (d - 30.0).abs() < 1.5), "{iv:?}");
    assert!(b.beat_frames.len() >= 38);
}

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/motion")
        .join(name)
}

fn cv(x: &[f64]) -> f64 {
    let d: Vec<f64> = x.windows(2).map(|w| w[1] - w[0]).collect();
    let m = d.iter().sum::<f64>() / d.len() as f64;
    (d.iter().map(|v| (v - m).powi(2)).sum::<f64>() / d.len() as f64).sqrt() / m
}

#[test]
fn real_clips_have_steady_plausible_beats_units_and_segments() {
    for (file, trim, fps) in [
        ("cmu_93_04.bvh.gz", 0, None),
        ("daz_salsa_61_01_first600.bvh.gz", 5, Some(60.0)),
        ("bandai_dance_short_first450.bvh.gz", 0, None),
    ] {
        let clip = load_file(&fixture(file)).unwrap();
        let opts = AnalysisOptions {
            trim_start: trim,
            fps_override: fps,
            ..Default::default()
        };
        let a = analyze(&clip, &opts).unwrap();
        assert!(
            (60.0..=200.0).contains(&a.tempo_bpm),
            "{file}: {}",
            a.tempo_bpm
        );
        assert!(
            cv(&a.beat_frames) < 0.2,
            "{file}: cv {}",
            cv(&a.beat_frames)
        );
        assert!(a.beat_frames[0] >= trim as f64);
        // Accents: inside the clip, after the trim, in order, weights in [0, 1].
        assert!(a.accents.len() >= 4, "{file}: {} accents", a.accents.len());
        for w in a.accents.windows(2) {
            assert!(w[1].frame > w[0].frame);
        }
        assert!(a.accents.iter().all(|x| x.frame >= trim as f64
            && x.frame < a.frames as f64
            && (0.0..=1.0).contains(&x.weight)));
        // Beats moved onto accents land exactly on them: on the accents the clip shows
        // at its own pace (those with a shorter reach show only when it plays slower).
        let own: Vec<_> = a
            .accents
            .iter()
            .filter(|x| x.shows_at(1.0, a.fps))
            .collect();
        assert!(
            own.len() < a.accents.len(),
            "{file}: no minimum of a shorter reach"
        );
        let on_accent = a
            .beat_frames
            .iter()
            .filter(|b| own.iter().any(|x| x.frame == **b))
            .count();
        // At least half of them do, or half of the accents where the beats outnumber
        // them (a pulse read at twice the rate of the accents, docs/motion-features.md).
        assert!(
            on_accent * 2 >= a.beat_frames.len().min(own.len()),
            "{file}: {on_accent} of {} beats on accents",
            a.beat_frames.len()
        );
        assert!(!a.units.is_empty());
        for u in &a.units {
            assert_eq!(u.beat_frames.len(), 5);
            assert!(u.start_frame >= trim && u.end_frame < a.frames);
            assert_eq!(u.beat_frames[0], a.beat_frames[u.first_beat]);
        }
        // A unit every 2 beats (a unit left out for a jerk spike leaves a gap).
        for w in a.units.windows(2) {
            assert_eq!((w[1].first_beat - w[0].first_beat) % 2, 0);
        }
        let segs = dancegraph::motion::analysis::segments(&clip, &a, 16, 4).unwrap();
        for s in &segs {
            assert_eq!(s.beat_frames.len(), 17);
            assert_eq!(s.features.len(), 37);
            assert!(s.features.iter().all(|v| v.is_finite()));
        }
        for w in segs.windows(2) {
            assert_eq!(w[1].first_beat - w[0].first_beat, 4);
        }
    }
}

fn analyze_trimmed(
    clip: &dancegraph::motion::Clip,
    trim_start: usize,
) -> Result<dancegraph::motion::analysis::MotionAnalysis, dancegraph::motion::MotionError> {
    analyze(
        clip,
        &AnalysisOptions {
            trim_start,
            ..Default::default()
        },
    )
}

/// CMU 93_05 is a Charleston stepping about 200 times a minute. The tempo prior alone
/// reads it at half that, with every other step halfway between two beats; the octave
/// check on the accents reads it at its steps, so nearly every accent sits on a beat.
#[test]
fn a_fast_charleston_is_read_at_its_steps_not_at_half_of_them() {
    let clip =
        load_file(&PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("data/motions/cmu/93_05.bvh.gz"))
            .unwrap();
    let a = analyze_trimmed(&clip, 5).unwrap();
    assert!((180.0..=200.0).contains(&a.tempo_bpm), "{}", a.tempo_bpm);
    let period = 60.0 * a.fps / a.tempo_bpm;
    let (first, last) = (a.beat_frames[0], a.beat_frames[a.beat_frames.len() - 1]);
    let inside: Vec<f64> = a
        .accents
        .iter()
        .map(|x| x.frame)
        .filter(|f| *f >= first && *f <= last)
        .collect();
    let on = inside
        .iter()
        .filter(|f| {
            a.beat_frames
                .iter()
                .any(|b| (*f - b).abs() <= SNAP_TOLERANCE * period)
        })
        .count();
    assert!(inside.len() >= 8, "{} accents", inside.len());
    assert!(
        on as f64 >= 0.8 * inside.len() as f64,
        "{on} of {} accents on a beat",
        inside.len()
    );
}

#[test]
fn a_pose_jump_in_real_motion_is_repaired_before_analysis() {
    let mut clip = load_file(&fixture("daz_salsa_61_01_first600.bvh.gz")).unwrap();
    let clean = clip.clone();
    // The left thigh (a 3-channel joint) turns 40° away for one frame, as a marker swap does.
    let j = clip.skeleton.joint_index("lThigh").unwrap();
    let at = clip.skeleton.channel_starts()[j];
    let cc = clip.channel_count();
    clip.values[300 * cc + at] += 40.0;
    let opts = AnalysisOptions {
        trim_start: 5,
        fps_override: Some(60.0),
        ..Default::default()
    };
    let (_, repairs) = dancegraph::motion::repair_and_analyze(&mut clip, &opts, &[]).unwrap();
    assert!(
        repairs
            .iter()
            .any(|r| r.start <= 300 && r.end >= 300 && r.end - r.start <= 6),
        "{repairs:?}"
    );
    // The repaired frame is back near the clean motion (within 5°), the jump (40°) gone.
    let d = (clip.values[300 * cc + at] - clean.values[300 * cc + at]).abs();
    assert!(d < 5.0, "{d}");
    // A clip whose trim leaves nothing is too short.
    let e = analyze_trimmed(&clip, 10_000).unwrap_err();
    assert_eq!(e.code(), "too_short");
}

/// Times parsing and analysis of the bundled library (run with `--release --ignored`).
#[test]
#[ignore]
fn bundled_library_timing() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("data/motions/cmu");
    let (mut parse, mut analysis, mut minutes, mut frames, mut segs) = (0.0, 0.0, 0.0, 0, 0);
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        let t0 = std::time::Instant::now();
        let clip = load_file(&p).unwrap();
        let t1 = std::time::Instant::now();
        let a = analyze_trimmed(&clip, 5).unwrap();
        let t2 = std::time::Instant::now();
        parse += (t1 - t0).as_secs_f64();
        analysis += (t2 - t1).as_secs_f64();
        minutes += a.duration_s / 60.0;
        frames += a.frames;
        segs += a.units.len();
        assert!((60.0..=200.0).contains(&a.tempo_bpm));
        println!(
            "{} {:.1} BPM {} units",
            p.display(),
            a.tempo_bpm,
            a.units.len()
        );
    }
    println!(
        "{frames} frames, {minutes:.1} min, {segs} units: parse {parse:.2} s ({:.3} s/min), analysis {analysis:.2} s ({:.3} s/min)",
        parse / minutes,
        analysis / minutes
    );
}
