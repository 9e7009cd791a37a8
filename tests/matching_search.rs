//! Beam search against exhaustive search, plus the choose_path contract.

use dancegraph::generate::{self, Strategy};
use dancegraph::graph::{Edge, MotionGraph, Node};
use dancegraph::matching::exhaustive::exhaustive_search;
use dancegraph::matching::{
    beam_search, choose_path, default_model, earned_prior, search, search_with, ssm, style_prior,
    BeamOptions, CorrelationModel, MatchError, MatchOptions, MotionSpace, NodeCosts,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn normal(rng: &mut ChaCha8Rng) -> f64 {
    // Box-Muller: enough for test data.
    let u: f64 = rng.gen_range(1e-12..1.0);
    let v: f64 = rng.gen_range(0.0..1.0);
    (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
}

fn rows(rng: &mut ChaCha8Rng, n: usize, d: usize) -> Vec<Vec<f64>> {
    (0..n)
        .map(|_| (0..d).map(|_| normal(rng)).collect())
        .collect()
}

fn adjacency(rng: &mut ChaCha8Rng, n: usize, degree: usize) -> Vec<Vec<usize>> {
    (0..n)
        .map(|i| {
            // The natural successor keeps the graph strongly connected.
            let mut out = vec![(i + 1) % n];
            while out.len() < degree.min(n) {
                let j = rng.gen_range(0..n);
                if !out.contains(&j) {
                    out.push(j);
                }
            }
            out
        })
        .collect()
}

/// A model without correlation pairs: the search's SSM term alone.
fn no_pairs() -> CorrelationModel {
    CorrelationModel {
        name: "none".into(),
        provenance: String::new(),
        pairs: vec![],
    }
}

/// A random space of 60 nodes (37 features, out-degree 6) and a song of 8 segments.
fn random_space_and_song(rng: &mut ChaCha8Rng) -> (MotionSpace, Vec<Vec<f64>>) {
    let space = MotionSpace::from_parts(rows(rng, 60, 37), adjacency(rng, 60, 6), 1 << 20).unwrap();
    let music = rows(rng, 8, 30);
    (space, music)
}

fn graph(rng: &mut ChaCha8Rng, n: usize, degree: usize) -> MotionGraph {
    let feats = rows(rng, n, 37);
    let adj = adjacency(rng, n, degree);
    MotionGraph {
        nodes: feats
            .into_iter()
            .enumerate()
            .map(|(i, f)| Node {
                window_id: i as i64,
                units: vec![i],
                beats: 16,
                style: None,
                duration_s: 8.0,
                features: f.iter().map(|v| 3.0 * v + 10.0).collect(),
                prefix_features: Vec::new(),
            })
            .collect(),
        edges: adj
            .into_iter()
            .map(|succ| {
                succ.into_iter()
                    .map(|to| Edge {
                        to,
                        natural: false,
                        cost: 0.0,
                        theta: 0.0,
                        dx: 0.0,
                        dz: 0.0,
                    })
                    .collect()
            })
            .collect(),
        ..MotionGraph::default()
    }
}

fn valid(space: &MotionSpace, path: &[usize]) -> bool {
    path.windows(2).all(|w| space.has_edge(w[0], w[1]))
}

struct Gap {
    mean: f64,
    max: f64,
    exact: usize,
    total: usize,
}

fn gaps(opts: &BeamOptions, instances: usize) -> Gap {
    gaps_sized(opts, instances, 8, 9, 3)
}

/// Instances of `base + k % spread` nodes, out-degree `degree`, 4–7 segments.
fn gaps_sized(
    opts: &BeamOptions,
    instances: usize,
    base: usize,
    spread: usize,
    degree: usize,
) -> Gap {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let (mut sum, mut max, mut exact) = (0.0, 0.0f64, 0);
    for k in 0..instances {
        let n = base + k % spread;
        let segments = 4 + k % 4;
        let space = MotionSpace::from_parts(
            rows(&mut rng, n, 37),
            adjacency(&mut rng, n, degree),
            1 << 20,
        )
        .unwrap();
        let music_ssm = ssm(&rows(&mut rng, segments, 30));
        let best = exhaustive_search(&space, &music_ssm, segments).unwrap();
        let found = beam_search(&space, &music_ssm, segments, opts);
        let top = &found[0];
        assert!(valid(&space, &top.path) && top.path.len() == segments);
        assert!(
            top.ssm_difference >= best.ssm_difference - 1e-9,
            "beam beat the exhaustive optimum"
        );
        let gap = (top.ssm_difference - best.ssm_difference) / best.ssm_difference.max(1e-12);
        sum += gap;
        max = max.max(gap);
        exact += usize::from(gap < 1e-9);
    }
    Gap {
        mean: sum / instances as f64 * 100.0,
        max: max * 100.0,
        exact,
        total: instances,
    }
}

#[test]
fn beam_search_is_near_optimal_on_small_instances() {
    let default = gaps(&BeamOptions::default(), 120);
    let narrow = gaps(
        &BeamOptions {
            beam_width: 8,
            per_node: 1,
            ..BeamOptions::default()
        },
        120,
    );
    println!(
        "default beam: mean gap {:.3} %, max {:.3} %, optimal {}/{}",
        default.mean, default.max, default.exact, default.total
    );
    println!(
        "width 8, 1 per node: mean gap {:.3} %, max {:.3} %, optimal {}/{}",
        narrow.mean, narrow.max, narrow.exact, narrow.total
    );
    assert!(default.mean < 1.0, "mean gap {} %", default.mean);
    assert!(default.max < 10.0, "max gap {} %", default.max);
    assert!(
        default.exact * 10 >= default.total * 8,
        "optimal on {} of {}",
        default.exact,
        default.total
    );
    assert!(
        narrow.mean >= default.mean,
        "a narrower beam cannot be better on average here"
    );
}

#[test]
fn beam_finds_a_planted_exact_match_in_a_larger_graph() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let n = 400;
    let space = MotionSpace::from_parts(rows(&mut rng, n, 37), adjacency(&mut rng, n, 8), 64 << 20)
        .unwrap();
    // A 24-node walk; its own SSM is the "music".
    let mut path = vec![rng.gen_range(0..n)];
    while path.len() < 24 {
        let s = space.successors(*path.last().unwrap());
        path.push(s[rng.gen_range(0..s.len())] as usize);
    }
    let music_ssm = space.path_ssm(&path);
    let found = beam_search(&space, &music_ssm, path.len(), &BeamOptions::default());
    assert!(
        found[0].ssm_difference < 1e-6,
        "best {}",
        found[0].ssm_difference
    );
    assert_eq!(found[0].path, path);
    // Candidates: best first, all within 10 %, valid, capped.
    assert!(found.len() <= BeamOptions::default().max_candidates);
    for c in &found {
        assert!(valid(&space, &c.path));
        assert!(c.ssm_difference <= found[0].ssm_difference * 1.1 + 1e-9);
    }
}

#[test]
fn the_last_segment_is_matched_as_it_shows_each_node() {
    // A song whose last segment is short shows only the start of its window: the search
    // compares that segment with the nodes' last-segment rows, not their whole rows.
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    let n = 120;
    let whole = rows(&mut rng, n, 37);
    let adj = adjacency(&mut rng, n, 6);
    let plain = MotionSpace::from_parts(whole.clone(), adj.clone(), 64 << 20).unwrap();
    let shown = MotionSpace::from_parts(whole, adj, 64 << 20)
        .unwrap()
        .with_last(rows(&mut rng, n, 37))
        .unwrap();
    assert!(shown.has_last() && !plain.has_last());
    let mut path = vec![rng.gen_range(0..n)];
    while path.len() < 6 {
        let s = plain.successors(*path.last().unwrap());
        path.push(s[rng.gen_range(0..s.len())] as usize);
    }
    // The music is the planted path as shown: its last row differs from the whole one.
    let music_ssm = shown.path_ssm(&path);
    let s = path.len();
    let whole_ssm = plain.path_ssm(&path);
    for i in 0..s - 1 {
        for j in 0..s - 1 {
            assert_eq!(music_ssm[i * s + j], whole_ssm[i * s + j]);
        }
    }
    assert!(dancegraph::matching::ssm_difference(&music_ssm, &whole_ssm) > 0.5);
    let found = beam_search(&shown, &music_ssm, s, &BeamOptions::default());
    assert_eq!(found[0].path, path);
    assert!(
        found[0].ssm_difference < 1e-6,
        "{}",
        found[0].ssm_difference
    );
    let exact = exhaustive_search(&shown, &music_ssm, s).unwrap();
    assert_eq!(exact.path, path);
    // Searched on the whole rows, the planted path is no longer an exact match.
    let whole = beam_search(&plain, &music_ssm, s, &BeamOptions::default());
    assert!(
        whole[0].ssm_difference > 1e-3,
        "{}",
        whole[0].ssm_difference
    );
    // Bad last rows are refused.
    let bad = MotionSpace::from_parts(
        rows(&mut rng, 4, 3),
        vec![vec![1], vec![2], vec![3], vec![0]],
        0,
    )
    .unwrap();
    assert!(bad.clone().with_last(rows(&mut rng, 3, 3)).is_err());
    assert!(bad.with_last(vec![vec![f64::NAN, 0.0, 0.0]; 4]).is_err());
}

#[test]
fn cached_and_uncached_distances_give_the_same_search() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let feats = rows(&mut rng, 150, 37);
    let adj = adjacency(&mut rng, 150, 6);
    let cached = MotionSpace::from_parts(feats.clone(), adj.clone(), 1 << 20).unwrap();
    let plain = MotionSpace::from_parts(feats, adj, 0).unwrap();
    assert!(cached.has_cache() && !plain.has_cache());
    let music_ssm = ssm(&rows(&mut rng, 12, 30));
    let serial = BeamOptions {
        parallel: false,
        ..BeamOptions::default()
    };
    let a = beam_search(&cached, &music_ssm, 12, &BeamOptions::default());
    let b = beam_search(&plain, &music_ssm, 12, &serial);
    assert_eq!(a, b);
}

