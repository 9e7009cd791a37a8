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
pub mod random_walk;
pub mod space;
pub mod ssm;

pub use beam::{beam_search, BeamOptions, Candidate};
pub use correlation::{learn, CorrelationModel, ExamplePair, FeaturePair, PairKind};
pub use default_model::default_model;
pub use normalize::FeatureStats;
pub use space::{MotionSpace, DEFAULT_CACHE_BYTES};
pub use ssm::{ssm, ssm_correlation, ssm_difference};

use crate::error_code::ErrorCode;
use crate::generate::Strategy;
use crate::graph::MotionGraph;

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
    model.validate(music[0].len(), space.dims())?;
    let segments = music.len();
    let music_ssm = ssm(&music);
    let motion_rows =
        |path: &[usize]| -> Vec<&[f64]> { path.iter().map(|&i| space.features(i)).collect() };
    let finish = |path: Vec<usize>, candidates: usize| {
        let motion_ssm = space.path_ssm(&path);
        MatchResult {
            ssm_difference: ssm_difference(&music_ssm, &motion_ssm),
            correlation_cost: model.deviation(&music, &motion_rows(&path)),
            candidates,
            ssm_correlation: ssm_correlation(&music_ssm, &motion_ssm),
            path,
            music_ssm: music_ssm.clone(),
            motion_ssm,
        }
    };
    match strategy {
        Strategy::Random => Ok(finish(random_walk::random_walk(space, segments, seed)?, 1)),
        Strategy::Matched => {
            let found = beam_search(space, &music_ssm, segments, &opts.beam());
            opts.cancel.check()?;
            if found.is_empty() {
                return Err(MatchError::NoPath { segments });
            }
            let count = found.len();
            // Smallest deviation wins; ties go to the better SSM match (the
            // candidates come best first), so the choice is deterministic.
            let best = found
                .into_iter()
                .map(|c| (model.deviation(&music, &motion_rows(&c.path)), c))
                .enumerate()
                .min_by(|(ia, (da, _)), (ib, (db, _))| da.total_cmp(db).then(ia.cmp(ib)))
                .map(|(_, (_, c))| c)
                .expect("at least one candidate");
            Ok(finish(best.path, count))
        }
    }
}
