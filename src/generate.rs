//! Music in, dance out: the whole pipeline behind `dancegraph generate` and the
//! server's jobs.

use serde::{Deserialize, Serialize};

pub use crate::matching::Strategy;

pub use crate::output::OutputFormat;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GenerateOptions {
    pub strategy: Strategy,
    pub seed: u64,
    pub fps: f64,
    /// The format `GET /jobs/{id}/result` answers with by default.
    pub format: OutputFormat,
    /// Set to stop the run: checked inside decoding, the search and synthesis.
    #[serde(skip)]
    pub cancel: crate::cancel::Cancel,
    /// Dance only in this style of the library (`None`: any).
    #[serde(default)]
    pub style: Option<String>,
    /// Put the dance on this character instead of the library's skeleton.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rig: Option<crate::rig::Rig>,
}

impl Default for GenerateOptions {
    fn default() -> Self {
        Self {
            strategy: Strategy::Matched,
            seed: 0,
            fps: 30.0,
            format: OutputFormat::Bvh,
            cancel: Default::default(),
            style: None,
            rig: None,
        }
    }
}

use std::time::Instant;

use crate::error_code::ErrorCode;
use crate::music::MusicAnalysis;
use crate::store::Library;
use crate::synthesis::{synthesize, DanceSegment, SynthesisOptions};

/// The accents of every clip `segments` play, as `rig` shows them, over the frames they
/// play (clips not played: `None`).
fn accents_on_rig(
    library: &Library,
    segments: &[DanceSegment],
    rig: &crate::rig::Rig,
) -> Result<Vec<Option<Vec<crate::motion::Accent>>>, GenerateError> {
    use rayon::prelude::*;
    let graph = &library.graph;
    let mut ranges: Vec<Vec<(usize, usize)>> = vec![Vec::new(); library.clips.len()];
    for seg in segments {
        for &u in &graph.nodes[seg.node].units {
            let unit = &graph.units[u];
            let (a, b) = unit.span();
            ranges[unit.clip].push((a.floor().max(0.0) as usize, b.ceil().max(0.0) as usize));
        }
    }
    let figure = crate::output::Figure::library(library);
    let roles = crate::rig::retarget::library_roles(&library.skeleton)?;
    ranges
        .into_par_iter()
        .enumerate()
        .map(|(c, r)| {
            if r.is_empty() {
                return Ok(None);
            }
            let merged = crate::motion::glitch::merge_spans(r, 0);
            crate::rig::accents::clip_accents_on_rig(
                &figure,
                &roles,
                &library.clips[c],
                &merged,
                rig,
            )
            .map(Some)
            .map_err(GenerateError::from)
        })
        .collect()
}

/// A finished dance, rendered in each format asked for, plus the match report.
#[derive(Debug, Clone)]
pub struct Generated {
    /// The files, keyed by format (docs/output-formats.md).
    pub outputs: Vec<(OutputFormat, Vec<u8>)>,
    /// The match report (`--report`), serialised JSON.
    pub report: String,
    /// Things the client should know about a run that still succeeded.
    pub warnings: Vec<String>,
}

impl Generated {
    pub fn output(&self, format: OutputFormat) -> Option<&[u8]> {
        self.outputs
            .iter()
            .find(|(f, _)| *f == format)
            .map(|(_, b)| b.as_slice())
    }

    /// A text output (`None` for glb).
    pub fn text(&self, format: OutputFormat) -> Option<&str> {
        self.output(format)
            .and_then(|b| std::str::from_utf8(b).ok())
    }
}

