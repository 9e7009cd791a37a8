//! The dance on other characters: real rigs of other topologies (the 43-joint DAZ-style
//! salsa skeleton, the 22-joint Bandai Namco skeleton whose zero pose is no T-pose) keep
//! the dance's foot contacts and beat alignment; a rig whose joints' local frames differ
//! from the library's gets the same world motion; a glTF skin works as a rig.

mod common;

use std::collections::BTreeMap;
use std::sync::OnceLock;

use dancegraph::evaluation;
use dancegraph::generate::{generate_formats, GenerateOptions, OutputFormat, Strategy};
use dancegraph::motion::fk::FkPlan;
use dancegraph::motion::{parse_bvh, Clip};
use dancegraph::output::Figure;
use dancegraph::rig::{Preset, Rig, RigOptions, Role};
use dancegraph::synthesis::Dance;
use glam::{DQuat, DVec3};

fn rig_fixture(name: &str) -> Vec<u8> {
    std::fs::read(common::fixture("rigs").join(name)).expect("rig fixture")
}

fn music() -> &'static dancegraph::music::MusicAnalysis {
    static M: OnceLock<dancegraph::music::MusicAnalysis> = OnceLock::new();
    M.get_or_init(|| {
        dancegraph::music::analyze_bytes(&common::music_fixture(), &Default::default()).unwrap()
    })
}

/// The dance as BVH on the library skeleton or on `rig`, parsed back, and the report.
fn dance(rig: Option<Rig>) -> (Clip, serde_json::Value) {
    dance_with(GenerateOptions {
        rig,
        ..GenerateOptions::default()
    })
}

fn dance_with(opts: GenerateOptions) -> (Clip, serde_json::Value) {
    let g = generate_formats(
        common::bundled_library(),
        &common::music_fixture(),
        &opts,
        &[OutputFormat::Bvh],
        &mut |_, _| true,
    )
    .unwrap();
    let clip = parse_bvh(g.output(OutputFormat::Bvh).unwrap()).expect("the BVH parses");
    (clip, serde_json::from_str(&g.report).unwrap())
}

fn source() -> &'static (Clip, serde_json::Value) {
    static S: OnceLock<(Clip, serde_json::Value)> = OnceLock::new();
    S.get_or_init(|| dance(None))
}

fn seams(report: &serde_json::Value) -> Vec<f64> {
    report["seams_s"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect()
}

/// The role → joint mapping of the Bandai rig (no preset names its joints).
fn bandai_mapping() -> BTreeMap<String, String> {
    serde_json::from_slice(&rig_fixture("bandai_22_joints.mapping.json")).unwrap()
}

/// The library dance put on `rig` frame by frame, as it is (no accents of the rig's).
fn retargeted(rig: &Rig) -> Clip {
    let (clip, report) = source();
    retargeted_clip(clip, report, rig)
}

fn world(clip: &Clip) -> Vec<Vec<DVec3>> {
    dancegraph::motion::fk::clip_positions_m(clip, 1.0)
}

/// Largest angle (degrees) between the source's and the target's bone `a → b` over the dance.
fn worst_bone_angle(
    src: &Clip,
    src_roles: &[Option<Role>],
    tgt: &Clip,
    rig: &Rig,
    a: Role,
    b: Role,
) -> f64 {
    let at = |roles: &[Option<Role>], r: Role| roles.iter().position(|x| *x == Some(r)).unwrap();
    let (sa, sb) = (at(src_roles, a), at(src_roles, b));
    let (ta, tb) = (at(&rig.roles, a), at(&rig.roles, b));
    world(src)
        .iter()
        .zip(world(tgt))
        .map(|(s, t)| {
            let (u, v) = ((s[sb] - s[sa]).normalize(), (t[tb] - t[ta]).normalize());
            u.dot(v).clamp(-1.0, 1.0).acos().to_degrees()
        })
        .fold(0.0, f64::max)
}

/// The dances the beat claims are measured on: the matched dance and random walks 0–7.
const DANCES: [(Strategy, u64); 9] = [
    (Strategy::Matched, 0),
    (Strategy::Random, 0),
    (Strategy::Random, 1),
    (Strategy::Random, 2),
    (Strategy::Random, 3),
    (Strategy::Random, 4),
    (Strategy::Random, 5),
    (Strategy::Random, 6),
    (Strategy::Random, 7),
];

fn options(strategy: Strategy, seed: u64, rig: Option<Rig>) -> GenerateOptions {
    GenerateOptions {
        strategy,
        seed,
        rig,
        ..GenerateOptions::default()
    }
}

/// The library skeleton's [`DANCES`], with their reports.
fn library_dances() -> &'static [(Clip, serde_json::Value)] {
    static D: OnceLock<Vec<(Clip, serde_json::Value)>> = OnceLock::new();
    D.get_or_init(|| {
        DANCES
            .iter()
            .map(|&(strategy, seed)| dance_with(options(strategy, seed, None)))
            .collect()
    })
}

