//! Learning a correlation model must recover planted relations; the default
//! model resolves by name; models round-trip through JSON and SQLite.

use dancegraph::matching::correlation::{example_pair_from, learn_with_names};
use dancegraph::matching::{default_model, learn, CorrelationModel, ExamplePair, PairKind};
use dancegraph::music::{MusicAnalysis, MusicSegment};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn normal(rng: &mut ChaCha8Rng) -> f64 {
    let u: f64 = rng.gen_range(1e-12..1.0);
    let v: f64 = rng.gen_range(0.0..1.0);
    (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
}

/// 12 pairs × 40 segments. Planted: motion 0 = 2·music 3 + N(0, 0.5²) (Level);
/// Δmotion 5 = −Δmusic 10 (Delta), music 10 a random walk; the rest noise.
fn planted() -> Vec<ExamplePair> {
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    (0..12)
        .map(|_| {
            let s = 40;
            let mut music: Vec<Vec<f64>> = (0..s)
                .map(|_| (0..30).map(|_| normal(&mut rng) * 5.0 + 100.0).collect())
                .collect();
            let mut walk = 0.0;
            for row in music.iter_mut() {
                walk += normal(&mut rng);
                row[3] = normal(&mut rng); // N(0, 1)
                row[10] = walk;
            }
            let mut motion: Vec<Vec<f64>> = (0..s)
                .map(|_| (0..37).map(|_| normal(&mut rng)).collect())
                .collect();
            let mut level5 = 7.0;
            for k in 0..s {
                motion[k][0] = 2.0 * music[k][3] + 0.5 * normal(&mut rng);
                if k > 0 {
                    level5 -= music[k][10] - music[k - 1][10];
                }
                motion[k][5] = level5 + 0.1 * normal(&mut rng);
            }
            ExamplePair { music, motion }
        })
        .collect()
}

#[test]
fn learning_recovers_planted_relations_and_rejects_noise() {
    let pairs = planted();
    let model = learn(&pairs, 0.5);
    let level = model
        .pairs
        .iter()
        .find(|p| p.kind == PairKind::Level && p.music_feature == 3 && p.motion_feature == 0)
        .expect("planted level pair");
    // On z-scored features the slope is r·σy/σx = r = 2/sqrt(4.25) ≈ 0.970.
    let expected = 2.0 / 4.25f64.sqrt();
    assert_eq!(level.sign, 1);
    assert!((level.r - expected).abs() < 0.03, "r {}", level.r);
    assert!(
        (level.slope - expected).abs() < 0.03,
        "slope {}",
        level.slope
    );
    assert!(level.intercept.abs() < 0.05);
    assert_eq!(level.music_name, "music_3");

    let delta = model
        .pairs
        .iter()
        .find(|p| p.kind == PairKind::Delta && p.music_feature == 10 && p.motion_feature == 5)
        .expect("planted delta pair");
    assert_eq!(delta.sign, -1);
    assert!(delta.r < -0.9, "r {}", delta.r);
    // Δz5 = −(σ10/σ5)·Δz10: the two random walks have nearly the same spread.
    assert!(
        delta.slope < -0.7 && delta.slope > -1.4,
        "slope {}",
        delta.slope
    );

    // Everything else is noise: nothing unrelated passes 0.5.
    for p in &model.pairs {
        let planted_level = p.music_feature == 3 && p.motion_feature == 0;
        let planted_delta = p.music_feature == 10 && p.motion_feature == 5;
        // The walk relation also shows as a level correlation (both are integrated).
        assert!(
            planted_level || planted_delta,
            "spurious pair {:?} {} -> {} r {}",
            p.kind,
            p.music_feature,
            p.motion_feature,
            p.r
        );
    }
    assert!(
        model.provenance.contains("12 example pairs"),
        "{}",
        model.provenance
    );
}

#[test]
fn learning_uses_names_and_skips_malformed_examples() {
    let mut pairs = planted();
    pairs.push(ExamplePair {
        music: vec![vec![1.0; 30]; 3],
        motion: vec![vec![1.0; 37]; 2],
    });
    pairs.push(ExamplePair {
        music: vec![vec![f64::NAN; 30]; 3],
        motion: vec![vec![1.0; 37]; 3],
    });
    let music: Vec<String> = (0..30).map(|i| format!("m{i}")).collect();
    let motion: Vec<String> = (0..37).map(|i| format!("v{i}")).collect();
    let mr: Vec<&str> = music.iter().map(String::as_str).collect();
    let vr: Vec<&str> = motion.iter().map(String::as_str).collect();
    let model = learn_with_names(&pairs, 0.5, &mr, &vr);
    assert!(model.provenance.contains("12 example pairs"));
    assert!(model
        .pairs
        .iter()
        .any(|p| p.music_name == "m3" && p.motion_name == "v0"));
    assert!(learn(&[], 0.5).pairs.is_empty());
    assert!(learn(&pairs, f64::NAN).pairs.is_empty());
    // A threshold of 1 keeps (almost) nothing; 0 keeps every defined pair.
    assert!(learn(&pairs, 1.0).pairs.len() < 3);
    assert!(learn(&pairs, 0.0).pairs.len() > 1000);
}

#[test]
fn learned_model_prefers_the_dance_that_follows_the_relation() {
    let pairs = planted();
    let model = learn(&pairs, 0.5);
    // Normalise a held-out example with its own stats, as matching does with corpus stats.
    let ex = &pairs[0];
    let z = |rows: &[Vec<f64>]| {
        let stats = dancegraph::matching::FeatureStats::from_rows(rows).unwrap();
        rows.iter().map(|r| stats.normalise(r)).collect::<Vec<_>>()
    };
    let music = z(&ex.music);
    let good = z(&ex.motion);
    let mut shuffled = good.clone();
    shuffled.rotate_left(7);
    assert!(model.deviation(&music, &good) < model.deviation(&music, &shuffled));
}

#[test]
fn default_model_resolves_by_name_and_survives_reordering() {
    let mut music: Vec<&str> = vec!["centroid_mean", "loudness_db", "beat_sum", "zcr_mean"];
    let mut motion: Vec<&str> = vec!["velocity_mean", "velocity_var", "acceleration_mean"];
    let model = default_model(&music, &motion);
    assert_eq!(model.pairs.len(), 4);
    for p in &model.pairs {
        assert_eq!(music[p.music_feature], p.music_name);
        assert_eq!(motion[p.motion_feature], p.motion_name);
        assert_eq!(p.slope, p.sign as f64 * 1.0);
        assert_eq!(p.r, p.sign as f64 * 0.5);
        assert_eq!(p.intercept, 0.0);
        assert!(!p.source.is_empty());
    }
    music.reverse();
    motion.reverse();
    let resolved = model.resolve(&music, &motion);
    assert_eq!(resolved.pairs.len(), 4);
    for p in &resolved.pairs {
        assert_eq!(music[p.music_feature], p.music_name);
        assert_eq!(motion[p.motion_feature], p.motion_name);
    }
    // Missing names drop pairs instead of pointing at the wrong feature.
    assert_eq!(
        default_model(&["loudness_db"], &["velocity_mean"])
            .pairs
            .len(),
        2
    );
    assert!(model.resolve(&["zcr_mean"], &motion).pairs.is_empty());
}

/// JSON keeps every number to within an ulp or so.
fn same(a: &CorrelationModel, b: &CorrelationModel) -> bool {
    let close = |x: f64, y: f64| (x - y).abs() <= 1e-12 * (1.0 + x.abs());
    a.name == b.name
        && a.provenance == b.provenance
        && a.pairs.len() == b.pairs.len()
        && a.pairs.iter().zip(&b.pairs).all(|(p, q)| {
            (
                p.music_feature,
                p.motion_feature,
                &p.music_name,
                &p.motion_name,
                p.kind,
                &p.source,
                p.sign,
            ) == (
                q.music_feature,
                q.motion_feature,
                &q.music_name,
                &q.motion_name,
                q.kind,
                &q.source,
                q.sign,
            ) && close(p.r, q.r)
                && close(p.slope, q.slope)
                && close(p.intercept, q.intercept)
        })
}

#[test]
fn model_json_round_trip() {
    let model = learn(&planted(), 0.6);
    let back = CorrelationModel::from_json(&model.to_json()).unwrap();
    assert!(same(&back, &model));
    assert!(model.to_json().contains("\"kind\":\"level\""));
    assert!(CorrelationModel::from_json("{\"name\":1}").is_err());
}

#[test]
fn example_pair_from_a_music_analysis() {
    let seg = |i: usize| MusicSegment {
        start_s: i as f64 * 8.0,
        end_s: (i + 1) as f64 * 8.0,
        first_beat: i * 16,
        beat_count: 16,
        features: vec![i as f64; 30],
        energy: Default::default(),
        bar_loudness_db: Vec::new(),
    };
    let analysis = MusicAnalysis {
        duration_s: 24.0,
        sample_rate: 22050,
        tempo_bpm: 120.0,
        beats_s: (0..48).map(|b| b as f64 * 0.5).collect(),
        beat_strengths: vec![1.0; 48],
        beats_continued: [0, 0],
        sounding_s: None,
        pauses_s: Vec::new(),
        pulse_strength: None,
        tempo_sections: Vec::new(),
        feature_names: (0..30).map(|i| format!("f{i}")).collect(),
        segments: (0..3).map(seg).collect(),
    };
    let ex = example_pair_from(&analysis, vec![vec![0.0; 37]; 4]);
    assert_eq!(ex.music.len(), 3);
    assert_eq!(ex.motion.len(), 3);
    assert_eq!(ex.music[2][0], 2.0);
    let short = example_pair_from(&analysis, vec![vec![0.0; 37]; 2]);
    assert_eq!((short.music.len(), short.motion.len()), (2, 2));
}

#[tokio::test]
async fn models_are_stored_upserted_and_loaded() {
    use dancegraph::store::correlation::{list_models, load_model, load_or_default, save_model};
    let dir = tempfile::tempdir().unwrap();
    let url = format!("sqlite://{}", dir.path().join("t.db").display());
    let pool = dancegraph::store::open(&url).await.unwrap();
    assert!(load_model(&pool, "learned").await.unwrap().is_none());
    let mut model = learn(&planted(), 0.5);
    model.name = "learned".into();
    save_model(&pool, &model).await.unwrap();
    assert!(same(
        &load_model(&pool, "learned").await.unwrap().unwrap(),
        &model
    ));
    model.provenance = "second run".into();
    model.pairs.truncate(1);
    save_model(&pool, &model).await.unwrap();
    let loaded = load_model(&pool, "learned").await.unwrap().unwrap();
    assert_eq!(loaded.provenance, "second run");
    assert_eq!(loaded.pairs.len(), 1);
    assert_eq!(list_models(&pool).await.unwrap().len(), 1);

    let music: Vec<String> = (0..30).map(|i| format!("music_{i}")).collect();
    let motion: Vec<String> = (0..37).map(|i| format!("motion_{i}")).collect();
    let mr: Vec<&str> = music.iter().map(String::as_str).collect();
    let vr: Vec<&str> = motion.iter().map(String::as_str).collect();
    assert_eq!(
        load_or_default(&pool, "learned", &mr, &vr)
            .await
            .unwrap()
            .pairs
            .len(),
        1
    );
    let fallback = load_or_default(&pool, "default", &["loudness_db"], &["velocity_mean"])
        .await
        .unwrap();
    assert_eq!(fallback.name, "default");
    assert_eq!(fallback.pairs.len(), 2);

    sqlx::query("UPDATE correlation_models SET model_json = 'not json' WHERE name = 'learned'")
        .execute(&pool)
        .await
        .unwrap();
    assert_eq!(
        load_model(&pool, "learned").await.unwrap_err().code(),
        "database_corrupt"
    );
}
