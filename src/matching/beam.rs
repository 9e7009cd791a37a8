//! Step 1 of the matching: beam search for the graph paths whose motion SSM is
//! closest to the music SSM (Eq. 8).
//!
//! A prefix of t nodes costs C_t = Σ_{i,j<t} (M^music_ij − M^motion_ij)². Adding
//! node t adds 2·Σ_{j<t} (M^music_tj − d(p_t, p_j))², so every expansion costs
//! O(t) cached distances (O(t·dims) without the cache) and the final Eq. 8 value
//! is sqrt(C_S). States are deduplicated to the best `per_node` per last node,
//! then the best `beam_width` survive each step; ties go to the lower node and
//! parent index, so the search is deterministic.

use rayon::prelude::*;

use super::space::MotionSpace;

/// A complete path and its Eq. 8 SSM difference.
#[derive(Debug, Clone, PartialEq)]
pub struct Candidate {
    pub path: Vec<usize>,
    pub ssm_difference: f64,
    /// What the search minimised: C_S / (S(S−1)·var M^music) + the extra cost (C_S alone
    /// without one).
    pub search_cost: f64,
}

/// A cost the search adds to the SSM term, step by step: the cost of putting `node` at
/// segment `t = prefix.len()` after the path `prefix` (empty at t = 0).
pub trait StepCost: Sync {
    fn step(&self, prefix: &[usize], node: usize) -> f64;
}

#[derive(Debug, Clone, PartialEq)]
pub struct BeamOptions {
    pub beam_width: usize,
    pub per_node: usize,
    /// Keep complete paths within this fraction of the best difference (0.1 = 10 %).
    pub threshold: f64,
    pub max_candidates: usize,
    /// Candidates differ from each other in at least this fraction of segments (0: any).
    pub diversity: f64,
    pub parallel: bool,
    /// Checked once per step: a cancelled search returns no candidates.
    pub cancel: crate::cancel::Cancel,
}

impl Default for BeamOptions {
    fn default() -> Self {
        Self {
            beam_width: 200,
            per_node: 8,
            threshold: 0.10,
            max_candidates: 32,
            diversity: 0.0,
            parallel: true,
            cancel: Default::default(),
        }
    }
}

#[derive(Debug, Clone, Copy)]
struct State {
    /// What the search minimises: C_t / scale + the extra cost so far.
    cost: f64,
    /// Sum of squares so far (C_t).
    ssm: f64,
    node: u32,
    /// Index into the previous layer.
    parent: u32,
}

fn order(a: &State, b: &State) -> std::cmp::Ordering {
    a.cost
        .total_cmp(&b.cost)
        .then(a.node.cmp(&b.node))
        .then(a.parent.cmp(&b.parent))
}

/// Incremental cost of appending `next` to `prefix` (t = prefix.len() nodes); on the
/// last segment, `next` as that segment shows it (`MotionSpace::with_last`).
#[inline]
pub(crate) fn step_cost(
    space: &MotionSpace,
    music_ssm: &[f64],
    segments: usize,
    prefix: &[usize],
    next: usize,
) -> f64 {
    let t = prefix.len();
    let row = &music_ssm[t * segments..t * segments + t];
    let last = t + 1 == segments;
    let mut s = 0.0;
    for (m, &p) in row.iter().zip(prefix) {
        let motion = if last {
            space.distance_from_last(next, p)
        } else {
            space.distance(next, p)
        };
        let d = m - motion;
        s += d * d;
    }
    2.0 * s
}

/// Sorted, deduplicated (≤ per_node per last node) states, best first, at most `keep`.
fn select(
    mut states: Vec<State>,
    n: usize,
    per_node: usize,
    keep: usize,
    parallel: bool,
) -> Vec<State> {
    // Only the best few usually matter: sort a prefix first, and the whole
    // list only when the dedupe leaves too few (the result is the same).
    let prefix = keep.saturating_mul(4);
    if prefix < states.len() {
        states.select_nth_unstable_by(prefix, order);
        let mut head: Vec<State> = states[..prefix].to_vec();
        sort(&mut head, parallel);
        let out = dedupe(head, n, per_node, keep);
        if out.len() == keep {
            return out;
        }
    }
    sort(&mut states, parallel);
    dedupe(states, n, per_node, keep)
}

fn sort(states: &mut [State], parallel: bool) {
    if parallel {
        states.par_sort_unstable_by(order);
    } else {
        states.sort_unstable_by(order);
    }
}

fn dedupe(states: Vec<State>, n: usize, per_node: usize, keep: usize) -> Vec<State> {
    let mut count = vec![0u16; n];
    let mut out = Vec::with_capacity(keep.min(states.len()));
    for s in states {
        let c = &mut count[s.node as usize];
        if (*c as usize) < per_node {
            *c += 1;
            out.push(s);
            if out.len() == keep {
                break;
            }
        }
    }
    out
}

fn path_of(layers: &[Vec<State>], last: &State, out: &mut Vec<usize>) {
    out.clear();
    out.push(last.node as usize);
    let mut parent = last.parent;
    for layer in layers.iter().rev() {
        let s = &layer[parent as usize];
        out.push(s.node as usize);
        parent = s.parent;
    }
    out.reverse();
}