fn stats() -> (Vec<f64>, Vec<f64>) {
    (vec![0.0; 30], vec![1.0; 30])
}

#[test]
fn choose_path_matched_and_random() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let g = graph(&mut rng, 60, 5);
    let music = rows(&mut rng, 10, 30);
    let (m, s) = stats();
    let names: Vec<String> = (0..30).map(|i| format!("m{i}")).collect();
    let model = no_pairs();
    let opts = MatchOptions::default();
    let matched = choose_path(&music, (&m, &s), &g, &model, Strategy::Matched, 1, &opts).unwrap();
    let again = choose_path(&music, (&m, &s), &g, &model, Strategy::Matched, 2, &opts).unwrap();
    assert_eq!(matched, again, "matched must be deterministic");
    assert_eq!(matched.path.len(), 10);
    assert!(matched.candidates >= 1);
    let space = MotionSpace::new(&g, 1 << 20).unwrap();
    assert!(valid(&space, &matched.path));

    let r1 = choose_path(&music, (&m, &s), &g, &model, Strategy::Random, 42, &opts).unwrap();
    let r2 = choose_path(&music, (&m, &s), &g, &model, Strategy::Random, 42, &opts).unwrap();
    let r3 = choose_path(&music, (&m, &s), &g, &model, Strategy::Random, 43, &opts).unwrap();
    assert_eq!(r1, r2);
    assert_ne!(r1.path, r3.path);
    assert!(valid(&space, &r1.path) && r1.path.len() == 10);
    assert_eq!(r1.candidates, 1);
    // The method beats the baseline on its own objective.
    assert!(matched.ssm_difference < r1.ssm_difference);
    assert!(matched.ssm_correlation > r1.ssm_correlation);
    let _ = names;
}

