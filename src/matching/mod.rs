//! Motion-to-music matching (Kim et al. 2009, section "Motion-to-Music Matching").
//!
//! Step 1 finds graph paths, one node per music segment, whose motion
//! self-similarity matrix is closest to the music's (Eq. 7–8) by beam search;
//! every path within a threshold of the best is a candidate. Step 2 re-ranks
//! the candidates by the deviation from the music-motion feature correlations
//! (Eq. 9–12). The `random` strategy is the paper's baseline random walk.
//! docs/matching.md gives the normalisation, the search and its measured
//! optimality and speed.

pub mod beam;
pub mod correlation;
pub mod default_model;
pub mod exhaustive;
pub mod normalize;
pub mod profile;
pub mod random_walk;
pub mod song;
pub mod space;
pub mod ssm;

pub use beam::{beam_search, beam_search_with, BeamOptions, Candidate, StepCost};
pub use correlation::{learn, CorrelationModel, ExamplePair, FeaturePair, PairKind};
pub use default_model::default_model;
pub use normalize::FeatureStats;
pub use song::{
    earned_prior, match_song, song_graph, style_prior, SongFilter, SongGraph, SongMatch, SongMusic,
};
pub use space::{MotionSpace, DEFAULT_CACHE_BYTES};
pub use ssm::{ssm, ssm_correlation, ssm_difference};

use serde::{Deserialize, Serialize};

use crate::error_code::ErrorCode;
use crate::graph::MotionGraph;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Strategy {
    /// The method: self-similarity matching plus correlation re-ranking.
    Matched,
    /// The paper's baseline: a random walk through the graph, beats aligned.
    Random,
}

#[derive(Debug, Clone, PartialEq)]
pub struct MatchOptions {
    /// States kept per beam step.
    pub beam_width: usize,
    /// States kept per last node at each step (diversity of the beam).
    pub per_node: usize,
    /// Candidates are the paths within this fraction of the best SSM difference.
    pub threshold: f64,
    /// At most this many candidates go to the correlation step.
    pub max_candidates: usize,
    /// Memory allowed for the pairwise motion-distance cache.
    pub cache_bytes: usize,
    /// Weight of the correlation deviation (Eq. 12) inside the search, against the SSM
    /// term `C_S / S`; 0 searches on Eq. 8 alone, as the paper's step 1 does.
    pub correlation_weight: f64,
    /// Weight of the off-beat term inside the search and in step 2: the mean share of the
    /// path's accents that the time warp does not land on a beat (`SongFilter::landed`);
    /// 0 leaves it out.
    pub beat_weight: f64,
    /// Weight of the style prior inside the search and in step 2: per segment, the
    /// window's cost in nats for the share of the offered windows its style holds
    /// (`song::style_prior`); 0 leaves it out, and a song graph of one style has none.
    pub style_weight: f64,
    /// Weight of the energy-inside-a-segment term inside the search and in step 2: per
    /// segment, the mean absolute difference between the music's bar profile and the
    /// window's (`profile`); 0 leaves it out.
    pub profile_weight: f64,
    /// Candidates differ from each other in at least this fraction of segments.
    pub diversity: f64,
    /// Use rayon inside the search.
    pub parallel: bool,
    /// Checked once per beam step.
    pub cancel: crate::cancel::Cancel,
}

impl Default for MatchOptions {
    fn default() -> Self {
        let b = BeamOptions::default();
        Self {
            beam_width: b.beam_width,
            per_node: b.per_node,
            threshold: b.threshold,
            max_candidates: b.max_candidates,
            cache_bytes: space::DEFAULT_CACHE_BYTES,
            correlation_weight: 0.0,
            beat_weight: 0.0,
            style_weight: 0.0,
            profile_weight: 0.0,
            diversity: b.diversity,
            parallel: b.parallel,
            cancel: b.cancel,
        }
    }
}

impl MatchOptions {
    fn beam(&self) -> BeamOptions {
        BeamOptions {
            beam_width: self.beam_width,
            per_node: self.per_node,
            threshold: self.threshold,
            max_candidates: self.max_candidates,
            diversity: self.diversity,
            parallel: self.parallel,
            cancel: self.cancel.clone(),
        }
    }