/// `clip` (a dance on the library skeleton) put on `rig` frame by frame.
fn retargeted_clip(clip: &Clip, report: &serde_json::Value, rig: &Rig) -> Clip {
    let (figure, dance) = as_dance(clip, report);
    let roles = dancegraph::rig::retarget::library_roles(&figure.skeleton).unwrap();
    let (f, out, _) = dancegraph::rig::retarget(&figure, &roles, &dance, rig).unwrap();
    Clip {
        skeleton: f.skeleton,
        frame_time: 1.0 / dance.fps,
        values: out.values,
    }
}

fn beat_scores(clip: &Clip, report: &serde_json::Value) -> evaluation::BeatScores {
    evaluation::evaluate(music(), None, clip, &seams(report))
        .unwrap()
        .beats
}

/// BAS (every joint) of [`DANCES`]: on the library skeleton, made for `rig` (its own
/// accents pinned), and the library's dance retargeted onto `rig` frame by frame.
struct RigBeats {
    library: Vec<f64>,
    on_rig: Vec<f64>,
    on_rig_excess: Vec<f64>,
    frame_by_frame: Vec<f64>,
}

fn rig_beats(rig: &Rig) -> RigBeats {
    let mut out = RigBeats {
        library: Vec::new(),
        on_rig: Vec::new(),
        on_rig_excess: Vec::new(),
        frame_by_frame: Vec::new(),
    };
    for (&(strategy, seed), (clip, report)) in DANCES.iter().zip(library_dances()) {
        out.library.push(beat_scores(clip, report).bas_aist);
        let (on_rig, rig_report) = dance_with(options(strategy, seed, Some(rig.clone())));
        let s = beat_scores(&on_rig, &rig_report);
        out.on_rig.push(s.bas_aist);
        out.on_rig_excess.push(s.bas_aist_excess);
        let plain = retargeted_clip(clip, report, rig);
        out.frame_by_frame
            .push(beat_scores(&plain, report).bas_aist);
    }
    eprintln!(
        "{}: BAS of the matched dance and random walks 0-7: library {:.3?}, made for the \
         rig {:.3?} (excess {:.3?}), retargeted frame by frame {:.3?}",
        rig.name, out.library, out.on_rig, out.on_rig_excess, out.frame_by_frame
    );
    out
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

fn check_real_rig(rig: Rig, joints: usize) {
    let (src, src_report) = source();
    let (tgt, report) = dance(Some(rig.clone()));
    // The dance made for the rig pins the rig's own accents, so its frames are not the
    // library dance's: the geometry is checked on the library dance retargeted as it is.
    let same = retargeted(&rig);
    assert_eq!(tgt.skeleton.joints.len(), joints);
    assert_eq!(same.skeleton.joints.len(), joints);
    assert_eq!(tgt.frame_count(), src.frame_count());
    let r = &report["rig"];
    assert_eq!(r["rig"], rig.name.as_str());
    assert!(r["root_scale"].as_f64().unwrap() > 0.0, "{r}");

    // Limbs point where the library's limbs point, whatever the rig's own joint frames.
    let src_roles = dancegraph::rig::retarget::library_roles(&src.skeleton).unwrap();
    for (a, b) in [
        (Role::Spine3, Role::Neck),
        (Role::LeftShoulder, Role::LeftElbow),
        (Role::RightElbow, Role::RightWrist),
    ] {
        let worst = worst_bone_angle(src, &src_roles, &same, &rig, a, b);
        assert!(worst < 0.5, "{}: {a:?}→{b:?} off by {worst:.3}°", rig.name);
    }

    // Ankles go where the library's ankles go, scaled by leg length (two-bone IK), so
    // planted feet stay planted whatever the rig's proportions.
    let leg_s = dancegraph::rig::load::leg_length_units(&src.skeleton, &src_roles);
    let leg_t = dancegraph::rig::load::leg_length_units(&rig.skeleton, &rig.roles);
    let k = leg_t / leg_s;
    assert!((r["root_scale"].as_f64().unwrap() - k).abs() < 1e-9);
    let at = |roles: &[Option<Role>], r: Role| roles.iter().position(|x| *x == Some(r)).unwrap();
    let (ws, wg) = (world(src), world(&same));
    for side in [Role::LeftAnkle, Role::RightAnkle] {
        let (a, b) = (at(&src_roles, side), at(&rig.roles, side));
        let worst = ws
            .iter()
            .zip(&wg)
            .map(|(s, t)| {
                let d = t[b] - s[a] * k;
                (d.x * d.x + d.z * d.z).sqrt()
            })
            .fold(0.0, f64::max);
        assert!(
            worst < 0.03 * leg_t,
            "{}: {side:?} strays {worst} units from the scaled source",
            rig.name
        );
    }

    let seams = seams(src_report);
    let e_src = dancegraph::evaluation::evaluate(music(), None, src, &seams).unwrap();
    let e_tgt = dancegraph::evaluation::evaluate(music(), None, &tgt, &seams).unwrap();
    eprintln!(
        "{}: foot skating {:.4} → {:.4} ({} → {} contact frames), BAS {:.4} → {:.4}",
        rig.name,
        e_src.foot_skating.ratio,
        e_tgt.foot_skating.ratio,
        e_src.foot_skating.contact_frames,
        e_tgt.foot_skating.contact_frames,
        e_src.beats.bas_aist,
        e_tgt.beats.bas_aist
    );
    assert!(
        e_tgt.foot_skating.contact_frames > e_src.foot_skating.contact_frames / 2,
        "the feet still touch the floor: {:?} vs {:?}",
        e_tgt.foot_skating,
        e_src.foot_skating
    );
    assert!(
        e_tgt.foot_skating.ratio <= e_src.foot_skating.ratio + 0.02,
        "{}: foot skating {:?} vs source {:?}",
        rig.name,
        e_tgt.foot_skating,
        e_src.foot_skating
    );
    // The beat, on the same body points: summed over every joint, the speed envelope of
    // a 43-joint rig (extra spine, finger and face joints) is another function of the
    // same motion, so BAS is compared over the joints whose roles both skeletons have.
    let shared: Vec<(usize, usize)> = Role::ALL
        .iter()
        .filter_map(|&r| {
            let s = src_roles.iter().position(|x| *x == Some(r))?;
            let t = rig.roles.iter().position(|x| *x == Some(r))?;
            Some((s, t))
        })
        .collect();
    assert!(shared.len() >= 16, "{} shared roles", shared.len());
    let wt = world(&tgt);
    let envelope = |w: &[Vec<DVec3>], pick: &dyn Fn(&(usize, usize)) -> usize, scale: f64| {
        let fps = src.fps();
        let mut e: Vec<f64> = w
            .windows(2)
            .map(|p| {
                shared
                    .iter()
                    .map(|j| p[1][pick(j)].distance(p[0][pick(j)]))
                    .sum::<f64>()
                    * fps
                    / scale
            })
            .collect();
        e.push(*e.last().unwrap_or(&0.0));
        e
    };
    let scores = |e: &[f64]| evaluation::BeatScores::compute(e, src.fps(), &music().beats_s);
    let s_src = scores(&envelope(&ws, &|j| j.0, leg_s));
    let s_tgt = scores(&envelope(&wt, &|j| j.1, leg_t));
    eprintln!(
        "{}: BAS over {} shared joints {:.4} → {:.4} (excess over chance {:.4} → {:.4})",
        rig.name,
        shared.len(),
        s_src.bas_aist,
        s_tgt.bas_aist,
        s_src.bas_aist_excess,
        s_tgt.bas_aist_excess
    );
    // On the rig the dance stays on the beat: synthesis pins the accents the rig shows
    // (its speed minima over every joint, as `evaluate` measures them). Over nine dances
    // every one keeps the margin over chance every dance must keep and their mean the
    // mean target (docs/evaluation.md), and pinning the rig's accents wins back at least
    // half of what the library's dance loses when it is put on the rig frame by frame.
    // It need not reach the library skeleton's own BAS: a body that weighs its joints
    // otherwise can show speed minima between the beats that no warp within the playback
    // limits puts on a beat (docs/output-formats.md, "Your rig").
    let b = rig_beats(&rig);
    let (lib, on_rig, plain) = (mean(&b.library), mean(&b.on_rig), mean(&b.frame_by_frame));
    assert!(
        on_rig - plain >= 0.5 * (lib - plain),
        "{}: mean BAS {on_rig:.4} made for the rig, {plain:.4} retargeted frame by frame, \
         {lib:.4} on the library skeleton",
        rig.name
    );
    let worst = b
        .on_rig_excess
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min);
    assert!(
        worst >= 0.25 && mean(&b.on_rig_excess) >= 0.40,
        "{}: BAS excess over chance on the rig {:.3?}",
        rig.name,
        b.on_rig_excess
    );
    assert!(
        s_tgt.bas_aist_excess >= 0.25,
        "{}: BAS {:?} on the rig",
        rig.name,
        s_tgt
    );
}