#[test]
fn correlation_step_picks_the_candidate_with_the_smallest_deviation() {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let g = graph(&mut rng, 80, 6);
    let music = rows(&mut rng, 8, 30);
    let (m, s) = stats();
    let music_names = ["flux_mean", "beat_sum"]
        .iter()
        .copied()
        .chain(std::iter::repeat_n("x", 28))
        .collect::<Vec<_>>();
    let mut motion_names = vec!["y"; 37];
    motion_names[0] = "velocity_mean";
    motion_names[3] = "acceleration_mean";
    let model = default_model(&music_names, &motion_names);
    assert!(!model.pairs.is_empty());
    let opts = MatchOptions {
        threshold: 0.5,
        max_candidates: 64,
        ..MatchOptions::default()
    };
    let none = no_pairs();
    let plain = choose_path(&music, (&m, &s), &g, &none, Strategy::Matched, 0, &opts).unwrap();
    let reranked = choose_path(&music, (&m, &s), &g, &model, Strategy::Matched, 0, &opts).unwrap();
    assert!(reranked.candidates > 1);
    assert!(reranked.correlation_cost <= model_cost(&g, &music, &model, &plain.path) + 1e-9);
    assert!(reranked.ssm_difference >= plain.ssm_difference - 1e-9);
    assert!(reranked.ssm_difference <= plain.ssm_difference * 1.5 + 1e-9);
}

