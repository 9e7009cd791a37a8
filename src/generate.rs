//! Music in, dance out: the whole pipeline behind `dancegraph generate` and the
//! server's jobs.

use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Strategy {
    /// The method: self-similarity matching plus correlation re-ranking.
    Matched,
    /// The paper's baseline: a random walk through the graph, beats aligned.
    Random,
}

/// A rendering of the dance. Adding a variant (and its output in [`generate`]) is
/// all the job store, `GET /jobs/{id}/result`, content negotiation and the
/// OpenAPI enum need: they iterate over [`OutputFormat::all`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum OutputFormat {
    Bvh,
    Json,
}

impl OutputFormat {
    /// Every format, in declaration order (clap's derive lists them all).
    pub fn all() -> &'static [OutputFormat] {
        <OutputFormat as clap::ValueEnum>::value_variants()
    }

    /// The name in `?format=`, in the job options and in the database.
    pub fn name(self) -> &'static str {
        match self {
            OutputFormat::Bvh => "bvh",
            OutputFormat::Json => "json",
        }
    }

    pub fn media_type(self) -> &'static str {
        match self {
            OutputFormat::Bvh => "text/plain; charset=utf-8",
            OutputFormat::Json => "application/json",
        }
    }

    pub fn extension(self) -> &'static str {
        match self {
            OutputFormat::Bvh => "bvh",
            OutputFormat::Json => "json",
        }
    }

    pub fn parse(name: &str) -> Option<OutputFormat> {
        OutputFormat::all()
            .iter()
            .copied()
            .find(|f| f.name().eq_ignore_ascii_case(name))
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GenerateOptions {
    pub strategy: Strategy,
    pub seed: u64,
    pub fps: f64,
    pub format: OutputFormat,
    /// Set to stop the run: checked inside decoding, the search and synthesis.
    #[serde(skip)]
    pub cancel: crate::cancel::Cancel,
}

impl Default for GenerateOptions {
    fn default() -> Self {
        Self {
            strategy: Strategy::Matched,
            seed: 0,
            fps: 30.0,
            format: OutputFormat::Bvh,
            cancel: Default::default(),
        }
    }
}

use std::time::Instant;

use crate::error_code::ErrorCode;
use crate::music::MusicAnalysis;
use crate::store::Library;
use crate::synthesis::{synthesize, DanceSegment, SynthesisOptions};

/// A finished dance in every output format, plus the match report.
#[derive(Debug, Clone)]
pub struct Generated {
    /// One rendering per format (docs/output-formats.md).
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

    /// A text output (every format so far is text).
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
        }
    }
}

/// Progress callback: stage name and overall progress in 0..=1. Returning
/// `false` asks the pipeline to stop (the job was cancelled).
pub type Progress<'a> = &'a mut dyn FnMut(&str, f64) -> bool;

/// How many dance beats go to one music beat, so that the library's motion
/// plays at a natural speed: 2 (half-beats) for slow music, 1/2 for fast music.
pub fn beat_factor(music_tempo_bpm: f64, library_tempo_bpm: f64) -> f64 {
    [0.5, 1.0, 2.0]
        .into_iter()
        .min_by(|a, b| {
            let d = |f: f64| (music_tempo_bpm * f / library_tempo_bpm).ln().abs();
            d(*a).total_cmp(&d(*b))
        })
        .unwrap_or(1.0)
}

/// The median motion tempo of the graph's nodes, BPM.
pub fn library_tempo_bpm(library: &Library) -> f64 {
    let mut tempos: Vec<f64> = library
        .graph
        .nodes
        .iter()
        .filter_map(|n| {
            let fps = library.clips[n.clip].fps;
            let beats = n.beat_frames.len().checked_sub(1)? as f64;
            let span = (n.beat_frames.last()? - n.beat_frames.first()?) / fps;
            (span > 0.0).then(|| beats * 60.0 / span)
        })
        .collect();
    if tempos.is_empty() {
        return 120.0;
    }
    tempos.sort_by(f64::total_cmp);
    tempos[tempos.len() / 2]
}

