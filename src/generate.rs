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

pub use crate::output::OutputFormat;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GenerateOptions {
    pub strategy: Strategy,
    pub seed: u64,
    pub fps: f64,
    /// The format `GET /jobs/{id}/result` answers with by default.
    pub format: OutputFormat,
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
            rig: None,
        }
    }
}

use std::time::Instant;

use crate::music::MusicAnalysis;
use crate::store::Library;
use crate::synthesis::{synthesize, DanceSegment, SynthesisOptions};

/// A finished dance, rendered in each format asked for, plus the match report.
#[derive(Debug, Clone)]
pub struct Generated {
    /// The files, keyed by format (docs/output-formats.md).
    pub outputs: Vec<(OutputFormat, Vec<u8>)>,
    /// The match report (`--report`), serialised JSON.
    pub report: String,
}

impl Generated {
    pub fn output(&self, format: OutputFormat) -> Option<&[u8]> {
        self.outputs
            .iter()
            .find(|(f, _)| *f == format)
            .map(|(_, b)| b.as_slice())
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
    pub fn code(&self) -> &'static str {
        match self {
            GenerateError::Music(e) => e.code(),
            GenerateError::InvalidOption(_) => "invalid_option",
            GenerateError::Match(e) => e.code(),
            GenerateError::Synthesis(crate::synthesis::SynthesisError::BadFps(_)) => {
                "invalid_option"
            }
            GenerateError::Synthesis(_) => "internal_error",
            GenerateError::Rig(e) => e.code(),
            GenerateError::EmptyGraph => "empty_library",
            GenerateError::Cancelled => "cancelled",
            GenerateError::Internal(_) => "internal_error",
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
    pub segments: Vec<crate::synthesis::Placement>,
    pub seams_s: Vec<f64>,
    pub ssm_difference: f64,
    pub ssm_correlation: f64,
    pub correlation_cost: f64,
    pub candidates: usize,
    /// How the dance was put on the requested rig.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rig: Option<crate::rig::RetargetReport>,
    pub timings_ms: std::collections::BTreeMap<String, f64>,
}

/// The whole pipeline, synchronous and CPU-bound: run it off the async runtime.
/// Renders every output format.
pub fn generate(
    library: &Library,
    music_bytes: &[u8],
    opts: &GenerateOptions,
    progress: Progress<'_>,
) -> Result<Generated, GenerateError> {
    generate_formats(library, music_bytes, opts, &OutputFormat::ALL, progress)
}

/// [`generate`], rendering only `formats`.
pub fn generate_formats(
    library: &Library,
    music_bytes: &[u8],
    opts: &GenerateOptions,
    formats: &[OutputFormat],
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
    check(progress, "analysing music", 0.05)?;
    let music = crate::music::analyze_bytes(music_bytes, &crate::music::Limits::default())?;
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
        &crate::matching::MatchOptions::default(),
    )?;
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
    let mut dance = synthesize(
        library,
        &segments,
        music.duration_s,
        opts.fps,
        &SynthesisOptions::default(),
    )?;
    lap("synthesis", &mut timings);

    let mut figure = crate::output::Figure::library(library);
    let mut retargeted = None;
    if let Some(rig) = &opts.rig {
        check(progress, "retargeting", 0.8)?;
        let roles = crate::rig::retarget::library_roles(&library.skeleton)?;
        let (f, d, report) = crate::rig::retarget(&figure, &roles, &dance, rig)?;
        (figure, dance, retargeted) = (f, d, Some(report));
        lap("retarget", &mut timings);
    }

    check(progress, "writing", 0.9)?;
    let timeline = crate::output::Timeline {
        beats_s: &music.beats_s,
        duration_s: music.duration_s,
    };
    let mut outputs = Vec::with_capacity(formats.len());
    for &format in formats {
        outputs.push((
            format,
            crate::output::render(format, &figure, &dance, &timeline),
        ));
        lap(&format!("output_{}", format.name()), &mut timings);
    }
    let report = Report {
        strategy: opts.strategy,
        seed: opts.seed,
        tempo_bpm: music.tempo_bpm,
        duration_s: music.duration_s,
        beat_factor: factor,
        library: library.name.clone(),
        library_version: library.version,
        segments: dance.placements.clone(),
        seams_s: dance.seams_s.clone(),
        ssm_difference: matched.ssm_difference,
        ssm_correlation: matched.ssm_correlation,
        correlation_cost: matched.correlation_cost,
        candidates: matched.candidates,
        rig: retargeted,
        timings_ms: timings,
    };
    let report = serde_json::to_string_pretty(&report).expect("report serialises");
    progress("done", 1.0);
    Ok(Generated { outputs, report })
}
