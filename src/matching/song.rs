//! The motion graph as one song can use it (docs/matching.md, "Per song").
//!
//! A window lasting `d` clip seconds, on a music segment lasting `D` seconds, plays at
//! speed `d / D`. Only windows whose speed keeps inside a band around 1 are offered, so
//! the time warp has room to pin accents to beats within its playback limits; the band
//! widens step by step when a style has too little material at the song's tempo. Their
//! features are taken *as rendered* at that speed (`motion::features::rendered_at`) and
//! z-scored over the windows offered, and the walk stays in the largest strongly
//! connected component of what is offered.

use super::normalize::FeatureStats;
use super::space::MotionSpace;
use super::MatchError;
use crate::graph::{largest_scc, MotionGraph};
use crate::motion::features::{rendered_at, FEATURE_COUNT};
use rayon::prelude::*;

/// Speed bands tried in turn (clip seconds per music second).
pub const SPEED_BANDS: [(f64, f64); 4] = [(0.8, 1.25), (0.72, 1.4), (0.67, 1.5), (0.4, 2.5)];
/// A band is used when its component has at least this many windows.
pub const MIN_WINDOWS: usize = 24;
/// Fewest windows a band within the playback limits may offer before a style falls back
/// to any speed: four, so that a path need not alternate between two.
pub const MIN_FEW_WINDOWS: usize = 4;
/// The time warp's playback limits (`synthesis::SpeedLimits`): bands inside them first.
pub const PLAYBACK: (f64, f64) = (0.67, 1.5);

/// Per graph node, the share of its accents the time warp lands on a beat when the window
/// plays one of this song's segments (1 = all of them). Synthesis measures it
/// (`synthesis::landing::landed_share`); the caller passes it in, so matching does not
/// depend on synthesis, and only the windows the song graph offers are measured.
pub type LandedShare<'a> = &'a (dyn Fn(usize) -> f64 + Sync + 'a);

/// Which windows a song may use.
#[derive(Clone)]
pub struct SongFilter<'a> {
    /// Only windows whose clips all have this style (`None`: any).
    pub style: Option<&'a str>,
    /// Typical length of the song's music segments, seconds.
    pub segment_s: f64,
    /// How much of its 16 beats the song's last segment lasts before the song ends,
    /// in beats (16: all of them). The dance stops with the song, so a shorter last
    /// segment shows only the first units of its window (docs/matching.md).
    pub last_beats: f64,
    /// What the beat term weighs ([`LandedShare`]); `None`: no beat term in the search.
    pub landed: Option<LandedShare<'a>>,
}

impl std::fmt::Debug for SongFilter<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SongFilter")
            .field("style", &self.style)
            .field("segment_s", &self.segment_s)
            .field("last_beats", &self.last_beats)
            .field("landed", &self.landed.is_some())
            .finish()
    }
}

/// The windows one song may use, ready for the search.
#[derive(Debug, Clone)]
pub struct SongGraph {
    /// Graph node of each local node.
    pub nodes: Vec<usize>,
    /// Playback speed each local node needs.
    pub speeds: Vec<f64>,
    /// Raw features of each local node as rendered at its speed.
    pub rendered: Vec<Vec<f64>>,
    pub space: MotionSpace,
    /// The speed band used.
    pub band: (f64, f64),
    /// Share of each local node's accents that will miss the beat (empty: not known).
    pub off_beat: Vec<f64>,
    /// Style prior of each local node in nats ([`style_prior`], as [`earned_prior`] lets
    /// it act on the beat; empty: one style).
    pub prior: Vec<f64>,
    /// Bar profile of each local node (`profile::window_profile`), scaled by their spread
    /// over the song graph.
    pub profile: Vec<Option<super::profile::Profile>>,
}

impl SongGraph {
    /// Graph nodes of a local path.
    pub fn to_graph(&self, path: &[usize]) -> Vec<usize> {
        path.iter().map(|&i| self.nodes[i]).collect()
    }
}