    fn validate(&self) -> Result<(), MatchError> {
        let bad = |m: &str| Err(MatchError::InvalidOption(m.into()));
        if self.beam_width == 0 || self.beam_width > 1_000_000 {
            return bad("beam_width must be within 1..=1000000");
        }
        if self.per_node == 0 || self.per_node > 1000 {
            return bad("per_node must be within 1..=1000");
        }
        if !(self.threshold.is_finite() && self.threshold >= 0.0) {
            return bad("threshold must be a finite fraction >= 0");
        }
        if self.max_candidates == 0 {
            return bad("max_candidates must be at least 1");
        }
        if !(self.correlation_weight.is_finite() && self.correlation_weight >= 0.0) {
            return bad("correlation_weight must be a finite number >= 0");
        }
        if !(self.beat_weight.is_finite() && self.beat_weight >= 0.0) {
            return bad("beat_weight must be a finite number >= 0");
        }
        if !(self.style_weight.is_finite() && self.style_weight >= 0.0) {
            return bad("style_weight must be a finite number >= 0");
        }
        if !(self.profile_weight.is_finite() && self.profile_weight >= 0.0) {
            return bad("profile_weight must be a finite number >= 0");
        }
        if !(0.0..=1.0).contains(&self.diversity) {
            return bad("diversity must be within 0..=1");
        }
        Ok(())
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct MatchResult {
    /// Graph node indices, one per music segment.
    pub path: Vec<usize>,
    /// Eq. 8 between the music SSM and the path's motion SSM.
    pub ssm_difference: f64,
    /// Summed Eq. 12 deviation of the path under the correlation model.
    pub correlation_cost: f64,
    /// Candidates the correlation step chose from (1 for the random walk).
    pub candidates: usize,
    /// Pearson r between the upper triangles of the two SSMs (evaluation).
    pub ssm_correlation: f64,
    /// Rank (0 = best search cost) of the candidate step 2 chose.
    pub winner_rank: usize,
    /// Mean fraction of segments in which two candidates differ.
    pub candidate_diversity: f64,
    /// The music's self-similarity matrix (Eq. 7), n×n row-major over the segments.
    pub music_ssm: Vec<f64>,
    /// The chosen path's motion self-similarity matrix, same layout.
    pub motion_ssm: Vec<f64>,
}

#[derive(Debug, thiserror::Error)]
pub enum MatchError {
    #[error("the song has no music segments")]
    NoSegments,
    #[error("feature row {row} has {found} values, expected {expected}")]
    FeatureLength {
        row: usize,
        expected: usize,
        found: usize,
    },
    #[error("feature {feature} of row {row} is not a finite number")]
    NonFiniteFeature { row: usize, feature: usize },
    #[error("invalid feature statistics: {0}")]
    InvalidStats(String),
    #[error("the motion graph has no nodes")]
    EmptyGraph,
    #[error("invalid motion graph: {0}")]
    InvalidGraph(String),
    #[error("invalid correlation model: {0}")]
    InvalidModel(String),
    #[error("invalid matching option: {0}")]
    InvalidOption(String),
    #[error("the motion graph has no path of {segments} segments")]
    NoPath { segments: usize },
    #[error(transparent)]
    Cancelled(#[from] crate::cancel::Cancelled),
    #[error("the library has no motion of style `{0}`")]
    NoStyle(String),
}

impl MatchError {
    pub fn code(&self) -> ErrorCode {
        match self {
            MatchError::NoSegments => ErrorCode::NoMusicSegments,
            MatchError::FeatureLength { .. } | MatchError::NonFiniteFeature { .. } => {
                ErrorCode::InvalidMusicFeatures
            }
            MatchError::InvalidStats(_) => ErrorCode::InvalidMusicStats,
            MatchError::EmptyGraph => ErrorCode::EmptyLibrary,
            MatchError::InvalidGraph(_) => ErrorCode::InvalidGraph,
            MatchError::InvalidModel(_) => ErrorCode::InvalidCorrelationModel,
            MatchError::InvalidOption(_) => ErrorCode::InvalidOption,
            MatchError::NoPath { .. } => ErrorCode::NoPath,
            MatchError::Cancelled(_) => ErrorCode::Cancelled,
            MatchError::NoStyle(_) => ErrorCode::UnknownStyle,
        }
    }
}

/// Choose the graph path for a song. `music_features` are raw (segments × 30),
/// z-scored with `music_stats` = (corpus mean, corpus std); the graph's node
/// features are z-scored against the graph itself. `model` indices must match
/// the feature order (see [`CorrelationModel::resolve`]).
pub fn choose_path(
    music_features: &[Vec<f64>],
    music_stats: (&[f64], &[f64]),
    graph: &MotionGraph,
    model: &CorrelationModel,
    strategy: Strategy,
    seed: u64,
    opts: &MatchOptions,
) -> Result<MatchResult, MatchError> {
    opts.validate()?;
    let space = MotionSpace::new(graph, opts.cache_bytes)?;
    choose_path_in(
        &space,
        music_features,
        music_stats,
        model,
        strategy,
        seed,
        opts,
    )
}

/// [`choose_path`] over a prepared (reusable) [`MotionSpace`].
pub fn choose_path_in(
    space: &MotionSpace,
    music_features: &[Vec<f64>],
    music_stats: (&[f64], &[f64]),
    model: &CorrelationModel,
    strategy: Strategy,
    seed: u64,
    opts: &MatchOptions,
) -> Result<MatchResult, MatchError> {
    opts.validate()?;
    if music_features.is_empty() {
        return Err(MatchError::NoSegments);
    }
    let music = normalize::normalise_music(music_features, music_stats.0, music_stats.1)?;
    search(space, &music, &music, &[], &[], model, strategy, seed, opts)
}

/// What the search adds to the SSM term for putting a node at a segment: the correlation
/// deviation (Eq. 12), the share of the node's accents that will miss the beat, and the
/// node's style prior.
struct Deviation<'a> {
    model: &'a CorrelationModel,
    music: &'a [Vec<f64>],
    space: &'a MotionSpace,
    weight: f64,
    /// Per local node, with its weight (already divided by the segment count).
    off_beat: &'a [f64],
    beat_weight: f64,
    /// Per local node, the style prior in nats (empty: none), and its weight (already
    /// divided by the segment count).
    prior: &'a [f64],
    style_weight: f64,
    /// The largest group's prior, the highest: what a window whose motion the path has
    /// already danced all of costs ([`Deviation::node`]).
    repeat_prior: f64,
    /// Per local node, the graph units it plays (empty: each window is its own motion).
    material: &'a [&'a [usize]],
    /// Bar profiles of the segments and the local nodes, with their weight (already
    /// divided by the segment count); no music profiles: no term.
    profiles: profile::Profiles<'a>,
    profile_weight: f64,
}

impl Deviation<'_> {
    /// The energy-inside-a-segment term of `node` on segment `t`.
    fn profile(&self, t: usize, node: usize) -> f64 {
        match self.profiles.music.get(t).copied().flatten() {
            Some(m) if self.profile_weight > 0.0 => {
                self.profile_weight
                    * profile::distance(&m, self.profiles.nodes.get(node).and_then(Option::as_ref))
            }
            _ => 0.0,
        }
    }

