//! `dancegraph analyze-music`.

use std::path::PathBuf;

use crate::music::{self, Limits};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Audio file (WAV, FLAC, MP3, Ogg Vorbis, Opus in Ogg or WebM, AAC/ALAC in MP4); the format is read from its content.
    pub file: PathBuf,
    /// Print the full analysis as JSON.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let a = music::analyze_file(&args.file, &Limits::default())
        .map_err(|e| anyhow::anyhow!("{}: {e} [{}]", args.file.display(), e.code()))?;
    if args.json {
        println!("{}", serde_json::to_string(&a)?);
        return Ok(());
    }
    println!(
        "{}: {:.1} s, {:.1} BPM, {} beats, {} segments of {} beats",
        args.file.display(),
        a.duration_s,
        a.tempo_bpm,
        a.beats_s.len(),
        a.segments.len(),
        music::BEATS_PER_SEGMENT
    );
    for [from, to] in &a.pauses_s {
        println!("pause: silent {from:.1}-{to:.1} s, the dance holds still");
    }
    if let Some(last) = a.segments.last() {
        if last.beat_count < music::BEATS_PER_SEGMENT {
            println!(
                "last segment: {} beats, {:.1}-{:.1} s",
                last.beat_count, last.start_s, last.end_s
            );
        }
    }
    Ok(())
}