/// Largest component of the windows that pass `keep`, as (members, local adjacency).
fn component(graph: &MotionGraph, keep: &[bool]) -> (Vec<usize>, Vec<Vec<usize>>) {
    let pairs: Vec<(usize, usize)> = graph
        .edges
        .iter()
        .enumerate()
        .filter(|(a, _)| keep[*a])
        .flat_map(|(a, es)| es.iter().filter(|e| keep[e.to]).map(move |e| (a, e.to)))
        .collect();
    let inside = largest_scc(graph.nodes.len(), &pairs);
    let members: Vec<usize> = (0..graph.nodes.len()).filter(|&i| inside[i]).collect();
    let mut local = vec![usize::MAX; graph.nodes.len()];
    for (k, &g) in members.iter().enumerate() {
        local[g] = k;
    }
    let adjacency = members
        .iter()
        .map(|&g| {
            graph.edges[g]
                .iter()
                .filter(|e| inside[e.to])
                .map(|e| local[e.to])
                .collect()
        })
        .collect();
    (members, adjacency)
}

/// A speed band and the largest strongly connected component of the windows that play
/// within it, as (band, members, local adjacency).
type Pick = ((f64, f64), Vec<usize>, Vec<Vec<usize>>);

/// The band a song uses: tier by tier (below), the first band whose component has enough
/// windows. `styled` marks the windows of the requested style, `unit_speeds` the slowest
/// and fastest unit of each window at the song's tempo.
fn pick_band(graph: &MotionGraph, styled: &[bool], unit_speeds: &[(f64, f64)]) -> Option<Pick> {
    pick_in_tiers(graph, styled, unit_speeds, true)
}

/// The song graph under `--style any`: each style's windows as that style alone would be
/// offered them, joined. For each style (windows across two styles are a group of their
/// own) the band is picked as [`pick_band`] picks it for the style alone, within the
/// playback limits in single or half time (its first two tiers); the windows of each
/// style's band are kept, with those of the band [`pick_band`] picks over all styles at
/// once (the largest style's, which may need double time or any speed), and the largest
/// strongly connected component of them all is offered, never fewer windows than the
/// all-styles band alone. Windows of one style (`--style`) are [`pick_band`]'s.
///
/// Why: one band for all styles is the band of the style with most material at the song's
/// tempo, and a style whose clips are a little faster or slower than that style's had no
/// window in it and was never offered, though `--style` offers it within the playback
/// limits. Whether such a window is taken is for the search's beat term and style prior to
/// weigh, not for the band (docs/matching.md, "Under `any`, each style in its own band").
fn pick_any(graph: &MotionGraph, styled: &[bool], unit_speeds: &[(f64, f64)]) -> Option<Pick> {
    let whole = pick_band(graph, styled, unit_speeds)?;
    let mut groups = std::collections::BTreeMap::<Option<&str>, Vec<bool>>::new();
    for (i, n) in graph.nodes.iter().enumerate() {
        if styled[i] {
            groups
                .entry(n.style.as_deref())
                .or_insert_with(|| vec![false; graph.nodes.len()])[i] = true;
        }
    }
    if groups.len() < 2 {
        return Some(whole);
    }
    let mut keep = vec![false; graph.nodes.len()];
    let (mut lo, mut hi) = whole.0;
    for &g in &whole.1 {
        keep[g] = true;
    }
    for mask in groups.values() {
        if let Some((band, members, _)) = pick_in_tiers(graph, mask, unit_speeds, false) {
            lo = lo.min(band.0);
            hi = hi.max(band.1);
            for g in members {
                keep[g] = true;
            }
        }
    }
    let (members, adjacency) = component(graph, &keep);
    if members.len() <= whole.1.len() {
        return Some(whole);
    }
    Some(((lo, hi), members, adjacency))
}

