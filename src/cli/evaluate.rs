//! `dancegraph evaluate --music FILE --bvh FILE`: objective measures of a dance.

use std::path::PathBuf;

use anyhow::Context;

use crate::evaluation;
use crate::music::{self, Limits};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The music the dance was made for.
    #[arg(long)]
    pub music: PathBuf,
    /// The dance (BVH).
    #[arg(long)]
    pub bvh: PathBuf,
    /// The match report of `generate --report`, for the seam measures.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

fn seams_of(report: Option<&PathBuf>) -> anyhow::Result<Vec<f64>> {
    let Some(path) = report else {
        return Ok(Vec::new());
    };
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let v: serde_json::Value = serde_json::from_str(&text)
        .with_context(|| format!("{}: not a JSON report", path.display()))?;
    Ok(v["seams_s"]
        .as_array()
        .map(|a| a.iter().filter_map(|x| x.as_f64()).collect())
        .unwrap_or_default())
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map_or("n/a".into(), |r| format!("{r:.digits$}"))
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let limits = Limits::default();
    let bytes = crate::store::sources::read_capped(&args.music, limits.max_bytes as u64)?;
    let audio =
        music::decode_mono(&bytes, &limits).with_context(|| args.music.display().to_string())?;
    let music = music::analyze_samples(&audio).with_context(|| args.music.display().to_string())?;
    let clip =
        crate::motion::load_file(&args.bvh).with_context(|| args.bvh.display().to_string())?;
    let seams = seams_of(args.report.as_ref())?;
    let e = evaluation::evaluate(&music, Some(&audio), &clip, &seams)
        .with_context(|| args.bvh.display().to_string())?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&e)?);
        return Ok(());
    }
    let b = &e.beats;
    println!(
        "BAS (AIST++) {:.3}, chance {:.3} (mean over {} phase shifts), excess {:+.3}, worst case {:.3}",
        b.bas_aist,
        b.bas_aist_chance,
        evaluation::beats::CHANCE_SHIFTS,
        b.bas_aist_excess,
        b.bas_aist_worst_case
    );
    println!(
        "BAS (Bailando) {:.3}, chance {:.3}, excess {:+.3}; phase concentration {:.3} at phase {:.2}",
        b.bas_bailando,
        b.bas_bailando_chance,
        b.bas_bailando_excess,
        b.phase_concentration,
        b.mean_phase
    );
    println!(
        "SSM correlation (37 features) {}; structure on other descriptors {} (Mantel p {}); \
         energy r {}",
        opt(e.ssm_correlation, 3),
        opt(e.structure.as_ref().map(|s| s.r), 3),
        opt(e.structure.as_ref().map(|s| s.mantel_p), 3),
        opt(e.energy_correlation, 3)
    );
    println!(
        "seam jump ratio {}; jerk ratio {:.1}; foot skating {:.3}",
        opt(e.seam_jump_ratio, 2),
        e.jerk_ratio,
        e.foot_skating.ratio
    );
    Ok(())
}
