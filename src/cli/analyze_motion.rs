//! `dancegraph analyze-motion`: motion beats, accents, tempo, units, and 16-beat segments with
//! their 37 features.

use crate::motion::{analyze, feature_names, load_file, AnalysisOptions};
use anyhow::Context;
use std::path::PathBuf;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// BVH file (.bvh or .bvh.gz).
    pub file: PathBuf,
    /// Print the analysis as JSON.
    #[arg(long)]
    pub json: bool,
    /// Frames to drop at the start.
    #[arg(long, default_value_t = 0)]
    pub trim_start: usize,
    /// Frame rate to use instead of the file's header.
    #[arg(long)]
    pub fps: Option<f64>,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let clip = load_file(&args.file).with_context(|| format!("{}", args.file.display()))?;
    let opts = AnalysisOptions {
        trim_start: args.trim_start,
        fps_override: args.fps,
        ..AnalysisOptions::default()
    };
    let a = analyze(&clip, &opts).with_context(|| format!("{}", args.file.display()))?;
    // The accents at the clip's own pace; `a.accents` also holds the minima it shows
    // only when played slower.
    let own = crate::motion::accents::own_pace(&a.accents, a.fps);
    let segs = crate::motion::analysis::segments(&clip, &a, 16, 4)
        .with_context(|| format!("{}", args.file.display()))?;
    if args.json {
        let segments: Vec<_> = segs
            .iter()
            .map(|s| {
                serde_json::json!({
                    "start_s": s.start_s,
                    "end_s": s.end_s,
                    "start_frame": s.start_frame,
                    "end_frame": s.end_frame,
                    "features": s.features,
                })
            })
            .collect();
        let out = serde_json::json!({
            "frames": a.frames,
            "fps": a.fps,
            "duration_s": a.duration_s,
            "joints": a.joints,
            "height_m": a.height_m,
            "unit_m": a.unit_m,
            "tempo_bpm": a.tempo_bpm,
            "motion_beats_s": a.motion_beats_s,
            "accents_s": own.iter().map(|x| x.frame / a.fps).collect::<Vec<_>>(),
            "accent_weights": own.iter().map(|x| x.weight).collect::<Vec<_>>(),
            // Every stored minimum and how far it is strict, seconds: what the clip shows
            // played slower than its own pace (docs/motion-features.md, "Accents").
            "minima_s": a.accents.iter().map(|x| x.frame / a.fps).collect::<Vec<_>>(),
            "minima_reach_s": a.accents.iter().map(|x| x.reach).collect::<Vec<_>>(),
            "units": a.units.len(),
            "feature_names": feature_names().to_vec(),
            "segments": segments,
        });
        println!("{}", serde_json::to_string(&out)?);
    } else {
        println!("{}", args.file.display());
        println!(
            "  {} frames at {:.2} fps ({:.1} s), {} joints, height {:.2} m",
            a.frames, a.fps, a.duration_s, a.joints, a.height_m
        );
        println!(
            "  motion tempo {:.1} BPM, {} motion beats, {} accents ({} at 0.67x), {} units of {} \
             beats, {} segments of 16 beats",
            a.tempo_bpm,
            a.motion_beats_s.len(),
            own.len(),
            a.accents.iter().filter(|x| x.shows_at(0.67, a.fps)).count(),
            a.units.len(),
            opts.beats_per_unit,
            segs.len()
        );
    }
    Ok(())
}
