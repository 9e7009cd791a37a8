//! BVH boundary, rotation order and forward kinematics on synthetic and real clips.

use dancegraph::motion::fk::{clip_positions_m, end_site_positions, local_pose, world_positions};
use dancegraph::motion::rotation::{angle_between, euler_for_channels, joint_rotation};
use dancegraph::motion::units::{rest_height, standing_height, unit_m, CMU_ASF_UNIT_M};
use dancegraph::motion::{load_file, parse_bvh, Channel, MotionError};
use glam::{DQuat, DVec3};
use std::path::PathBuf;

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/motion")
        .join(name)
}

fn gunzip(name: &str) -> Vec<u8> {
    use std::io::Read;
    let mut out = Vec::new();
    flate2::read::GzDecoder::new(std::fs::File::open(fixture(name)).unwrap())
        .read_to_end(&mut out)
        .unwrap();
    out
}

/// Root at the origin with 6 channels, a child 2 units up with ZXY rotation, End Site 1 up.
const SMALL: &str = "HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation
  JOINT Spine
  {
    OFFSET 0 2 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 0 1 0
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.5
1 2 3 0 0 0 0 0 0
0 0 0 90 0 0 0 90 0
";

#[test]
fn fk_small_skeleton_matches_hand_computed_positions() {
    let clip = parse_bvh(SMALL.as_bytes()).unwrap();
    assert_eq!(clip.frame_count(), 2);
    assert_eq!(clip.fps(), 2.0);
    let p0 = world_positions(&clip.skeleton, clip.frame(0));
    assert!((p0[0] - DVec3::new(1.0, 2.0, 3.0)).length() < 1e-12);
    assert!((p0[1] - DVec3::new(1.0, 4.0, 3.0)).length() < 1e-12);
    // Frame 1: root turned 90° about Z, so the child's +Y offset points to -X. The child's own
    // 90° about X then swings its End Site (0,1,0) to its local +Z, which stays +Z in the world.
    let p1 = world_positions(&clip.skeleton, clip.frame(1));
    assert!(
        (p1[1] - DVec3::new(-2.0, 0.0, 0.0)).length() < 1e-12,
        "{p1:?}"
    );
    let ends = end_site_positions(&clip.skeleton, clip.frame(1));
    assert_eq!(ends.len(), 1);
    assert_eq!(ends[0].0, 1);
    assert!(
        (ends[0].1 - DVec3::new(-2.0, 0.0, 1.0)).length() < 1e-12,
        "{ends:?}"
    );
    let (root, rots) = local_pose(&clip.skeleton, clip.frame(0));
    assert_eq!(root, DVec3::new(1.0, 2.0, 3.0));
    assert_eq!(rots.len(), 2);
    let m = clip_positions_m(&clip, 0.5);
    assert!((m[0][1] - DVec3::new(0.5, 2.0, 1.5)).length() < 1e-12);
}

#[test]
fn rotation_channels_compose_in_listed_order() {
    use Channel::*;
    // Z then X, intrinsic: R = Rz(90)·Rx(90). Applied to +Y: Rx takes Y to Z, Rz keeps Z.
    let q = joint_rotation(&[Zrotation, Xrotation], &[90.0, 90.0]);
    assert!((q * DVec3::Y - DVec3::Z).length() < 1e-12);
    // The other order gives a different result: Rx(90)·Rz(90)·Y = Rx(-X) = -X.
    let q = joint_rotation(&[Xrotation, Zrotation], &[90.0, 90.0]);
    assert!((q * DVec3::Y + DVec3::X).length() < 1e-12);
}

#[test]
fn euler_round_trips_for_all_six_orders_including_gimbal_lock() {
    use Channel::*;
    let orders = [
        [Xrotation, Yrotation, Zrotation],
        [Xrotation, Zrotation, Yrotation],
        [Yrotation, Xrotation, Zrotation],
        [Yrotation, Zrotation, Xrotation],
        [Zrotation, Xrotation, Yrotation],
        [Zrotation, Yrotation, Xrotation],
    ];
    let angles = [
        [10.0, 20.0, 30.0],
        [-170.0, 45.0, 120.0],
        [33.0, 89.999, -47.0],
        [33.0, 90.0, -47.0],
        [-60.0, -90.0, 15.0],
        [0.0, 0.0, 0.0],
        [179.0, -1.0, -179.0],
    ];
    for order in &orders {
        for a in &angles {
            let q = joint_rotation(order, a);
            let back = euler_for_channels(q, order);
            let q2 = joint_rotation(order, &back);
            assert!(angle_between(q, q2) < 1e-6, "{order:?} {a:?} -> {back:?}");
            if a[1].abs() < 89.0 {
                for k in 0..3 {
                    assert!((back[k] - a[k]).abs() < 1e-9, "{order:?} {a:?} -> {back:?}");
                }
            }
        }
    }
    // Position channels between rotation channels are skipped.
    let ch = [Xposition, Zrotation, Yposition, Xrotation];
    let q = joint_rotation(&ch, &[5.0, 30.0, 7.0, 40.0]);
    let e = euler_for_channels(q, &ch);
    assert!((e[0] - 30.0).abs() < 1e-9 && (e[1] - 40.0).abs() < 1e-9);
    assert!(
        angle_between(
            q,
            DQuat::from_rotation_z(30f64.to_radians()) * DQuat::from_rotation_x(40f64.to_radians())
        ) < 1e-12
    );
}

#[test]
fn cmu_asf_clip_parses_with_31_joints_and_cmu_units() {
    let clip = load_file(&fixture("cmu_93_04.bvh.gz")).unwrap();
    assert_eq!(clip.skeleton.joints.len(), 31);
    assert_eq!(clip.channel_count(), 96);
    assert_eq!(clip.frame_count(), 506);
    assert!((clip.fps() - 120.0).abs() < 1e-3);
    let units = unit_m(&clip).unwrap();
    assert_eq!(units.known_unit_m, Some(CMU_ASF_UNIT_M));
    // CMU subject 93 is about 1.6 m tall at rest; standing in the dance a little less.
    assert!((1.4..1.75).contains(&units.height_m), "{units:?}");
    assert!((units.unit_m * units.height_units - 1.7).abs() < 1e-9);
}

#[test]
fn daz_salsa_clip_with_tabs_and_trailing_spaces_parses() {
    let clip = load_file(&fixture("daz_salsa_61_01_first600.bvh.gz")).unwrap();
    assert_eq!(clip.skeleton.joints.len(), 43);
    assert_eq!(clip.skeleton.joints[0].name, "hip");
    assert_eq!(clip.channel_count(), 132);
    assert_eq!(clip.frame_count(), 600);
    // Arbitrary units, about 1.1 to 1.2 tall.
    let h = standing_height(&clip);
    assert!((0.9..1.3).contains(&h), "{h}");
    assert!((1.0..1.3).contains(&rest_height(&clip.skeleton)));
    assert_eq!(unit_m(&clip).unwrap().known_unit_m, None);
}

#[test]
fn bandai_clip_with_six_channels_on_every_joint_parses() {
    let clip = load_file(&fixture("bandai_dance_short_first450.bvh.gz")).unwrap();
    assert_eq!(clip.skeleton.joints.len(), 22);
    assert!(clip.skeleton.joints.iter().all(|j| j.channels.len() == 6));
    assert_eq!(clip.frame_count(), 450);
    assert!((clip.fps() - 30.0).abs() < 1e-3);
    // Position channels on non-root joints equal the offsets here, so FK must agree with an
    // FK that uses the offsets.
    let frame = clip.frame(100);
    let mut no_pos = clip.skeleton.clone();
    let mut vals = Vec::new();
    let mut i = 0;
    for (j, joint) in clip.skeleton.joints.iter().enumerate() {
        let keep: Vec<usize> = (0..joint.channels.len())
            .filter(|k| {
                j <= 1
                    || !matches!(
                        joint.channels[*k],
                        Channel::Xposition | Channel::Yposition | Channel::Zposition
                    )
            })
            .collect();
        no_pos.joints[j].channels = keep.iter().map(|k| joint.channels[*k]).collect();
        vals.extend(keep.iter().map(|k| frame[i + k]));
        i += joint.channels.len();
    }
    let a = world_positions(&clip.skeleton, frame);
    let b = world_positions(&no_pos, &vals);
    for (p, q) in a.iter().zip(&b) {
        assert!((*p - *q).length() < 1e-3, "{p} vs {q}");
    }
    // Centimetres, about 1.4 m tall standing.
    let units = unit_m(&clip).unwrap();
    assert_eq!(units.known_unit_m, Some(0.01));
    assert!((1.2..1.6).contains(&units.height_m), "{units:?}");
}

#[test]
fn crlf_and_plain_text_give_the_same_clip() {
    let text = gunzip("cmu_93_04.bvh.gz");
    let crlf: Vec<u8> = String::from_utf8(text.clone())
        .unwrap()
        .replace('\n', "\r\n")
        .into_bytes();
    let a = parse_bvh(&text).unwrap();
    let b = parse_bvh(&crlf).unwrap();
    assert_eq!(a, b);
}

fn err(bytes: &[u8]) -> MotionError {
    parse_bvh(bytes).expect_err("bad input must be refused")
}

#[test]
fn bad_inputs_give_clear_errors_not_panics() {
    let e = load_file(&fixture("no_such_file.bvh")).unwrap_err();
    assert_eq!(e.code(), "io");

    assert_eq!(err(b"").code(), "not_bvh");
    assert_eq!(err(b"   \n\n").code(), "not_bvh");
    assert_eq!(err(b"OggS\x00\x02 binary junk").code(), "not_bvh");
    assert_eq!(err(b"\x1f\x8b\x08\x00garbage").code(), "bad_gzip");

    let huge = SMALL.replace("Frames: 2", "Frames: 4000000000000");
    let e = err(huge.as_bytes());
    assert_eq!(e.code(), "too_many_frames");
    assert!(e.to_string().contains("4000000000000"), "{e}");
    let overflow = SMALL.replace("Frames: 2", "Frames: 99999999999999999999999999");
    assert_eq!(err(overflow.as_bytes()).code(), "too_many_frames");

    let more = SMALL.replace("Frames: 2", "Frames: 3");
    let e = err(more.as_bytes());
    assert_eq!(e.code(), "frame_count_mismatch");
    assert!(
        e.to_string().contains("3") && e.to_string().contains("2 data rows"),
        "{e}"
    );
    let fewer = SMALL.replace("Frames: 2", "Frames: 1");
    assert_eq!(err(fewer.as_bytes()).code(), "frame_count_mismatch");

    let short_row = SMALL.replace("1 2 3 0 0 0 0 0 0", "1 2 3 0 0 0 0 0");
    let e = err(short_row.as_bytes());
    assert_eq!(e.code(), "channel_count_mismatch");
    assert_eq!(e.to_string(), "line 19: expected 9 channel values, found 8");
    let long_row = SMALL.replace("1 2 3 0 0 0 0 0 0", "1 2 3 0 0 0 0 0 0 7 7");
    assert!(err(long_row.as_bytes()).to_string().contains("found 11"));

    for bad in ["NaN", "inf", "-infinity", "1e999", "abc", "1,5"] {
        let t = SMALL.replace("1 2 3 0", &format!("1 2 {bad} 0"));
        let e = err(t.as_bytes());
        assert_eq!(e.code(), "bad_number", "{bad}");
        assert!(e.to_string().starts_with("line 19:"), "{e}");
    }

    // Truncated in the middle of the hierarchy, and in the middle of the motion.
    assert_eq!(err(&SMALL.as_bytes()[..60]).code(), "bad_hierarchy");
    let cut = &SMALL[..SMALL.len() - 10];
    assert_eq!(err(cut.as_bytes()).code(), "channel_count_mismatch");

    let zero = SMALL.replace("Frames: 2", "Frames: 0");
    let zero = &zero[..zero.find("1 2 3").unwrap()];
    assert_eq!(err(zero.as_bytes()).code(), "no_motion");

    let bad_ft = SMALL.replace("Frame Time: 0.5", "Frame Time: 0");
    assert_eq!(err(bad_ft.as_bytes()).code(), "bad_frame_time");
    let bad_ch = SMALL.replace("CHANNELS 3 Zrotation", "CHANNELS 4 Zrotation");
    assert_eq!(err(bad_ch.as_bytes()).code(), "bad_hierarchy");
    let unbalanced = SMALL.replacen("}\n}\nMOTION", "}\nMOTION", 1);
    assert_eq!(err(unbalanced.as_bytes()).code(), "bad_hierarchy");

    // Truncated real file, gzipped and plain.
    let text = gunzip("cmu_93_04.bvh.gz");
    let e = err(&text[..text.len() / 2]);
    assert!(
        matches!(
            e.code().as_str(),
            "channel_count_mismatch" | "frame_count_mismatch"
        ),
        "{e}"
    );
    let gz = std::fs::read(fixture("cmu_93_04.bvh.gz")).unwrap();
    let e = err(&gz[..gz.len() / 2]);
    assert_eq!(e.code(), "bad_gzip", "{e}");
}

#[test]
fn gzip_bomb_is_capped() {
    use std::io::Write;
    // 80 MiB of spaces after a valid header compress to about 80 KiB.
    let mut enc = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
    enc.write_all(b"HIERARCHY\n").unwrap();
    let chunk = vec![b' '; 1 << 20];
    for _ in 0..80 {
        enc.write_all(&chunk).unwrap();
    }
    let gz = enc.finish().unwrap();
    assert_eq!(err(&gz).code(), "too_large");
}

/// The whole bundled library parses (slow in debug builds: run with `--ignored`).
#[test]
#[ignore]
fn bundled_library_parses() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("data/motions/cmu");
    let mut n = 0;
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        let clip = load_file(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        assert_eq!(clip.skeleton.joints.len(), 31);
        n += 1;
    }
    assert_eq!(n, 46);
}