/// The beat term steers the search away from windows whose accents miss the beat, and is
/// inert at weight 0.
#[test]
fn beat_term_avoids_windows_whose_accents_miss_the_beat() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let (space, music) = random_space_and_song(&mut rng);
    let none = no_pairs();
    let run = |off_beat: &[f64], beat_weight: f64| {
        let opts = MatchOptions {
            beat_weight,
            ..MatchOptions::default()
        };
        search(
            &space,
            &music,
            &music,
            off_beat,
            &[],
            &none,
            Strategy::Matched,
            0,
            &opts,
        )
        .unwrap()
    };
    let plain = run(&[], 0.0);
    // Every window the plain search chose misses the beat; every other one hits it.
    let mut off_beat = vec![0.0; space.len()];
    for &i in &plain.path {
        off_beat[i] = 1.0;
    }
    assert_eq!(
        run(&off_beat, 0.0).path,
        plain.path,
        "weight 0 must change nothing"
    );
    let steered = run(&off_beat, 1.0);
    assert!(
        steered.path.iter().all(|&i| off_beat[i] == 0.0),
        "{:?} against {:?}",
        steered.path,
        plain.path
    );
    // Its structure is still far better than a random walk's.
    let walk = search(
        &space,
        &music,
        &music,
        &[],
        &[],
        &none,
        Strategy::Random,
        0,
        &MatchOptions::default(),
    )
    .unwrap();
    assert!(steered.ssm_difference < walk.ssm_difference);
    // Shares for the wrong number of windows are refused.
    let opts = MatchOptions {
        beat_weight: 1.0,
        ..MatchOptions::default()
    };
    let short = search(
        &space,
        &music,
        &music,
        &[0.0; 3],
        &[],
        &none,
        Strategy::Matched,
        0,
        &opts,
    );
    assert!(matches!(short, Err(MatchError::InvalidGraph(_))));
}

