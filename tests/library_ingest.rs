//! Ingest into a real SQLite file: totals, idempotence, atomicity, topology
//! refusal, separate libraries, and a graph whose edges really join close poses.

use std::path::{Path, PathBuf};

use dancegraph::graph::{align_point_clouds, build::largest_scc, GraphParams};
use dancegraph::store::{self, sources::collect_sources, ClipSource, IngestError};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn bundled(names: &[&str]) -> Vec<PathBuf> {
    names
        .iter()
        .map(|n| root().join("data/motions/cmu").join(format!("{n}.bvh.gz")))
        .collect()
}

async fn temp_db() -> (tempfile::TempDir, sqlx::SqlitePool) {
    let dir = tempfile::tempdir().unwrap();
    let url = format!("sqlite://{}", dir.path().join("lib.db").display());
    let pool = store::open(&url).await.unwrap();
    (dir, pool)
}

async fn count(pool: &sqlx::SqlitePool, table: &str) -> i64 {
    sqlx::query_scalar(&format!("SELECT COUNT(*) FROM {table}"))
        .fetch_one(pool)
        .await
        .unwrap()
}

fn fixture(name: &str) -> ClipSource {
    let path = root().join("tests/fixtures/motion").join(name);
    ClipSource {
        name: name.into(),
        bytes: std::fs::read(path).unwrap(),
        meta: Default::default(),
        reference: false,
    }
}

#[tokio::test(flavor = "multi_thread")]
async fn ingest_builds_a_strongly_connected_graph_of_close_poses() {
    let (_dir, pool) = temp_db().await;
    let sources = collect_sources(&bundled(&["60_05", "61_05", "55_02"])).unwrap();
    let params = GraphParams::default();
    let report = store::ingest(&pool, "default", sources, &params)
        .await
        .unwrap();
    let t = &report.totals;
    assert_eq!(t.clips, 3);
    assert!(t.units >= 20, "{t:?}");
    assert!(t.graph_nodes >= 5, "{t:?}");
    assert!(t.edges >= t.units / 2, "units have out-edges: {t:?}");
    assert_eq!(
        t.nodes_per_style.values().sum::<i64>(),
        t.graph_nodes,
        "every window counted under one style"
    );

    let lib = store::load_library(&pool, "default").await.unwrap();
    assert_eq!(lib.graph.nodes.len() as i64, t.graph_nodes);
    let unit_edges: usize = lib.graph.unit_edges.iter().map(Vec::len).sum();
    assert_eq!(unit_edges as i64, t.edges);
    let pairs: Vec<(usize, usize)> = lib
        .graph
        .edges
        .iter()
        .enumerate()
        .flat_map(|(a, es)| es.iter().map(move |e| (a, e.to)))
        .collect();
    assert!(
        largest_scc(lib.graph.nodes.len(), &pairs)
            .iter()
            .all(|&b| b),
        "the loaded graph is one SCC"
    );
    // What a short last segment shows of a window is measured on the window's first
    // units: the same features a window of just those units has.
    let by_units: std::collections::HashMap<&[usize], &dancegraph::graph::Node> = lib
        .graph
        .nodes
        .iter()
        .map(|n| (n.units.as_slice(), n))
        .collect();
    let mut compared = 0;
    for node in &lib.graph.nodes {
        assert_eq!(node.prefix_features.len(), node.units.len() - 1);
        for (k, prefix) in node.prefix_features.iter().enumerate() {
            assert_eq!(
                prefix.len(),
                37,
                "window {} prefix {}",
                node.window_id,
                k + 1
            );
            if let Some(shorter) = by_units.get(&node.units[..k + 1]) {
                for (a, b) in prefix.iter().zip(&shorter.features) {
                    assert!((a - b).abs() <= 1e-9 * b.abs().max(1.0), "{a} vs {b}");
                }
                compared += 1;
            }
        }
        assert_ne!(node.prefix_features.first(), Some(&node.features));
    }
    assert!(
        compared >= 10,
        "only {compared} prefixes have a window of their own"
    );
    for node in &lib.graph.nodes {
        assert_eq!(node.features.len(), 37);
        assert!([2, 4, 8].contains(&node.units.len()), "{:?}", node.units);
        assert_eq!(node.beats, 4 * node.units.len());
        // Consecutive units of a window are joined by a unit edge.
        for w in node.units.windows(2) {
            assert!(lib.graph.unit_edge(w[0], w[1]).is_some());
        }
    }

    // Transitions join poses that really are close: recompute one distance by FK.
    let plan = dancegraph::motion::fk::FkPlan::new(&lib.skeleton);
    let window = |clip: usize, frame: f64| -> Vec<[f64; 3]> {
        let c = &lib.clips[clip];
        let half = params.window_s * 0.5 * c.fps;
        let (mut pos, mut rot) = (Vec::new(), Vec::new());
        let mut out = Vec::new();
        for k in 0..params.window_samples {
            let t = -half + 2.0 * half * k as f64 / (params.window_samples - 1) as f64;
            let f = (frame + t).round().clamp(0.0, (c.frame_count - 1) as f64) as usize;
            plan.pose(c.frame(f), &mut pos, &mut rot);
            out.extend(
                pos.iter()
                    .map(|p| [p.x * lib.unit_m, p.y * lib.unit_m, p.z * lib.unit_m]),
            );
        }
        out
    };
    let mut transitions = 0;
    for (a, edges) in lib.graph.unit_edges.iter().enumerate() {
        for e in edges.iter().filter(|e| !e.natural) {
            let (ua, ub) = (&lib.graph.units[a], &lib.graph.units[e.to]);
            let (_, cost) =
                align_point_clouds(&window(ua.clip, ua.span().1), &window(ub.clip, ub.span().0));
            assert!(
                (cost.sqrt() - e.cost).abs() < 1e-3,
                "stored {} vs recomputed {}",
                e.cost,
                cost.sqrt()
            );
            let same_style = lib.clips[ua.clip].style == lib.clips[ub.clip].style;
            let limit = if same_style {
                params.max_rms_m
            } else {
                params.max_rms_other_group_m
            };
            assert!(e.cost <= limit + 1e-9, "{} over {limit}", e.cost);
            transitions += 1;
        }
    }
    assert!(transitions > 0, "clips of one style must meet somewhere");
}

