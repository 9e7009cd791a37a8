//! Step 2 of the matching: music-to-motion feature correlations (Eq. 9–12).
//!
//! A model is a list of strongly correlated (music feature, motion feature)
//! pairs, each with a regression line R on z-scored features, either on the
//! segment values themselves (Level, Eq. 9) or on their segment-to-segment
//! changes (Delta, Eq. 10). A candidate path's cost is the summed deviation
//! |R(F^music) − F^motion| (Eq. 12) over pairs and segments; the smallest wins.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::normalize::FeatureStats;
use super::MatchError;
use crate::music::MusicAnalysis;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PairKind {
    /// The features of one segment (Eq. 9).
    Level,
    /// The change from one segment to the next (Eq. 10).
    Delta,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FeaturePair {
    /// Index into the music feature vector; re-resolved from `music_name` by
    /// [`CorrelationModel::resolve`].
    pub music_feature: usize,
    pub motion_feature: usize,
    pub music_name: String,
    pub motion_name: String,
    pub kind: PairKind,
    /// Pearson r (learned) or the assumed strength (default model).
    pub r: f64,
    /// R(x) = slope · x + intercept, on z-scored features.
    pub slope: f64,
    pub intercept: f64,
    /// Where the pair comes from: a citation or the training set.
    pub source: String,
    /// Direction of the relation: +1 or −1.
    pub sign: i8,
}

impl FeaturePair {
    #[inline]
    pub fn predict(&self, music: f64) -> f64 {
        self.slope * music + self.intercept
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CorrelationModel {
    pub name: String,
    pub provenance: String,
    pub pairs: Vec<FeaturePair>,
}

impl CorrelationModel {
    /// Point every pair's indices at the features of these names, dropping
    /// (with a warning) pairs whose names are missing. Makes a stored model
    /// survive a reordering of the feature lists.
    pub fn resolve(&self, music_names: &[&str], motion_names: &[&str]) -> CorrelationModel {
        let pairs = self
            .pairs
            .iter()
            .filter_map(|p| {
                let mi = music_names.iter().position(|n| *n == p.music_name);
                let vi = motion_names.iter().position(|n| *n == p.motion_name);
                match (mi, vi) {
                    (Some(mi), Some(vi)) => Some(FeaturePair {
                        music_feature: mi,
                        motion_feature: vi,
                        ..p.clone()
                    }),
                    _ => {
                        tracing::warn!(
                            model = %self.name,
                            music = %p.music_name,
                            motion = %p.motion_name,
                            "correlation pair dropped: feature name not found"
                        );
                        None
                    }
                }
            })
            .collect();
        CorrelationModel {
            name: self.name.clone(),
            provenance: self.provenance.clone(),
            pairs,
        }
    }

    /// Every index within the feature vectors and every number finite.
    pub fn validate(&self, music_dims: usize, motion_dims: usize) -> Result<(), MatchError> {
        for (k, p) in self.pairs.iter().enumerate() {
            if p.music_feature >= music_dims || p.motion_feature >= motion_dims {
                return Err(MatchError::InvalidModel(format!(
                    "pair {k} ({} -> {}) indexes feature {}/{} outside {music_dims}/{motion_dims}",
                    p.music_name, p.motion_name, p.music_feature, p.motion_feature
                )));
            }
            if !(p.slope.is_finite() && p.intercept.is_finite() && p.r.is_finite()) {
                return Err(MatchError::InvalidModel(format!(
                    "pair {k} has a non-finite coefficient"
                )));
            }
        }
        Ok(())
    }

    /// Summed Eq. 12 deviation of one candidate: `music[k]` and `motion[k]` are
    /// the normalised features of segment k and of the path's k-th node.
    pub fn deviation<M: AsRef<[f64]>, V: AsRef<[f64]>>(&self, music: &[M], motion: &[V]) -> f64 {
        let s = music.len().min(motion.len());
        let mut total = 0.0;
        for p in &self.pairs {
            let x = |k: usize| music[k].as_ref()[p.music_feature];
            let y = |k: usize| motion[k].as_ref()[p.motion_feature];
            match p.kind {
                PairKind::Level => {
                    for k in 0..s {
                        total += (p.predict(x(k)) - y(k)).abs();
                    }
                }
                PairKind::Delta => {
                    for k in 1..s {
                        total += (p.predict(x(k) - x(k - 1)) - (y(k) - y(k - 1))).abs();
                    }
                }
            }
        }
        total
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string(self).expect("a model always serialises")
    }

    pub fn from_json(text: &str) -> Result<Self, serde_json::Error> {
        serde_json::from_str(text)
    }
}

/// One music/dance example: both cut into the same segments (time-aligned).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ExamplePair {
    /// segments × music features, raw.
    pub music: Vec<Vec<f64>>,
    /// segments × motion features, raw, one row per music segment.
    pub motion: Vec<Vec<f64>>,
}

/// An example pair from a music analysis and the dance's features computed
/// over each music segment's time span. Extra rows on either side are cut.
pub fn example_pair_from(
    music: &MusicAnalysis,
    dance_features_per_music_segment: Vec<Vec<f64>>,
) -> ExamplePair {
    let mut motion = dance_features_per_music_segment;
    let n = music.segments.len().min(motion.len());
    motion.truncate(n);
    ExamplePair {
        music: music.segments[..n]
            .iter()
            .map(|s| s.features.clone())
            .collect(),
        motion,
    }
}

/// Pearson r; None when undefined (fewer than 3 values, a constant side, or
/// non-finite input).
pub fn pearson(x: &[f64], y: &[f64]) -> Option<f64> {
    let n = x.len();
    if n != y.len() || n < 3 {
        return None;
    }
    let mx = x.iter().sum::<f64>() / n as f64;
    let my = y.iter().sum::<f64>() / n as f64;
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (a, b) in x.iter().zip(y) {
        let (dx, dy) = (a - mx, b - my);
        sxy += dx * dy;
        sxx += dx * dx;
        syy += dy * dy;
    }
    let scale = sxx.sqrt() * syy.sqrt();
    if !(scale.is_finite() && scale > 1e-12 * n as f64) {
        return None;
    }
    let r = (sxy / scale).clamp(-1.0, 1.0);
    r.is_finite().then_some(r)
}

/// Least-squares line y ≈ slope·x + intercept; None when x is constant.
pub fn fit_line(x: &[f64], y: &[f64]) -> Option<(f64, f64)> {
    let n = x.len();
    if n != y.len() || n < 2 {
        return None;
    }
    let mx = x.iter().sum::<f64>() / n as f64;
    let my = y.iter().sum::<f64>() / n as f64;
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for (a, b) in x.iter().zip(y) {
        sxy += (a - mx) * (b - my);
        sxx += (a - mx) * (a - mx);
    }
    if sxx.is_nan() || sxx <= 1e-12 * n as f64 {
        return None;
    }
    let slope = sxy / sxx;
    Some((slope, my - slope * mx))
}

/// Learn a model, naming features `music_<i>` / `motion_<j>`; see [`learn_with_names`].
pub fn learn(pairs: &[ExamplePair], threshold: f64) -> CorrelationModel {
    learn_with_names(pairs, threshold, &[], &[])
}

/// Learn a model from example pairs (Eq. 9–11).
///
/// Features are z-scored over all segments of all pairs (standing in for the
/// corpus and library statistics used at matching time). Pearson r is taken
/// for every (music i, motion j) over all segments (Level) and over the
/// consecutive-segment changes inside each pair (Delta); pairs with |r| ≥
/// `threshold` get a least-squares line. Malformed examples (rows of another
/// length, non-finite values, unequal segment counts) are skipped with a
/// warning. A threshold outside [0, 1] is clamped; NaN learns nothing.
/// Names missing from the lists fall back to `music_<i>` / `motion_<j>`.
pub fn learn_with_names(
    pairs: &[ExamplePair],
    threshold: f64,
    music_names: &[&str],
    motion_names: &[&str],
) -> CorrelationModel {
    let threshold = if threshold.is_nan() {
        f64::INFINITY
    } else {
        threshold.clamp(0.0, 1.0)
    };
    let dims = pairs
        .iter()
        .find_map(|p| Some((p.music.first()?.len(), p.motion.first()?.len())));
    let mut model = CorrelationModel {
        name: "learned".into(),
        provenance: String::new(),
        pairs: Vec::new(),
    };
    let Some((dm, dv)) = dims else {
        model.provenance = "learned from 0 example pairs".into();
        return model;
    };
    let usable = usable_pairs(pairs, dm, dv);
    let music_rows: Vec<Vec<f64>> = usable
        .iter()
        .flat_map(|p| p.music.iter().cloned())
        .collect();
    let motion_rows: Vec<Vec<f64>> = usable
        .iter()
        .flat_map(|p| p.motion.iter().cloned())
        .collect();
    let segments = music_rows.len();
    model.provenance = format!(
        "learned from {} example pairs ({segments} segments), |r| >= {threshold}, features z-scored over the examples",
        usable.len()
    );
    if segments < 3 {
        return model;
    }
    let (Ok(ms), Ok(vs)) = (
        FeatureStats::from_rows(&music_rows),
        FeatureStats::from_rows(&motion_rows),
    ) else {
        return model;
    };
    // Column-major normalised features, plus per-pair consecutive differences.
    let column = |rows: &[Vec<f64>], stats: &FeatureStats, d: usize| -> Vec<Vec<f64>> {
        let z: Vec<Vec<f64>> = rows.iter().map(|r| stats.normalise(r)).collect();
        (0..d).map(|k| z.iter().map(|r| r[k]).collect()).collect()
    };
    let mcol = column(&music_rows, &ms, dm);
    let vcol = column(&motion_rows, &vs, dv);
    let mut starts = Vec::with_capacity(usable.len());
    let mut at = 0;
    for p in &usable {
        starts.push((at, p.music.len()));
        at += p.music.len();
    }
    let deltas = |col: &Vec<f64>| -> Vec<f64> {
        starts
            .iter()
            .flat_map(|&(s, n)| (s + 1..s + n).map(move |k| col[k] - col[k - 1]))
            .collect()
    };
    let mdelta: Vec<Vec<f64>> = mcol.iter().map(deltas).collect();
    let vdelta: Vec<Vec<f64>> = vcol.iter().map(deltas).collect();
    let source = format!(
        "learned: {} example pairs, {segments} segments",
        usable.len()
    );
    let names = [music_names, motion_names];
    let found = correlated_pairs(
        [&mcol, &vcol],
        [&mdelta, &vdelta],
        threshold,
        names,
        &source,
    );
    model.pairs = found;
    model
}

/// The example pairs that can be learned from: as many music as motion segments, every
/// row `dm` (music) or `dv` (motion) long, every value finite. The others are skipped with
/// a warning.
fn usable_pairs(pairs: &[ExamplePair], dm: usize, dv: usize) -> Vec<&ExamplePair> {
    pairs
        .iter()
        .enumerate()
        .filter(|(k, p)| {
            let ok = !p.music.is_empty()
                && p.music.len() == p.motion.len()
                && p.music
                    .iter()
                    .all(|r| r.len() == dm && r.iter().all(|v| v.is_finite()))
                && p.motion
                    .iter()
                    .all(|r| r.len() == dv && r.iter().all(|v| v.is_finite()));
            if !ok {
                tracing::warn!(
                    example = k,
                    "example pair skipped: segment counts, lengths or values are invalid"
                );
            }
            ok
        })
        .map(|(_, p)| p)
        .collect()
}

/// Every (music i, motion j) whose Pearson r over the levels (`levels`: music columns,
/// motion columns) or over the consecutive changes (`deltas`) reaches `threshold` in
/// magnitude, with its least-squares line.
fn correlated_pairs(
    levels: [&[Vec<f64>]; 2],
    deltas: [&[Vec<f64>]; 2],
    threshold: f64,
    names: [&[&str]; 2],
    source: &str,
) -> Vec<FeaturePair> {
    let name = |names: &[&str], prefix: &str, i: usize| {
        names
            .get(i)
            .map_or(format!("{prefix}_{i}"), |s| s.to_string())
    };
    let ([mcol, vcol], [mdelta, vdelta]) = (levels, deltas);
    (0..mcol.len())
        .into_par_iter()
        .flat_map_iter(|i| {
            let mut out = Vec::new();
            for j in 0..vcol.len() {
                for (kind, x, y) in [
                    (PairKind::Level, &mcol[i], &vcol[j]),
                    (PairKind::Delta, &mdelta[i], &vdelta[j]),
                ] {
                    let Some(r) = pearson(x, y) else { continue };
                    if r.abs() < threshold {
                        continue;
                    }
                    let Some((slope, intercept)) = fit_line(x, y) else {
                        continue;
                    };
                    out.push(FeaturePair {
                        music_feature: i,
                        motion_feature: j,
                        music_name: name(names[0], "music", i),
                        motion_name: name(names[1], "motion", j),
                        kind,
                        r,
                        slope,
                        intercept,
                        source: source.to_string(),
                        sign: if r < 0.0 { -1 } else { 1 },
                    });
                }
            }
            out
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pearson_and_line() {
        let x = [1.0, 2.0, 3.0, 4.0];
        let y = [3.0, 5.0, 7.0, 9.0];
        assert!((pearson(&x, &y).unwrap() - 1.0).abs() < 1e-12);
        let (s, b) = fit_line(&x, &y).unwrap();
        assert!((s - 2.0).abs() < 1e-12 && (b - 1.0).abs() < 1e-12);
        assert!(pearson(&x, &[1.0, 1.0, 1.0, 1.0]).is_none());
        assert!(pearson(&x[..2], &y[..2]).is_none());
        let neg: Vec<f64> = y.iter().map(|v| -v).collect();
        assert!((pearson(&x, &neg).unwrap() + 1.0).abs() < 1e-12);
    }

    #[test]
    fn deviation_sums_level_and_delta() {
        let pair = |kind| FeaturePair {
            music_feature: 0,
            motion_feature: 1,
            music_name: "a".into(),
            motion_name: "b".into(),
            kind,
            r: 0.9,
            slope: 2.0,
            intercept: 0.0,
            source: "test".into(),
            sign: 1,
        };
        let music = vec![vec![1.0], vec![2.0], vec![4.0]];
        let motion = vec![vec![0.0, 2.0], vec![0.0, 5.0], vec![0.0, 8.0]];
        let level = CorrelationModel {
            name: "l".into(),
            provenance: String::new(),
            pairs: vec![pair(PairKind::Level)],
        };
        // |2−2| + |4−5| + |8−8| = 1
        assert!((level.deviation(&music, &motion) - 1.0).abs() < 1e-12);
        let delta = CorrelationModel {
            name: "d".into(),
            provenance: String::new(),
            pairs: vec![pair(PairKind::Delta)],
        };
        // Δx = 1, 2 → predicted 2, 4; Δy = 3, 3 → |2−3| + |4−3| = 2
        assert!((delta.deviation(&music, &motion) - 2.0).abs() < 1e-12);
        assert!(level.validate(1, 2).is_ok());
        assert!(level.validate(1, 1).is_err());
    }
}
