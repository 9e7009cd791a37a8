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
    /// Score the beat measures against these beats instead of the ones this service tracks
    /// (another beat tracker's, or annotations): times in seconds, one per line or separated
    /// by commas or spaces (`#` starts a comment), or a JSON array. Every other measure keeps
    /// the service's own 16-beat segments.
    #[arg(long)]
    pub beats: Option<PathBuf>,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

/// Largest beats file read (a beat list of a 3-hour song at 300 BPM is about 0.5 MB).
const MAX_BEATS_FILE: u64 = 4 << 20;

/// Beat times from text: a JSON array of numbers, or numbers separated by whitespace or
/// commas with `#` comments. They must be finite, non-negative and strictly increasing,
/// and at least two (the chance level needs a beat period).
pub fn parse_beats(text: &str) -> anyhow::Result<Vec<f64>> {
    let beats: Vec<f64> = if text.trim_start().starts_with('[') {
        serde_json::from_str(text).context("not a JSON array of beat times in seconds")?
    } else {
        text.lines()
            .map(|l| l.split('#').next().unwrap_or(""))
            .flat_map(|l| l.split(|c: char| c == ',' || c.is_whitespace()))
            .filter(|t| !t.is_empty())
            .enumerate()
            .map(|(i, t)| {
                t.parse::<f64>()
                    .with_context(|| format!("beat {}: {t:?} is not a number of seconds", i + 1))
            })
            .collect::<anyhow::Result<_>>()?
    };
    if let Some(i) = beats.iter().position(|b| !b.is_finite() || *b < 0.0) {
        anyhow::bail!("beat {}: {} is not a time in seconds", i + 1, beats[i]);
    }
    if let Some(i) = beats.windows(2).position(|w| w[1] <= w[0]) {
        anyhow::bail!(
            "beat {}: {} does not come after {} (beats must be strictly increasing)",
            i + 2,
            beats[i + 1],
            beats[i]
        );
    }
    if beats.len() < 2 {
        anyhow::bail!("{} beats: at least two are needed", beats.len());
    }
    Ok(beats)
}

fn beats_of(path: &std::path::Path) -> anyhow::Result<Vec<f64>> {
    let bytes = crate::store::sources::read_capped(path, MAX_BEATS_FILE)?;
    let text = std::str::from_utf8(&bytes)
        .with_context(|| format!("{}: not a text file", path.display()))?;
    parse_beats(text).with_context(|| path.display().to_string())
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

/// Every measure of the dance in `args` (what `run` prints).
pub fn evaluation_of(args: &Args) -> anyhow::Result<evaluation::Evaluation> {
    let limits = Limits::default();
    let bytes = crate::store::sources::read_capped(&args.music, limits.max_bytes as u64)?;
    let audio =
        music::decode_mono(&bytes, &limits).with_context(|| args.music.display().to_string())?;
    let mut music =
        music::analyze_samples(&audio).with_context(|| args.music.display().to_string())?;
    if let Some(path) = &args.beats {
        // Only the beat measures read `beats_s`; the segments stay the service's own.
        music.beats_s = beats_of(path)?;
    }
    let clip =
        crate::motion::load_file(&args.bvh).with_context(|| args.bvh.display().to_string())?;
    let seams = seams_of(args.report.as_ref())?;
    evaluation::evaluate(&music, Some(&audio), &clip, &seams)
        .with_context(|| args.bvh.display().to_string())
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let e = evaluation_of(&args)?;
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
        "BAS (AIST++), motion beats stamped at the start of their frame step {:.3}, chance {:.3}, excess {:+.3}",
        b.bas_aist_early, b.bas_aist_early_chance, b.bas_aist_early_excess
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
         energy r {} ({} over the whole 16-beat segments)",
        opt(e.ssm_correlation, 3),
        opt(e.structure.as_ref().map(|s| s.r), 3),
        opt(e.structure.as_ref().map(|s| s.mantel_p), 3),
        opt(e.energy_correlation, 3),
        opt(e.energy_correlation_full, 3)
    );
    println!(
        "seam jump ratio {}; jerk ratio {:.1}; foot skating {:.3}",
        opt(e.seam_jump_ratio, 2),
        e.jerk_ratio,
        e.foot_skating.ratio
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::parse_beats;

    #[test]
    fn beats_are_read_from_lines_lists_and_json() {
        assert_eq!(
            parse_beats("0.5\n1.0\n# end\n1.5\n").unwrap(),
            [0.5, 1.0, 1.5]
        );
        assert_eq!(parse_beats("0.5, 1.0 1.5").unwrap(), [0.5, 1.0, 1.5]);
        assert_eq!(parse_beats("0.5 # first\n1\n").unwrap(), [0.5, 1.0]);
        assert_eq!(parse_beats(" [0.25, 0.75]").unwrap(), [0.25, 0.75]);
    }

    #[test]
    fn bad_beats_are_refused_with_the_beat_named() {
        let err = |t: &str| format!("{:#}", parse_beats(t).unwrap_err());
        assert!(
            err("0.5\n1.0\nabc\n").contains("beat 3"),
            "{}",
            err("0.5\n1.0\nabc\n")
        );
        assert!(
            err("0.5 1.5 1.0").contains("beat 3"),
            "{}",
            err("0.5 1.5 1.0")
        );
        assert!(err("0.5 0.5").contains("strictly increasing"));
        assert!(err("-1 2").contains("beat 1"));
        assert!(err("1 inf").contains("beat 2"));
        assert!(err("1.0").contains("at least two"));
        assert!(err("").contains("at least two"));
        assert!(err("[1, \"x\"]").contains("JSON"));
    }
}
