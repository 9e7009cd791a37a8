//! Foot locking on a real generated dance: a library of four bundled CMU clips,
//! 30 s of real music, the matched path synthesised with and without locking.

use std::path::PathBuf;

use dancegraph::evaluation::{self, evaluation_unit, foot_skating, Evaluation};
use dancegraph::generate::{self, GenerateOptions, Strategy};
use dancegraph::motion::body::BodyMap;
use dancegraph::motion::{fk, Clip};
use dancegraph::store::{self, sources::collect_sources, Library};
use dancegraph::synthesis::{
    lock_feet, synthesize, write_bvh, Dance, DanceSegment, FootLockOptions, SynthesisOptions,
};

const SOURCES: [&str; 4] = ["60_05", "61_05", "55_02", "05_02"];

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

async fn library() -> (tempfile::TempDir, Library) {
    let dir = tempfile::tempdir().unwrap();
    let url = format!("sqlite://{}", dir.path().join("lib.db").display());
    let pool = store::open(&url).await.unwrap();
    let paths: Vec<PathBuf> = SOURCES
        .iter()
        .map(|n| root().join("data/motions/cmu").join(format!("{n}.bvh.gz")))
        .collect();
    let sources = collect_sources(&paths).unwrap();
    store::ingest(&pool, "default", sources, &Default::default())
        .await
        .unwrap();
    let lib = store::load_library(&pool, "default").await.unwrap();
    (dir, lib)
}

fn as_clip(lib: &Library, fps: f64, values: &[f64]) -> Clip {
    Clip {
        skeleton: lib.skeleton.clone(),
        frame_time: 1.0 / fps,
        values: values.to_vec(),
    }
}

/// The matched path of `generate`, laid out as `generate` lays it out.
fn segments(lib: &Library, music: &dancegraph::music::MusicAnalysis) -> Vec<DanceSegment> {
    let factor = generate::beat_factor(music.tempo_bpm, generate::library_tempo_bpm(lib));
    let beats = generate::dance_beats(&music.beats_s, factor);
    let slots = generate::dance_slots(music, &beats, 16);
    let features: Vec<Vec<f64>> = slots.iter().map(|s| s.features.clone()).collect();
    let stats = dancegraph::music::corpus_stats();
    let matched = dancegraph::matching::choose_path(
        &features,
        (&stats.mean, &stats.std),
        &lib.graph,
        &lib.model,
        Strategy::Matched,
        0,
        &Default::default(),
    )
    .unwrap();
    matched
        .path
        .iter()
        .zip(&slots)
        .map(|(&node, slot)| DanceSegment {
            node,
            beats_s: slot.beats_s.clone(),
        })
        .collect()
}

fn score(lib: &Library, music: &dancegraph::music::MusicAnalysis, d: &Dance) -> Evaluation {
    evaluation::evaluate(music, &as_clip(lib, d.fps, &d.values), &d.seams_s).unwrap()
}

#[tokio::test(flavor = "multi_thread")]
async fn locked_dance_skates_no_more_than_its_sources_and_keeps_the_beat() {
    let (_dir, lib) = library().await;
    let bytes = std::fs::read(root().join("tests/fixtures/race1-jt_0-30s.ogg")).unwrap();
    let music = dancegraph::music::analyze_bytes(&bytes, &Default::default()).unwrap();
    let segs = segments(&lib, &music);
    let free = SynthesisOptions {
        foot_lock: None,
        ..Default::default()
    };
    let before = synthesize(&lib, &segs, music.duration_s, 30.0, &free).unwrap();
    let after = synthesize(
        &lib,
        &segs,
        music.duration_s,
        30.0,
        &SynthesisOptions::default(),
    )
    .unwrap();
    assert!(after.values.iter().all(|v| v.is_finite()));
    assert_eq!(before.values.len(), after.values.len());

    // The source clips, measured the same way.
    let body = BodyMap::find(&lib.skeleton).unwrap();
    let source_ratios: Vec<f64> = lib
        .clips
        .iter()
        .map(|c| {
            let clip = as_clip(&lib, c.fps, &c.values);
            let pts = fk::clip_points_m(&clip, evaluation_unit(&clip).unwrap());
            foot_skating(&pts, c.fps, [body.left.ankle, body.right.ankle]).ratio
        })
        .collect();
    let source_mean = source_ratios.iter().sum::<f64>() / source_ratios.len() as f64;

    let (b, a) = (score(&lib, &music, &before), score(&lib, &music, &after));
    let (sb, sa) = (b.foot_skating.ratio, a.foot_skating.ratio);
    assert!(a.foot_skating.contact_frames > 100, "{:?}", a.foot_skating);
    eprintln!(
        "skating {sb:.3} -> {sa:.3} (sources {source_ratios:.3?}); BAS {:.3} -> {:.3}; \
         seam jump {:?} -> {:?}",
        b.beats.bas_aist, a.beats.bas_aist, b.seam_jump_ratio, a.seam_jump_ratio
    );
    assert!(sa < sb, "locking lowers skating: {sb:.3} -> {sa:.3}");
    assert!(
        sa <= source_mean,
        "skating {sa:.3} above the sources' {source_ratios:?}"
    );
    assert!(
        a.beats.bas_aist >= b.beats.bas_aist - 0.03,
        "BAS {:.3} -> {:.3}",
        b.beats.bas_aist,
        a.beats.bas_aist
    );
    let (jb, ja) = (b.seam_jump_ratio.unwrap(), a.seam_jump_ratio.unwrap());
    assert!(ja <= jb * 1.2 + 0.05, "seam jump ratio {jb:.3} -> {ja:.3}");

    // Root untouched; deterministic; and `generate` itself writes the locked dance.
    let cc = after.channel_count;
    for f in 0..after.frame_count() {
        assert_eq!(
            before.values[f * cc..f * cc + 6],
            after.values[f * cc..f * cc + 6]
        );
    }
    let real_unit = lib.unit_m * lib.height_m / 1.7;
    let mut again = before.values.clone();
    lock_feet(
        &lib.skeleton,
        real_unit,
        30.0,
        &mut again,
        &FootLockOptions::default(),
    );
    assert_eq!(again, after.values);
    let generated =
        generate::generate(&lib, &bytes, &GenerateOptions::default(), &mut |_, _| true).unwrap();
    assert_eq!(
        generated.output(generate::OutputFormat::Bvh),
        Some(write_bvh(&lib.skeleton, 30.0, &after.values).as_bytes())
    );
}

#[tokio::test(flavor = "multi_thread")]
async fn bad_input_is_left_alone() {
    let (_dir, lib) = library().await;
    let opts = FootLockOptions::default();
    // Values that do not fit the skeleton, a bad unit, too few frames: nothing changes.
    let mut odd = vec![1.0; lib.skeleton.channel_count() + 1];
    assert!(lock_feet(&lib.skeleton, 0.05, 30.0, &mut odd, &opts)
        .skipped
        .is_some());
    assert!(odd.iter().all(|v| *v == 1.0));
    let mut clip = lib.clips[0].values[..lib.clips[0].channel_count * 60].to_vec();
    let copy = clip.clone();
    let r = lock_feet(&lib.skeleton, f64::NAN, 30.0, &mut clip, &opts);
    assert!(r.skipped.is_some() && clip == copy);
    // A skeleton without legs.
    let mut legless = lib.skeleton.clone();
    for j in &mut legless.joints {
        j.name = format!("bone{}", j.name.len());
    }
    let r = lock_feet(&legless, 0.05, 30.0, &mut clip, &opts);
    assert!(r.skipped.unwrap().contains("no legs"));
    assert_eq!(clip, copy);
}
