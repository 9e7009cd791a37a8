//! `dancegraph bench`: time the pipeline's stages in this build (use `--release`).

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context;

use super::common::runtime;
use crate::generate::{GenerateOptions, OutputFormat, Strategy};
use crate::graph::GraphParams;
use crate::store;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Music files to generate dances for (each timed per strategy).
    pub music: Vec<PathBuf>,
    /// Repetitions of each generation (the median is reported).
    #[arg(long, default_value_t = 3)]
    pub repeat: usize,
    /// Print the results as JSON.
    #[arg(long)]
    pub json: bool,
    /// Also time the dance put on this rig (BVH or glTF; joint names must fit a preset).
    #[arg(long)]
    pub rig: Option<PathBuf>,
}

/// Per-stage median over the repetitions' reports.
fn median_timings(reports: &[serde_json::Value]) -> serde_json::Value {
    let mut stages: std::collections::BTreeMap<String, Vec<f64>> = Default::default();
    for r in reports {
        if let Some(t) = r["timings_ms"].as_object() {
            for (k, v) in t {
                stages.entry(k.clone()).or_default().extend(v.as_f64());
            }
        }
    }
    stages
        .into_iter()
        .map(|(k, v)| (k, serde_json::json!(median(v))))
        .collect::<serde_json::Map<_, _>>()
        .into()
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let dir = tempfile_dir()?;
    let url = format!("sqlite://{}", dir.join("bench.db").display());
    let (report, library, ingest_s, load_s) = ingest_bundled(&url)?;
    let mocap_minutes = library
        .clips
        .iter()
        .map(|c| c.frame_count as f64 / c.fps)
        .sum::<f64>()
        / 60.0;
    let mut results = serde_json::json!({
        "ingest": {
            "clips": report.totals.clips, "units": report.totals.units, "nodes_per_style": report.totals.nodes_per_style,
            "graph_nodes": report.totals.graph_nodes, "edges": report.totals.edges,
            "mocap_minutes": mocap_minutes, "seconds": ingest_s,
            "seconds_per_mocap_minute": ingest_s / mocap_minutes,
            "timings_ms": report.timings_ms,
        },
        "library_load_seconds": load_s,
        "generate": [],
    });
    let rig = match &args.rig {
        Some(p) => {
            let bytes = std::fs::read(p).with_context(|| format!("cannot read {}", p.display()))?;
            Some(crate::rig::Rig::from_bytes(
                "bench",
                &bytes,
                &Default::default(),
            )?)
        }
        None => None,
    };
    let mut runs = vec![(Strategy::Matched, None), (Strategy::Random, None)];
    if rig.is_some() {
        runs.push((Strategy::Matched, rig));
    }
    for path in &args.music {
        let bytes =
            std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
        for (strategy, rig) in &runs {
            let opts = GenerateOptions {
                strategy: *strategy,
                rig: rig.clone(),
                ..GenerateOptions::default()
            };
            let mut timed = time_generation(&library, &bytes, &opts, args.repeat)?;
            timed["music"] =
                serde_json::json!(path.file_name().map(|n| n.to_string_lossy().to_string()));
            results["generate"]
                .as_array_mut()
                .expect("array")
                .push(timed);
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    if args.json {
        println!("{}", serde_json::to_string_pretty(&results)?);
    } else {
        print_results(&results);
    }
    Ok(())
}

/// Ingest the bundled library into a fresh database at `url`: the ingest report, the
/// loaded library, and the seconds ingesting (with loading) and loading took.
fn ingest_bundled(url: &str) -> anyhow::Result<(store::IngestReport, store::Library, f64, f64)> {
    let rt = runtime()?;
    let sources = store::sources::collect_sources(&[crate::config::bundled_library_dir()])?;
    let t = Instant::now();
    let (report, library, load_s) = rt.block_on(async {
        let pool = store::open(url).await?;
        let report = store::ingest(&pool, "default", sources, &GraphParams::default()).await?;
        let t = Instant::now();
        let library = store::load_library(&pool, "default").await?;
        let load_s = t.elapsed().as_secs_f64();
        pool.close().await;
        anyhow::Ok((report, library, load_s))
    })?;
    Ok((report, library, t.elapsed().as_secs_f64(), load_s))
}

/// One strategy on one song, `repeat` times: the median wall time and stage timings, the
/// output sizes, and each writer's share of the pipeline.
fn time_generation(
    library: &store::Library,
    bytes: &[u8],
    opts: &GenerateOptions,
    repeat: usize,
) -> anyhow::Result<serde_json::Value> {
    let mut times = Vec::new();
    let mut reports = Vec::new();
    let mut sizes = serde_json::Map::new();
    // Each format's cost as a user asking for that format alone pays it: the same
    // generation with one writer, so no other writer shares the cores with it (the run
    // with every format, the server's, gives `all`).
    let mut alone: std::collections::BTreeMap<&str, Vec<f64>> = Default::default();
    for _ in 0..repeat.max(1) {
        let t = Instant::now();
        let g = crate::generate::generate(library, bytes, opts, &mut |_, _| true)?;
        times.push(t.elapsed().as_secs_f64());
        reports.push(serde_json::from_str::<serde_json::Value>(&g.report)?);
        sizes = output_sizes(&g.outputs);
        for format in OutputFormat::ALL {
            let g =
                crate::generate::generate_formats(library, bytes, opts, &[format], &mut |_, _| {
                    true
                })?;
            let r: serde_json::Value = serde_json::from_str(&g.report)?;
            let share = output_shares(&r["timings_ms"]);
            alone
                .entry(format.name())
                .or_default()
                .extend(share.get(format.name()).and_then(|v| v.as_f64()));
        }
    }
    let mut shares = output_shares(&median_timings(&reports));
    shares.retain(|k, _| k == "all");
    for (format, v) in alone {
        shares.insert(format.to_string(), serde_json::json!(median(v)));
    }
    let mut report = reports.last().cloned().unwrap_or_default();
    report["timings_ms"] = median_timings(&reports);
    let duration = report["duration_s"].as_f64().unwrap_or(0.0);
    let secs = median(times);
    Ok(serde_json::json!({
        "strategy": opts.strategy, "rig": opts.rig.as_ref().map(|r| r.skeleton.joints.len()),
        "duration_s": duration, "seconds": secs,
        "real_time_factor": duration / secs, "timings_ms": report["timings_ms"],
        "output_bytes": sizes,
        "output_share": shares,
    }))
}

fn print_results(results: &serde_json::Value) {
    let i = &results["ingest"];
    let f = |v: &serde_json::Value| v.as_f64().unwrap_or(0.0);
    println!(
        "ingest: {} clips ({:.1} min of mocap) in {:.2} s = {:.2} s per mocap minute; {} nodes, {} edges",
        i["clips"], f(&i["mocap_minutes"]), f(&i["seconds"]), f(&i["seconds_per_mocap_minute"]), i["graph_nodes"], i["edges"]
    );
    println!("ingest stages (ms): {}", i["timings_ms"]);
    println!(
        "library load: {:.1} ms",
        f(&results["library_load_seconds"]) * 1e3
    );
    for g in results["generate"].as_array().expect("array") {
        println!(
            "generate {} ({}, rig joints {}): {:.1} s of music in {:.3} s ({:.0}x real time) {}; \
             output bytes [raw, gzip] {}; output time / rest of the pipeline {}",
            g["music"],
            g["strategy"],
            g["rig"],
            f(&g["duration_s"]),
            f(&g["seconds"]),
            f(&g["real_time_factor"]),
            g["timings_ms"],
            g["output_bytes"],
            g["output_share"]
        );
    }
}

/// Each writer's time (`output_<format>`) over the rest of the pipeline measured in the
/// same generation (every stage that is not a writer: analysis, matching, synthesis and,
/// with a rig, retargeting): what writing that format adds to the end-to-end time; and
/// `all`, the wall time of every writer together (they run side by side).
fn output_shares(timings_ms: &serde_json::Value) -> serde_json::Map<String, serde_json::Value> {
    let Some(stages) = timings_ms.as_object() else {
        return Default::default();
    };
    let rest: f64 = stages
        .iter()
        .filter(|(k, _)| *k != "output" && !k.starts_with("output_"))
        .filter_map(|(_, v)| v.as_f64())
        .sum();
    stages
        .iter()
        .filter_map(|(k, v)| {
            let name = if k == "output" {
                "all"
            } else {
                k.strip_prefix("output_")?
            };
            Some((name, v.as_f64()?))
        })
        .map(|(format, ms)| (format.to_string(), serde_json::json!(ms / rest.max(1e-9))))
        .collect()
}

/// Bytes of each output, raw and gzipped (default level), as `[raw, gzip]`.
fn output_sizes(
    outputs: &[(crate::generate::OutputFormat, Vec<u8>)],
) -> serde_json::Map<String, serde_json::Value> {
    use std::io::Write;
    outputs
        .iter()
        .map(|(f, body)| {
            let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
            let gz_len = gz
                .write_all(body)
                .and_then(|_| gz.finish())
                .map_or(0, |v| v.len());
            (
                f.name().to_string(),
                serde_json::json!([body.len(), gz_len]),
            )
        })
        .collect()
}

fn tempfile_dir() -> anyhow::Result<PathBuf> {
    let dir = std::env::temp_dir().join(format!("dancegraph-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    Ok(dir)
}