#[derive(Debug, thiserror::Error)]
pub enum GenerateError {
    #[error(transparent)]
    Music(#[from] crate::music::MusicError),
    #[error("invalid option: {0}")]
    InvalidOption(String),
    #[error("the motion library has no graph to walk")]
    EmptyGraph,
    #[error(transparent)]
    Match(#[from] crate::matching::MatchError),
    #[error(transparent)]
    Synthesis(#[from] crate::synthesis::SynthesisError),
    #[error(transparent)]
    Rig(#[from] crate::rig::RigError),
    #[error("cancelled")]
    Cancelled,
    #[error("internal error: {0}")]
    Internal(String),
}

impl GenerateError {
    pub fn code(&self) -> ErrorCode {
        use crate::synthesis::SynthesisError;
        match self {
            GenerateError::Music(e) => e.code(),
            GenerateError::InvalidOption(_) => ErrorCode::InvalidOption,
            GenerateError::Match(e) => e.code(),
            GenerateError::Synthesis(SynthesisError::BadFps(_)) => ErrorCode::InvalidOption,
            GenerateError::Synthesis(SynthesisError::Cancelled(_)) => ErrorCode::Cancelled,
            GenerateError::Synthesis(_) => ErrorCode::InternalError,
            GenerateError::EmptyGraph => ErrorCode::EmptyLibrary,
            GenerateError::Cancelled => ErrorCode::Cancelled,
            GenerateError::Internal(_) => ErrorCode::InternalError,
            GenerateError::Rig(e) => e.code(),
        }
    }
}

/// Progress callback: stage name and overall progress in 0..=1. Returning
/// `false` asks the pipeline to stop (the job was cancelled).
pub type Progress<'a> = &'a mut dyn FnMut(&str, f64) -> bool;

/// The style option as given by a user: `any` (or nothing) means every style.
pub fn style_option(s: &str) -> Option<String> {
    let s = s.trim();
    (!s.is_empty() && !s.eq_ignore_ascii_case("any")).then(|| s.to_ascii_lowercase())
}

/// Weight of the correlation deviation inside the search against the SSM term
/// (`matching::MatchOptions::correlation_weight`). A setting: docs/matching.md says what it
/// means on the two normalised scales; docs/evaluation.md measures what it does.
pub const CORRELATION_WEIGHT: f64 = 2.0;
/// Weight of the off-beat term inside the search and step 2
/// (`matching::MatchOptions::beat_weight`): the same as the correlation term's, so a path
/// whose every accent falls between the beats costs what a mean deviation of one standard
/// deviation on every correlation pair costs (docs/matching.md).
pub const BEAT_WEIGHT: f64 = CORRELATION_WEIGHT;
/// Weight of the style prior (`matching::MatchOptions::style_weight`): per segment, a
/// window of a style with `e` times the windows of the song's smallest style costs
/// `STYLE_WEIGHT · ln e`, so that how much of a style the library holds does not decide the
/// dance's style (docs/matching.md, "Style prior"; docs/evaluation.md measures it).
pub const STYLE_WEIGHT: f64 = 0.75;
/// Weight of the energy-inside-a-segment term (`matching::profile`): one correlation
/// pair's worth (the default model has four), so that a window whose speed rises and
/// falls against the music's bars by one spread on every bar costs what a deviation of
/// one standard deviation on one pair does.
pub const PROFILE_WEIGHT: f64 = CORRELATION_WEIGHT / 4.0;
/// Beam of the search: wide, with at most two states per last window, so that the
/// states kept differ in the window they end on (both terms need choice).
pub const BEAM_WIDTH: usize = 1000;
pub const PER_NODE: usize = 2;
/// Step-2 candidates differ from each other in at least this share of segments.
pub const CANDIDATE_DIVERSITY: f64 = 0.2;

/// The dance's segments: one per music segment, each with its 16 beats and where the next
/// one starts (past the song's last beat the median beat period goes on), and the beats'
/// strengths.
pub fn dance_segments(music: &MusicAnalysis) -> Vec<(Vec<f64>, Vec<f64>)> {
    let beats = &music.beats_s;
    let period = {
        let mut p: Vec<f64> = beats.windows(2).map(|w| w[1] - w[0]).collect();
        p.sort_by(f64::total_cmp);
        p.get(p.len() / 2).copied().unwrap_or(0.5)
    };
    let at = |i: usize| -> f64 {
        match beats.get(i) {
            Some(&b) => b,
            None => beats.last().copied().unwrap_or(0.0) + (i + 1 - beats.len()) as f64 * period,
        }
    };
    music
        .segments
        .iter()
        .map(|seg| {
            let times: Vec<f64> = (seg.first_beat..=seg.first_beat + 16).map(at).collect();
            let strengths: Vec<f64> = (seg.first_beat..=seg.first_beat + 16)
                .map(|i| music.beat_strengths.get(i).copied().unwrap_or(0.5))
                .collect();
            (times, strengths)
        })
        .collect()
}

/// Matching for one analysed song: the chosen windows and their place on the music's
/// beats, ready for synthesis.
pub fn plan(
    library: &Library,
    music: &MusicAnalysis,
    opts: &GenerateOptions,
) -> Result<(crate::matching::SongMatch, Vec<DanceSegment>), GenerateError> {
    let segs = dance_segments(music);
    let segment_s = segment_length_s(&segs);
    let features: Vec<Vec<f64>> = music.segments.iter().map(|s| s.features.clone()).collect();
    let energy: Vec<Vec<f64>> = music.segments.iter().map(|s| s.energy.to_vec()).collect();
    let bars: Vec<Vec<f64>> = music
        .segments
        .iter()
        .map(|s| s.bar_loudness_db.clone())
        .collect();
    let stats = crate::music::corpus_stats();
    // The beat term: how much of each offered window's accents the warp lands on a beat
    // at this song's speed (docs/matching.md, "Beat term").
    let source = library.source();
    let landed = |g: usize| {
        crate::synthesis::landing::landed_share(&source, g, segment_s, Default::default())
    };
    let matched = crate::matching::match_song(
        &library.graph,
        &crate::matching::SongMusic {
            features: &features,
            stats: (&stats.mean, &stats.std),
            energy: &energy,
            bars: &bars,
        },
        &library.model,
        opts.strategy,
        opts.seed,
        &crate::matching::SongFilter {
            style: opts.style.as_deref(),
            segment_s,
            last_beats: last_segment_beats(music, segment_s),
            landed: Some(&landed),
        },
        &crate::matching::MatchOptions {
            correlation_weight: CORRELATION_WEIGHT,
            beat_weight: BEAT_WEIGHT,
            style_weight: STYLE_WEIGHT,
            profile_weight: PROFILE_WEIGHT,
            diversity: CANDIDATE_DIVERSITY,
            beam_width: BEAM_WIDTH,
            per_node: PER_NODE,
            cancel: opts.cancel.clone(),
            ..crate::matching::MatchOptions::default()
        },
    )?;
    let segments = matched
        .result
        .path
        .iter()
        .zip(segs)
        .map(|(&node, (beats_s, strengths))| DanceSegment {
            node,
            beats_s,
            strengths,
        })
        .collect();
    Ok((matched, segments))
}

/// How many beats (of 16) the song's last segment lasts before the song ends, at the
/// typical beat period `segment_s / 16`.
pub fn last_segment_beats(music: &MusicAnalysis, segment_s: f64) -> f64 {
    match music.segments.last() {
        Some(last) if segment_s > 0.0 => {
            ((last.end_s - last.start_s) / (segment_s / 16.0)).clamp(1.0, 16.0)
        }
        _ => 16.0,
    }
}

/// Typical length of the song's 16-beat segments (the median over full ones).
pub fn segment_length_s(segments: &[(Vec<f64>, Vec<f64>)]) -> f64 {
    let mut d: Vec<f64> = segments.iter().map(|(t, _)| t[16] - t[0]).collect();
    d.sort_by(f64::total_cmp);
    d.get(d.len() / 2).copied().unwrap_or(8.0)
}

#[derive(Debug, Clone, Serialize)]
pub struct Report {
    pub strategy: Strategy,
    pub seed: u64,
    pub tempo_bpm: f64,
    pub duration_s: f64,
    /// Where the music sounds; the dance holds still before and after (`warp.held_s`).
    pub sounding_s: Option<[f64; 2]>,
    /// The silences inside the song where the dance holds still too.
    pub pauses_s: Vec<[f64; 2]>,
    /// The style asked for (`null`: any).
    pub style: Option<String>,
    pub library: String,
    pub library_version: i64,
    /// Windows the song could use, and the playback-speed band that chose them.
    pub windows_offered: usize,
    /// Of them, how many each style holds (`mixed`: windows across styles): a style the
    /// dance does not use may have had no window at the song's tempo.
    pub windows_offered_per_style: std::collections::BTreeMap<String, usize>,
    pub speed_band: (f64, f64),
    pub segments: Vec<crate::synthesis::Placement>,
    pub seams_s: Vec<f64>,
    pub ssm_difference: f64,
    pub ssm_correlation: f64,
    pub correlation_cost: f64,
    pub candidates: usize,
    /// Search-cost rank of the candidate the correlation step chose (0 = the best).
    pub winner_rank: usize,
    /// Mean share of segments in which two candidates differ.
    pub candidate_diversity: f64,
    /// Self-similarity matrices over the music's segments: the music's and the dance's
    /// (the chosen windows as rendered), as matching computed them.
    pub music_ssm: Vec<Vec<f64>>,
    pub motion_ssm: Vec<Vec<f64>>,
    pub warp: crate::synthesis::WarpReport,
    /// How the dance was put on the requested rig.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rig: Option<crate::rig::RetargetReport>,
    pub timings_ms: std::collections::BTreeMap<String, f64>,
}

/// Rows of a row-major square matrix.
fn square(flat: &[f64], n: usize) -> Vec<Vec<f64>> {
    flat.chunks(n.max(1)).map(<[f64]>::to_vec).collect()
}

/// The whole pipeline, synchronous and CPU-bound: run it off the async runtime.
/// Renders every output format.
pub fn generate(
    library: &Library,
    music_bytes: &[u8],
    opts: &GenerateOptions,
    progress: Progress<'_>,
) -> Result<Generated, GenerateError> {
    generate_formats(library, music_bytes, opts, OutputFormat::all(), progress)
}

/// [`generate`], rendering only `formats`.
pub fn generate_formats(
    library: &Library,
    music_bytes: &[u8],
    opts: &GenerateOptions,
    formats: &[OutputFormat],
    progress: Progress<'_>,
) -> Result<Generated, GenerateError> {
    generate_with(
        library,
        music_bytes,
        opts,
        &SynthesisOptions::default(),
        formats,
        progress,
    )
}

/// Milliseconds per pipeline stage, each lap from the end of the one before.
struct Laps {
    clock: Instant,
    ms: std::collections::BTreeMap<String, f64>,
}

impl Laps {
    fn start() -> Laps {
        Laps {
            clock: Instant::now(),
            ms: Default::default(),
        }
    }

    fn lap(&mut self, name: &str) {
        self.ms
            .insert(name.to_string(), self.clock.elapsed().as_secs_f64() * 1e3);
        self.clock = Instant::now();
    }
}

/// Every format of `formats`, with the time each took. The writers are independent: a job
/// that renders every format runs them side by side.
fn render_all(
    formats: &[OutputFormat],
    figure: &crate::output::Figure,
    dance: &crate::synthesis::Dance,
    timeline: &crate::output::Timeline<'_>,
) -> Vec<(OutputFormat, Vec<u8>, f64)> {
    use rayon::prelude::*;
    formats
        .par_iter()
        .map(|&format| {
            let t = Instant::now();
            let bytes = crate::output::render(format, figure, dance, timeline);
            (format, bytes, t.elapsed().as_secs_f64() * 1e3)
        })
        .collect()
}

/// What the match chose and how it was rendered, for `generate --report` and the jobs.
fn report(
    library: &Library,
    music: &MusicAnalysis,
    opts: &GenerateOptions,
    matched: &crate::matching::SongMatch,
    dance: &crate::synthesis::Dance,
    rig: Option<crate::rig::RetargetReport>,
    timings_ms: std::collections::BTreeMap<String, f64>,
) -> Report {
    let m = &matched.result;
    Report {
        strategy: opts.strategy,
        seed: opts.seed,
        tempo_bpm: music.tempo_bpm,
        duration_s: music.duration_s,
        sounding_s: music.sounding_s,
        pauses_s: music.pauses_s.clone(),
        style: opts.style.clone(),
        library: library.name.clone(),
        library_version: library.version,
        windows_offered: matched.offered,
        windows_offered_per_style: matched.offered_per_style.clone(),
        speed_band: matched.band,
        segments: dance.placements.clone(),
        seams_s: dance.seams_s.clone(),
        ssm_difference: m.ssm_difference,
        ssm_correlation: m.ssm_correlation,
        correlation_cost: m.correlation_cost,
        candidates: m.candidates,
        winner_rank: m.winner_rank,
        candidate_diversity: m.candidate_diversity,
        music_ssm: square(&m.music_ssm, m.path.len()),
        motion_ssm: square(&m.motion_ssm, m.path.len()),
        warp: dance.warp.clone(),
        rig,
        timings_ms,
    }
}

/// [`generate_formats`] with synthesis options of one's own (e.g. without foot locking,
/// to measure what each pass does).
pub fn generate_with(
    library: &Library,
    music_bytes: &[u8],
    opts: &GenerateOptions,
    synthesis: &SynthesisOptions,
    formats: &[OutputFormat],
    progress: Progress<'_>,
) -> Result<Generated, GenerateError> {
    let mut laps = Laps::start();
    if !(1.0..=240.0).contains(&opts.fps) {
        return Err(GenerateError::InvalidOption(format!(
            "fps must be within 1..=240, got {}",
            opts.fps
        )));
    }
    if library.graph.nodes.is_empty() {
        return Err(GenerateError::EmptyGraph);
    }
    let check = |p: &mut dyn FnMut(&str, f64) -> bool, stage: &str, f: f64| {
        if p(stage, f) {
            Ok(())
        } else {
            Err(GenerateError::Cancelled)
        }
    };
    // A stage stopped by the flag fails with its own error; report it as cancelled.
    let cancelled = |e: GenerateError| {
        if opts.cancel.is_cancelled() {
            GenerateError::Cancelled
        } else {
            e
        }
    };
    check(progress, "analysing music", 0.05)?;
    let limits = crate::music::Limits {
        cancel: opts.cancel.clone(),
        ..Default::default()
    };
    let (music, truncated) = crate::music::analyze_bytes_noting(music_bytes, &limits)
        .map_err(|e| cancelled(e.into()))?;
    laps.lap("music_analysis");

    check(progress, "matching", 0.4)?;
    let (matched, segments) = plan(library, &music, opts).map_err(cancelled)?;
    laps.lap("matching");

    // On a rig, the accents synthesis pins are the rig's own (`rig::accents`).
    let rig_accents = match &opts.rig {
        Some(rig) => {
            check(progress, "measuring accents on the rig", 0.6)?;
            let a = accents_on_rig(library, &segments, rig)?;
            laps.lap("rig_accents");
            Some(a)
        }
        None => None,
    };

    check(progress, "synthesising", 0.7)?;
    let synthesis = SynthesisOptions {
        cancel: opts.cancel.clone(),
        rest: crate::synthesis::Rest::outside(
            music.sounding_s,
            music.duration_s,
            60.0 / music.tempo_bpm,
        )
        .with_pauses(&music.pauses_s),
        ..synthesis.clone()
    };
    let source = crate::synthesis::Source {
        accents: rig_accents.as_deref(),
        ..library.source()
    };
    let mut dance = synthesize(&source, &segments, music.duration_s, opts.fps, &synthesis)
        .map_err(|e| cancelled(e.into()))?;
    laps.lap("synthesis");

    let mut figure = crate::output::Figure::library(library);
    let mut retargeted = None;
    if let Some(rig) = &opts.rig {
        check(progress, "retargeting", 0.8)?;
        let roles = crate::rig::retarget::library_roles(&library.skeleton)?;
        let (f, d, report) = crate::rig::retarget(&figure, &roles, &dance, rig)?;
        (figure, dance, retargeted) = (f, d, Some(report));
        laps.lap("retarget");
    }

    check(progress, "writing", 0.9)?;
    let timeline = crate::output::Timeline {
        beats_s: &music.beats_s,
        duration_s: music.duration_s,
    };
    // Each format's own time is reported; `output` is the wall time of all.
    let rendered = render_all(formats, &figure, &dance, &timeline);
    laps.lap("output");
    let mut outputs = Vec::with_capacity(rendered.len());
    for (format, bytes, ms) in rendered {
        laps.ms.insert(format!("output_{}", format.name()), ms);
        outputs.push((format, bytes));
    }
    let report = report(library, &music, opts, &matched, &dance, retargeted, laps.ms);
    let report = serde_json::to_string_pretty(&report).expect("report serialises");
    progress("done", 1.0);
    let mut warnings = Vec::new();
    if truncated {
        warnings.push(
            "the audio ends before its declared length (the file looks cut): the dance covers the decodable part".into(),
        );
    }
    if music.weak_pulse() {
        warnings.push(format!(
            "the music has no steady beat (pulse strength {:.2}, below {}): the dance keeps the tempo of {:.0} BPM that fits its onsets best, which the music does not mark",
            music.pulse_strength.unwrap_or(0.0),
            crate::music::WEAK_PULSE_STRENGTH,
            music.tempo_bpm
        ));
    }
    Ok(Generated {
        outputs,
        report,
        warnings,
    })
}