#[test]
fn the_daz_salsa_rig_keeps_contacts_and_beats() {
    let rig = Rig::from_bytes(
        "daz",
        &rig_fixture("daz_salsa_43_joints.bvh"),
        &RigOptions::default(),
    )
    .unwrap();
    assert_eq!(rig.preset, Some(Preset::Daz), "detected from the names");
    let role = |r: Role| {
        let j = rig.roles.iter().position(|x| *x == Some(r)).unwrap();
        rig.skeleton.joints[j].name.as_str()
    };
    assert_eq!(role(Role::Spine1), "abdomen");
    assert_eq!(role(Role::Spine3), "chest");
    assert_eq!(role(Role::LeftShoulder), "lShldr");
    check_real_rig(rig, 43);
}

#[test]
fn the_bandai_rig_needs_a_mapping_and_then_keeps_contacts_and_beats() {
    let bytes = rig_fixture("bandai_22_joints.bvh");
    let err = Rig::from_bytes("bandai", &bytes, &RigOptions::default()).unwrap_err();
    assert_eq!(err.code(), "invalid_rig");
    assert!(err.to_string().contains("left_hip"), "{err}");
    let rig = Rig::from_bytes(
        "bandai",
        &bytes,
        &RigOptions {
            mapping: bandai_mapping(),
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(
        rig.unit_m, 0.01,
        "centimetres recognised from the leg length"
    );
    check_real_rig(rig, 22);
}

/// The bundled dance as a `Dance` on the library skeleton.
fn source_dance() -> (Figure, Dance) {
    let (clip, report) = source();
    as_dance(clip, report)
}

/// A dance written on the library skeleton, read back as a `Dance`.
fn as_dance(clip: &Clip, report: &serde_json::Value) -> (Figure, Dance) {
    let figure = Figure::library(common::bundled_library());
    let dance = Dance {
        fps: clip.fps(),
        channel_count: clip.channel_count(),
        values: clip.values.clone(),
        seams_s: seams(report),
        placements: vec![],
        warp: Default::default(),
    };
    (figure, dance)
}

/// World positions (metres) of every frame of `dance` on `figure`.
fn positions_m(figure: &Figure, dance: &Dance) -> Vec<Vec<DVec3>> {
    let mut poses = dancegraph::output::Poses::new(figure, dance);
    let mut out = Vec::new();
    while let Some(p) = poses.next_pose() {
        out.push(p.world_positions.clone());
    }
    out
}

fn max_distance(a: &[Vec<DVec3>], b: &[Vec<DVec3>]) -> f64 {
    a.iter()
        .zip(b)
        .flat_map(|(x, y)| x.iter().zip(y).map(|(p, q)| p.distance(*q)))
        .fold(0.0, f64::max)
}

#[test]
fn rotated_joint_frames_get_the_same_world_motion() {
    let (figure, dance) = source_dance();
    let lib = &figure.skeleton;
    // The library's rest pose, but every joint's local frame turned by its own rotation:
    // rest rotations F_p⁻¹·F_j and offsets F_p⁻¹·(P_j − P_p) keep the rest pose's shape.
    let frames: Vec<DQuat> = (0..lib.joints.len())
        .map(|j| {
            let a = j as f64;
            DQuat::from_euler(glam::EulerRot::YXZ, 0.7 * a.sin(), 1.3 * a.cos(), 0.4 * a)
        })
        .collect();
    let rest_pos = dancegraph::motion::fk::rest_points(lib);
    let mut skeleton = lib.clone();
    let mut rest = Vec::new();
    for (j, joint) in skeleton.joints.iter_mut().enumerate() {
        let (parent_frame, parent_pos) = match joint.parent {
            Some(p) => (frames[p], rest_pos[p]),
            None => (DQuat::IDENTITY, DVec3::ZERO),
        };
        let offset = parent_frame.inverse() * (rest_pos[j] - parent_pos);
        joint.offset = offset.to_array();
        joint.end_site = joint
            .end_site
            .map(|e| (frames[j].inverse() * DVec3::from(e)).to_array());
        rest.push((parent_frame.inverse() * frames[j]).to_array());
    }
    let roles = dancegraph::rig::retarget::library_roles(lib).unwrap();
    let rig = Rig {
        id: None,
        name: "turned".into(),
        source_format: "gltf".into(),
        skeleton,
        rest,
        unit_m: figure.unit_m,
        roles: roles.clone(),
        preset: Some(Preset::Cmu),
    };
    let (target, moved, report) = dancegraph::rig::retarget(&figure, &roles, &dance, &rig).unwrap();
    assert!((report.root_scale - 1.0).abs() < 1e-9, "{report:?}");
    let expected = positions_m(&figure, &dance);
    let got = positions_m(&target, &moved);
    let err = max_distance(&expected, &got);
    assert!(err < 1e-6, "world positions differ by {err} m");

    // Copying the local rotations instead would put the joints elsewhere.
    let naive = Dance {
        channel_count: rig.skeleton.channel_count(),
        ..dance.clone()
    };
    let naive_err = max_distance(&expected, &positions_m(&target, &naive));
    assert!(naive_err > 0.1, "local copying is wrong by {naive_err} m");
}

#[test]
fn a_gltf_skin_is_a_rig() {
    let (figure, dance) = source_dance();
    let timeline = dancegraph::output::Timeline {
        beats_s: &[],
        duration_s: (dance.frame_count() - 1) as f64 / dance.fps,
    };
    let glb = dancegraph::output::render(OutputFormat::Glb, &figure, &dance, &timeline);
    let rig = Rig::from_bytes("glb", &glb, &RigOptions::default()).unwrap();
    assert_eq!(rig.source_format, "gltf");
    assert_eq!(rig.unit_m, 1.0, "glTF is in metres");
    assert_eq!(rig.preset, Some(Preset::Cmu));
    assert_eq!(rig.skeleton.joints.len(), figure.skeleton.joints.len());
    let roles = dancegraph::rig::retarget::library_roles(&figure.skeleton).unwrap();
    let (target, moved, _) = dancegraph::rig::retarget(&figure, &roles, &dance, &rig).unwrap();
    let err = max_distance(&positions_m(&figure, &dance), &positions_m(&target, &moved));
    // The file keeps 32-bit floats.
    assert!(err < 1e-3, "world positions differ by {err} m");
    let _ = FkPlan::new(&target.skeleton);
}