/// [`pick_band`]'s tiers in turn; without `fallback`, only single and half time within the
/// playback limits (its first two tiers), and `None` when they have no window.
fn pick_in_tiers(
    graph: &MotionGraph,
    styled: &[bool],
    unit_speeds: &[(f64, f64)],
    fallback: bool,
) -> Option<Pick> {
    // Double time (a window of more than 16 motion beats on a 16-beat segment) puts
    // half its accents between the beats: it is offered only where nothing else fits.
    let double = |i: usize| graph.nodes[i].beats > 16;
    // In turn: single and half time within the playback limits with [`MIN_WINDOWS`]
    // windows, then with fewer (a slow song or a style with little material: repeating a
    // few windows at a natural speed looks better than playing them at twice it, and
    // keeps every accent on a beat); then double time within the limits, with as many and
    // then with fewer; then anything at any speed. A tier is taken by its first band with
    // enough windows; the last tier, whatever it has.
    let within = |b: &(f64, f64)| b.0 >= PLAYBACK.0 && b.1 <= PLAYBACK.1;
    type Tier<'a> = (bool, &'a dyn Fn(&(f64, f64)) -> bool, usize);
    let tiers: [Tier; 5] = [
        (false, &within, MIN_WINDOWS),
        (false, &within, MIN_FEW_WINDOWS),
        (true, &within, MIN_WINDOWS),
        (true, &within, MIN_FEW_WINDOWS),
        (true, &|b| !within(b), 1),
    ];
    let mut chosen: Option<Pick> = None;
    let tried = if fallback { tiers.len() } else { 2 };
    for (allow_double, admits, min_windows) in tiers.into_iter().take(tried) {
        let mut best: Option<Pick> = None;
        for band in SPEED_BANDS.into_iter().chain([(0.0, f64::INFINITY)]) {
            if !admits(&band) {
                continue;
            }
            let keep: Vec<bool> = (0..graph.nodes.len())
                .map(|i| {
                    styled[i]
                        && (allow_double || !double(i))
                        && unit_speeds[i].0 >= band.0
                        && unit_speeds[i].1 <= band.1
                })
                .collect();
            let (members, adjacency) = component(graph, &keep);
            let enough = members.len() >= min_windows;
            if best.as_ref().is_none_or(|b| members.len() > b.1.len()) || enough {
                best = Some((band, members, adjacency));
            }
            if enough {
                break;
            }
        }
        let last = admits(&(0.0, f64::INFINITY));
        if let Some(b) = best {
            if b.1.len() >= min_windows || (last && !b.1.is_empty()) {
                chosen = Some(b);
                break;
            }
        }
    }
    chosen
}

pub fn song_graph(
    graph: &MotionGraph,
    filter: &SongFilter<'_>,
    cache_bytes: usize,
) -> Result<SongGraph, MatchError> {
    super::space::check_graph(graph)?;
    if !(filter.segment_s.is_finite() && filter.segment_s > 0.0) {
        return Err(MatchError::InvalidOption(format!(
            "segment length {} s",
            filter.segment_s
        )));
    }
    let styled: Vec<bool> = graph
        .nodes
        .iter()
        .map(|n| filter.style.is_none_or(|s| n.style.as_deref() == Some(s)))
        .collect();
    if !styled.iter().any(|&b| b) {
        return Err(MatchError::NoStyle(filter.style.unwrap_or("").to_string()));
    }
    let speed = |i: usize| graph.nodes[i].duration_s / filter.segment_s;
    // Each unit gets an equal share of the segment's beats, so every unit (not only the
    // window on average) must play within the band.
    let unit_speeds: Vec<(f64, f64)> = graph
        .nodes
        .iter()
        .map(|n| {
            let share = filter.segment_s / n.units.len().max(1) as f64;
            n.units
                .iter()
                .fold((f64::INFINITY, 0.0f64), |(lo, hi), &u| {
                    let s = graph.unit_seconds(u) / share;
                    (lo.min(s), hi.max(s))
                })
        })
        .collect();
    let (band, nodes, adjacency) =
        pick_any(graph, &styled, &unit_speeds).ok_or(MatchError::NoPath { segments: 1 })?;
    // The share of each offered window's accents that will miss the beat: a warp per
    // window, so in parallel (the windows are independent).
    let off_beat: Vec<f64> = match filter.landed {
        None => Vec::new(),
        Some(landed) => nodes
            .par_iter()
            .map(|&g| {
                let share = landed(g);
                if share.is_finite() {
                    (1.0 - share).clamp(0.0, 1.0)
                } else {
                    1.0
                }
            })
            .collect(),
    };
    let speeds: Vec<f64> = nodes.iter().map(|&g| speed(g)).collect();
    let rendered: Vec<Vec<f64>> = nodes
        .iter()
        .zip(&speeds)
        .map(|(&g, &s)| rendered_row(g, &graph.nodes[g].features, s))
        .collect::<Result<_, MatchError>>()?;
    let stats = FeatureStats::from_rows(&rendered)
        .map_err(|e| MatchError::InvalidGraph(format!("node features: {e}")))?;
    let normalised: Vec<Vec<f64>> = rendered.iter().map(|r| stats.normalise(r)).collect();
    let mut space = MotionSpace::from_parts(normalised, adjacency, cache_bytes)?;
    if let Some(last) = last_segment_rows(graph, &nodes, &speeds, filter.last_beats)? {
        // On the same scale as the rest, so the last row compares with the others.
        space = space.with_last(last.iter().map(|r| stats.normalise(r)).collect())?;
    }
    let prior = earned_prior(&style_prior(graph, &nodes), &off_beat);
    let mut profile: Vec<_> = nodes
        .iter()
        .map(|&g| super::profile::window_profile(graph, g))
        .collect();
    super::profile::normalise(&mut profile, 0.0);
    Ok(SongGraph {
        nodes,
        speeds,
        rendered,
        space,
        band,
        off_beat,
        prior,
        profile,
    })
}