/// The dance's beat grid: the music's beats, halved or doubled by `factor`.
pub fn dance_beats(music_beats: &[f64], factor: f64) -> Vec<f64> {
    if factor > 1.5 {
        let mut out = Vec::with_capacity(music_beats.len() * 2);
        for w in music_beats.windows(2) {
            out.push(w[0]);
            out.push(0.5 * (w[0] + w[1]));
        }
        out.extend(music_beats.last());
        out
    } else if factor < 0.75 {
        music_beats.iter().step_by(2).copied().collect()
    } else {
        music_beats.to_vec()
    }
}

/// A dance segment: 16 dance beats (fewer at the end) and its music features.
#[derive(Debug, Clone, PartialEq)]
pub struct DanceSlot {
    /// Beat boundaries: its beats, then where the next slot starts (or one more period).
    pub beats_s: Vec<f64>,
    pub start_s: f64,
    pub end_s: f64,
    pub features: Vec<f64>,
}

/// Cut the dance beat grid into 16-beat slots covering `[0, duration]`, each
/// described by the overlap-weighted mean of the music segments' features (the
/// music's own 16-beat segments when the grid is the music's).
pub fn dance_slots(music: &MusicAnalysis, beats: &[f64], beats_per_slot: usize) -> Vec<DanceSlot> {
    let period = {
        let mut p: Vec<f64> = beats.windows(2).map(|w| w[1] - w[0]).collect();
        p.sort_by(f64::total_cmp);
        p.get(p.len() / 2).copied().unwrap_or(0.5)
    };
    let mut slots = Vec::new();
    let mut i = 0;
    while i < beats.len() {
        let end = (i + beats_per_slot).min(beats.len());
        let mut b: Vec<f64> = beats[i..end].to_vec();
        b.push(beats.get(end).copied().unwrap_or(beats[end - 1] + period));
        let start_s = if i == 0 { 0.0 } else { beats[i] };
        let end_s = if end >= beats.len() {
            music.duration_s
        } else {
            beats[end]
        };
        slots.push(DanceSlot {
            beats_s: b,
            start_s,
            end_s,
            features: Vec::new(),
        });
        i = end;
    }
    for slot in &mut slots {
        slot.features = overlap_mean(music, slot.start_s, slot.end_s);
    }
    slots
}

fn overlap_mean(music: &MusicAnalysis, start: f64, end: f64) -> Vec<f64> {
    let dims = music.segments.first().map_or(0, |s| s.features.len());
    let mut acc = vec![0.0; dims];
    let mut total = 0.0;
    for s in &music.segments {
        let w = (end.min(s.end_s) - start.max(s.start_s)).max(0.0);
        if w > 0.0 {
            total += w;
            for (a, f) in acc.iter_mut().zip(&s.features) {
                *a += w * f;
            }
        }
    }
    if total > 0.0 {
        acc.iter_mut().for_each(|a| *a /= total);
        acc
    } else {
        // A slot past the last segment's end: take the nearest segment.
        music
            .segments
            .iter()
            .min_by(|a, b| {
                (a.start_s - start)
                    .abs()
                    .total_cmp(&(b.start_s - start).abs())
            })
            .map(|s| s.features.clone())
            .unwrap_or(acc)
    }
}

#[derive(Debug, Clone, Serialize)]
pub struct Report {
    pub strategy: Strategy,
    pub seed: u64,
    pub tempo_bpm: f64,
    pub duration_s: f64,
    /// Dance beats per music beat (0.5, 1 or 2).
    pub beat_factor: f64,
    pub library: String,
    pub library_version: i64,
    pub segments: Vec<ReportSegment>,
    pub seams_s: Vec<f64>,
    pub ssm_difference: f64,
    pub ssm_correlation: f64,
    pub correlation_cost: f64,
    pub candidates: usize,
    pub timings_ms: std::collections::BTreeMap<String, f64>,
    /// The music's self-similarity matrix over the dance's 16-beat segments.
    pub music_ssm: Vec<Vec<f64>>,
    /// The dance's self-similarity matrix over the same segments.
    pub motion_ssm: Vec<Vec<f64>>,
}

