//! The motion graph (Kovar, Gleicher & Pighin 2002), in two layers.
//!
//! **Units** are 4 motion beats of one clip (one bar), starting every 2 beats. A unit edge
//! joins A to B when the clip naturally goes on from A to B, or when A's end pose is close
//! to B's start pose after the best floor alignment (a transition).
//!
//! **Nodes** are what matching compares with a 16-beat music segment: *windows* of units
//! joined by unit edges, 4 units (16 motion beats, danced on the music's beat) or 2 units
//! (8 motion beats, danced at half time on fast music). Most windows are natural stretches
//! of one clip; clips too short for one get composite windows that continue through their
//! best transitions, so every clip with a transition takes part (docs/matching.md). A node
//! edge joins window A to window B when A's last unit has a unit edge to B's first unit.

pub mod align;
pub mod assemble;
pub mod build;
pub mod windows;

pub use align::{align_point_clouds, FloorAlignment};
pub use assemble::{assemble, Assembled, WindowBuilt};
pub use build::{build, largest_scc, BuiltEdge, BuiltGraph, GraphParams, NodeInput};

use serde::{Deserialize, Serialize};

/// A unit: 4 motion beats of one clip.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Unit {
    /// Database id of the unit (a row of `segments`).
    pub segment_id: i64,
    /// Index into the library's clips.
    pub clip: usize,
    pub first_beat: usize,
    pub start_frame: usize,
    pub end_frame: usize,
    /// Frames (in the clip) of the unit's motion beats, 5 for a 4-beat unit.
    pub beat_frames: Vec<f64>,
}

impl Unit {
    /// Clip frames the unit spans, from its first beat to its last.
    pub fn span(&self) -> (f64, f64) {
        (
            *self
                .beat_frames
                .first()
                .unwrap_or(&(self.start_frame as f64)),
            *self.beat_frames.last().unwrap_or(&(self.end_frame as f64)),
        )
    }
}

/// A directed edge with the floor alignment that carries the target into the frame of
/// the source's end. Between units (`MotionGraph::unit_edges`) or windows
/// (`MotionGraph::edges`, where it copies the unit edge that joins them).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Edge {
    pub to: usize,
    pub natural: bool,
    /// Point-cloud distance (RMS, metres) after alignment; 0 for natural successors.
    pub cost: f64,
    /// Rotation about the vertical axis, radians.
    pub theta: f64,
    pub dx: f64,
    pub dz: f64,
}

impl Edge {
    pub fn alignment(&self) -> FloorAlignment {
        FloorAlignment {
            theta: self.theta,
            dx: self.dx,
            dz: self.dz,
        }
    }
}

/// A window: the motion matching puts against one music segment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Node {
    /// Database id of the window.
    pub window_id: i64,
    /// Indices into [`MotionGraph::units`], each joined to the next by a unit edge.
    pub units: Vec<usize>,
    /// Motion beats it spans (16 or 8).
    pub beats: usize,
    /// The style of its clips, when they all share one.
    pub style: Option<String>,
    /// Clip seconds it lasts at its own tempo.
    pub duration_s: f64,
    /// The 37 motion features at its own tempo.
    pub features: Vec<f64>,
    /// The 37 features of its first k units, for k = 1 .. units − 1 (index k − 1): what
    /// a song's shorter last segment shows of it, since the dance stops with the song.
    /// Empty where that prefix was too short to measure.
    #[serde(default)]
    pub prefix_features: Vec<Vec<f64>>,
}

impl Node {
    /// The features of what a segment shows when only `units_shown` of the window's
    /// units play: the whole window's when it shows them all.
    pub fn features_showing(&self, units_shown: usize) -> &[f64] {
        match units_shown.checked_sub(1) {
            Some(k) if units_shown < self.units.len() => self
                .prefix_features
                .get(k)
                .filter(|f| f.len() == self.features.len())
                .map_or(&self.features[..], |f| &f[..]),
            _ => &self.features,
        }
    }
}

/// The graph as loaded for matching and synthesis. Nodes are the windows of the largest
/// strongly connected component, so every walk can go on.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct MotionGraph {
    pub units: Vec<Unit>,
    /// Frame rate of each unit's clip.
    pub unit_fps: Vec<f64>,
    /// `unit_edges[a]`: out-edges of unit `a`.
    pub unit_edges: Vec<Vec<Edge>>,
    pub nodes: Vec<Node>,
    /// `edges[a]`: out-edges of node `a`; never empty.
    pub edges: Vec<Vec<Edge>>,
}

impl MotionGraph {
    pub fn edge_count(&self) -> usize {
        self.edges.iter().map(Vec::len).sum()
    }

    /// Clip seconds unit `u` lasts at its own tempo (its beats' span over its clip's rate,
    /// which the nodes' `duration_s` sums).
    pub fn unit_seconds(&self, u: usize) -> f64 {
        let unit = &self.units[u];
        let (a, b) = unit.span();
        (b - a) / self.unit_fps.get(u).copied().unwrap_or(1.0)
    }

    /// How many of `nodes` (indices into [`MotionGraph::nodes`]) each style holds;
    /// windows across styles count as `mixed`.
    pub fn nodes_per_style(
        &self,
        nodes: impl IntoIterator<Item = usize>,
    ) -> std::collections::BTreeMap<String, usize> {
        let mut out = std::collections::BTreeMap::new();
        for g in nodes {
            let style = self.nodes[g].style.as_deref().unwrap_or("mixed");
            *out.entry(style.to_string()).or_insert(0) += 1;
        }
        out
    }

    /// The unit edge from unit `a` to unit `b`, if any.
    pub fn unit_edge(&self, a: usize, b: usize) -> Option<&Edge> {
        self.unit_edges.get(a)?.iter().find(|e| e.to == b)
    }

    /// Node edges derived from the unit edges: window A → window B when A's last unit has
    /// a unit edge to B's first unit.
    pub fn derive_edges(units: usize, unit_edges: &[Vec<Edge>], nodes: &[Node]) -> Vec<Vec<Edge>> {
        let mut starting: Vec<Vec<usize>> = vec![Vec::new(); units];
        for (i, n) in nodes.iter().enumerate() {
            if let Some(&u) = n.units.first() {
                starting[u].push(i);
            }
        }
        nodes
            .iter()
            .map(|n| {
                let Some(&last) = n.units.last() else {
                    return Vec::new();
                };
                let mut out = Vec::new();
                for e in &unit_edges[last] {
                    for &w in &starting[e.to] {
                        out.push(Edge { to: w, ..*e });
                    }
                }
                out
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::Node;

    #[test]
    fn a_node_shows_its_prefix_features_and_its_own_where_a_prefix_is_missing() {
        let node = Node {
            window_id: 1,
            units: vec![0, 1, 2, 3],
            beats: 16,
            style: None,
            duration_s: 8.0,
            features: vec![4.0; 2],
            prefix_features: vec![vec![1.0; 2], Vec::new(), vec![3.0; 2]],
        };
        assert_eq!(node.features_showing(1), [1.0, 1.0]);
        // Too short to measure when ingested: the whole window's features stand in.
        assert_eq!(node.features_showing(2), [4.0, 4.0]);
        assert_eq!(node.features_showing(3), [3.0, 3.0]);
        assert_eq!(node.features_showing(4), [4.0, 4.0]);
        assert_eq!(node.features_showing(9), [4.0, 4.0]);
        assert_eq!(node.features_showing(0), [4.0, 4.0]);
    }
}
