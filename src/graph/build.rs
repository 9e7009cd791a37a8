//! Building the graph: natural successors, transitions between close poses,
//! and the largest strongly connected component.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::align::{align_point_clouds, FloorAlignment};

/// How transitions are found. Costs are in metres: the root-mean-square joint
/// distance between the two pose windows after the best floor alignment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GraphParams {
    /// Length of the pose window compared at a seam, seconds (Kovar et al.: about 1/3 s).
    pub window_s: f64,
    /// Poses sampled evenly over the window.
    pub window_samples: usize,
    /// A transition needs an RMS joint distance below this, in metres.
    pub max_rms_m: f64,
    /// At most this many transitions leave a node (the closest ones) ...
    pub max_transitions_per_node: usize,
    /// ... plus the closest this many into every other group (style), so that a style
    /// with fewer clips is not crowded out by the nearest poses of a larger one ...
    pub per_other_group: usize,
    /// ... which may be up to this far apart (metres, RMS): a style whose poses differ
    /// from all others still gets a way in and out.
    pub max_rms_other_group_m: f64,
}

impl Default for GraphParams {
    fn default() -> Self {
        Self {
            window_s: 1.0 / 3.0,
            window_samples: 5,
            max_rms_m: 0.15,
            max_transitions_per_node: 12,
            per_other_group: 2,
            max_rms_other_group_m: 0.2,
        }
    }
}

/// What the builder needs of a segment: where it sits and its pose windows.
#[derive(Debug, Clone)]
pub struct NodeInput {
    pub clip: usize,
    /// Group (e.g. style) of the clip, for [`GraphParams::per_other_group`].
    pub group: usize,
    pub first_beat: usize,
    pub beat_count: usize,
    /// Joint positions (metres, y up) of the window centred on the segment's
    /// first frame, samples × joints, sample-major.
    pub start_window: Vec<[f64; 3]>,
    /// The same around the segment's last frame.
    pub end_window: Vec<[f64; 3]>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BuiltEdge {
    pub from: usize,
    pub to: usize,
    pub natural: bool,
    /// RMS distance in metres (0 for natural successors).
    pub cost: f64,
    /// Carries the target's coordinates into the source's: `a_end ≈ T(b_start)`.
    pub alignment: FloorAlignment,
}

#[derive(Debug, Clone)]
pub struct BuiltGraph {
    pub edges: Vec<BuiltEdge>,
    /// `in_component[i]`: node `i` is in the largest strongly connected component.
    pub in_component: Vec<bool>,
}

impl BuiltGraph {
    pub fn component_size(&self) -> usize {
        self.in_component.iter().filter(|&&b| b).count()
    }