    /// The beat term and the style prior of a node (0 where they are not known) after
    /// the path `before`.
    ///
    /// The prior pays for the motion a style brings, not for playing it again: a
    /// discounted window's prior `p` moves towards the largest group's `p_max` by the
    /// share of its motion the path `before` has already danced,
    /// `p' = p_max − f·(p_max − p)`, `f` the share of its units that no window of `before`
    /// holds (of the window itself, when units are not known). The prior undoes the
    /// largest group's advantage of numbers in *choosing* motion; motion already danced is
    /// no new choice, and with its discount on every repeat a style of a few seconds of
    /// motion fills a whole song by looping them (a 170 s song danced on 3.7 s of one
    /// Charleston clip, docs/matching.md). The largest group's windows cost what they did.
    fn node(&self, before: &[usize], node: usize) -> f64 {
        let beat = self
            .off_beat
            .get(node)
            .map_or(0.0, |s| self.beat_weight * s);
        let prior = self.prior.get(node).map_or(0.0, |&p| {
            if p < self.repeat_prior {
                self.repeat_prior - self.fresh(before, node) * (self.repeat_prior - p)
            } else {
                p
            }
        });
        beat + self.style_weight * prior
    }

    /// The share of `node`'s motion (its units) that no window of `before` plays.
    fn fresh(&self, before: &[usize], node: usize) -> f64 {
        match self.material.get(node) {
            Some(units) if !units.is_empty() => {
                let played = |u: &usize| before.iter().any(|&b| self.material[b].contains(u));
                units.iter().filter(|u| !played(u)).count() as f64 / units.len() as f64
            }
            _ if before.contains(&node) => 0.0,
            _ => 1.0,
        }
    }
}