/// The style prior of each local node, in nats: `ln(n_s / n_min)`, `n_s` the windows the
/// song graph offers of the node's style (windows across styles are a group of their own)
/// and `n_min` those of its smallest group; empty when one group has them all.
///
/// A style prior uniform over the styles, then over each style's windows, gives a window
/// `P = 1 / (K·n_s)`; against the prior uniform over all `N` windows the search had, that
/// costs `ln(K·n_s / N)`, the same for every path up to the constant removed here. Without
/// it the style with most windows wins on numbers alone: the best of many windows lies
/// closer to any target than the best of a few (docs/matching.md, "Style prior").
pub fn style_prior(graph: &MotionGraph, nodes: &[usize]) -> Vec<f64> {
    let mut counts = std::collections::BTreeMap::<Option<&str>, usize>::new();
    for &g in nodes {
        *counts.entry(graph.nodes[g].style.as_deref()).or_default() += 1;
    }
    if counts.len() < 2 {
        return Vec::new();
    }
    let min = counts.values().copied().min().unwrap_or(1) as f64;
    nodes
        .iter()
        .map(|&g| (counts[&graph.nodes[g].style.as_deref()] as f64 / min).ln())
        .collect()
}

/// The style prior as the beat lets it act: a window of a smaller style earns its
/// discount against the largest group (`prior` at its highest) in proportion to how far
/// its landed share `h = 1 − off_beat` reaches into the largest group's own shares:
/// `p' = p_max − f·(p_max − p)`, `f = clamp((h − h_lo) / (h_mid − h_lo), 0, 1)`, with
/// `h_lo` and `h_mid` the lowest and the median share of the largest group's windows.
///
/// Why: the prior undoes the largest group's advantage of numbers, the best of many
/// windows lying closer to any target. A smaller style's window as much on the beat as
/// the largest group's typical window is a fair exchange; one less on the beat than any
/// of them would buy style with beat, which the beat term alone (one nat per half of the
/// accents) cannot refuse against a discount of up to `ln(n_max / n_min)` nats per
/// segment. Unchanged where the shares or the prior are not known.
pub fn earned_prior(prior: &[f64], off_beat: &[f64]) -> Vec<f64> {
    if prior.is_empty() || prior.len() != off_beat.len() {
        return prior.to_vec();
    }
    let top = prior.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let mut largest: Vec<f64> = prior
        .iter()
        .zip(off_beat)
        .filter(|(&p, _)| p >= top - 1e-12)
        .map(|(_, &o)| 1.0 - o)
        .collect();
    largest.sort_by(f64::total_cmp);
    let (lo, mid) = (largest[0], largest[(largest.len() - 1).div_ceil(2)]);
    prior
        .iter()
        .zip(off_beat)
        .map(|(&p, &o)| {
            let h = 1.0 - o;
            let earned = if mid - lo > 1e-9 {
                ((h - lo) / (mid - lo)).clamp(0.0, 1.0)
            } else if h >= mid {
                1.0
            } else {
                0.0
            };
            top - earned * (top - p)
        })
        .collect()
}

/// Node `g`'s `features` as rendered at playback speed `speed`.
fn rendered_row(g: usize, features: &[f64], speed: f64) -> Result<Vec<f64>, MatchError> {
    let f: [f64; FEATURE_COUNT] = features
        .try_into()
        .map_err(|_| MatchError::InvalidGraph(format!("node {g} has not 37 features")))?;
    Ok(rendered_at(&f, speed).to_vec())
}

