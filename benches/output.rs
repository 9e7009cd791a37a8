//! Writer and retargeting speed on a 5-minute dance: `cargo bench --bench output`.
//!
//! The dance is the CMU fixture clip (31 joints) looped to 300 s at 30 fps (9001 frames);
//! the writers' cost depends on frames and joints, not on the moves. The end-to-end
//! baseline these are compared against is `dancegraph bench` (docs/output-formats.md).

use std::path::Path;

use criterion::{criterion_group, criterion_main, Criterion};
use dancegraph::generate::OutputFormat;
use dancegraph::output::{render, Figure, Timeline};
use dancegraph::rig::{Rig, RigOptions};
use dancegraph::synthesis::Dance;

fn five_minutes() -> (Figure, Dance) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let clip = dancegraph::motion::load_file(&root.join("tests/fixtures/motion/cmu_93_04.bvh.gz"))
        .expect("fixture");
    let fps = 30.0;
    let frames = (300.0 * fps) as usize + 1;
    let step = (clip.fps() / fps).round().max(1.0) as usize;
    let mut values = Vec::with_capacity(frames * clip.channel_count());
    for i in 0..frames {
        values.extend_from_slice(clip.frame((i * step) % clip.frame_count()));
    }
    let dance = Dance {
        fps,
        channel_count: clip.channel_count(),
        values,
        seams_s: vec![],
        placements: vec![],
        warp: Default::default(),
    };
    (Figure::bvh(clip.skeleton, 0.056444), dance)
}

fn writers(c: &mut Criterion) {
    let (figure, dance) = five_minutes();
    let beats: Vec<f64> = (0..600).map(|i| i as f64 * 0.5).collect();
    let timeline = Timeline {
        beats_s: &beats,
        duration_s: 300.0,
    };
    let mut g = c.benchmark_group("write_5_minutes");
    g.sample_size(10);
    for format in OutputFormat::ALL {
        g.bench_function(format.name(), |b| {
            b.iter(|| render(format, &figure, &dance, &timeline).len())
        });
    }
    let rig_bytes = std::fs::read(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/rigs/daz_salsa_43_joints.bvh"),
    )
    .expect("rig fixture");
    let rig = Rig::from_bytes("daz", &rig_bytes, &RigOptions::default()).expect("rig");
    let roles = dancegraph::rig::retarget::library_roles(&figure.skeleton).expect("roles");
    g.bench_function("retarget_daz", |b| {
        b.iter(|| {
            dancegraph::rig::retarget(&figure, &roles, &dance, &rig)
                .expect("retarget")
                .1
                .values
                .len()
        })
    });
    g.finish();
}

criterion_group!(benches, writers);
criterion_main!(benches);
