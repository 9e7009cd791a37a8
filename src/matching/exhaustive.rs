//! Exact search, for checking the beam search on small instances: depth-first
//! over every path with branch and bound (a prefix's cost only grows).

use super::beam::{step_cost, Candidate};
use super::space::MotionSpace;

/// The optimal path of `segments` nodes, or None when no such path exists.
/// Exponential in `segments`: for tests and small graphs only.
pub fn exhaustive_search(
    space: &MotionSpace,
    music_ssm: &[f64],
    segments: usize,
) -> Option<Candidate> {
    if segments == 0 || space.is_empty() || music_ssm.len() != segments * segments {
        return None;
    }
    let mut best: Option<(f64, Vec<usize>)> = None;
    let mut path = Vec::with_capacity(segments);
    for start in 0..space.len() {
        path.clear();
        path.push(start);
        dfs(space, music_ssm, segments, &mut path, 0.0, &mut best);
    }
    best.map(|(cost, path)| Candidate {
        search_cost: cost,
        path,
        ssm_difference: cost.max(0.0).sqrt(),
    })
}

fn dfs(
    space: &MotionSpace,
    music_ssm: &[f64],
    segments: usize,
    path: &mut Vec<usize>,
    cost: f64,
    best: &mut Option<(f64, Vec<usize>)>,
) {
    if best.as_ref().is_some_and(|(b, _)| cost >= *b) {
        return;
    }
    if path.len() == segments {
        *best = Some((cost, path.clone()));
        return;
    }
    let last = *path.last().expect("non-empty path");
    for &next in space.successors(last) {
        let c = cost + step_cost(space, music_ssm, segments, path, next as usize);
        path.push(next as usize);
        dfs(space, music_ssm, segments, path, c, best);
        path.pop();
    }
}