/// Units of a window of `units` that a last segment of `last_beats` (of 16) shows: each
/// unit takes an equal share of the segment's beats; at least one.
pub fn units_shown(units: usize, last_beats: f64) -> usize {
    let share = (last_beats / 16.0).clamp(0.0, 1.0);
    ((share * units as f64).round() as usize).clamp(1, units.max(1))
}

/// Raw features, as rendered, of each local node on a last segment of `last_beats`;
/// None when that segment shows every node whole.
fn last_segment_rows(
    graph: &MotionGraph,
    nodes: &[usize],
    speeds: &[f64],
    last_beats: f64,
) -> Result<Option<Vec<Vec<f64>>>, MatchError> {
    if !last_beats.is_finite() || last_beats <= 0.0 {
        return Err(MatchError::InvalidOption(format!(
            "last segment of {last_beats} beats"
        )));
    }
    let partial = |g: usize| {
        let n = &graph.nodes[g];
        units_shown(n.units.len(), last_beats) < n.units.len()
    };
    if !nodes.iter().any(|&g| partial(g)) {
        return Ok(None);
    }
    nodes
        .iter()
        .zip(speeds)
        .map(|(&g, &s)| {
            let n = &graph.nodes[g];
            rendered_row(
                g,
                n.features_showing(units_shown(n.units.len(), last_beats)),
                s,
            )
        })
        .collect::<Result<Vec<_>, _>>()
        .map(Some)
}

/// A song as matching needs it: raw features per music segment.
#[derive(Debug, Clone, Copy)]
pub struct SongMusic<'a> {
    /// The 30 Tzanetakis & Cook features, z-scored with `stats` (corpus mean, std).
    pub features: &'a [Vec<f64>],
    pub stats: (&'a [f64], &'a [f64]),
    /// Energy descriptors (`music::ENERGY_NAMES`), z-scored within the song: what matters
    /// is where this song gets louder, not how loud it is against other music.
    pub energy: &'a [Vec<f64>],
    /// Per segment, its bars' loudness in dB (`music::MusicSegment::bar_loudness_db`;
    /// empty rows for the short ones, an empty slice for none): the energy-inside-a-segment
    /// term (`profile`).
    pub bars: &'a [Vec<f64>],
}

/// The chosen path (graph nodes) and what the song graph offered.
#[derive(Debug, Clone)]
pub struct SongMatch {
    pub result: super::MatchResult,
    /// Playback speed of each chosen window.
    pub speeds: Vec<f64>,
    pub band: (f64, f64),
    /// Windows the song could use.
    pub offered: usize,
    /// Of them, how many each style holds (`mixed`: windows across styles).
    pub offered_per_style: std::collections::BTreeMap<String, usize>,
}

/// Match one song: the song graph, normalised music, both steps, graph node indices.
/// `model` indexes the 30 features followed by the energy descriptors.
pub fn match_song(
    graph: &MotionGraph,
    music: &SongMusic<'_>,
    model: &super::CorrelationModel,
    strategy: super::Strategy,
    seed: u64,
    filter: &SongFilter<'_>,
    opts: &super::MatchOptions,
) -> Result<SongMatch, MatchError> {
    opts.validate()?;
    if music.features.is_empty() {
        return Err(MatchError::NoSegments);
    }
    if music.energy.len() != music.features.len() {
        return Err(MatchError::FeatureLength {
            row: music.energy.len(),
            expected: music.features.len(),
            found: music.energy.len(),
        });
    }
    // The random walk has no beat term: its windows' landed shares are not measured.
    let filter = SongFilter {
        landed: filter
            .landed
            .filter(|_| strategy != super::Strategy::Random),
        ..filter.clone()
    };
    let song = song_graph(graph, &filter, opts.cache_bytes)?;
    // The graph units each offered window plays: what the style prior counts as danced.
    let material: Vec<&[usize]> = song
        .nodes
        .iter()
        .map(|&g| graph.nodes[g].units.as_slice())
        .collect();
    let z = super::normalize::normalise_music(music.features, music.stats.0, music.stats.1)?;
    let energy = FeatureStats::from_rows(music.energy)?.normalise_rows(music.energy)?;
    let correlates: Vec<Vec<f64>> = z
        .iter()
        .zip(&energy)
        .map(|(a, b)| a.iter().chain(b).copied().collect())
        .collect();
    let mut bars: Vec<_> = music
        .bars
        .iter()
        .map(|b| super::profile::music_profile(b))
        .collect();
    super::profile::normalise(&mut bars, super::profile::MUSIC_FLOOR_DB);
    let mut result = super::search_with(
        &song.space,
        &z,
        &correlates,
        super::NodeCosts {
            off_beat: &song.off_beat,
            prior: &song.prior,
            material: &material,
        },
        super::profile::Profiles {
            music: &bars,
            nodes: &song.profile,
        },
        model,
        strategy,
        seed,
        opts,
    )?;
    let speeds = result.path.iter().map(|&i| song.speeds[i]).collect();
    result.path = song.to_graph(&result.path);
    Ok(SongMatch {
        result,
        speeds,
        band: song.band,
        offered: song.nodes.len(),
        offered_per_style: graph.nodes_per_style(song.nodes.iter().copied()),
    })
}

