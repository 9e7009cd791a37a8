//! Every output format of a real dance, checked by the tools its users use: the Khronos
//! glTF-Validator, three.js' GLTFLoader and Blender's glTF importer for `.glb`, the JSON
//! Schema in `schemas/` for JSON v2, and dancegraph's own BVH reader for BVH.
//!
//! The glTF checks run Node.js (the npm packages are installed into `tests/js` on first
//! use) and Blender (`blender` on the PATH; CI installs it, elsewhere the Blender check
//! is skipped with a notice unless `CI` is set).

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use dancegraph::generate::{generate, GenerateOptions, Generated, OutputFormat};
use dancegraph::rig::{Rig, RigOptions};
use serde_json::Value;

struct Run {
    generated: Generated,
    report: Value,
}

fn run(rig: Option<Rig>) -> Run {
    let opts = GenerateOptions {
        rig,
        ..GenerateOptions::default()
    };
    let generated = generate(
        common::bundled_library(),
        &common::music_fixture(),
        &opts,
        &mut |_, _| true,
    )
    .unwrap();
    let report = serde_json::from_str(&generated.report).unwrap();
    Run { generated, report }
}

fn library_run() -> &'static Run {
    static R: OnceLock<Run> = OnceLock::new();
    R.get_or_init(|| run(None))
}

fn bandai_run() -> &'static Run {
    static R: OnceLock<Run> = OnceLock::new();
    R.get_or_init(|| {
        let bytes = std::fs::read(common::fixture("rigs/bandai_22_joints.bvh")).unwrap();
        let mapping = [
            ("pelvis", "Hips"),
            ("spine1", "Spine"),
            ("spine3", "Chest"),
            ("head", "Head"),
            ("left_shoulder", "UpperArm_L"),
            ("right_shoulder", "UpperArm_R"),
            ("left_hip", "UpperLeg_L"),
            ("right_hip", "UpperLeg_R"),
            ("left_knee", "LowerLeg_L"),
            ("right_knee", "LowerLeg_R"),
            ("left_ankle", "Foot_L"),
            ("right_ankle", "Foot_R"),
        ]
        .into_iter()
        .map(|(a, b)| (a.to_string(), b.to_string()))
        .collect();
        let opts = RigOptions {
            mapping,
            ..Default::default()
        };
        run(Some(Rig::from_bytes("bandai", &bytes, &opts).unwrap()))
    })
}

fn duration(run: &Run) -> f64 {
    run.report["duration_s"].as_f64().unwrap()
}

fn out(run: &Run, f: OutputFormat) -> &[u8] {
    run.generated.output(f).expect("every format is rendered")
}

fn write_temp(name: &str, bytes: &[u8]) -> PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    let dir = DIR.get_or_init(|| tempfile::tempdir().unwrap().keep());
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap();
    path
}

fn js_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/js")
}

