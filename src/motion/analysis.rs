//! Whole-clip analysis: units, motion beats, accents, and the 4-beat units the motion
//! graph is built from (docs/motion-features.md).

use glam::DVec3;
use serde::{Deserialize, Serialize};

use super::accents::{accents_within, own_pace, snap_beats, summed_speed, Accent, MIN_WINDOW_S};
use super::beats::{speed_envelope, track_accented};
use super::body::BodyMap;
use super::features::features_with_map;
use super::fk::clip_points_m;
use super::units::unit_m;
use super::{Clip, MotionError};

/// Motion beats per graph unit: one bar of four.
pub const BEATS_PER_UNIT: usize = 4;
/// A unit starts every this many beats.
pub const HOP_BEATS: usize = 2;
/// A tracked beat moves onto an accent this close to it (fraction of a beat period).
pub const SNAP_TOLERANCE: f64 = 0.2;
/// A unit is left out when its sharpest moment (summed root-relative joint jerk, sampled
/// at 30 Hz as a dance is shown) exceeds this many times the clip's 95th percentile: what
/// a glitch repair could not smooth.
pub const UNIT_JERK_LIMIT: f64 = 5.0;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AnalysisOptions {
    /// Frames dropped at the start (no beat, accent or unit before this frame).
    pub trim_start: usize,
    pub beats_per_unit: usize,
    pub hop_beats: usize,
    /// Frame rate to use instead of the header's (some files state a wrong one).
    pub fps_override: Option<f64>,
}

impl Default for AnalysisOptions {
    fn default() -> Self {
        AnalysisOptions {
            trim_start: 0,
            beats_per_unit: BEATS_PER_UNIT,
            hop_beats: HOP_BEATS,
            fps_override: None,
        }
    }
}

/// A graph unit: `beats_per_unit` consecutive motion beats of one clip.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MotionUnit {
    pub start_frame: usize,
    /// Last frame, inclusive (the frame of the closing beat, rounded up).
    pub end_frame: usize,
    /// Index of the unit's first beat in [`MotionAnalysis::beat_frames`].
    pub first_beat: usize,
    /// `beats_per_unit + 1` beat times in fractional clip frames.
    pub beat_frames: Vec<f64>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MotionAnalysis {
    pub frames: usize,
    pub fps: f64,
    pub duration_s: f64,
    pub joints: usize,
    /// Estimated real height (m), or the 1.7 m standard when the unit is unknown.
    pub height_m: f64,
    /// Metres per file unit used for the features (body normalised to 1.7 m).
    pub unit_m: f64,
    pub tempo_bpm: f64,
    pub motion_beats_s: Vec<f64>,
    /// Motion beats in fractional frames, snapped onto accents where one is near.
    pub beat_frames: Vec<f64>,
    /// Speed minima of the whole body (`motion::accents`), down to what the clip shows
    /// played at a third of its speed; each with its reach (`Accent::shows_at`).
    pub accents: Vec<Accent>,
    pub units: Vec<MotionUnit>,
    /// Units left out for a jerk spike (first beat of each).
    #[serde(default)]
    pub jerky_units: Vec<usize>,
}

impl MotionAnalysis {
    /// The analysis of a clip too short for a steady beat: kept, but without units.
    pub fn without_units(clip: &Clip, unit_m: f64, height_m: f64) -> Self {
        MotionAnalysis {
            frames: clip.frame_count(),
            fps: clip.fps(),
            duration_s: clip.duration_s(),
            joints: clip.skeleton.joints.len(),
            height_m,
            unit_m,
            tempo_bpm: 0.0,
            motion_beats_s: Vec::new(),
            beat_frames: Vec::new(),
            accents: Vec::new(),
            units: Vec::new(),
            jerky_units: Vec::new(),
        }
    }
}

fn frame_rate(clip: &Clip, opts: &AnalysisOptions) -> Result<f64, MotionError> {
    match opts.fps_override {
        Some(f) if f.is_finite() && f > 0.0 && f <= 1000.0 => Ok(f),
        Some(f) => Err(MotionError::BadOptions(format!("bad frame rate {f}"))),
        None => Ok(clip.fps()),
    }
}