/// Mark the library `default` as stored in graph layout `format`: loading it is refused,
/// opening it (`upgrade_graphs`, as the service does) re-analyses it. Returns it loaded.
async fn opened_as_layout(pool: &sqlx::SqlitePool, format: i64) -> store::Library {
    sqlx::query("UPDATE libraries SET graph_format = ?")
        .bind(format)
        .execute(pool)
        .await
        .unwrap();
    let err = store::load_library(pool, "default").await.unwrap_err();
    assert!(err.to_string().contains("older graph layout"), "{err}");
    assert_eq!(store::upgrade_graphs(pool).await.unwrap(), ["default"]);
    store::load_library(pool, "default").await.unwrap()
}

#[tokio::test(flavor = "multi_thread")]
async fn a_library_stored_without_window_prefixes_is_upgraded_when_opened() {
    let (_dir, pool) = temp_db().await;
    let sources = collect_sources(&bundled(&["60_05", "61_05"])).unwrap();
    store::ingest(&pool, "default", sources, &GraphParams::default())
        .await
        .unwrap();
    let fresh = store::load_library(&pool, "default").await.unwrap();
    // As a database from before the prefixes holds it.
    sqlx::query("UPDATE windows SET prefix_features = x''")
        .execute(&pool)
        .await
        .unwrap();
    let upgraded = opened_as_layout(&pool, 2).await;
    // The stored frames are analysed as they are (repaired and foot-locked once, at
    // ingest), so the upgraded graph is the one a fresh ingest builds.
    // (The frames are stored as f32, so sub-frame beat times move by up to 1e-3 frames.)
    let close_by = |a: &[f64], b: &[f64], tol: f64| {
        a.len() == b.len()
            && a.iter()
                .zip(b)
                .all(|(x, y)| (x - y).abs() <= tol * y.abs().max(1.0))
    };
    for (a, b) in upgraded.clips.iter().zip(&fresh.clips) {
        assert!(close_by(&a.beat_frames, &b.beat_frames, 1e-5), "{}", a.name);
        assert_eq!(a.accents.len(), b.accents.len(), "{}", a.name);
    }
    assert_eq!(upgraded.graph.nodes.len(), fresh.graph.nodes.len());
    // Speeds and accelerations magnify the f32 rounding: 1e-5 measured at most.
    let close = |a: &[f64], b: &[f64]| close_by(a, b, 1e-4);
    for (a, b) in upgraded.graph.nodes.iter().zip(&fresh.graph.nodes) {
        assert_eq!(a.units, b.units);
        assert!(close(&a.features, &b.features));
        assert_eq!(a.prefix_features.len(), b.prefix_features.len());
        for (p, q) in a.prefix_features.iter().zip(&b.prefix_features) {
            assert!(!p.is_empty() && close(p, q), "window {}", a.window_id);
        }
    }
    assert!(store::upgrade_graphs(&pool).await.unwrap().is_empty());
}

