//! Putting the chosen windows end to end on the music's time line (docs/synthesis.md).
//!
//! A path of windows is a sequence of units. Units that the clip plays on without a cut
//! form a *run*; each run gets one smooth warp whose knots pin its accents to the music's
//! beats (`align`), is placed on the floor where the previous run ended, and is blended
//! into the next over one beat that starts (or ends) on the seam's beat.

use glam::DQuat;
use serde::Serialize;

use super::align::{fit, BeatGrid, Stretch};
use super::pose::{blend_weight, Pose};
use super::rest::Rest;
use super::timewarp::{Knot, SpeedLimits, Warp};
use crate::graph::{FloorAlignment, MotionGraph};
use crate::motion::fk::FkPlan;
use crate::motion::footlock::{lock_feet_near, FootLockOptions};
use crate::motion::{Accent, Skeleton, StoredClip};

/// One window of the dance as matching chose it, on one music segment.
#[derive(Debug, Clone, PartialEq)]
pub struct DanceSegment {
    /// Node (window) of the motion graph.
    pub node: usize,
    /// Music times of the segment's beat boundaries: its 16 beats and where the next
    /// segment starts (past the song's end, the beat period goes on).
    pub beats_s: Vec<f64>,
    /// Strength of each of those beats in `[0, 1]`.
    pub strengths: Vec<f64>,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Placement {
    pub music_start_s: f64,
    pub music_end_s: f64,
    pub node: usize,
    /// The clip the window starts in, and every clip it uses.
    pub clip: String,
    pub clips: Vec<String>,
    pub style: Option<String>,
    pub clip_start_s: f64,
    pub clip_end_s: f64,
    /// Mean playback speed (clip seconds per music second).
    pub speed: f64,
    /// Accents pinned to one of the segment's beats.
    pub accents_on_beats: usize,
}

/// A half beat's strength, relative to the weaker of its two beats, in double time.
pub const HALF_BEAT_STRENGTH: f64 = 0.5;

/// Playback measures of a synthesised dance.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct WarpReport {
    pub min_speed: f64,
    pub max_speed: f64,
    /// Largest change of playback speed between consecutive output frames, within a run.
    pub max_speed_step: f64,
    /// Runs of the dance (stretches played without a cut) and their seams' blends.
    pub runs: usize,
    /// Accents pinned to beats, over all accents the runs cover.
    pub pinned_accents: usize,
    pub accents: usize,
    /// Pins the alignment chose but the warp let go: with them no C¹ warp stays within
    /// the playback limits (docs/synthesis.md, "Time warp").
    pub released_pins: usize,
    /// Seconds the dance holds still because the song is silent there (before the music
    /// starts, after it ends and in its pauses; `rest.rs`). The speeds above leave those
    /// frames out, and the eases into and out of rest.
    pub held_s: f64,
    /// Seconds of distinct source motion the dance plays: per clip, the union of the
    /// frame stretches its runs cover, at the clip's own rate. A dance much longer than
    /// this repeats its material ([`source_seconds`]).
    pub source_s: f64,
}

impl WarpReport {
    /// Count one output frame of run `r` played at `speed`; `prev` is the frame before's
    /// run and speed (`None` after a frame at rest), so a step is measured within a run.
    fn record_speed(&mut self, r: usize, speed: f64, prev: &mut Option<(usize, f64)>) {
        self.min_speed = self.min_speed.min(speed);
        self.max_speed = self.max_speed.max(speed);
        if let Some((pr, ps)) = *prev {
            if pr == r {
                self.max_speed_step = self.max_speed_step.max((speed - ps).abs());
            }
        }
        *prev = Some((r, speed));
    }
}

/// The synthesised dance: channel values per frame on the library skeleton.
#[derive(Debug, Clone)]
pub struct Dance {
    pub fps: f64,
    pub channel_count: usize,
    /// `frames * channel_count` values, frame-major.
    pub values: Vec<f64>,
    /// Music times where one run hands over to the next.
    pub seams_s: Vec<f64>,
    pub placements: Vec<Placement>,
    pub warp: WarpReport,
}