/// The share of segments a small style (20 of 200 featureless windows) takes over 12
/// seeded graphs, at style weight `style_weight`. With `small_landed`, each window has a
/// landed share for the beat term: the small style's that one, the large style's drawn
/// from 0.8-0.95; with `earned`, the prior is the one the beat lets act.
fn small_style_share(style_weight: f64, small_landed: Option<f64>, earned: bool) -> f64 {
    let (n, small) = (200, 20);
    let none = no_pairs();
    let (mut hits, mut total) = (0usize, 0usize);
    for seed in 0..12 {
        let mut rng = ChaCha8Rng::seed_from_u64(100 + seed);
        let mut g = graph(&mut rng, n, 8);
        for (i, node) in g.nodes.iter_mut().enumerate() {
            node.style = Some(if i < small { "small" } else { "large" }.into());
        }
        let nodes: Vec<usize> = (0..n).collect();
        let off_beat: Vec<f64> = match small_landed {
            None => Vec::new(),
            Some(h) => (0..n)
                .map(|i| {
                    if i < small {
                        1.0 - h
                    } else {
                        1.0 - rng.gen_range(0.8..0.95)
                    }
                })
                .collect(),
        };
        let plain = style_prior(&g, &nodes);
        assert!((plain[n - 1] - 9f64.ln()).abs() < 1e-12 && plain[0] == 0.0);
        let prior = if earned {
            earned_prior(&plain, &off_beat)
        } else {
            plain
        };
        let space = MotionSpace::new(&g, 1 << 20).unwrap();
        let music = rows(&mut rng, 8, 30);
        let opts = MatchOptions {
            style_weight,
            ..MatchOptions::default()
        };
        let path = search(
            &space,
            &music,
            &music,
            &off_beat,
            &prior,
            &none,
            Strategy::Matched,
            0,
            &opts,
        )
        .unwrap()
        .path;
        hits += path.iter().filter(|&&i| i < small).count();
        total += path.len();
    }
    hits as f64 / total as f64
}

/// Where two styles offer windows of equal worth, the style with nine times the windows
/// wins most segments on numbers alone (the best of many lies closer to any target); the
/// style prior lets the smaller style in. Absent with one style.
#[test]
fn the_style_prior_keeps_the_larger_style_from_winning_on_numbers() {
    let without = small_style_share(0.0, None, false);
    let with = small_style_share(generate::STYLE_WEIGHT, None, false);
    // Without: about the small style's share of the windows (0.1), far from half.
    assert!(without < 0.25, "without the prior: {without}");
    // With: the small style is no longer a rare pick. How far the prior moves the choice
    // depends on how much the other terms tell the windows apart: on these featureless
    // windows, far (docs/matching.md, "Style prior").
    assert!(
        with > 0.25 && with > 3.0 * without,
        "with the prior: {with}"
    );
    // One style: no prior at all.
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let g = graph(&mut rng, 10, 3);
    assert!(style_prior(&g, &(0..10).collect::<Vec<_>>()).is_empty());
    // Priors for the wrong number of windows are refused.
    let none = no_pairs();
    let space = MotionSpace::new(&g, 0).unwrap();
    let music = rows(&mut rng, 4, 30);
    let opts = MatchOptions {
        style_weight: 1.0,
        ..MatchOptions::default()
    };
    let short = search(
        &space,
        &music,
        &music,
        &[],
        &[0.0; 3],
        &none,
        Strategy::Matched,
        0,
        &opts,
    );
    assert!(matches!(short, Err(MatchError::InvalidGraph(_))));
}

/// The same two styles, the small one's windows now landing half their accents where the
/// large one's land 80-95 %: the plain prior still buys the small style, off the beat; the
/// earned prior does not, and where the small style lands as well as the large one it
/// keeps the whole prior's effect.
#[test]
fn the_earned_style_prior_does_not_buy_windows_off_the_beat() {
    let share = |h, earned| small_style_share(generate::STYLE_WEIGHT, Some(h), earned);
    let (plain_off, earned_off) = (share(0.5, false), share(0.5, true));
    let (plain_on, earned_on) = (share(0.9, false), share(0.9, true));
    // Off the beat: the plain prior outweighs the beat term; the earned one leaves the
    // small style about as rare as its share of the windows (0.1) or rarer.
    assert!(
        plain_off > 0.25,
        "plain prior, small style off the beat: {plain_off}"
    );
    assert!(
        earned_off < 0.12,
        "earned prior, small style off the beat: {earned_off}"
    );
    // On the beat (0.9, above the large group's median of about 0.875): the same search.
    assert!(
        (earned_on - plain_on).abs() < 1e-12 && earned_on > 0.25,
        "small style on the beat: {earned_on} against {plain_on}"
    );
}