/// A database from before the accents kept their reach holds each clip's own-pace accents
/// only; opened, it is re-analysed and gets every minimum with its reach, as a fresh
/// ingest stores them.
#[tokio::test(flavor = "multi_thread")]
async fn a_library_stored_without_accent_reaches_is_upgraded_when_opened() {
    let (_dir, pool) = temp_db().await;
    let sources = collect_sources(&bundled(&["93_04", "61_05"])).unwrap();
    store::ingest(&pool, "default", sources, &GraphParams::default())
        .await
        .unwrap();
    let fresh = store::load_library(&pool, "default").await.unwrap();
    for c in &fresh.clips {
        let own: Vec<serde_json::Value> = c
            .accents
            .iter()
            .filter(|a| a.shows_at(1.0, c.fps))
            .map(|a| serde_json::json!({ "frame": a.frame, "weight": a.weight }))
            .collect();
        assert!(own.len() < c.accents.len(), "{}", c.name);
        sqlx::query("UPDATE clips SET accents_json = ? WHERE id = ?")
            .bind(serde_json::Value::from(own).to_string())
            .bind(c.id)
            .execute(&pool)
            .await
            .unwrap();
    }
    let upgraded = opened_as_layout(&pool, 3).await;
    // The stored frames are f32: a minimum's reach can move by a frame where two speeds
    // were within rounding of each other, and its sub-frame position by a little.
    for (a, b) in upgraded.clips.iter().zip(&fresh.clips) {
        assert_eq!(a.accents.len(), b.accents.len(), "{}", a.name);
        for (x, y) in a.accents.iter().zip(&b.accents) {
            assert!(
                (x.frame - y.frame).abs() <= 1e-3 + 1e-5 * y.frame
                    && (x.reach - y.reach).abs() <= 1.0 / a.fps + 1e-9,
                "{}: {x:?} against {y:?}",
                a.name
            );
        }
    }
    assert_eq!(upgraded.graph.nodes.len(), fresh.graph.nodes.len());
}

#[tokio::test(flavor = "multi_thread")]
async fn ingesting_twice_adds_nothing() {
    let (_dir, pool) = temp_db().await;
    let paths = bundled(&["60_05"]);
    let first = store::ingest(
        &pool,
        "default",
        collect_sources(&paths).unwrap(),
        &GraphParams::default(),
    )
    .await
    .unwrap();
    let again = store::ingest(
        &pool,
        "default",
        collect_sources(&paths).unwrap(),
        &GraphParams::default(),
    )
    .await
    .unwrap();
    assert_eq!(again.added.len(), 0);
    assert_eq!(again.already_present, vec!["60_05".to_string()]);
    assert_eq!(first.totals, again.totals);
    assert_eq!(count(&pool, "clips").await, 1);
}