impl StepCost for Deviation<'_> {
    fn step(&self, prefix: &[usize], node: usize) -> f64 {
        let t = prefix.len();
        let prev = prefix.last().copied();
        let fixed = self.node(prefix, node) + self.profile(t, node);
        if self.weight == 0.0 {
            return fixed;
        }
        let y = self.space.features_at(node, t + 1 == self.music.len());
        let x = &self.music[t];
        let mut d = 0.0;
        for p in &self.model.pairs {
            match p.kind {
                PairKind::Level => d += (p.predict(x[p.music_feature]) - y[p.motion_feature]).abs(),
                PairKind::Delta => {
                    if let Some(prev) = prev {
                        let dx = x[p.music_feature] - self.music[t - 1][p.music_feature];
                        let dy = y[p.motion_feature] - self.space.features(prev)[p.motion_feature];
                        d += (p.predict(dx) - dy).abs();
                    }
                }
            }
        }
        self.weight * d + fixed
    }
}

/// Mean fraction of segments in which two candidates differ, over all pairs (0 for one).
fn diversity(paths: &[&[usize]]) -> f64 {
    let mut total = 0.0;
    let mut pairs = 0usize;
    for i in 0..paths.len() {
        for j in 0..i {
            let s = paths[i].len().max(1);
            let differ = paths[i]
                .iter()
                .zip(paths[j])
                .filter(|(a, b)| a != b)
                .count();
            total += differ as f64 / s as f64;
            pairs += 1;
        }
    }
    if pairs == 0 {
        0.0
    } else {
        total / pairs as f64
    }
}

/// What each local node costs wherever it is put, and the motion it plays.
#[derive(Debug, Clone, Copy, Default)]
pub struct NodeCosts<'a> {
    /// Per node, the share of its accents that will miss the beat (empty: no beat term).
    pub off_beat: &'a [f64],
    /// Per node, the style prior in nats (empty: none).
    pub prior: &'a [f64],
    /// Per node, the graph units it plays, for the prior's repeats ([`Deviation::node`];
    /// empty: each window is its own motion).
    pub material: &'a [&'a [usize]],
}

/// Both steps on normalised music: `music` (segments × 30) for the SSM, `correlates`
/// (segments × the model's music features) for Eq. 12, `off_beat` (per node of `space`,
/// or empty) for the beat term, `prior` (per node, in nats, or empty) for the style prior.
#[allow(clippy::too_many_arguments)]
pub fn search(
    space: &MotionSpace,
    music: &[Vec<f64>],
    correlates: &[Vec<f64>],
    off_beat: &[f64],
    prior: &[f64],
    model: &CorrelationModel,
    strategy: Strategy,
    seed: u64,
    opts: &MatchOptions,
) -> Result<MatchResult, MatchError> {
    search_with(
        space,
        music,
        correlates,
        NodeCosts {
            off_beat,
            prior,
            material: &[],
        },
        profile::Profiles::default(),
        model,
        strategy,
        seed,
        opts,
    )
}