/// Beam search over `segments` nodes for a row-major `segments × segments`
/// music SSM. Returns the complete candidates within `threshold` of the best,
/// best first (at most `max_candidates`); empty when no path of that length
/// exists. One segment: every node is an exact match and a candidate.
pub fn beam_search(
    space: &MotionSpace,
    music_ssm: &[f64],
    segments: usize,
    opts: &BeamOptions,
) -> Vec<Candidate> {
    beam_search_with(space, music_ssm, segments, None, opts)
}

/// [`beam_search`] minimising `C_S / (S(S−1)·var M^music) + Σ_t extra(t, prev, node)`
/// instead of C_S alone (the SSM term made dimensionless, below); candidates are kept within
/// `threshold` of the best of that, and still report their Eq. 8 difference.
pub fn beam_search_with(
    space: &MotionSpace,
    music_ssm: &[f64],
    segments: usize,
    extra: Option<&dyn StepCost>,
    opts: &BeamOptions,
) -> Vec<Candidate> {
    let n = space.len();
    if segments == 0 || n == 0 || music_ssm.len() != segments * segments {
        return Vec::new();
    }
    // With an extra cost, the SSM term is made dimensionless: C_S over what a path with
    // no relation to the music would score, S(S−1) times the music SSM's variance.
    let scale = if extra.is_some() {
        let off: Vec<f64> = (0..segments)
            .flat_map(|i| (0..segments).filter(move |&j| j != i).map(move |j| (i, j)))
            .map(|(i, j)| music_ssm[i * segments + j])
            .collect();
        let mean = off.iter().sum::<f64>() / off.len().max(1) as f64;
        let var = off.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / off.len().max(1) as f64;
        (segments * (segments - 1)) as f64 * var.max(1e-6)
    } else {
        1.0
    };
    let first = |i: usize| extra.map_or(0.0, |x| x.step(&[], i));
    if segments == 1 {
        let mut all: Vec<Candidate> = (0..n)
            .map(|i| Candidate {
                path: vec![i],
                ssm_difference: 0.0,
                search_cost: first(i),
            })
            .collect();
        all.sort_by(|a, b| a.search_cost.total_cmp(&b.search_cost));
        return all;
    }
    let per_node = opts.per_node.clamp(1, u16::MAX as usize);
    let width = opts.beam_width.max(1);
    // The first layer is every node: all cost 0, so truncating it would only
    // keep the lowest indices.
    let mut layers: Vec<Vec<State>> = vec![(0..n as u32)
        .map(|i| State {
            cost: first(i as usize),
            ssm: 0.0,
            node: i,
            parent: 0,
        })
        .collect()];
    if extra.is_some() {
        // With an extra cost the first layer is no longer all ties: order it (all kept).
        let first_layer = layers.pop().expect("first layer");
        layers.push(select(first_layer, n, per_node, n, opts.parallel));
    }
    for t in 1..segments {
        if opts.cancel.is_cancelled() {
            return Vec::new();
        }
        let prev = layers.last().expect("at least one layer");
        let expand = |(pi, s): (usize, &State)| {
            let mut prefix = Vec::with_capacity(t);
            path_of(&layers[..t - 1], s, &mut prefix);
            space
                .successors(s.node as usize)
                .iter()
                .map(|&next| {
                    let d = step_cost(space, music_ssm, segments, &prefix, next as usize);
                    let x = extra.map_or(0.0, |x| x.step(&prefix, next as usize));
                    State {
                        cost: s.cost + d / scale + x,
                        ssm: s.ssm + d,
                        node: next,
                        parent: pi as u32,
                    }
                })
                .collect::<Vec<_>>()
        };
        let expanded: Vec<State> = if opts.parallel {
            prev.par_iter().enumerate().flat_map_iter(expand).collect()
        } else {
            prev.iter().enumerate().flat_map(expand).collect()
        };
        if expanded.is_empty() {
            return Vec::new();
        }
        let last = t == segments - 1;
        let keep = if last { usize::MAX } else { width };
        let next = select(expanded, n, per_node, keep, opts.parallel);
        layers.push(next);
    }
    let finals = layers.pop().expect("last layer");
    let best = finals[0].cost.max(0.0);
    let within = |c: f64| {
        if extra.is_some() {
            c <= best * (1.0 + opts.threshold.max(0.0)) + 1e-12
        } else {
            // Without an extra cost the threshold is on Eq. 8 itself, sqrt(C_S).
            c.max(0.0).sqrt() <= best.sqrt() * (1.0 + opts.threshold.max(0.0)) + 1e-12
        }
    };
    let min_differ = (opts.diversity.clamp(0.0, 1.0) * segments as f64).ceil() as usize;
    let mut out: Vec<Candidate> = Vec::new();
    let mut path = Vec::with_capacity(segments);
    for s in finals.iter() {
        if !within(s.cost) || out.len() >= opts.max_candidates.max(1) {
            break;
        }
        path_of(&layers, s, &mut path);
        let differs = |c: &Candidate| c.path.iter().zip(&path).filter(|(a, b)| a != b).count();
        if min_differ > 0 && out.iter().any(|c| differs(c) < min_differ) {
            continue;
        }
        out.push(Candidate {
            path: path.clone(),
            ssm_difference: s.ssm.max(0.0).sqrt(),
            search_cost: s.cost,
        });
    }
    out
}
