//! The motion graph prepared for searching: normalised node features, distinct
//! successors per node and, when it fits in memory, every pairwise distance.

use rayon::prelude::*;

use super::normalize::{graph_stats, FeatureStats};
use super::{ssm, MatchError};
use crate::graph::MotionGraph;

/// Default memory allowed for the pairwise-distance cache (f32): 64 MiB, i.e.
/// libraries up to 4096 nodes.
pub const DEFAULT_CACHE_BYTES: usize = 64 << 20;

/// Build once per library and reuse across songs.
#[derive(Debug, Clone)]
pub struct MotionSpace {
    n: usize,
    dims: usize,
    /// n × dims normalised features, row-major.
    features: Vec<f64>,
    /// Distinct successors of each node, in edge order.
    adjacency: Vec<Vec<u32>>,
    /// n × n scaled distances, rounded to f32; None when too large.
    cache: Option<Vec<f32>>,
    stats: Option<FeatureStats>,
    /// n × dims normalised features of each node as a song's last segment shows it, when
    /// that segment is shorter than the others (`with_last`); None: as everywhere else.
    last: Option<Vec<f64>>,
}

/// A graph matching can walk: some nodes, and one edge list per node.
pub(super) fn check_graph(graph: &MotionGraph) -> Result<(), MatchError> {
    if graph.nodes.is_empty() {
        return Err(MatchError::EmptyGraph);
    }
    if graph.edges.len() != graph.nodes.len() {
        return Err(MatchError::InvalidGraph(format!(
            "{} nodes but {} edge lists",
            graph.nodes.len(),
            graph.edges.len()
        )));
    }
    Ok(())
}

impl MotionSpace {
    /// From a graph: motion features z-scored against the graph's own nodes.
    pub fn new(graph: &MotionGraph, cache_bytes: usize) -> Result<Self, MatchError> {
        check_graph(graph)?;
        let stats = graph_stats(graph)?;
        let rows: Vec<Vec<f64>> = graph
            .nodes
            .iter()
            .map(|n| stats.normalise(&n.features))
            .collect();
        let adjacency: Vec<Vec<usize>> = graph
            .edges
            .iter()
            .map(|es| es.iter().map(|e| e.to).collect())
            .collect();
        let mut space = Self::from_parts(rows, adjacency, cache_bytes)?;
        space.stats = Some(stats);
        Ok(space)
    }

    /// From already-normalised node features and successor lists (benches,
    /// tests, or callers with their own normalisation).
    pub fn from_parts(
        features_normalised: Vec<Vec<f64>>,
        adjacency: Vec<Vec<usize>>,
        cache_bytes: usize,
    ) -> Result<Self, MatchError> {
        let n = features_normalised.len();
        if n == 0 {
            return Err(MatchError::EmptyGraph);
        }
        if n > u32::MAX as usize {
            return Err(MatchError::InvalidGraph(format!("{n} nodes is too many")));
        }
        if adjacency.len() != n {
            return Err(MatchError::InvalidGraph(format!(
                "{n} nodes but {} edge lists",
                adjacency.len()
            )));
        }
        let dims = features_normalised[0].len();
        let mut features = Vec::with_capacity(n * dims);
        for (i, row) in features_normalised.iter().enumerate() {
            if row.len() != dims {
                return Err(MatchError::InvalidGraph(format!(
                    "node {i} has {} features, node 0 has {dims}",
                    row.len()
                )));
            }
            if let Some(k) = row.iter().position(|v| !v.is_finite()) {
                return Err(MatchError::InvalidGraph(format!(
                    "node {i} feature {k} is not finite"
                )));
            }
            features.extend_from_slice(row);
        }
        let mut adj = Vec::with_capacity(n);
        for (a, succ) in adjacency.into_iter().enumerate() {
            let mut out: Vec<u32> = Vec::with_capacity(succ.len());
            for to in succ {
                if to >= n {
                    return Err(MatchError::InvalidGraph(format!(
                        "edge {a} -> {to}: no node {to}"
                    )));
                }
                if !out.contains(&(to as u32)) {
                    out.push(to as u32);
                }
            }
            adj.push(out);
        }
        let mut space = Self {
            n,
            dims,
            features,
            adjacency: adj,
            cache: None,
            stats: None,
            last: None,
        };
        let bytes = n.checked_mul(n).and_then(|m| m.checked_mul(4));
        if bytes.is_some_and(|b| b <= cache_bytes) {
            // Lower triangle in parallel, then mirrored: half the work.
            let rows: Vec<Vec<f32>> = (0..n)
                .into_par_iter()
                .map(|i| (0..i).map(|j| space.raw_distance(i, j)).collect())
                .collect();
            let mut cache = vec![0f32; n * n];
            for (i, row) in rows.iter().enumerate() {
                for (j, &d) in row.iter().enumerate() {
                    cache[i * n + j] = d;
                    cache[j * n + i] = d;
                }
            }
            space.cache = Some(cache);
        }
        Ok(space)
    }