/// Runs a Node.js script of `tests/js`, installing its npm packages the first time.
fn node(script: &str, args: &[&Path]) -> Vec<Value> {
    static INSTALLED: OnceLock<()> = OnceLock::new();
    INSTALLED.get_or_init(|| {
        if !js_dir().join("node_modules/gltf-validator").exists() {
            let status = Command::new("npm")
                .args(["ci", "--no-audit", "--no-fund", "--silent"])
                .current_dir(js_dir())
                .status()
                .expect("npm (Node.js) is needed for the glTF checks");
            assert!(status.success(), "npm ci in tests/js failed");
        }
    });
    let output = Command::new("node")
        .arg(js_dir().join(script))
        .args(args)
        .output()
        .expect("node is needed for the glTF checks");
    assert!(
        output.status.success(),
        "{script}: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    String::from_utf8(output.stdout)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).expect("one JSON line per file"))
        .collect()
}

#[test]
fn every_glb_passes_the_khronos_validator_without_errors() {
    let files = [
        write_temp("library.glb", out(library_run(), OutputFormat::Glb)),
        write_temp("bandai.glb", out(bandai_run(), OutputFormat::Glb)),
    ];
    let refs: Vec<&Path> = files.iter().map(PathBuf::as_path).collect();
    let reports = node("validate.mjs", &refs);
    assert_eq!(reports.len(), 2);
    for r in reports {
        assert_eq!(r["errors"], 0, "{r}");
        assert_eq!(r["warnings"], 0, "{r}");
        assert_eq!(r["animationCount"], 1, "{r}");
    }
}

#[test]
fn three_js_loads_the_glb_with_the_songs_duration() {
    for (name, run, joints) in [("library", library_run(), 31), ("bandai", bandai_run(), 22)] {
        let path = write_temp(&format!("three-{name}.glb"), out(run, OutputFormat::Glb));
        let r = &node("three-load.mjs", &[&path])[0];
        assert_eq!(r["skinnedMeshes"], 1, "{r}");
        assert_eq!(r["bones"], joints, "{r}");
        let anims = r["animations"].as_array().unwrap();
        assert_eq!(anims.len(), 1, "{r}");
        assert_eq!(anims[0]["valid"], true, "{r}");
        let d = anims[0]["duration"].as_f64().unwrap();
        assert!(
            (d - duration(run)).abs() < 1e-3,
            "{name}: {d} s vs {} s",
            duration(run)
        );
    }
}

#[test]
fn blender_imports_the_glb_with_the_songs_duration() {
    let found = Command::new("blender").arg("--version").output().is_ok();
    if !found {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI must install Blender (apt-get install blender python3-numpy)"
        );
        eprintln!("blender is not installed here: the Blender import check is skipped");
        return;
    }
    let run = library_run();
    let path = write_temp("blender.glb", out(run, OutputFormat::Glb));
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/blender/import_glb.py");
    let output = Command::new("blender")
        .args(["-b", "--factory-startup", "--python"])
        .arg(&script)
        .arg("--")
        .arg(&path)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&output.stdout);
    let line = stdout
        .lines()
        .find_map(|l| l.strip_prefix("DANCEGRAPH "))
        .unwrap_or_else(|| panic!("no result from Blender: {stdout}"));
    let r: Value = serde_json::from_str(line).unwrap();
    assert_eq!(r["armatures"], 1, "{r}");
    assert_eq!(r["bones"], 31, "{r}");
    assert_eq!(r["meshes"], 1, "{r}");
    let actions = r["actions"].as_array().unwrap();
    assert_eq!(actions.len(), 1, "{r}");
    let seconds = actions[0]["seconds"].as_f64().unwrap();
    assert!(
        (seconds - duration(run)).abs() < 1e-3,
        "{seconds} s vs {} s",
        duration(run)
    );
}

#[test]
fn the_glb_holds_the_skeleton_skin_and_one_animation() {
    let run = library_run();
    let glb = out(run, OutputFormat::Glb);
    let doc = gltf::Gltf::from_slice(glb).expect("the glb parses");
    let lib = common::bundled_library();
    let joints = lib.skeleton.joints.len();
    assert_eq!(
        doc.nodes().count(),
        joints + 1,
        "a node per joint and the body"
    );
    let skin = doc.skins().next().unwrap();
    assert_eq!(skin.joints().count(), joints);
    for (node, joint) in skin.joints().zip(&lib.skeleton.joints) {
        assert_eq!(node.name(), Some(joint.name.as_str()));
    }
    let anims: Vec<_> = doc.animations().collect();
    assert_eq!(anims.len(), 1);
    let channels: Vec<_> = anims[0].channels().collect();
    let rotations = channels
        .iter()
        .filter(|c| c.target().property() == gltf::animation::Property::Rotation)
        .count();
    let translations: Vec<_> = channels
        .iter()
        .filter(|c| c.target().property() == gltf::animation::Property::Translation)
        .map(|c| c.target().node().name().unwrap_or("").to_string())
        .collect();
    assert_eq!(rotations, joints, "every library joint rotates");
    assert_eq!(translations, vec![lib.skeleton.joints[0].name.clone()]);
    for c in &channels {
        let input = c.sampler().input();
        assert_eq!(
            c.sampler().interpolation(),
            gltf::animation::Interpolation::Linear
        );
        let max = input.max().unwrap()[0].as_f64().unwrap();
        assert!(
            (max - duration(run)).abs() < 1e-4,
            "{max} vs {}",
            duration(run)
        );
    }
    // Small enough to send: no larger than the BVH of the same dance.
    let bvh = out(run, OutputFormat::Bvh);
    assert!(
        glb.len() <= bvh.len(),
        "glb {} B vs BVH {} B",
        glb.len(),
        bvh.len()
    );
}

fn schema() -> jsonschema::Validator {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("schemas/dance-v2.schema.json");
    let schema: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    jsonschema::validator_for(&schema).expect("the schema compiles")
}

