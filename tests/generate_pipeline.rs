//! `generate` end to end on the bundled library and real music: reproducible,
//! covering the whole song, beat-aligned, parseable BVH that round-trips, and
//! the method against its random-walk baseline.

mod common;

use std::sync::OnceLock;

use dancegraph::generate::{generate, GenerateOptions, Generated, OutputFormat, Strategy};
use dancegraph::store::{self, Library};

/// The bundled library, ingested once for this test binary.
fn library() -> &'static Library {
    static LIB: OnceLock<Library> = OnceLock::new();
    LIB.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap().keep();
        let db = common::seeded_database(&dir);
        let rt = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .unwrap();
        rt.block_on(async {
            let pool = store::open(&common::sqlite_url(&db)).await.unwrap();
            store::load_library(&pool, "default").await.unwrap()
        })
    })
}

fn run(strategy: Strategy, seed: u64) -> Generated {
    let opts = GenerateOptions {
        strategy,
        seed,
        ..GenerateOptions::default()
    };
    generate(library(), &common::music_fixture(), &opts, &mut |_, _| true).unwrap()
}

fn report(g: &Generated) -> serde_json::Value {
    serde_json::from_str(&g.report).unwrap()
}

#[test]
fn same_input_and_seed_give_byte_identical_output() {
    let (a, b) = (run(Strategy::Matched, 7), run(Strategy::Matched, 7));
    assert!(a.outputs == b.outputs);
    let (r1, r2) = (run(Strategy::Random, 1), run(Strategy::Random, 1));
    assert!(r1.outputs == r2.outputs);
    let r3 = run(Strategy::Random, 2);
    assert_ne!(
        report(&r1)["segments"],
        report(&r3)["segments"],
        "another seed walks elsewhere"
    );
}

#[test]
fn the_dance_covers_the_whole_song_and_parses_back() {
    let g = run(Strategy::Matched, 0);
    let r = report(&g);
    let duration = r["duration_s"].as_f64().unwrap();
    assert!((duration - 30.0).abs() < 0.1, "{duration}");
    let segments = r["segments"].as_array().unwrap();
    assert_eq!(segments[0]["music_start_s"], 0.0);
    assert!((segments.last().unwrap()["music_end_s"].as_f64().unwrap() - duration).abs() < 1e-9);
    for w in segments.windows(2) {
        assert_eq!(
            w[0]["music_end_s"], w[1]["music_start_s"],
            "no gap between segments"
        );
    }
    for key in [
        "strategy",
        "tempo_bpm",
        "seams_s",
        "ssm_difference",
        "correlation_cost",
        "timings_ms",
    ] {
        assert!(!r[key].is_null(), "report has {key}");
    }
    for s in segments {
        for key in [
            "music_start_s",
            "music_end_s",
            "node",
            "clip",
            "clip_start_s",
            "clip_end_s",
        ] {
            assert!(!s[key].is_null(), "segment has {key}");
        }
        let speed = s["speed"].as_f64().unwrap();
        assert!(
            (0.5..=2.0).contains(&speed),
            "natural playback speed, got {speed}"
        );
    }

    let clip = dancegraph::motion::parse_bvh(g.output(OutputFormat::Bvh).unwrap())
        .expect("our BVH parses with our loader");
    let lib = library();
    assert_eq!(clip.skeleton.joints.len(), lib.skeleton.joints.len());
    assert_eq!(clip.frame_count(), (duration * 30.0).floor() as usize + 1);
    assert!((clip.fps() - 30.0).abs() < 1e-4, "{}", clip.fps());
    // Round trip: what we read back writes out to the same text.
    let again = dancegraph::synthesis::write_bvh(&clip.skeleton, clip.fps(), &clip.values);
    assert_eq!(Some(again.as_str()), g.text(OutputFormat::Bvh));

    let json: serde_json::Value =
        serde_json::from_slice(g.output(OutputFormat::BvhJson).unwrap()).unwrap();
    assert_eq!(json["fps"], 30.0);
    assert_eq!(json["frames"].as_array().unwrap().len(), clip.frame_count());
    assert_eq!(
        json["skeleton"]["joints"].as_array().unwrap().len(),
        lib.skeleton.joints.len()
    );
    for key in ["name", "parent", "offset", "channels"] {
        assert!(
            json["skeleton"]["joints"][1].get(key).is_some(),
            "joint has {key}"
        );
    }
    assert!(json["beats_s"].as_array().unwrap().len() > 40);
}

#[test]
fn matching_beats_the_random_walk_on_structure_and_lands_on_the_beat() {
    let matched = report(&run(Strategy::Matched, 0));
    let best_random = (0..4)
        .map(|seed| {
            report(&run(Strategy::Random, seed))["ssm_difference"]
                .as_f64()
                .unwrap()
        })
        .fold(f64::INFINITY, f64::min);
    let m = matched["ssm_difference"].as_f64().unwrap();
    assert!(
        m <= best_random + 1e-9,
        "matched {m} vs best random {best_random}"
    );

    let g = run(Strategy::Matched, 0);
    let clip = dancegraph::motion::parse_bvh(g.output(OutputFormat::Bvh).unwrap()).unwrap();
    let music =
        dancegraph::music::analyze_bytes(&common::music_fixture(), &Default::default()).unwrap();
    let e = dancegraph::evaluation::evaluate(&music, None, &clip, &[]).unwrap();
    // The target of every bundled track: a quarter above the chance level.
    assert!(
        e.beats.bas_aist_excess > 0.25,
        "motion beats sit on the music's beats: {:?}",
        e.beats
    );
}

#[test]
fn the_generate_command_writes_dance_and_report_and_refuses_bad_music() {
    let dir = tempfile::tempdir().unwrap();
    let db = common::seeded_database(dir.path());
    let url = common::sqlite_url(&db);
    let exe = env!("CARGO_BIN_EXE_dancegraph");
    let out_bvh = dir.path().join("dance.bvh");
    let out_report = dir.path().join("report.json");
    let status = std::process::Command::new(exe)
        .args(["generate"])
        .arg(common::fixture("race1-jt_0-30s.ogg"))
        .args(["-o"])
        .arg(&out_bvh)
        .args([
            "--database",
            &url,
            "--strategy",
            "random",
            "--seed",
            "3",
            "--report",
        ])
        .arg(&out_report)
        .output()
        .unwrap();
    assert!(
        status.status.success(),
        "{}",
        String::from_utf8_lossy(&status.stderr)
    );
    assert!(std::fs::read_to_string(&out_bvh)
        .unwrap()
        .starts_with("HIERARCHY"));
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out_report).unwrap()).unwrap();
    assert_eq!(r["strategy"], "random");

    let junk = dir.path().join("junk.ogg");
    std::fs::write(&junk, vec![0x5au8; 5000]).unwrap();
    let out = std::process::Command::new(exe)
        .arg("generate")
        .arg(&junk)
        .arg("-o")
        .arg(dir.path().join("x.bvh"))
        .args(["--database", &url])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(
        !dir.path().join("x.bvh").exists(),
        "nothing written on failure"
    );
}