    /// Edges whose both ends are in the component.
    pub fn component_edges(&self) -> impl Iterator<Item = &BuiltEdge> {
        self.edges
            .iter()
            .filter(|e| self.in_component[e.from] && self.in_component[e.to])
    }
}

pub fn build(nodes: &[NodeInput], params: &GraphParams) -> BuiltGraph {
    let mut edges = natural_edges(nodes);
    edges.extend(transition_edges(nodes, params));
    let pairs: Vec<(usize, usize)> = edges.iter().map(|e| (e.from, e.to)).collect();
    let in_component = largest_scc(nodes.len(), &pairs);
    BuiltGraph {
        edges,
        in_component,
    }
}

/// A clip goes on: the segment starting where this one ends.
fn natural_edges(nodes: &[NodeInput]) -> Vec<BuiltEdge> {
    let index: std::collections::HashMap<(usize, usize), usize> = nodes
        .iter()
        .enumerate()
        .map(|(i, n)| ((n.clip, n.first_beat), i))
        .collect();
    nodes
        .iter()
        .enumerate()
        .filter_map(|(i, n)| {
            index
                .get(&(n.clip, n.first_beat + n.beat_count))
                .map(|&j| BuiltEdge {
                    from: i,
                    to: j,
                    natural: true,
                    cost: 0.0,
                    alignment: FloorAlignment::IDENTITY,
                })
        })
        .collect()
}

fn is_natural(a: &NodeInput, b: &NodeInput) -> bool {
    a.clip == b.clip && a.first_beat + a.beat_count == b.first_beat
}

/// Transitions A→B where A's end window is close to B's start window.
fn transition_edges(nodes: &[NodeInput], params: &GraphParams) -> Vec<BuiltEdge> {
    let max_cost = params.max_rms_m * params.max_rms_m;
    let max_other = params.max_rms_other_group_m.max(params.max_rms_m).powi(2);
    nodes
        .par_iter()
        .enumerate()
        .flat_map_iter(|(i, a)| {
            let mut found: Vec<BuiltEdge> = nodes
                .iter()
                .enumerate()
                .filter(|(_, b)| !is_natural(a, b) && b.start_window.len() == a.end_window.len())
                .filter_map(|(j, b)| {
                    let (alignment, cost) = align_point_clouds(&a.end_window, &b.start_window);
                    let limit = if b.group == a.group {
                        max_cost
                    } else {
                        max_other
                    };
                    (cost <= limit).then_some(BuiltEdge {
                        from: i,
                        to: j,
                        natural: false,
                        cost: cost.sqrt(),
                        alignment,
                    })
                })
                .collect();
            found.sort_by(|x, y| x.cost.total_cmp(&y.cost).then(x.to.cmp(&y.to)));
            let mut kept = Vec::new();
            let mut per_group: std::collections::HashMap<usize, usize> = Default::default();
            for (rank, e) in found.into_iter().enumerate() {
                let g = nodes[e.to].group;
                let other = g != a.group;
                let count = per_group.entry(g).or_insert(0);
                let close = e.cost <= params.max_rms_m;
                if (close && rank < params.max_transitions_per_node)
                    || (other && *count < params.per_other_group)
                {
                    *count += 1;
                    kept.push(e);
                }
            }
            kept.into_iter()
        })
        .collect()
}

/// Nodes of the largest strongly connected component (Tarjan, iterative so deep
/// graphs cannot overflow the stack). Ties go to the component found first.
pub fn largest_scc(n: usize, edges: &[(usize, usize)]) -> Vec<bool> {
    let mut adj = vec![Vec::new(); n];
    for &(a, b) in edges {
        adj[a].push(b);
    }
    const UNSEEN: usize = usize::MAX;
    let mut index = vec![UNSEEN; n];
    let mut low = vec![0; n];
    let mut on_stack = vec![false; n];
    let mut stack = Vec::new();
    let mut next = 0;
    let mut best: Vec<usize> = Vec::new();
    for root in 0..n {
        if index[root] != UNSEEN {
            continue;
        }
        // Call stack of (node, next child position).
        let mut calls = vec![(root, 0usize)];
        index[root] = next;
        low[root] = next;
        next += 1;
        stack.push(root);
        on_stack[root] = true;
        while let Some(&mut (v, ref mut pos)) = calls.last_mut() {
            if let Some(&w) = adj[v].get(*pos) {
                *pos += 1;
                if index[w] == UNSEEN {
                    index[w] = next;
                    low[w] = next;
                    next += 1;
                    stack.push(w);
                    on_stack[w] = true;
                    calls.push((w, 0));
                } else if on_stack[w] {
                    low[v] = low[v].min(index[w]);
                }
            } else {
                calls.pop();
                if let Some(&(parent, _)) = calls.last() {
                    low[parent] = low[parent].min(low[v]);
                }
                if low[v] == index[v] {
                    let mut component = Vec::new();
                    loop {
                        let w = stack.pop().expect("Tarjan stack holds the component");
                        on_stack[w] = false;
                        component.push(w);
                        if w == v {
                            break;
                        }
                    }
                    if component.len() > best.len() {
                        best = component;
                    }
                }
            }
        }
    }
    let mut in_component = vec![false; n];
    // A single node without a self-loop is no cycle: no walk could go on from it.
    let has_cycle = best.len() > 1 || best.first().is_some_and(|&v| adj[v].contains(&v));
    if has_cycle {
        for v in best {
            in_component[v] = true;
        }
    }
    in_component
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scc_picks_the_largest_cycle() {
        // 0→1→2→0 is a cycle of 3; 3→4→3 of 2; 5 is a dead end reached from 2.
        let edges = [(0, 1), (1, 2), (2, 0), (3, 4), (4, 3), (2, 5), (4, 0)];
        let c = largest_scc(6, &edges);
        assert_eq!(c, vec![true, true, true, false, false, false]);
    }

    #[test]
    fn scc_of_acyclic_graph_is_empty() {
        let c = largest_scc(3, &[(0, 1), (1, 2)]);
        assert!(c.iter().all(|&b| !b));
        assert_eq!(largest_scc(1, &[(0, 0)]), vec![true]);
    }

    #[test]
    fn scc_handles_a_long_chain_without_recursion() {
        let n = 200_000;
        let mut edges: Vec<_> = (0..n - 1).map(|i| (i, i + 1)).collect();
        edges.push((n - 1, 0));
        assert!(largest_scc(n, &edges).iter().all(|&b| b));
    }

    fn window(shift: f64, theta: f64) -> Vec<[f64; 3]> {
        let t = FloorAlignment {
            theta,
            dx: shift,
            dz: 0.0,
        };
        [
            [0.0, 1.0, 0.0],
            [0.3, 0.5, 0.1],
            [-0.3, 0.5, 0.1],
            [0.0, 1.6, 0.05],
        ]
        .iter()
        .map(|p| t.apply(*p))
        .collect()
    }

    #[test]
    fn transitions_join_close_poses_only() {
        let pose_a = window(0.0, 0.0);
        let mut far = pose_a.clone();
        far[0][1] += 0.8; // a very different pose: head height far off
        let nodes = vec![
            NodeInput {
                clip: 0,
                group: 0,
                first_beat: 0,
                beat_count: 16,
                start_window: pose_a.clone(),
                end_window: pose_a.clone(),
            },
            // Same pose, but turned and moved: must match after alignment.
            NodeInput {
                clip: 1,
                group: 0,
                first_beat: 0,
                beat_count: 16,
                start_window: window(2.0, 1.2),
                end_window: far.clone(),
            },
            NodeInput {
                clip: 2,
                group: 0,
                first_beat: 0,
                beat_count: 16,
                start_window: far.clone(),
                end_window: far,
            },
        ];
        let g = build(&nodes, &GraphParams::default());
        let has = |a, b| g.edges.iter().any(|e| e.from == a && e.to == b);
        assert!(
            has(0, 1),
            "rigidly moved copy of the same pose must be a transition"
        );
        assert!(has(0, 0), "a segment may loop on itself");
        assert!(!has(0, 2), "a far pose is no transition");
        assert!(has(1, 2) && has(2, 2));
        let e01 = g.edges.iter().find(|e| e.from == 0 && e.to == 1).unwrap();
        assert!(e01.cost < 1e-9);
        // The stored alignment carries node 1's start onto node 0's end.
        for (p, q) in nodes[0].end_window.iter().zip(&nodes[1].start_window) {
            let m = e01.alignment.apply(*q);
            assert!((0..3).all(|k| (p[k] - m[k]).abs() < 1e-9));
        }
    }

    #[test]
    fn natural_successors_are_edges() {
        let w = window(0.0, 0.0);
        let mk = |first_beat| NodeInput {
            clip: 0,
            group: 0,
            first_beat,
            beat_count: 16,
            start_window: w.clone(),
            end_window: w.clone(),
        };
        let nodes = vec![mk(0), mk(16), mk(4)];
        let g = build(
            &nodes,
            &GraphParams {
                max_rms_m: 0.0,
                ..GraphParams::default()
            },
        );
        let natural: Vec<_> = g
            .edges
            .iter()
            .filter(|e| e.natural)
            .map(|e| (e.from, e.to))
            .collect();
        assert_eq!(natural, vec![(0, 1)]);
    }
}