/// The inputs agree in length: one row per segment, and one entry per node (or none,
/// where the term is optional) for the window profiles, off-beat shares and style priors.
fn check_lengths(
    space: &MotionSpace,
    music: &[Vec<f64>],
    correlates: &[Vec<f64>],
    terms: &NodeCosts<'_>,
    profiles: &profile::Profiles<'_>,
) -> Result<(), MatchError> {
    let per_node = |n: usize, what: &str| {
        if n != 0 && n != space.len() {
            Err(MatchError::InvalidGraph(format!(
                "{} nodes but {n} {what}",
                space.len()
            )))
        } else {
            Ok(())
        }
    };
    if !profiles.music.is_empty() && profiles.music.len() != music.len() {
        return Err(MatchError::InvalidGraph(format!(
            "{} segments but {} bar profiles",
            music.len(),
            profiles.music.len()
        )));
    }
    per_node(profiles.nodes.len(), "window profiles")?;
    if music.is_empty() || correlates.len() != music.len() {
        return Err(MatchError::NoSegments);
    }
    per_node(terms.off_beat.len(), "off-beat shares")?;
    per_node(terms.prior.len(), "style priors")?;
    per_node(terms.material.len(), "unit lists")
}

/// [`search`] with the bar profiles of the segments and of the local nodes (each empty or
/// one per segment / node) for the energy-inside-a-segment term.
#[allow(clippy::too_many_arguments)]
pub fn search_with(
    space: &MotionSpace,
    music: &[Vec<f64>],
    correlates: &[Vec<f64>],
    terms: NodeCosts<'_>,
    profiles: profile::Profiles<'_>,
    model: &CorrelationModel,
    strategy: Strategy,
    seed: u64,
    opts: &MatchOptions,
) -> Result<MatchResult, MatchError> {
    opts.validate()?;
    check_lengths(space, music, correlates, &terms, &profiles)?;
    let NodeCosts {
        off_beat, prior, ..
    } = terms;
    model.validate(correlates[0].len(), space.dims())?;
    let segments = music.len();
    let music_ssm = ssm(music);
    // A whole path's rows: its last node as the song's last segment shows it.
    let motion_rows = |path: &[usize]| -> Vec<&[f64]> {
        let s = path.len();
        path.iter()
            .enumerate()
            .map(|(k, &i)| space.features_at(i, k + 1 == s))
            .collect()
    };
    let finish = |path: Vec<usize>, candidates: usize, rank: usize, diversity: f64| {
        let motion_ssm = space.path_ssm(&path);
        MatchResult {
            ssm_difference: ssm_difference(&music_ssm, &motion_ssm),
            correlation_cost: model.deviation(correlates, &motion_rows(&path)),
            candidates,
            ssm_correlation: ssm_correlation(&music_ssm, &motion_ssm),
            winner_rank: rank,
            candidate_diversity: diversity,
            music_ssm: music_ssm.clone(),
            motion_ssm,
            path,
        }
    };
    match strategy {
        Strategy::Random => Ok(finish(
            random_walk::random_walk(space, segments, seed)?,
            1,
            0,
            0.0,
        )),
        Strategy::Matched => {
            // Eq. 12 made dimensionless too: per segment and pair; the beat term per
            // segment.
            let correlate = opts.correlation_weight > 0.0 && !model.pairs.is_empty();
            let beat = opts.beat_weight > 0.0 && !off_beat.is_empty();
            let styled = opts.style_weight > 0.0 && !prior.is_empty();
            let profiled = opts.profile_weight > 0.0 && !profiles.music.is_empty();
            let cost = Deviation {
                model,
                music: correlates,
                space,
                weight: if correlate {
                    opts.correlation_weight / (segments as f64 * model.pairs.len().max(1) as f64)
                } else {
                    0.0
                },
                off_beat: if beat { off_beat } else { &[] },
                beat_weight: opts.beat_weight / segments as f64,
                prior: if styled { prior } else { &[] },
                style_weight: opts.style_weight / segments as f64,
                repeat_prior: prior.iter().copied().fold(0.0, f64::max),
                material: terms.material,
                profiles,
                profile_weight: if profiled {
                    opts.profile_weight / segments as f64
                } else {
                    0.0
                },
            };
            let extra: Option<&dyn StepCost> =
                (correlate || beat || styled || profiled).then_some(&cost);
            let found = beam_search_with(space, &music_ssm, segments, extra, &opts.beam());
            opts.cancel.check()?;
            if found.is_empty() {
                return Err(MatchError::NoPath { segments });
            }
            let count = found.len();
            let spread = diversity(&found.iter().map(|c| c.path.as_slice()).collect::<Vec<_>>());
            // Step 2: the smallest deviation wins (plus the beat term and the style prior
            // when there are, on the search's scale, so that step 2 does not undo them);
            // ties go to the better search cost (the candidates come best first), so the
            // choice is deterministic.
            let per_pair = 1.0 / (segments as f64 * model.pairs.len().max(1) as f64);
            let deviation_weight = if correlate {
                opts.correlation_weight * per_pair
            } else {
                per_pair
            };
            let step2 = |path: &[usize]| {
                let d = model.deviation(correlates, &motion_rows(path)) * deviation_weight;
                d + path
                    .iter()
                    .enumerate()
                    .map(|(t, &i)| cost.node(&path[..t], i) + cost.profile(t, i))
                    .sum::<f64>()
            };
            let (rank, best) = found
                .into_iter()
                .map(|c| (step2(&c.path), c))
                .enumerate()
                .min_by(|(ia, (da, _)), (ib, (db, _))| da.total_cmp(db).then(ia.cmp(ib)))
                .map(|(i, (_, c))| (i, c))
                .expect("at least one candidate");
            Ok(finish(best.path, count, rank, spread))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The style prior of a discounted window moves to the largest group's by the share
    /// of its units the path has already danced; the largest group's windows, and a path
    /// without the window's motion, keep their own.
    #[test]
    fn the_style_prior_pays_only_for_motion_not_yet_danced() {
        let model = CorrelationModel {
            name: String::new(),
            provenance: String::new(),
            pairs: Vec::new(),
        };
        let music = vec![vec![0.0]; 4];
        let space = MotionSpace::from_parts(vec![vec![0.0]; 4], vec![vec![0]; 4], 0).unwrap();
        // Windows 0-2 are a small style (prior 0) over units 0-2; window 3 is the largest
        // group's (prior 2).
        let material: [&[usize]; 4] = [&[0, 1], &[1, 2], &[2], &[7]];
        let prior = [0.0, 0.0, 0.0, 2.0];
        fn cost<'a>(
            (model, music, space): (&'a CorrelationModel, &'a [Vec<f64>], &'a MotionSpace),
            prior: &'a [f64],
            material: &'a [&'a [usize]],
        ) -> Deviation<'a> {
            Deviation {
                model,
                music,
                space,
                weight: 0.0,
                off_beat: &[],
                beat_weight: 0.0,
                prior,
                style_weight: 1.0,
                repeat_prior: 2.0,
                material,
                profiles: profile::Profiles::default(),
                profile_weight: 0.0,
            }
        }
        let parts = (&model, music.as_slice(), &space);
        let with_units = cost(parts, &prior, &material);
        let close = |a: f64, b: f64| (a - b).abs() < 1e-12;
        assert!(close(with_units.node(&[], 0), 0.0));
        assert!(close(with_units.node(&[3], 0), 0.0), "other motion danced");
        assert!(close(with_units.node(&[2], 1), 1.0), "half of it danced");
        assert!(close(with_units.node(&[1], 0), 1.0), "half of it danced");
        assert!(
            close(with_units.node(&[3, 0, 2], 1), 2.0),
            "all of it danced"
        );
        assert!(close(with_units.node(&[0], 0), 2.0), "the window again");
        assert!(
            close(with_units.node(&[3, 3], 3), 2.0),
            "the largest group's"
        );
        // Without units, a window is its own motion.
        let by_window = cost(parts, &prior, &[]);
        assert!(close(by_window.node(&[1], 0), 0.0));
        assert!(close(by_window.node(&[1, 0], 0), 2.0));
    }
}