fn model_cost(
    g: &MotionGraph,
    music: &[Vec<f64>],
    model: &CorrelationModel,
    path: &[usize],
) -> f64 {
    let space = MotionSpace::new(g, 0).unwrap();
    let motion: Vec<&[f64]> = path.iter().map(|&i| space.features(i)).collect();
    model.deviation(music, &motion)
}

#[test]
fn single_segment_and_short_trailing_segment() {
    let mut rng = ChaCha8Rng::seed_from_u64(13);
    let g = graph(&mut rng, 30, 4);
    let (m, s) = stats();
    let model = no_pairs();
    let one = choose_path(
        &rows(&mut rng, 1, 30),
        (&m, &s),
        &g,
        &model,
        Strategy::Matched,
        0,
        &MatchOptions::default(),
    )
    .unwrap();
    assert_eq!(one.path.len(), 1);
    assert_eq!(one.ssm_difference, 0.0);
    assert_eq!(one.candidates, 30);
    assert_eq!(one.ssm_correlation, 0.0);
    let rnd = choose_path(
        &rows(&mut rng, 1, 30),
        (&m, &s),
        &g,
        &model,
        Strategy::Random,
        0,
        &MatchOptions::default(),
    )
    .unwrap();
    assert_eq!(rnd.path.len(), 1);
    // A 5-segment song whose last segment is short is still 5 nodes.
    let five = choose_path(
        &rows(&mut rng, 5, 30),
        (&m, &s),
        &g,
        &model,
        Strategy::Matched,
        0,
        &MatchOptions::default(),
    )
    .unwrap();
    assert_eq!(five.path.len(), 5);
}

#[test]
fn bad_input_is_an_error_not_a_panic() {
    let mut rng = ChaCha8Rng::seed_from_u64(17);
    let g = graph(&mut rng, 20, 3);
    let (m, s) = stats();
    let model = no_pairs();
    let o = MatchOptions::default();
    let run = |music: &[Vec<f64>], g: &MotionGraph, o: &MatchOptions, mean: &[f64]| {
        choose_path(music, (mean, &s), g, &model, Strategy::Matched, 0, o).unwrap_err()
    };
    assert_eq!(run(&[], &g, &o, &m).code(), "no_music_segments");
    assert_eq!(
        run(&[vec![0.0; 29]], &g, &o, &m).code(),
        "invalid_music_features"
    );
    assert!(matches!(
        run(&[vec![f64::NAN; 30]], &g, &o, &m),
        MatchError::NonFiniteFeature { .. }
    ));
    assert_eq!(
        run(&[vec![0.0; 30]], &g, &o, &m[..10]).code(),
        "invalid_music_stats"
    );
    assert_eq!(
        run(&[vec![0.0; 30]], &MotionGraph::default(), &o, &m).code(),
        "empty_library"
    );
    let mut broken = g.clone();
    broken.edges[0][0].to = 999;
    assert_eq!(
        run(&[vec![0.0; 30]], &broken, &o, &m).code(),
        "invalid_graph"
    );
    let mut ragged = g.clone();
    ragged.nodes[3].features.pop();
    assert_eq!(
        run(&[vec![0.0; 30]], &ragged, &o, &m).code(),
        "invalid_graph"
    );
    let bad_opts = MatchOptions {
        beam_width: 0,
        ..MatchOptions::default()
    };
    assert_eq!(
        run(&[vec![0.0; 30]], &g, &bad_opts, &m).code(),
        "invalid_option"
    );
    // A graph where every path dies after one step.
    let mut dead = g.clone();
    dead.edges.iter_mut().for_each(Vec::clear);
    assert_eq!(
        run(&vec![vec![0.0; 30]; 3], &dead, &o, &m).code(),
        "no_path"
    );
    let rand_err = choose_path(
        &vec![vec![0.0; 30]; 3],
        (&m, &s),
        &dead,
        &model,
        Strategy::Random,
        0,
        &o,
    )
    .unwrap_err();
    assert_eq!(rand_err.code(), "invalid_graph");
    let mut bad_model = default_model(&["loudness_db"], &["velocity_mean"]);
    bad_model.pairs[0].motion_feature = 99;
    let e = choose_path(
        &[vec![0.0; 30]],
        (&m, &s),
        &g,
        &bad_model,
        Strategy::Matched,
        0,
        &o,
    )
    .unwrap_err();
    assert_eq!(e.code(), "invalid_correlation_model");
}