/// A placement of the dance and the style of the clip it comes from.
#[derive(Debug, Clone, Serialize)]
pub struct ReportSegment {
    #[serde(flatten)]
    pub placement: crate::synthesis::Placement,
    pub style: Option<String>,
}

/// Rows of a row-major square matrix.
fn square_rows(m: &[f64], n: usize) -> Vec<Vec<f64>> {
    m.chunks(n.max(1)).map(<[f64]>::to_vec).collect()
}

/// The whole pipeline, synchronous and CPU-bound: run it off the async runtime.
pub fn generate(
    library: &Library,
    music_bytes: &[u8],
    opts: &GenerateOptions,
    progress: Progress<'_>,
) -> Result<Generated, GenerateError> {
    let mut timings = std::collections::BTreeMap::new();
    let mut clock = Instant::now();
    let mut lap = |name: &str, timings: &mut std::collections::BTreeMap<String, f64>| {
        timings.insert(name.to_string(), clock.elapsed().as_secs_f64() * 1e3);
        clock = Instant::now();
    };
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
    lap("music_analysis", &mut timings);

    check(progress, "matching", 0.4)?;
    let factor = beat_factor(music.tempo_bpm, library_tempo_bpm(library));
    let beats = dance_beats(&music.beats_s, factor);
    let slots = dance_slots(&music, &beats, 16);
    let features: Vec<Vec<f64>> = slots.iter().map(|s| s.features.clone()).collect();
    let stats = crate::music::corpus_stats();
    let matched = crate::matching::choose_path(
        &features,
        (&stats.mean, &stats.std),
        &library.graph,
        &library.model,
        opts.strategy,
        opts.seed,
        &crate::matching::MatchOptions {
            cancel: opts.cancel.clone(),
            ..Default::default()
        },
    )
    .map_err(|e| cancelled(e.into()))?;
    lap("matching", &mut timings);

    check(progress, "synthesising", 0.7)?;
    let segments: Vec<DanceSegment> = matched
        .path
        .iter()
        .zip(&slots)
        .map(|(&node, slot)| DanceSegment {
            node,
            beats_s: slot.beats_s.clone(),
        })
        .collect();
    let dance = synthesize(
        library,
        &segments,
        music.duration_s,
        opts.fps,
        &SynthesisOptions {
            cancel: opts.cancel.clone(),
            ..Default::default()
        },
    )
    .map_err(|e| cancelled(e.into()))?;
    lap("synthesis", &mut timings);

    check(progress, "writing", 0.9)?;
    let bvh = crate::synthesis::write_bvh(&library.skeleton, dance.fps, &dance.values);
    let json = crate::synthesis::json_out::write_json(&library.skeleton, &dance, &music.beats_s);
    lap("output", &mut timings);
    let report = Report {
        strategy: opts.strategy,
        seed: opts.seed,
        tempo_bpm: music.tempo_bpm,
        duration_s: music.duration_s,
        beat_factor: factor,
        library: library.name.clone(),
        library_version: library.version,
        segments: dance
            .placements
            .iter()
            .map(|p| ReportSegment {
                placement: p.clone(),
                style: library
                    .graph
                    .nodes
                    .get(p.node)
                    .and_then(|n| library.clips.get(n.clip))
                    .and_then(|c| c.style.clone()),
            })
            .collect(),
        seams_s: dance.seams_s.clone(),
        ssm_difference: matched.ssm_difference,
        ssm_correlation: matched.ssm_correlation,
        correlation_cost: matched.correlation_cost,
        candidates: matched.candidates,
        timings_ms: timings,
        music_ssm: square_rows(&matched.music_ssm, matched.path.len()),
        motion_ssm: square_rows(&matched.motion_ssm, matched.path.len()),
    };
    let report = serde_json::to_string_pretty(&report).expect("report serialises");
    progress("done", 1.0);
    let warnings = if truncated {
        vec![
            "the audio ends before its declared length (the file looks cut): the dance covers the decodable part".into(),
        ]
    } else {
        Vec::new()
    };
    Ok(Generated {
        outputs: vec![
            (OutputFormat::Bvh, bvh.into_bytes()),
            (OutputFormat::Json, json.into_bytes()),
        ],
        report,
        warnings,
    })
}