#[tokio::test(flavor = "multi_thread")]
async fn a_bad_clip_fails_the_whole_ingest_and_leaves_the_database_as_it_was() {
    let (_dir, pool) = temp_db().await;
    store::ingest(
        &pool,
        "default",
        collect_sources(&bundled(&["61_05"])).unwrap(),
        &GraphParams::default(),
    )
    .await
    .unwrap();
    let before = (
        count(&pool, "clips").await,
        count(&pool, "segments").await,
        count(&pool, "edges").await,
    );
    let version_before = store::library_totals(&pool, "default")
        .await
        .unwrap()
        .version;

    let mut sources = collect_sources(&bundled(&["60_05"])).unwrap();
    let text = String::from_utf8(
        std::fs::read(root().join("tests/fixtures/motion/cmu_93_04.bvh.gz"))
            .map(|b| {
                let mut s = String::new();
                use std::io::Read;
                flate2::read::GzDecoder::new(&b[..])
                    .read_to_string(&mut s)
                    .unwrap();
                s.into_bytes()
            })
            .unwrap(),
    )
    .unwrap();
    let truncated = text[..text.len() * 2 / 3].to_string();
    sources.push(ClipSource {
        name: "truncated".into(),
        bytes: truncated.into_bytes(),
        meta: Default::default(),
        reference: false,
    });
    let err = store::ingest(&pool, "default", sources, &GraphParams::default())
        .await
        .unwrap_err();
    assert!(
        matches!(err, IngestError::Motion { ref name, .. } if name == "truncated"),
        "{err}"
    );
    let after = (
        count(&pool, "clips").await,
        count(&pool, "segments").await,
        count(&pool, "edges").await,
    );
    assert_eq!(before, after);
    assert_eq!(
        store::library_totals(&pool, "default")
            .await
            .unwrap()
            .version,
        version_before
    );
}

#[tokio::test(flavor = "multi_thread")]
async fn other_skeletons_are_refused_by_name_and_live_in_libraries_of_their_own() {
    let (_dir, pool) = temp_db().await;
    store::ingest(
        &pool,
        "default",
        collect_sources(&bundled(&["61_05"])).unwrap(),
        &GraphParams::default(),
    )
    .await
    .unwrap();
    let err = store::ingest(
        &pool,
        "default",
        vec![fixture("daz_salsa_61_01_first600.bvh.gz")],
        &GraphParams::default(),
    )
    .await
    .unwrap_err();
    let message = err.to_string();
    assert_eq!(err.code(), "topology_mismatch");
    assert!(
        message.contains("Hips") || message.contains("hip"),
        "names the joints that differ: {message}"
    );

    let bandai = store::ingest(
        &pool,
        "bandai",
        vec![fixture("bandai_dance_short_first450.bvh.gz")],
        &GraphParams::default(),
    )
    .await
    .unwrap();
    assert_eq!(bandai.totals.clips, 1);
    assert_eq!(
        store::library_totals(&pool, "default").await.unwrap().clips,
        1
    );
}

#[test]
fn the_ingest_command_prints_totals_and_refuses_bad_input_in_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let db = format!("sqlite://{}", dir.path().join("cli.db").display());
    let exe = env!("CARGO_BIN_EXE_dancegraph");
    let out = std::process::Command::new(exe)
        .args(["ingest", "--database", &db, "--json"])
        .arg(bundled(&["61_12"])[0].as_os_str())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in ["clips", "units", "edges", "graph_nodes"] {
        assert!(v[key].is_number(), "{key} in {v}");
    }
    assert_eq!(v["clips"], 1);
    // One salsa clip: every graph node is salsa.
    assert_eq!(v["nodes_per_style"]["salsa"], v["graph_nodes"]);

    let bad = dir.path().join("not.bvh");
    std::fs::write(&bad, b"RIFF....WAVEfmt ").unwrap();
    for arg in [bad.as_path(), Path::new("missing.bvh")] {
        let out = std::process::Command::new(exe)
            .args(["ingest", "--database", &db])
            .arg(arg)
            .output()
            .unwrap();
        assert!(!out.status.success());
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(err.trim().lines().count(), 1, "one line: {err}");
        assert!(err.starts_with("error: "), "{err}");
    }
}