fn check_json_v2(run: &Run, joints: usize) {
    let doc: Value = serde_json::from_slice(out(run, OutputFormat::Json)).unwrap();
    let validator = schema();
    let errors: Vec<String> = validator
        .iter_errors(&doc)
        .take(5)
        .map(|e| format!("{} at {}", e, e.instance_path()))
        .collect();
    assert!(errors.is_empty(), "{errors:?}");
    assert_eq!(doc["schema_version"], 2);
    assert!((doc["duration_s"].as_f64().unwrap() - duration(run)).abs() < 1e-9);
    let skel = doc["skeleton"]["joints"].as_array().unwrap();
    assert_eq!(skel.len(), joints);
    for (i, j) in skel.iter().enumerate() {
        if let Some(p) = j["parent"].as_u64() {
            assert!((p as usize) < i, "parents first");
        }
    }
    let frames = doc["frames"].as_array().unwrap();
    assert_eq!(frames.len(), doc["frame_count"].as_u64().unwrap() as usize);
    let fps = doc["fps"].as_f64().unwrap();
    assert!(((frames.len() - 1) as f64 / fps - duration(run)).abs() < 1.0 / fps);
    // The file is self-consistent: world positions follow from the offsets, the root's
    // translation and the local rotations (to the 0.1 mm the file keeps, plus rounding).
    let v3 = |v: &Value| {
        glam::DVec3::from_slice(&serde_json::from_value::<Vec<f64>>(v.clone()).unwrap())
    };
    let q4 = |v: &Value| {
        glam::DQuat::from_slice(&serde_json::from_value::<Vec<f64>>(v.clone()).unwrap())
    };
    let mut prev: Option<Vec<glam::DQuat>> = None;
    for f in frames.iter().step_by(97) {
        let rots: Vec<glam::DQuat> = f["rotations"].as_array().unwrap().iter().map(q4).collect();
        let pos: Vec<glam::DVec3> = f["positions"].as_array().unwrap().iter().map(v3).collect();
        let (mut wp, mut wq) = (Vec::new(), Vec::new());
        for (j, joint) in skel.iter().enumerate() {
            assert!((rots[j].length() - 1.0).abs() < 1e-5, "unit quaternions");
            let (p, q) = match joint["parent"].as_u64() {
                None => (v3(&f["root"]), rots[j]),
                Some(pi) => {
                    let pi = pi as usize;
                    (wp[pi] + wq[pi] * v3(&joint["offset"]), wq[pi] * rots[j])
                }
            };
            assert!(p.distance(pos[j]) < 2e-3, "joint {j}: {p} vs {}", pos[j]);
            wp.push(p);
            wq.push(q);
        }
        prev = Some(rots);
    }
    assert!(prev.is_some());
    // Consecutive frames keep each quaternion's hemisphere, across the pieces
    // the writer formats in parallel too.
    assert!(
        frames.len() > 600,
        "a dance long enough to be written in pieces"
    );
    for w in frames.windows(2) {
        for (a, b) in w[0]["rotations"]
            .as_array()
            .unwrap()
            .iter()
            .zip(w[1]["rotations"].as_array().unwrap())
        {
            assert!(q4(a).dot(q4(b)) >= 0.0);
        }
    }
}

#[test]
fn json_v2_matches_its_schema_and_its_own_kinematics() {
    check_json_v2(library_run(), 31);
    check_json_v2(bandai_run(), 22);
}

#[test]
fn the_schema_rejects_what_it_should() {
    let doc: Value = serde_json::from_slice(out(library_run(), OutputFormat::Json)).unwrap();
    let validator = schema();
    assert!(validator.is_valid(&doc));
    let broken = |edit: &dyn Fn(&mut Value)| {
        let mut d = doc.clone();
        edit(&mut d);
        validator.is_valid(&d)
    };
    assert!(!broken(&|d| d["schema_version"] = 1.into()));
    assert!(!broken(&|d| d["unit"] = "cm".into()));
    assert!(!broken(
        &|d| d["frames"][0]["rotations"][0] = serde_json::json!([0, 0, 1])
    ));
    assert!(!broken(
        &|d| d["skeleton"]["joints"][1]["parent"] = "Hips".into()
    ));
    assert!(!broken(&|d| {
        d.as_object_mut().unwrap().remove("beats_s");
    }));
}

#[test]
fn bvh_json_keeps_the_bvh_layout_and_bvh_parses_back() {
    let run = library_run();
    let clip = dancegraph::motion::parse_bvh(out(run, OutputFormat::Bvh)).unwrap();
    let doc: Value = serde_json::from_slice(out(run, OutputFormat::BvhJson)).unwrap();
    assert_eq!(doc["frames"].as_array().unwrap().len(), clip.frame_count());
    assert_eq!(
        doc["skeleton"]["joints"][1]["parent"],
        clip.skeleton.joints[0].name.as_str()
    );
    assert!(doc.get("schema_version").is_none(), "the v1 layout");
    // On the rig, the BVH carries the rig's own hierarchy.
    let rigged = dancegraph::motion::parse_bvh(out(bandai_run(), OutputFormat::Bvh)).unwrap();
    assert_eq!(rigged.skeleton.joints[0].name, "joint_Root");
    assert_eq!(rigged.frame_count(), clip.frame_count());
}