pub fn analyze(clip: &Clip, opts: &AnalysisOptions) -> Result<MotionAnalysis, MotionError> {
    if opts.beats_per_unit == 0 || opts.hop_beats == 0 {
        return Err(MotionError::BadOptions(
            "beats_per_unit and hop_beats must be positive".into(),
        ));
    }
    let fps = frame_rate(clip, opts)?;
    let frames = clip.frame_count();
    if frames == 0 {
        return Err(MotionError::NoMotion);
    }
    let body = BodyMap::find(&clip.skeleton)?;
    let units = unit_m(clip)?;
    let points = clip_points_m(clip, units.unit_m);
    analyze_points(
        clip,
        &points,
        &body,
        fps,
        units.unit_m,
        units.height_m,
        opts,
    )
}

/// [`analyze`] on joint positions already computed (body-normalised metres).
pub fn analyze_points(
    clip: &Clip,
    points: &[Vec<DVec3>],
    body: &BodyMap,
    fps: f64,
    unit_m: f64,
    height_m: f64,
    opts: &AnalysisOptions,
) -> Result<MotionAnalysis, MotionError> {
    let frames = points.len();
    let speed = speed_envelope(points, &body.key_points(), fps);
    let whole_body = summed_speed(points, clip.skeleton.joints.len(), fps);
    let accents = accents_within(&whole_body, fps, opts.trim_start, MIN_WINDOW_S);
    // The beats follow the accents the clip shows at its own pace.
    let own = own_pace(&accents, fps);
    let accent_frames: Vec<f64> = own.iter().map(|a| a.frame).collect();
    let tracked = track_accented(
        &speed,
        fps,
        opts.trim_start,
        &[],
        &accent_frames,
        SNAP_TOLERANCE,
    )?;
    let beat_frames = snap_beats(
        &tracked.beat_frames,
        &own,
        SNAP_TOLERANCE * tracked.period_frames,
    );

    let jerk = jerk_30hz(points, clip.skeleton.joints.len(), fps);
    let jerk_p95 = {
        let mut v: Vec<f64> = jerk.iter().skip(opts.trim_start).copied().collect();
        v.sort_by(f64::total_cmp);
        v.get(((v.len().max(1) - 1) as f64 * 0.95) as usize)
            .copied()
            .unwrap_or(0.0)
    };
    let mut jerky_units = Vec::new();
    let bpu = opts.beats_per_unit;
    let mut units = Vec::new();
    let mut b = 0;
    while b + bpu < beat_frames.len() {
        let bf = &beat_frames[b..=b + bpu];
        let start = bf[0].floor().max(0.0) as usize;
        let end = (bf[bpu].ceil() as usize).min(frames - 1);
        let spike = jerk[start..=end].iter().fold(0.0f64, |m, v| m.max(*v));
        if jerk_p95 > 0.0 && spike > UNIT_JERK_LIMIT * jerk_p95 {
            jerky_units.push(b);
        } else if start >= opts.trim_start && end > start {
            units.push(MotionUnit {
                start_frame: start,
                end_frame: end,
                first_beat: b,
                beat_frames: bf.to_vec(),
            });
        }
        b += opts.hop_beats;
    }
    Ok(MotionAnalysis {
        frames,
        fps,
        duration_s: frames as f64 / fps,
        joints: clip.skeleton.joints.len(),
        height_m,
        unit_m,
        tempo_bpm: tracked.tempo_bpm,
        motion_beats_s: beat_frames.iter().map(|f| f / fps).collect(),
        beat_frames,
        accents,
        units,
        jerky_units,
    })
}