    /// The same space for one song whose last segment shows each node as `rows` (its
    /// normalised features there; the song ends before the node does).
    pub fn with_last(mut self, rows: Vec<Vec<f64>>) -> Result<Self, MatchError> {
        if rows.len() != self.n {
            return Err(MatchError::InvalidGraph(format!(
                "{} nodes but {} last-segment rows",
                self.n,
                rows.len()
            )));
        }
        let mut flat = Vec::with_capacity(self.n * self.dims);
        for (i, row) in rows.iter().enumerate() {
            if row.len() != self.dims || row.iter().any(|v| !v.is_finite()) {
                return Err(MatchError::InvalidGraph(format!(
                    "last-segment row {i} is not {} finite features",
                    self.dims
                )));
            }
            flat.extend_from_slice(row);
        }
        self.last = Some(flat);
        Ok(self)
    }

    /// Whether the last segment shows the nodes otherwise than the others do.
    pub fn has_last(&self) -> bool {
        self.last.is_some()
    }

    pub fn len(&self) -> usize {
        self.n
    }

    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    pub fn dims(&self) -> usize {
        self.dims
    }

    pub fn has_cache(&self) -> bool {
        self.cache.is_some()
    }

    /// The motion statistics used for normalisation (None from `from_parts`).
    pub fn stats(&self) -> Option<&FeatureStats> {
        self.stats.as_ref()
    }

    /// Normalised features of node `i`.
    #[inline]
    pub fn features(&self, i: usize) -> &[f64] {
        &self.features[i * self.dims..(i + 1) * self.dims]
    }

    /// Normalised features of node `i` at a segment, `last` when it is the song's last.
    #[inline]
    pub fn features_at(&self, i: usize, last: bool) -> &[f64] {
        match (&self.last, last) {
            (Some(l), true) => &l[i * self.dims..(i + 1) * self.dims],
            _ => self.features(i),
        }
    }

    /// Distinct successors of node `i`.
    #[inline]
    pub fn successors(&self, i: usize) -> &[u32] {
        &self.adjacency[i]
    }

    /// Whether `b` follows `a` in the graph.
    pub fn has_edge(&self, a: usize, b: usize) -> bool {
        a < self.n && b < self.n && self.adjacency[a].contains(&(b as u32))
    }

    #[inline]
    fn raw_distance(&self, i: usize, j: usize) -> f32 {
        ssm::distance(self.features(i), self.features(j)) as f32
    }

    /// Scaled Eq. 7 distance between nodes, rounded through f32 so that the
    /// cached and uncached paths give identical results.
    #[inline]
    pub fn distance(&self, i: usize, j: usize) -> f64 {
        match &self.cache {
            Some(c) => c[i * self.n + j] as f64,
            None => self.raw_distance(i, j) as f64,
        }
    }

    /// Distance between node `i` on the song's last segment and node `j` on an earlier
    /// one, with the same rounding as [`Self::distance`].
    #[inline]
    pub fn distance_from_last(&self, i: usize, j: usize) -> f64 {
        if self.last.is_none() {
            return self.distance(i, j);
        }
        ssm::distance(self.features_at(i, true), self.features(j)) as f32 as f64
    }

    /// The motion SSM of a whole song's path (its last node as the last segment shows
    /// it), with the same rounding as the search.
    pub fn path_ssm(&self, path: &[usize]) -> Vec<f64> {
        let s = path.len();
        let mut m = vec![0.0; s * s];
        for i in 0..s {
            for j in 0..i {
                let d = if i + 1 == s {
                    self.distance_from_last(path[i], path[j])
                } else {
                    self.distance(path[i], path[j])
                };
                m[i * s + j] = d;
                m[j * s + i] = d;
            }
        }
        m
    }
}