impl Dance {
    pub fn frame_count(&self) -> usize {
        self.values.len() / self.channel_count.max(1)
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct SynthesisOptions {
    /// Longest blend at a transition, seconds; 0 cuts without blending.
    pub blend_s: f64,
    pub limits: SpeedLimits,
    /// Pin planted feet after synthesis (`None`: leave the feet as blended).
    pub foot_lock: Option<FootLockOptions>,
    /// Checked once per output frame.
    pub cancel: crate::cancel::Cancel,
    /// Where the song is silent and the dance holds still (`rest.rs`; none by default).
    pub rest: Rest,
}

impl Default for SynthesisOptions {
    fn default() -> Self {
        Self {
            blend_s: 0.6,
            limits: SpeedLimits::default(),
            foot_lock: Some(FootLockOptions::default()),
            cancel: Default::default(),
            rest: Rest::NONE,
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum SynthesisError {
    #[error("the path has no segments")]
    Empty,
    #[error("the path goes from node {0} to node {1}, which the graph does not join")]
    NoEdge(usize, usize),
    #[error("segment {0} has {1} beat boundaries, expected 17")]
    BadBeats(usize, usize),
    #[error("output frame rate must be between 1 and 240 fps, got {0}")]
    BadFps(f64),
    #[error(transparent)]
    Cancelled(#[from] crate::cancel::Cancelled),
}

/// What synthesis reads of a library.
#[derive(Debug, Clone, Copy)]
pub struct Source<'a> {
    pub skeleton: &'a Skeleton,
    pub clips: &'a [StoredClip],
    pub graph: &'a MotionGraph,
    /// Metres per skeleton unit (features and floor alignments).
    pub unit_m: f64,
    /// Real metres per skeleton unit (foot contacts), when known.
    pub real_unit_m: f64,
    /// Accents to pin instead of a clip's own, by clip index (`None`: the clip's): those
    /// of the character the dance is made for (`rig::accents`).
    pub accents: Option<&'a [Option<Vec<Accent>>]>,
}

impl Source<'_> {
    /// The accents synthesis pins for clip `clip`.
    pub fn accents_of(&self, clip: usize) -> &[Accent] {
        self.accents
            .and_then(|a| a.get(clip))
            .and_then(|a| a.as_deref())
            .unwrap_or(&self.clips[clip].accents)
    }
}

/// A unit on the time line.
pub(super) struct Slot {
    pub(super) unit: usize,
    seg: usize,
    beats: Vec<f64>,
    strengths: Vec<f64>,
}

/// A stretch of one clip played without a cut.
pub(super) struct Run {
    pub(super) clip: usize,
    pub(super) slots: std::ops::Range<usize>,
    pub(super) warp: Warp,
    place: FloorAlignment,
    start_s: f64,
    knots: Vec<Knot>,
    /// The accents the warp was fitted to (`align::Fitted::shown`).
    pub(super) accents: Vec<Accent>,
    released_pins: usize,
}

/// Blend window of a seam: `[from, to]` in music time.
#[derive(Debug, Clone, Copy)]
struct Blend {
    from: f64,
    to: f64,
}

impl Blend {
    /// How far `t` is into the blend, `0` at `from`, or `None` outside `[from, to)`.
    ///
    /// `from` itself is inside: a blend starting on a seam begins with weight 0, the old
    /// run's pose, on the frame where the new run has already begun. Leaving it out (as an
    /// open interval did) showed the new run's pose unblended for that one frame whenever a
    /// seam fell exactly on a frame time, a pose pop (a forearm 95° off, 16 times the
    /// dance's 95th percentile of jerk).
    fn progress(&self, t: f64) -> Option<f64> {
        (t >= self.from && t < self.to).then(|| (t - self.from) / (self.to - self.from))
    }
}

pub(super) fn slots_of(
    src: &Source<'_>,
    segments: &[DanceSegment],
) -> Result<Vec<Slot>, SynthesisError> {
    let mut slots = Vec::new();
    for (s, seg) in segments.iter().enumerate() {
        if seg.beats_s.len() != 17 {
            return Err(SynthesisError::BadBeats(s, seg.beats_s.len()));
        }
        let node = &src.graph.nodes[seg.node];
        let units = node.units.len().clamp(1, 16);
        let per = (16 / units).max(1);
        for (k, &u) in node.units.iter().enumerate() {
            let range = k * per..=(k + 1) * per;
            let mut beats = seg.beats_s[range.clone()].to_vec();
            let mut strengths: Vec<f64> = range
                .map(|i| seg.strengths.get(i).copied().unwrap_or(1.0))
                .collect();
            // Double time: a unit's 4 motion beats over fewer music beats; its accents go
            // on the beats and on the half beats between them (weaker).
            let motion_beats = src.graph.units[u].beat_frames.len().saturating_sub(1);
            while beats.len() - 1 < motion_beats {
                let (b, w) = (beats.clone(), strengths.clone());
                beats.clear();
                strengths.clear();
                for i in 0..b.len() - 1 {
                    beats.push(b[i]);
                    beats.push(0.5 * (b[i] + b[i + 1]));
                    strengths.push(w[i]);
                    strengths.push(HALF_BEAT_STRENGTH * w[i].min(w[i + 1]));
                }
                beats.push(b[b.len() - 1]);
                strengths.push(w[w.len() - 1]);
            }
            slots.push(Slot {
                unit: u,
                seg: s,
                beats,
                strengths,
            });
        }
    }
    Ok(slots)
}

/// How slot `k` joins slot `k − 1`: the unit edge (natural or a transition).
fn join(
    src: &Source<'_>,
    segments: &[DanceSegment],
    slots: &[Slot],
    k: usize,
) -> Result<crate::graph::Edge, SynthesisError> {
    let (a, b) = (slots[k - 1].unit, slots[k].unit);
    src.graph.unit_edge(a, b).copied().ok_or_else(|| {
        SynthesisError::NoEdge(segments[slots[k - 1].seg].node, segments[slots[k].seg].node)
    })
}

pub(super) fn build_runs(
    src: &Source<'_>,
    segments: &[DanceSegment],
    slots: &[Slot],
    opts: &SynthesisOptions,
) -> Result<Vec<Run>, SynthesisError> {
    let plan = FkPlan::new(src.skeleton);
    let mut bounds = vec![0];
    let mut joins = Vec::new();
    for k in 1..slots.len() {
        let e = join(src, segments, slots, k)?;
        if !e.natural {
            bounds.push(k);
            joins.push(e.alignment());
        }
    }
    bounds.push(slots.len());
    let mut runs: Vec<Run> = Vec::with_capacity(bounds.len() - 1);
    for (r, w) in bounds.windows(2).enumerate() {
        let slots_r = &slots[w[0]..w[1]];
        let first = &src.graph.units[slots_r[0].unit];
        let last = &src.graph.units[slots_r[slots_r.len() - 1].unit];
        let clip = &src.clips[first.clip];
        let (c0, c1) = (first.span().0, last.span().1);
        let mut beats = Vec::new();
        let mut strengths = Vec::new();
        for s in slots_r {
            let skip = usize::from(!beats.is_empty());
            beats.extend_from_slice(&s.beats[skip..]);
            strengths.extend_from_slice(&s.strengths[skip..]);
        }
        let grid = BeatGrid {
            times: &beats,
            strengths: &strengths,
        };
        let accents = src.accents_of(first.clip);
        let stretch = Stretch {
            c0,
            c1,
            accents,
            fps: clip.fps,
        };
        let fitted = fit(grid, stretch, opts.limits);
        let (warp, knots, accents) = (fitted.warp, fitted.knots, fitted.shown);
        let warp = warp.within(0.0, (clip.frame_count - 1) as f64);
        let place = if r == 0 {
            // The dance starts at the floor origin.
            let start = Pose::sample(&plan, clip, warp.frame_at(0.0)).translations[0];
            FloorAlignment {
                theta: 0.0,
                dx: -start.x * src.unit_m,
                dz: -start.z * src.unit_m,
            }
        } else {
            runs[r - 1].place.compose(&joins[r - 1])
        };
        runs.push(Run {
            clip: first.clip,
            slots: w[0]..w[1],
            warp,
            place,
            start_s: beats[0],
            released_pins: fitted.released,
            knots,
            accents,
        });
    }
    Ok(runs)
}

/// The blend window of the seam into run `r` (r ≥ 1): one beat long (at most `blend_s`),
/// starting on the seam's beat when the previous clip has motion left to give, else
/// ending on it when the next clip has motion before its start, so that both ends of the
/// blend sit on beats and the blend's fastest mixing falls between them.
fn blend_window(src: &Source<'_>, runs: &[Run], slots: &[Slot], r: usize, blend_s: f64) -> Blend {
    let s = runs[r].start_s;
    if blend_s <= 0.0 {
        return Blend { from: s, to: s };
    }
    let next = &slots[runs[r].slots.start].beats;
    let prev = &slots[runs[r - 1].slots.end - 1].beats;
    let beat_after = (next[1] - next[0]).clamp(0.15, blend_s);
    let beat_before = (prev[prev.len() - 1] - prev[prev.len() - 2]).clamp(0.15, blend_s);
    let (a, b) = (&runs[r - 1], &runs[r]);
    let (ca, cb) = (&src.clips[a.clip], &src.clips[b.clip]);
    let left_after = (ca.frame_count as f64 - 1.0) - a.warp.frame_at(s + beat_after);
    let left_before = b.warp.frame_at(s - beat_before);
    if left_after >= 0.0 {
        Blend {
            from: s,
            to: s + beat_after,
        }
    } else if left_before >= 0.0 {
        Blend {
            from: s - beat_before,
            to: s,
        }
    } else {
        // Neither clip has a full beat to spare: what both have, centred on the seam.
        let spare_a = ((ca.frame_count as f64 - 1.0) - a.warp.frame_at(s)) / ca.fps;
        let spare_b = b.warp.frame_at(s) / cb.fps;
        let h = spare_a.min(spare_b).clamp(0.0, 0.5 * blend_s);
        Blend {
            from: s - h,
            to: s + h,
        }
    }
}

/// Seconds of distinct source motion `runs` play over `[0, duration_s]`: run `r` plays its
/// clip's frames `warp(start_r) … warp(start_{r+1})`; the stretches are merged per clip
/// and summed at each clip's frame rate. A short style looped through its own transitions
/// shows here: a whole song danced on a few seconds of one clip.
fn source_seconds(src: &Source<'_>, runs: &[Run], duration_s: f64) -> f64 {
    let mut spans: Vec<(usize, f64, f64)> = runs
        .iter()
        .enumerate()
        .map(|(r, run)| {
            let end = runs.get(r + 1).map_or(duration_s, |n| n.start_s);
            let last = (src.clips[run.clip].frame_count as f64 - 1.0).max(0.0);
            let a = run.warp.frame_at(run.start_s).clamp(0.0, last);
            let b = run.warp.frame_at(end.max(run.start_s)).clamp(0.0, last);
            (run.clip, a.min(b), a.max(b))
        })
        .collect();
    spans.sort_by(|x, y| x.0.cmp(&y.0).then(x.1.total_cmp(&y.1)));
    let mut merged: Vec<(usize, f64, f64)> = Vec::with_capacity(spans.len());
    for (c, a, b) in spans {
        match merged.last_mut() {
            Some(last) if last.0 == c && a <= last.2 => last.2 = last.2.max(b),
            _ => merged.push((c, a, b)),
        }
    }
    merged
        .iter()
        .map(|&(c, a, b)| (b - a) / src.clips[c].fps)
        .sum()
}

/// Lay `segments` on the time line `[0, duration_s]` at `fps`.
pub fn synthesize(
    src: &Source<'_>,
    segments: &[DanceSegment],
    duration_s: f64,
    fps: f64,
    opts: &SynthesisOptions,
) -> Result<Dance, SynthesisError> {
    if segments.is_empty() {
        return Err(SynthesisError::Empty);
    }
    if !(1.0..=240.0).contains(&fps) {
        return Err(SynthesisError::BadFps(fps));
    }
    let plan = FkPlan::new(src.skeleton);
    let slots = slots_of(src, segments)?;
    let runs = build_runs(src, segments, &slots, opts)?;
    let blends = blends_into(src, &runs, &slots, opts.blend_s);
    let seams: Vec<f64> = runs.iter().skip(1).map(|r| r.start_s).collect();
    let pose_of = |r: usize, t: f64| {
        let run = &runs[r];
        let mut p = Pose::sample(&plan, &src.clips[run.clip], run.warp.frame_at(t));
        p.place(&run.place, src.unit_m);
        p
    };

    let frames = (duration_s * fps).floor() as usize + 1;
    let channel_count = src.skeleton.channel_count();
    let mut values = Vec::with_capacity(frames * channel_count);
    let mut report = WarpReport {
        min_speed: f64::INFINITY,
        runs: runs.len(),
        pinned_accents: runs
            .iter()
            .map(|r| r.knots.iter().filter(|k| k.accent).count())
            .sum(),
        accents: runs.iter().map(|r| r.accents.len()).sum(),
        released_pins: runs.iter().map(|r| r.released_pins).sum(),
        held_s: opts.rest.held_s(duration_s),
        source_s: source_seconds(src, &runs, duration_s),
        ..WarpReport::default()
    };
    let mut prev: Option<(usize, f64)> = None;
    // Per blend (by the run it leads into): each joint's rotation from the old pose to the
    // new one on the previous frame, so the blend keeps turning the same way round.
    let mut turns: Vec<Option<Vec<DQuat>>> = vec![None; runs.len()];
    let composed = |t: f64, turns: &mut [Option<Vec<DQuat>>]| {
        let r = seams.partition_point(|&s| s <= t);
        let mut pose = pose_of(r, t);
        // Inside the blend into run r (it may start on the seam) or into run r + 1 (it may
        // end on that seam).
        for (into, b) in [
            (r, blends[r]),
            (r + 1, blends.get(r + 1).copied().unwrap_or(blends[0])),
        ] {
            if into == 0 || into >= runs.len() {
                continue;
            }
            let Some(u) = b.progress(t) else {
                continue;
            };
            let (before, after) = if into == r {
                (pose_of(r - 1, t), pose)
            } else {
                (pose, pose_of(r + 1, t))
            };
            pose = before.blend_continuing(&after, blend_weight(u), &mut turns[into]);
        }
        (r, pose)
    };
    let (held, shifts) = pauses_held(&opts.rest, |t| composed(t, &mut vec![None; runs.len()]).1);
    let mut pause_turns = None;
    let mut last_entered = 0;
    for i in 0..frames {
        opts.cancel.check()?;
        // The dance's own clock: the music's while it sounds, held where it is silent.
        let music_t = i as f64 / fps;
        let (t, rate) = opts.rest.dance_time(music_t);
        let entered = opts.rest.pauses_entered(music_t);
        if entered != last_entered {
            // Coming in from a pause the clock jumps ahead: a blend there starts afresh.
            turns.iter_mut().for_each(|t| *t = None);
            last_entered = entered;
        }
        let (r, mut pose) = composed(t, &mut turns);
        if entered > 0 {
            pose.place(&shifts[entered], 1.0);
        }
        // Coming in after a pause: from the pose held through it.
        match opts.rest.coming_in(music_t) {
            Some((k, weight)) => {
                pose = held[k].blend_continuing(&pose, weight, &mut pause_turns);
            }
            None => pause_turns = None,
        }
        pose.to_channels(src.skeleton, &mut values);
        if rate < 1.0 {
            // Resting or easing: not the clips' playback speed the limits are about.
            prev = None;
            continue;
        }
        let speed = runs[r].warp.rate_at(t) / src.clips[runs[r].clip].fps;
        report.record_speed(r, speed, &mut prev);
    }
    if let Some(fl) = &opts.foot_lock {
        lock_feet_at_blends(src, &blends, &opts.rest, fps, &mut values, fl);
    }
    let placements = placements(src, segments, &slots, &runs, duration_s);
    Ok(Dance {
        fps,
        channel_count,
        values,
        seams_s: seams,
        placements,
        warp: report,
    })
}

/// The blend into each run (none into the first).
fn blends_into(src: &Source<'_>, runs: &[Run], slots: &[Slot], blend_s: f64) -> Vec<Blend> {
    (0..runs.len())
        .map(|r| {
            if r == 0 {
                Blend {
                    from: f64::NEG_INFINITY,
                    to: f64::NEG_INFINITY,
                }
            } else {
                blend_window(src, runs, slots, r, blend_s)
            }
        })
        .collect()
}

/// The pose held through each pause of `rest` (`composed` gives the dance's pose at a
/// dance time), and the floor placement of the dance after each: `shifts[k]` places the
/// dance once it has come in from `k` pauses. The dance after pause `k` is turned and moved
/// on the floor so that the pose it comes in from stands where the held pose stands, facing
/// the same way: the blend between them then changes the body's posture, not its place.
fn pauses_held(rest: &Rest, composed: impl Fn(f64) -> Pose) -> (Vec<Pose>, Vec<FloorAlignment>) {
    let mut held = Vec::with_capacity(rest.pauses.len());
    let mut shifts = vec![FloorAlignment::IDENTITY];
    for p in &rest.pauses {
        let mut a = composed(p.held_at());
        a.place(&shifts[shifts.len() - 1], 1.0);
        let b = composed(p.comes_in_from());
        shifts.push(onto(&a, &b));
        held.push(a);
    }
    (held, shifts)
}

/// The floor move (in the poses' units) that puts `b`'s root where `a`'s is on the floor,
/// facing `a`'s way.
fn onto(a: &Pose, b: &Pose) -> FloorAlignment {
    // The root's turn about the vertical: the twist of its rotation about Y.
    let heading = |p: &Pose| {
        let q = p.rotations[0];
        2.0 * q.y.atan2(q.w)
    };
    let theta = heading(a) - heading(b);
    let turned = FloorAlignment {
        theta,
        dx: 0.0,
        dz: 0.0,
    }
    .apply(b.translations[0].to_array());
    FloorAlignment {
        theta,
        dx: a.translations[0].x - turned[0],
        dz: a.translations[0].z - turned[2],
    }
}

/// Foot locking where the blends are. The clips' own feet were cleaned at ingest and a
/// time warp keeps a planted foot planted: only the blends put two differently placed feet
/// together (at the seams, and where the dance comes in from a pause's held pose).
fn lock_feet_at_blends(
    src: &Source<'_>,
    blends: &[Blend],
    rest: &Rest,
    fps: f64,
    values: &mut [f64],
    fl: &FootLockOptions,
) {
    let coming_in = rest.pauses.iter().map(|p| Blend {
        from: p.to_s - p.ease_s,
        to: p.to_s,
    });
    let near: Vec<(usize, usize)> = blends
        .iter()
        .skip(1)
        .copied()
        .chain(coming_in)
        .filter(|b| b.to > b.from)
        .map(|b| {
            let a = ((b.from * fps).floor().max(0.0)) as usize;
            (a, ((b.to * fps).ceil().max(0.0)) as usize)
        })
        .collect();
    lock_feet_near(src.skeleton, src.real_unit_m, fps, values, fl, Some(&near));
}

fn placements(
    src: &Source<'_>,
    segments: &[DanceSegment],
    slots: &[Slot],
    runs: &[Run],
    duration_s: f64,
) -> Vec<Placement> {
    let run_of = |k: usize| runs.partition_point(|r| r.slots.end <= k);
    segments
        .iter()
        .enumerate()
        .map(|(s, seg)| {
            let node = &src.graph.nodes[seg.node];
            let ks: Vec<usize> = (0..slots.len()).filter(|&k| slots[k].seg == s).collect();
            let (k0, k1) = (ks[0], ks[ks.len() - 1]);
            let music_start_s = if s == 0 { 0.0 } else { seg.beats_s[0] };
            let music_end_s = seg.beats_s[16].min(duration_s);
            let (r0, r1) = (run_of(k0), run_of(k1));
            let (c0, c1) = (&src.clips[runs[r0].clip], &src.clips[runs[r1].clip]);
            let f0 = runs[r0].warp.frame_at(seg.beats_s[0]);
            let f1 = runs[r1].warp.frame_at(seg.beats_s[16]);
            let mut clips: Vec<String> = Vec::new();
            for &k in &ks {
                let name = &src.clips[src.graph.units[slots[k].unit].clip].name;
                if clips.last() != Some(name) {
                    clips.push(name.clone());
                }
            }
            let played: f64 = ks
                .iter()
                .map(|&k| {
                    let u = &src.graph.units[slots[k].unit];
                    let (a, b) = u.span();
                    (b - a) / src.clips[u.clip].fps
                })
                .sum();
            let (t0, t1) = (seg.beats_s[0], seg.beats_s[16]);
            let pinned = (r0..=r1)
                .flat_map(|r| runs[r].knots.iter())
                .filter(|k| k.accent && k.t >= t0 && k.t < t1)
                .count();
            Placement {
                music_start_s,
                music_end_s,
                node: seg.node,
                clip: c0.name.clone(),
                clips,
                style: node.style.clone().or_else(|| c0.style.clone()),
                clip_start_s: f0.max(0.0) / c0.fps,
                clip_end_s: f1.max(0.0) / c1.fps,
                speed: played / (seg.beats_s[16] - seg.beats_s[0]).max(1e-9),
                accents_on_beats: pinned,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::Blend;

    #[test]
    fn a_blend_begins_on_its_first_instant_and_ends_before_its_last() {
        let b = Blend { from: 1.0, to: 2.0 };
        assert_eq!(b.progress(1.0), Some(0.0));
        assert_eq!(b.progress(1.5), Some(0.5));
        assert_eq!(b.progress(2.0), None);
        assert_eq!(b.progress(0.999), None);
        let empty = Blend { from: 1.0, to: 1.0 };
        assert_eq!(empty.progress(1.0), None);
        let none = Blend {
            from: f64::NEG_INFINITY,
            to: f64::NEG_INFINITY,
        };
        assert_eq!(none.progress(0.0), None);
    }
}