/// Summed root-relative joint jerk at every frame, from samples ~1/30 s apart (the rate a
/// dance is usually shown at), in m/s³; frames too near the ends get their neighbours'.
fn jerk_30hz(points: &[Vec<DVec3>], joints: usize, fps: f64) -> Vec<f64> {
    let n = points.len();
    let k = ((fps / 30.0).round() as usize).max(1);
    let dt = k as f64 / fps;
    let mut out = vec![0.0; n];
    if n <= 3 * k {
        return out;
    }
    let rel = |t: usize, j: usize| points[t][j] - points[t][0];
    for (t, o) in out.iter_mut().enumerate().skip(3 * k) {
        *o = (0..joints)
            .map(|j| {
                (rel(t, j) - 3.0 * rel(t - k, j) + 3.0 * rel(t - 2 * k, j) - rel(t - 3 * k, j))
                    .length()
            })
            .sum::<f64>()
            / (dt * dt * dt);
    }
    // A spike at t shows in the window ending at t: spread it over the frames it spans.
    let mut spread = out.clone();
    for (t, &o) in out.iter().enumerate().skip(3 * k) {
        for s in &mut spread[t - 3 * k..t] {
            *s = s.max(o);
        }
    }
    spread
}

/// One stretch of `beats` consecutive motion beats of a clip with its 37 features.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MotionSegment {
    pub start_frame: usize,
    pub end_frame: usize,
    pub first_beat: usize,
    pub beat_frames: Vec<f64>,
    pub features: Vec<f64>,
    pub start_s: f64,
    pub end_s: f64,
}

/// The clip's `beats`-beat stretches every `hop` beats with their 37 features (what
/// `analyze-motion` prints; the graph computes the same features on its windows).
pub fn segments(
    clip: &Clip,
    analysis: &MotionAnalysis,
    beats: usize,
    hop: usize,
) -> Result<Vec<MotionSegment>, MotionError> {
    let body = BodyMap::find(&clip.skeleton)?;
    let points = clip_points_m(clip, analysis.unit_m);
    let fps = analysis.fps;
    let bf = &analysis.beat_frames;
    let mut out = Vec::new();
    let mut b = 0;
    while beats > 0 && hop > 0 && b + beats < bf.len() {
        let start = bf[b].floor().max(0.0) as usize;
        let end = (bf[b + beats].ceil() as usize).min(points.len() - 1);
        if end > start {
            out.push(MotionSegment {
                start_frame: start,
                end_frame: end,
                first_beat: b,
                beat_frames: bf[b..=b + beats].to_vec(),
                features: features_with_map(&points[start..=end], &body, fps)?,
                start_s: bf[b] / fps,
                end_s: bf[b + beats] / fps,
            });
        }
        b += hop;
    }
    Ok(out)
}

/// Repair the clip's glitches (`motion::glitch`, plus the `known` inclusive frame ranges),
/// lock its planted feet (`motion::footlock`: mocap feet slide a little, and a time warp
/// keeps a planted foot planted, so cleaning the source is what keeps the dance's feet
/// still), then analyse it, so its accents are those of the motion that will be played.
/// The cleaned channel values stay in `clip`.
pub fn repair_and_analyze(
    clip: &mut Clip,
    opts: &AnalysisOptions,
    known: &[(usize, usize)],
) -> Result<(MotionAnalysis, Vec<super::glitch::Repair>), MotionError> {
    let fps = frame_rate(clip, opts)?;
    if clip.frame_count() == 0 {
        return Err(MotionError::NoMotion);
    }
    let body = BodyMap::find(&clip.skeleton)?;
    let units = unit_m(clip)?;
    let mut points = clip_points_m(clip, units.unit_m);
    let repairs = super::glitch::repair_clip(
        clip,
        &points,
        opts.trim_start,
        known,
        units.unit_m,
        &body.key_points(),
    );
    let real_m = units.unit_m * units.height_m / super::units::STANDARD_HEIGHT_M;
    let locked = super::footlock::lock_feet(
        &clip.skeleton,
        real_m,
        fps,
        &mut clip.values,
        &super::footlock::FootLockOptions::default(),
    );
    if !repairs.is_empty() || locked.adjusted_frames > 0 {
        points = clip_points_m(clip, units.unit_m);
    }
    let analysis = analyze_points(
        clip,
        &points,
        &body,
        fps,
        units.unit_m,
        units.height_m,
        opts,
    )?;
    Ok((analysis, repairs))
}