#[test]
#[ignore]
fn gap_table() {
    for (base, spread, degree) in [(8, 9, 3), (30, 11, 5)] {
        for (w, k) in [
            (16, 1),
            (16, 2),
            (16, 4),
            (64, 2),
            (64, 4),
            (200, 2),
            (200, 4),
            (200, 8),
        ] {
            let opts = BeamOptions {
                beam_width: w,
                per_node: k,
                ..BeamOptions::default()
            };
            let g = gaps_sized(&opts, 200, base, spread, degree);
            println!(
                "nodes {base}-{} degree {degree} width {w} per_node {k}: mean {:.3} % max {:.3} % optimal {}/{}",
                base + spread - 1, g.mean, g.max, g.exact, g.total
            );
        }
    }
}

/// The energy-inside-a-segment term steers the search to windows whose speed rises and
/// falls with the music's bars, and is inert at weight 0 or without bar profiles.
#[test]
fn profile_term_prefers_windows_that_follow_the_bars() {
    use dancegraph::matching::profile::{Profile, Profiles};
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    let (space, music) = random_space_and_song(&mut rng);
    let none = no_pairs();
    let run = |music_bars: &[Option<Profile>], nodes: &[Option<Profile>], profile_weight: f64| {
        let opts = MatchOptions {
            profile_weight,
            ..MatchOptions::default()
        };
        search_with(
            &space,
            &music,
            &music,
            NodeCosts::default(),
            Profiles {
                music: music_bars,
                nodes,
            },
            &none,
            Strategy::Matched,
            0,
            &opts,
        )
        .unwrap()
    };
    let plain = run(&[], &[], 0.0);
    // Every segment's bars rise and fall; the windows the plain search chose do the
    // opposite, every other window follows.
    let bars = vec![Some([-1.0, 1.0, -1.0, 1.0]); music.len()];
    let mut nodes = vec![Some([-1.0, 1.0, -1.0, 1.0]); space.len()];
    for &i in &plain.path {
        nodes[i] = Some([1.0, -1.0, 1.0, -1.0]);
    }
    assert_eq!(
        run(&bars, &nodes, 0.0).path,
        plain.path,
        "weight 0 changes nothing"
    );
    assert_eq!(run(&[], &nodes, 1.0).path, plain.path, "no bars, no term");
    let steered = run(&bars, &nodes, 1.0);
    assert!(
        steered.path.iter().all(|&i| !plain.path.contains(&i)),
        "{:?} against {:?}",
        steered.path,
        plain.path
    );
    // Profiles for the wrong number of segments or windows are refused.
    let opts = MatchOptions {
        profile_weight: 1.0,
        ..MatchOptions::default()
    };
    for (m, n) in [(&bars[..3], &nodes[..]), (&bars[..], &nodes[..3])] {
        let bad = search_with(
            &space,
            &music,
            &music,
            NodeCosts::default(),
            Profiles { music: m, nodes: n },
            &none,
            Strategy::Matched,
            0,
            &opts,
        );
        assert!(bad.is_err());
    }
}