#[cfg(test)]
mod tests {
    use super::{earned_prior, pick_any, pick_band, units_shown, MIN_FEW_WINDOWS, MIN_WINDOWS};
    use crate::graph::{Edge, MotionGraph, Node};

    /// Windows of `beats` motion beats, each group of `(count, beats, speed)` joined in a
    /// ring (one strongly connected component per group); returns the graph and every
    /// window's (slowest, fastest) unit speed.
    fn rings(groups: &[(usize, usize, f64)]) -> (MotionGraph, Vec<(f64, f64)>) {
        let mut g = MotionGraph::default();
        let mut speeds = Vec::new();
        for &(count, beats, speed) in groups {
            let first = g.nodes.len();
            for k in 0..count {
                g.nodes.push(Node {
                    window_id: (first + k) as i64,
                    units: vec![],
                    beats,
                    style: None,
                    duration_s: 1.0,
                    features: vec![],
                    prefix_features: vec![],
                });
                let to = first + (k + 1) % count;
                g.edges.push(vec![Edge {
                    to,
                    natural: true,
                    cost: 0.0,
                    theta: 0.0,
                    dx: 0.0,
                    dz: 0.0,
                }]);
                speeds.push((speed, speed));
            }
        }
        (g, speeds)
    }

    /// Windows the picked band offers, and how many of them are double time.
    fn picked(groups: &[(usize, usize, f64)]) -> (usize, usize, (f64, f64)) {
        let (g, speeds) = rings(groups);
        let styled = vec![true; g.nodes.len()];
        let (band, members, _) = pick_band(&g, &styled, &speeds).expect("a band");
        let double = members.iter().filter(|&&i| g.nodes[i].beats > 16).count();
        (members.len(), double, band)
    }

    #[test]
    fn a_few_windows_in_single_time_come_before_double_time() {
        // Plenty of single time: it is taken in the narrowest band.
        assert_eq!(
            picked(&[(30, 16, 1.0), (200, 32, 1.0)]),
            (30, 0, (0.8, 1.25))
        );
        // A slow song: 18 single-time windows (under MIN_WINDOWS, at least
        // MIN_FEW_WINDOWS) and 232 double-time ones; the few single-time ones win.
        assert!((MIN_FEW_WINDOWS..MIN_WINDOWS).contains(&18));
        assert_eq!(
            picked(&[(18, 16, 1.0), (232, 32, 1.0)]),
            (18, 0, (0.8, 1.25))
        );
        // Too few single-time windows: double time within the limits.
        assert_eq!(
            picked(&[(3, 16, 1.0), (40, 32, 1.0)]),
            (40, 40, (0.8, 1.25))
        );
        // Single time only at 1.45x: the widest band within the limits, not double time.
        assert_eq!(
            picked(&[(30, 16, 1.45), (40, 32, 1.0)]),
            (30, 0, (0.67, 1.5))
        );
        // Nothing within the playback limits: whatever plays at any speed.
        assert_eq!(picked(&[(5, 16, 2.0), (3, 32, 0.3)]).0, 5);
    }

