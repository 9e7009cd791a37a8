//! `dancegraph ingest PATH...`: add exactly the clips named to a library.

use std::path::PathBuf;

use super::common::{runtime, spinner, DatabaseArgs};
use crate::graph::GraphParams;
use crate::store;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// BVH files (.bvh or .bvh.gz) or folders of them.
    #[arg(required = true)]
    pub paths: Vec<PathBuf>,
    #[command(flatten)]
    pub db: DatabaseArgs,
    /// Print the library's totals as JSON.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let bar = spinner("reading clips");
    let sources = store::sources::collect_sources(&args.paths)?;
    bar.set_message(format!(
        "analysing {} clips and building the motion graph",
        sources.len()
    ));
    let report = runtime()?.block_on(async {
        let pool = store::open(&args.db.database).await?;
        let report =
            store::ingest(&pool, &args.db.library, sources, &GraphParams::default()).await?;
        pool.close().await;
        anyhow::Ok(report)
    })?;
    bar.finish_and_clear();
    let t = &report.totals;
    if args.json {
        println!(
            "{}",
            serde_json::json!({ "clips": t.clips, "units": t.units, "nodes_per_style": t.nodes_per_style, "edges": t.edges,
                "graph_nodes": t.graph_nodes, "library": report.library, "version": t.version,
                "added": report.added, "already_present": report.already_present,
                "without_units": report.without_segments, "repairs": report.repairs,
                "jerky_units": report.jerky_units })
        );
    } else {
        println!(
            "library `{}`: added {} clip(s), {} already present; now {} clips, {} units, \
             {} unit edges (mean out-degree {:.1}), {} windows in the graph {:?}",
            report.library,
            report.added.len(),
            report.already_present.len(),
            t.clips,
            t.units,
            t.edges,
            if t.units > 0 {
                t.edges as f64 / t.units as f64
            } else {
                0.0
            },
            t.graph_nodes,
            t.nodes_per_style
        );
    }
    Ok(())
}
