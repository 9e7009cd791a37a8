//! `dancegraph bench`: time the pipeline's stages in this build (use `--release`).

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context;

use super::common::runtime;
use crate::generate::{GenerateOptions, Strategy};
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
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let dir = tempfile_dir()?;
    let url = format!("sqlite://{}", dir.join("bench.db").display());
    let rt = runtime()?;
    let sources = store::sources::collect_sources(&[crate::config::bundled_library_dir()])?;
    let t = Instant::now();
    let (report, library, load_s) = rt.block_on(async {
        let pool = store::open(&url).await?;
        let report = store::ingest(&pool, "default", sources, &GraphParams::default()).await?;
        let t = Instant::now();
        let library = store::load_library(&pool, "default").await?;
        let load_s = t.elapsed().as_secs_f64();
        pool.close().await;
        anyhow::Ok((report, library, load_s))
    })?;
    let ingest_s = t.elapsed().as_secs_f64();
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
    for path in &args.music {
        let bytes =
            std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
        for strategy in [Strategy::Matched, Strategy::Random] {
            let opts = GenerateOptions {
                strategy,
                ..GenerateOptions::default()
            };
            let mut times = Vec::new();
            let mut report = String::new();
            for _ in 0..args.repeat.max(1) {
                let t = Instant::now();
                let g = crate::generate::generate(&library, &bytes, &opts, &mut |_, _| true)?;
                times.push(t.elapsed().as_secs_f64());
                report = g.report;
            }
            let report: serde_json::Value = serde_json::from_str(&report)?;
            let duration = report["duration_s"].as_f64().unwrap_or(0.0);
            let secs = median(times);
            results["generate"]
                .as_array_mut()
                .expect("array")
                .push(serde_json::json!({
                    "music": path.file_name().map(|n| n.to_string_lossy().to_string()),
                    "strategy": strategy, "duration_s": duration, "seconds": secs,
                    "real_time_factor": duration / secs, "timings_ms": report["timings_ms"],
                }));
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    if args.json {
        println!("{}", serde_json::to_string_pretty(&results)?);
    } else {
        let i = &results["ingest"];
        println!(
            "ingest: {} clips ({:.1} min of mocap) in {:.2} s = {:.2} s per mocap minute; {} nodes, {} edges",
            i["clips"], mocap_minutes, ingest_s, ingest_s / mocap_minutes, i["graph_nodes"], i["edges"]
        );
        println!("ingest stages (ms): {}", i["timings_ms"]);
        println!("library load: {:.1} ms", load_s * 1e3);
        for g in results["generate"].as_array().expect("array") {
            println!(
                "generate {} ({}): {:.1} s of music in {:.3} s ({:.0}x real time) {}",
                g["music"],
                g["strategy"],
                g["duration_s"].as_f64().unwrap_or(0.0),
                g["seconds"].as_f64().unwrap_or(0.0),
                g["real_time_factor"].as_f64().unwrap_or(0.0),
                g["timings_ms"]
            );
        }
    }
    Ok(())
}

fn tempfile_dir() -> anyhow::Result<PathBuf> {
    let dir = std::env::temp_dir().join(format!("dancegraph-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    Ok(dir)
}