    /// Styled rings (`rings`), the first window of each ring after the first joined to the
    /// first ring's first window by an edge, and back when `back`.
    fn styled_rings(
        groups: &[(&str, usize, usize, f64)],
        back: bool,
    ) -> (MotionGraph, Vec<(f64, f64)>) {
        let plain: Vec<_> = groups.iter().map(|&(_, n, b, v)| (n, b, v)).collect();
        let (mut g, speeds) = rings(&plain);
        let mut first = 0;
        for &(style, count, _, _) in groups {
            for k in first..first + count {
                g.nodes[k].style = Some(style.to_string());
            }
            if first > 0 {
                // A transition like the rings' own edges, between the two rings.
                let edge = |to| Edge {
                    to,
                    natural: false,
                    ..g.edges[0][0]
                };
                let (there, home) = (edge(first), edge(0));
                g.edges[0].push(there);
                if back {
                    g.edges[first].push(home);
                }
            }
            first += count;
        }
        (g, speeds)
    }

    /// Under `any` a style whose windows play only in a wider band than the largest
    /// style's is offered in its own band, as `--style` would offer it; not in double
    /// time or outside the playback limits, and not where the walk could not come back.
    #[test]
    fn any_style_offers_each_style_in_its_own_band() {
        let groups = [
            ("salsa", 30, 16, 1.0),
            ("modern", 10, 16, 0.75),
            ("charleston", 6, 32, 1.0),
            ("lambada", 5, 16, 2.0),
        ];
        let (g, speeds) = styled_rings(&groups, true);
        let all = vec![true; g.nodes.len()];
        let (band, members, _) = pick_band(&g, &all, &speeds).expect("a band");
        assert_eq!((band, members.len()), ((0.8, 1.25), 30));
        let (band, members, adjacency) = pick_any(&g, &all, &speeds).expect("a band");
        assert_eq!(band, (0.72, 1.4));
        assert_eq!(members, (0..40).collect::<Vec<_>>());
        assert_eq!(adjacency.len(), 40);
        // Modern reached but never left: the largest style's band alone.
        let (g, speeds) = styled_rings(&groups, false);
        let (band, members, _) = pick_any(&g, &all, &speeds).expect("a band");
        assert_eq!((band, members.len()), ((0.8, 1.25), 30));
    }

    #[test]
    fn a_short_last_segment_shows_the_first_units_of_its_window() {
        // A 4-unit window (16 motion beats) on 16 music beats: one unit per 4 beats.
        assert_eq!(units_shown(4, 16.0), 4);
        assert_eq!(units_shown(4, 8.0), 2);
        assert_eq!(units_shown(4, 9.9), 2);
        assert_eq!(units_shown(4, 10.1), 3);
        // Always at least one, never more than there are.
        assert_eq!(units_shown(4, 0.5), 1);
        assert_eq!(units_shown(2, 20.0), 2);
        assert_eq!(units_shown(8, 4.0), 2);
    }

    /// The largest group (prior 3) lands shares 0.6 to 1.0, median 0.8. A smaller style's
    /// window (prior 1) keeps its discount from the median up, loses it below the
    /// lowest, and keeps the part its share reaches in between; the largest group's own
    /// windows and a prior without shares are unchanged.
    #[test]
    fn the_style_prior_is_earned_on_the_beat() {
        let prior = [3.0, 3.0, 3.0, 3.0, 3.0, 1.0, 1.0, 1.0, 1.0, 0.0];
        let landed = [0.6, 0.7, 0.8, 0.9, 1.0, 0.95, 0.8, 0.7, 0.5, 0.6];
        let off: Vec<f64> = landed.iter().map(|h| 1.0 - h).collect();
        let earned = earned_prior(&prior, &off);
        let want = [3.0, 3.0, 3.0, 3.0, 3.0, 1.0, 1.0, 2.0, 3.0, 3.0];
        for (k, (e, w)) in earned.iter().zip(want).enumerate() {
            assert!((e - w).abs() < 1e-9, "window {k}: {e} against {w}");
        }
        assert_eq!(earned_prior(&prior, &[]), prior.to_vec());
        assert!(earned_prior(&[], &off).is_empty());
        // Every share of the largest group the same: all or nothing at that share.
        let flat = earned_prior(&[2.0, 2.0, 0.0, 0.0], &[0.2, 0.2, 0.2, 0.3]);
        assert_eq!(flat, vec![2.0, 2.0, 0.0, 2.0]);
    }
}
