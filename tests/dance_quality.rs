//! What a viewer sees, measured on real dances from the bundled library and real music:
//! accents on the beat (also at half time and after the post-passes), every style in
//! play, no glitches, and features that follow the playback speed.

mod common;

use std::sync::OnceLock;

use dancegraph::evaluation::{self, Evaluation};
use dancegraph::generate::{self, GenerateOptions, Strategy};
use dancegraph::motion::accents::summed_speed;
use dancegraph::motion::{self, fk, Clip};
use dancegraph::store::{self, Library};
use dancegraph::synthesis::align::{fit, BeatGrid, Stretch};
use dancegraph::synthesis::{landing, SpeedLimits};

/// The bundled library, ingested once per test binary.
fn library() -> &'static Library {
    static LIB: OnceLock<Library> = OnceLock::new();
    LIB.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap().keep();
        let db = common::seeded_database(&dir);
        let url = common::sqlite_url(&db);
        std::thread::spawn(move || {
            tokio::runtime::Builder::new_current_thread()
                .enable_all()
                .build()
                .unwrap()
                .block_on(async {
                    let pool = store::open(&url).await.unwrap();
                    store::load_library(&pool, "default").await.unwrap()
                })
        })
        .join()
        .unwrap()
    })
}

fn music(name: &str) -> (Vec<u8>, dancegraph::music::MusicAnalysis, Vec<f32>) {
    let bytes = std::fs::read(common::fixture(name)).unwrap();
    let y = dancegraph::music::decode_mono(&bytes, &Default::default()).unwrap();
    let m = dancegraph::music::analyze_samples(&y).unwrap();
    (bytes, m, y)
}

fn dance(bytes: &[u8], opts: &GenerateOptions) -> (Clip, serde_json::Value) {
    let g = generate::generate(library(), bytes, opts, &mut |_, _| true).unwrap();
    let clip = motion::parse_bvh(g.output(generate::OutputFormat::Bvh).unwrap()).unwrap();
    (clip, serde_json::from_str(&g.report).unwrap())
}

fn evaluate(m: &dancegraph::music::MusicAnalysis, y: &[f32], clip: &Clip) -> Evaluation {
    evaluation::evaluate(m, Some(y), clip, &[]).unwrap()
}

/// At its own tempo, the warp pins a clip's accents (its AIST++ motion beats: the strict
/// speed minima within ±1/6 s) to the beats: the BAS of the minima against the frames
/// the fitted warp shows on the beats exceeds its chance level by at least 0.25 for
/// every clip in the graph, and is at least 0.7 for the median clip.
#[test]
fn every_clip_in_the_graph_has_its_accents_on_the_beats_it_is_warped_with() {
    let lib = library();
    let in_graph: std::collections::BTreeSet<usize> = lib
        .graph
        .nodes
        .iter()
        .flat_map(|n| n.units.iter().map(|&u| lib.graph.units[u].clip))
        .collect();
    let mut scores: Vec<(f64, f64, String)> = Vec::new();
    for &c in &in_graph {
        let clip = &lib.clips[c];
        // The clip's stretch of units, played as one run on a steady beat of its own tempo.
        let units: Vec<_> = lib.graph.units.iter().filter(|u| u.clip == c).collect();
        let (c0, c1) = (
            units
                .iter()
                .map(|u| u.span().0)
                .fold(f64::INFINITY, f64::min),
            units.iter().map(|u| u.span().1).fold(0.0, f64::max),
        );
        let beats = clip
            .beat_frames
            .iter()
            .filter(|&&b| b >= c0 - 1e-9 && b <= c1 + 1e-9)
            .count();
        let times: Vec<f64> = (0..beats)
            .map(|i| (c0 + (c1 - c0) * i as f64 / (beats - 1) as f64) / clip.fps)
            .collect();
        let strengths = vec![1.0; times.len()];
        // The warp synthesis fits to the run; every beat of the run falls where it puts
        // it (a beat between two pins too, as in the written dance).
        let fitted = fit(
            BeatGrid {
                times: &times,
                strengths: &strengths,
            },
            Stretch {
                c0,
                c1,
                accents: &clip.accents,
                fps: clip.fps,
            },
            SpeedLimits::default(),
        );
        let warped: Vec<f64> = times
            .iter()
            .map(|&t| fitted.warp.frame_at(t) / clip.fps)
            .collect();
        // The clip's own speed minima, found afresh from its frames.
        let (e, minima) = speed_minima(lib, &clip.values, clip.fps, c0 / clip.fps, c1 / clip.fps);
        let bas = evaluation::bas_aist(&minima, &warped);
        // Chance: the same beats at 24 phases of the beat cycle (`BeatScores`), on the
        // clip's stretch of frames.
        let (f0, f1) = (c0.ceil() as usize, (c1.floor() as usize).min(e.len() - 1));
        let rel: Vec<f64> = warped.iter().map(|t| t - f0 as f64 / clip.fps).collect();
        let chance = evaluation::BeatScores::compute(&e[f0..=f1], clip.fps, &rel).bas_aist_chance;
        scores.push((bas, chance, clip.name.clone()));
    }
    // Every clip's accents sit on its warp beats well above chance (the excess a dance
    // must reach on every track) ...
    for (bas, chance, name) in &scores {
        assert!(
            bas - chance >= 0.25,
            "clip {name}: {bas:.3} against a chance of {chance:.3}"
        );
    }
    // ... and the typical clip reaches 0.7. (Not every clip does: a dancer's accents
    // between the beats, as in 55_02, have no warp beat to land on; docs/synthesis.md.)
    let mut bas: Vec<f64> = scores.iter().map(|s| s.0).collect();
    bas.sort_by(f64::total_cmp);
    assert!(
        bas[bas.len() / 2] >= 0.7,
        "median {:.3}",
        bas[bas.len() / 2]
    );
}

/// The metric itself, on real data: a real dance on a real song's beats scores well above
/// chance; the same dance half a beat late scores no better than chance.
#[test]
fn a_dance_on_the_beat_scores_high_and_half_a_beat_late_at_chance() {
    let (bytes, m, y) = music("race1-jt_0-30s.ogg");
    let (clip, _) = dance(&bytes, &GenerateOptions::default());
    let on = evaluate(&m, &y, &clip);
    assert!(on.beats.bas_aist_excess > 0.3, "{:?}", on.beats);
    assert!(on.beats.phase_concentration > 0.5, "{:?}", on.beats);
    // Delay the whole dance by half the median beat period.
    let half = 0.5 * evaluation::beats::median_period(&m.beats_s);
    let shift = (half / clip.frame_time).round() as usize;
    let cc = clip.channel_count();
    let mut late = clip.clone();
    let mut values = clip.values[..cc].repeat(shift);
    values.extend_from_slice(&clip.values[..clip.values.len() - shift * cc]);
    late.values = values;
    let off = evaluate(&m, &y, &late);
    assert!(
        off.beats.bas_aist <= off.beats.bas_aist_chance + 0.02,
        "half a beat late: {:?}",
        off.beats
    );
}

/// `evaluate --beats` scores the beat measures against beats from elsewhere (another
/// tracker's) and leaves every other measure alone: given the service's own beats it
/// agrees with plain `evaluate`; given them half a beat late, the dance is at chance.
#[test]
fn evaluate_scores_a_real_dance_against_beats_from_a_file() {
    use dancegraph::cli::evaluate::{evaluation_of, Args};
    let name = "race1-jt_0-30s.ogg";
    let (bytes, m, _) = music(name);
    let g = generate::generate(
        library(),
        &bytes,
        &GenerateOptions::default(),
        &mut |_, _| true,
    )
    .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let bvh = dir.path().join("dance.bvh");
    std::fs::write(&bvh, g.output(generate::OutputFormat::Bvh).unwrap()).unwrap();
    let write_beats = |file: &str, beats: &[f64]| {
        let p = dir.path().join(file);
        let text: String = beats.iter().map(|b| format!("{b:.4}\n")).collect();
        std::fs::write(&p, text).unwrap();
        p
    };
    let args = |beats| Args {
        music: common::fixture(name),
        bvh: bvh.clone(),
        report: None,
        beats,
        json: true,
    };
    let own = evaluation_of(&args(None)).unwrap();
    let same = evaluation_of(&args(Some(write_beats("own.txt", &m.beats_s)))).unwrap();
    assert!(own.beats.bas_aist_excess > 0.3, "{:?}", own.beats);
    assert!(
        (same.beats.bas_aist - own.beats.bas_aist).abs() < 1e-3
            && (same.beats.bas_aist_chance - own.beats.bas_aist_chance).abs() < 1e-3,
        "{:?} against {:?}",
        same.beats,
        own.beats
    );
    let half = 0.5 * evaluation::beats::median_period(&m.beats_s);
    let late: Vec<f64> = m.beats_s.iter().map(|b| b + half).collect();
    let off = evaluation_of(&args(Some(write_beats("late.txt", &late)))).unwrap();
    assert!(
        off.beats.bas_aist <= off.beats.bas_aist_chance + 0.02,
        "half a beat late: {:?}",
        off.beats
    );
    // The other measures keep the service's own segments.
    assert_eq!(off.energy_correlation, own.energy_correlation);
    assert_eq!(off.ssm_correlation, own.ssm_correlation);
    let bad = write_beats("bad.txt", &[2.0, 1.0]);
    let err = format!("{:#}", evaluation_of(&args(Some(bad))).unwrap_err());
    assert!(
        err.contains("bad.txt") && err.contains("strictly increasing"),
        "{err}"
    );
}

/// The two descriptions of a song's structure, matching's 30 music features and the
/// evaluation's log-mel, RMS and onset descriptors, agree on where a real song repeats;
/// and the agreement compares segment with segment: the descriptors taken in another
/// order agree far less.
#[test]
fn the_two_music_descriptions_agree_on_where_a_real_song_repeats() {
    use dancegraph::evaluation::structure::{music_agreement, music_descriptors};
    let (_, m, y) = music("music/mirror_30s.ogg");
    let d = music_descriptors(&y, &m);
    assert!(d.len() >= 5, "{} segments", d.len());
    let a = music_agreement(&d, &m).unwrap();
    let mut rotated = d.clone();
    rotated.rotate_left(2);
    let b = music_agreement(&rotated, &m).unwrap();
    assert!(a > 0.5 && b < a - 0.3, "in order {a:.3}, rotated {b:.3}");
    assert_eq!(music_agreement(&d[..2], &m), None);
}

/// The two descriptions of a dance's structure, its 37 motion features and the
/// evaluation's speed, acceleration, hand and volume descriptors, agree on where a real
/// dance repeats; taken in another order, the descriptors agree far less.
#[test]
fn the_two_motion_descriptions_agree_on_where_a_real_dance_repeats() {
    use dancegraph::evaluation::structure::{motion_agreement, motion_descriptors};
    let (bytes, m, _) = music("music/mirror_30s.ogg");
    let (clip, _) = dance(&bytes, &GenerateOptions::default());
    let points = evaluation::feature_points(&clip).unwrap();
    let joints: Vec<Vec<glam::DVec3>> = points
        .iter()
        .map(|p| p[..clip.skeleton.joints.len()].to_vec())
        .collect();
    let body = motion::body::BodyMap::find(&clip.skeleton).unwrap();
    let d = motion_descriptors(&joints, &body, clip.fps(), &m);
    let (_, features) = evaluation::paired_segment_features(&m, &clip, &points);
    assert!(
        d.len() >= 5 && d.len() == features.len(),
        "{} segments",
        d.len()
    );
    let a = motion_agreement(&d, &features).unwrap();
    let mut rotated = d.clone();
    rotated.rotate_left(2);
    let b = motion_agreement(&rotated, &features).unwrap();
    eprintln!("motion agreement in order {a:.3}, rotated {b:.3}");
    assert!(a > 0.5 && b < a - 0.3, "in order {a:.3}, rotated {b:.3}");
    assert_eq!(motion_agreement(&d[..2], &features[..2]), None);
    assert_eq!(motion_agreement(&d, &features[1..]), None);
}

/// A fast song (144 BPM) is danced at half time, with its accents still on beats.
#[test]
fn a_fast_song_is_danced_at_half_time_on_the_beat() {
    let (bytes, m, y) = music("music/mirror_30s.ogg");
    assert!(m.tempo_bpm > 130.0, "{}", m.tempo_bpm);
    for strategy in [Strategy::Matched, Strategy::Random] {
        let (clip, report) = dance(
            &bytes,
            &GenerateOptions {
                strategy,
                ..Default::default()
            },
        );
        let lib = library();
        let half = report["segments"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|s| {
                lib.graph.nodes[s["node"].as_u64().unwrap() as usize]
                    .units
                    .len()
                    == 2
            })
            .count();
        assert!(half >= 1, "{strategy:?}: no half-time window");
        let e = evaluate(&m, &y, &clip);
        assert!(
            e.beats.bas_aist_excess > 0.25,
            "{strategy:?}: {:?}",
            e.beats
        );
    }
}

/// A slow song (71 BPM, where every window plays near the slowest speed the warp allows
/// and so cannot be bent onto late beats) is danced on the beat by `matched`: it prefers
/// windows whose accents the warp lands on this song's beats (`synthesis::landing`) to the
/// typical one offered.
#[test]
fn a_slow_song_is_danced_on_the_beat_with_windows_whose_accents_the_warp_lands() {
    let (bytes, m, y) = music("music/domina_30s.ogg");
    assert!(m.tempo_bpm < 80.0, "{}", m.tempo_bpm);
    let lib = library();
    let (clip, report) = dance(&bytes, &GenerateOptions::default());
    let e = evaluate(&m, &y, &clip);
    assert!(e.beats.bas_aist_excess > 0.25, "{:?}", e.beats);
    let segs = generate::dance_segments(&m);
    let segment_s = generate::segment_length_s(&segs);
    let src = lib.source();
    let landed = |g: usize| landing::landed_share(&src, g, segment_s, SpeedLimits::default());
    let chosen: Vec<f64> = report["segments"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| landed(s["node"].as_u64().unwrap() as usize))
        .collect();
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    // The windows this song is offered: same style and speed band as the dance used.
    let offered = dancegraph::matching::song_graph(
        &lib.graph,
        &dancegraph::matching::SongFilter {
            style: None,
            segment_s,
            last_beats: generate::last_segment_beats(&m, segment_s),
            landed: Some(&landed),
        },
        1 << 26,
    )
    .unwrap();
    let typical: Vec<f64> = offered.nodes.iter().map(|&g| landed(g)).collect();
    assert!(
        mean(&chosen) > mean(&typical),
        "chosen {chosen:?} against a mean of {:.3} over {} offered",
        mean(&typical),
        typical.len()
    );
}

/// The beat term's share says what the written dance shows. Every 8th window of the
/// bundled graph is danced alone on a steady 16-beat segment at its own tempo (blends and
/// foot locking included, written at 30 fps); the AIST++ BAS of the written dance's speed
/// minima against those beats is higher for the third of the windows with the highest
/// landed share than for the third with the lowest, and the two follow each other more
/// closely than the count of accents near the window's own beat grid that the term used
/// before did (r = 0.64 on the same windows; docs/matching.md).
#[test]
fn the_landed_share_predicts_the_beat_alignment_of_the_written_dance() {
    let lib = library();
    let src = lib.source();
    let mut pairs = shares_and_written(&src, 1.0);
    assert!(pairs.len() >= 150, "{} windows measured", pairs.len());
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
    let third = pairs.len() / 3;
    let mean = |v: &[(f64, f64)]| v.iter().map(|p| p.1).sum::<f64>() / v.len() as f64;
    let (low, high) = (mean(&pairs[..third]), mean(&pairs[pairs.len() - third..]));
    let (x, y): (Vec<f64>, Vec<f64>) = pairs.iter().copied().unzip();
    let r = dancegraph::matching::correlation::pearson(&x, &y).expect("shares and scores vary");
    assert!(
        high > low + 0.25 && r > 0.8,
        "written BAS {low:.3} for the lowest shares, {high:.3} for the highest; r = {r:.3}"
    );
}

/// Every 8th window of the bundled graph danced alone at `speed` times its own pace on a
/// steady beat (written at 30 fps, with blends and foot locking): its landed share and
/// the AIST++ BAS of the minima the written segment shows (the dance holds still before
/// and after it).
fn shares_and_written(src: &dancegraph::synthesis::Source<'_>, speed: f64) -> Vec<(f64, f64)> {
    let lib = library();
    let mut pairs = Vec::new();
    for g in (0..lib.graph.nodes.len()).step_by(8) {
        let d = lib.graph.nodes[g].duration_s / speed;
        let beats: Vec<f64> = (0..=16).map(|i| 1.0 + d * i as f64 / 16.0).collect();
        let share = landing::landed_share(src, g, d, SpeedLimits::default());
        let segment = dancegraph::synthesis::DanceSegment {
            node: g,
            beats_s: beats.clone(),
            strengths: vec![1.0; 17],
        };
        let dance = dancegraph::synthesis::synthesize(
            src,
            &[segment],
            beats[16] + 1.0,
            30.0,
            &Default::default(),
        )
        .unwrap();
        let (_, minima) = speed_minima(lib, &dance.values, dance.fps, beats[0], beats[16]);
        if !minima.is_empty() {
            pairs.push((share, evaluation::bas_aist(&minima, &beats)));
        }
    }
    pairs
}

/// [`shares_and_written`] at 0.8x: the mean share, the mean written BAS and their r.
fn shares_and_written_at_0_8(src: &dancegraph::synthesis::Source<'_>) -> (f64, f64, f64) {
    let (x, y): (Vec<f64>, Vec<f64>) = shares_and_written(src, 0.8).into_iter().unzip();
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let r = dancegraph::matching::correlation::pearson(&x, &y).expect("shares and scores vary");
    (mean(&x), mean(&y), r)
}

/// Played slower than its own pace, a clip shows minima that a deeper neighbour hides at
/// it: synthesis pins, and the landed share counts, the accents a run shows at its speed.
/// At 0.8x the share then predicts the written BAS without bias, and the dance lands more
/// than when only the accents of the clip's own pace are pinned and counted (which
/// overestimates what lands by about 0.06; docs/synthesis.md).
#[test]
fn played_slowly_the_dance_pins_and_counts_the_accents_it_shows() {
    let lib = library();
    let src = lib.source();
    let (share, written, r) = shares_and_written_at_0_8(&src);
    // The accents of each clip's own pace, shown at every speed: the rule before.
    let own_pace: Vec<Option<Vec<dancegraph::motion::Accent>>> = lib
        .clips
        .iter()
        .map(|c| {
            Some(
                c.accents
                    .iter()
                    .filter(|a| a.shows_at(1.0, c.fps))
                    .map(|a| dancegraph::motion::Accent { reach: 1.0, ..*a })
                    .collect(),
            )
        })
        .collect();
    let before = dancegraph::synthesis::Source {
        accents: Some(&own_pace),
        ..lib.source()
    };
    let (share_before, written_before, r_before) = shares_and_written_at_0_8(&before);
    assert!(
        (share - written).abs() < 0.03 && r > 0.9,
        "share {share:.3}, written {written:.3}, r {r:.3}"
    );
    assert!(
        share_before - written_before > (share - written).abs(),
        "before: share {share_before:.3}, written {written_before:.3}"
    );
    assert!(
        written > written_before && r > r_before,
        "written {written:.3} against {written_before:.3}, r {r:.3} against {r_before:.3}"
    );
}

/// The summed joint speed of `values` (frames on the library skeleton at `fps`) and its
/// AIST++ speed minima strictly between `from_s` and `to_s`.
fn speed_minima(
    lib: &Library,
    values: &[f64],
    fps: f64,
    from_s: f64,
    to_s: f64,
) -> (Vec<f64>, Vec<f64>) {
    let frames = Clip {
        skeleton: lib.skeleton.clone(),
        frame_time: 1.0 / fps,
        values: values.to_vec(),
    };
    let pts = fk::clip_positions_m(&frames, lib.unit_m);
    let e = summed_speed(&pts, lib.skeleton.joints.len(), fps);
    let minima = evaluation::motion_beats_aist(&e, fps)
        .into_iter()
        .filter(|&t| t > from_s && t < to_s)
        .collect();
    (e, minima)
}

/// Foot locking (at the seams) and blending do not move the accents off the beat: on
/// three real songs, each pass costs at most 0.03 of BAS on average and 0.05 on any one.
#[test]
fn post_passes_keep_the_beat() {
    let lib = library();
    let opts = GenerateOptions::default();
    let mut drops = Vec::new();
    for name in [
        "race1-jt_0-30s.ogg",
        "music/mirror_30s.ogg",
        "music/crossroads_12s.ogg",
    ] {
        let (bytes, m, y) = music(name);
        let score = |passes: &dancegraph::synthesis::SynthesisOptions| {
            let g = generate::generate_with(
                lib,
                &bytes,
                &opts,
                passes,
                &[generate::OutputFormat::Bvh],
                &mut |_, _| true,
            )
            .unwrap();
            evaluate(
                &m,
                &y,
                &motion::parse_bvh(g.output(generate::OutputFormat::Bvh).unwrap()).unwrap(),
            )
        };
        let all = score(&Default::default());
        let no_lock = score(&dancegraph::synthesis::SynthesisOptions {
            foot_lock: None,
            ..Default::default()
        });
        let none = score(&dancegraph::synthesis::SynthesisOptions {
            foot_lock: None,
            blend_s: 0.0,
            ..Default::default()
        });
        eprintln!(
            "{name}: BAS none {:.3}, blends {:.3}, blends + foot lock {:.3}",
            none.beats.bas_aist, no_lock.beats.bas_aist, all.beats.bas_aist
        );
        drops.push((
            no_lock.beats.bas_aist - all.beats.bas_aist,
            none.beats.bas_aist - no_lock.beats.bas_aist,
        ));
        assert!(
            all.foot_skating.ratio <= no_lock.foot_skating.ratio,
            "{name}"
        );
        // With blends there is no pop at the seams.
        assert!(
            all.jerk_ratio < 5.0,
            "{name}: jerk ratio {}",
            all.jerk_ratio
        );
    }
    let n = drops.len() as f64;
    let (lock, blend) = (
        drops.iter().map(|d| d.0).sum::<f64>() / n,
        drops.iter().map(|d| d.1).sum::<f64>() / n,
    );
    assert!(
        lock <= 0.03 && blend <= 0.03,
        "mean drop: foot locking {lock:.3}, blending {blend:.3}"
    );
    assert!(
        drops.iter().all(|d| d.0 <= 0.05 && d.1 <= 0.05),
        "drops (foot locking, blending) {drops:.3?}"
    );
}

/// `mirror_30s.ogg`, decoded to mono at the analysis rate.
fn mirror() -> Vec<f32> {
    dancegraph::music::decode_mono(
        &std::fs::read(common::fixture("music/mirror_30s.ogg")).unwrap(),
        &Default::default(),
    )
    .unwrap()
}

/// `y` (at the analysis rate) as a 16-bit WAV with silence put in: `(at, len)` samples of
/// it before sample `at` of `y`, in order.
fn with_silences(y: &[f32], gaps: &[(usize, usize)]) -> Vec<u8> {
    let rate = dancegraph::music::SAMPLE_RATE;
    let mut out = Vec::with_capacity(y.len() + gaps.iter().map(|g| g.1).sum::<usize>());
    let mut from = 0;
    for &(at, len) in gaps {
        out.extend_from_slice(&y[from..at]);
        out.extend(std::iter::repeat_n(0.0, len));
        from = at;
    }
    out.extend_from_slice(&y[from..]);
    common::wav(rate, out.len() as f64 / rate as f64, |i| {
        (out.get(i).copied().unwrap_or(0.0).clamp(-1.0, 1.0) * 32767.0) as i16
    })
}

/// The dance `strategy` makes for `bytes`, its report, and its summed joint speed per frame.
fn dance_speed(bytes: &[u8], strategy: Strategy) -> (Clip, serde_json::Value, Vec<f64>) {
    let lib = library();
    let (clip, report) = dance(
        bytes,
        &GenerateOptions {
            strategy,
            ..Default::default()
        },
    );
    let pts = fk::clip_positions_m(&clip, lib.unit_m);
    let e = summed_speed(&pts, lib.skeleton.joints.len(), clip.fps());
    (clip, report, e)
}

/// A song that begins and ends in silence: the dance holds still until the music starts
/// (coming out of rest over the beat before it), dances on the beat while it sounds, and
/// comes to rest after it, for `matched` and `random` alike.
#[test]
fn the_dance_waits_for_the_music_and_stops_with_it() {
    let y = mirror();
    let rate = dancegraph::music::SAMPLE_RATE;
    let (lead, tail) = (5.0, 4.0);
    let pad = |s: f64| (s * rate as f64) as usize;
    let bytes = with_silences(&y, &[(0, pad(lead)), (y.len(), pad(tail))]);
    let [plain_start, plain_end] = dancegraph::music::analyze_samples(&y)
        .unwrap()
        .sounding_s
        .unwrap();
    let y = dancegraph::music::decode_mono(&bytes, &Default::default()).unwrap();
    let m = dancegraph::music::analyze_samples(&y).unwrap();
    // Where the clip itself sounds, moved by the lead-in (the clip fades out over its
    // last quarter second).
    let [start, end] = m.sounding_s.unwrap();
    assert!(
        (start - plain_start - lead).abs() < 0.05 && (end - plain_end - lead).abs() < 0.05,
        "sounds {start}..{end}, the clip alone {plain_start}..{plain_end}"
    );
    let ease = (60.0 / m.tempo_bpm).clamp(0.3, 1.0);
    for strategy in [Strategy::Matched, Strategy::Random] {
        let (clip, report, e) = dance_speed(&bytes, strategy);
        let at = |t: f64| (t * clip.fps()) as usize;
        let sounding = &e[at(start) + 1..at(end)];
        let moving = sounding.iter().sum::<f64>() / sounding.len() as f64;
        let held: Vec<f64> = e[1..at(start - ease)]
            .iter()
            .chain(&e[at(end + ease) + 2..])
            .copied()
            .collect();
        let still = held.iter().cloned().fold(0.0, f64::max);
        assert!(
            moving > 0.5 && still < 1e-3 * moving,
            "{strategy:?}: summed joint speed {still} at rest against {moving} in the music"
        );
        let held_s = report["warp"]["held_s"].as_f64().unwrap();
        assert!(
            (held_s - (start + (m.duration_s - end) - 2.0 * ease)).abs() < 0.05,
            "{strategy:?}: held {held_s} s"
        );
        let ev = evaluate(&m, &y, &clip);
        assert!(
            ev.beats.bas_aist_excess > 0.25,
            "{strategy:?}: {:?}",
            ev.beats
        );
        assert!(ev.jerk_ratio < 5.0, "{strategy:?}: jerk {}", ev.jerk_ratio);
    }
}

/// A song that stops for 4 s in the middle (a break of true silence): the dance runs out
/// after the last sound, holds still, comes in again over the beat before the music does
/// and dances on the beat after it, without a jump, for `matched` and `random` alike.
#[test]
fn the_dance_holds_still_where_the_music_stops_and_comes_in_with_it() {
    let y = mirror();
    let rate = dancegraph::music::SAMPLE_RATE as usize;
    let bytes = with_silences(&y, &[(14 * rate, 4 * rate)]);
    let y = dancegraph::music::decode_mono(&bytes, &Default::default()).unwrap();
    let m = dancegraph::music::analyze_samples(&y).unwrap();
    // The silence is found where it is (to within a frame of 2048 samples either side).
    assert_eq!(m.pauses_s.len(), 1, "{:?}", m.pauses_s);
    let [p, q] = m.pauses_s[0];
    assert!(
        (p - 14.0).abs() < 0.1 && (q - 18.0).abs() < 0.1,
        "pause {p}..{q}"
    );
    // The beat goes on through it: segments stay 16 beats.
    assert!(m.beats_s.iter().any(|&b| b > p + 0.5 && b < q - 0.5));
    let ease = (60.0 / m.tempo_bpm).clamp(0.3, 1.0);
    for strategy in [Strategy::Matched, Strategy::Random] {
        let (clip, report, e) = dance_speed(&bytes, strategy);
        let at = |t: f64| (t * clip.fps()) as usize;
        let mean = |r: std::ops::Range<usize>| e[r.clone()].iter().sum::<f64>() / r.len() as f64;
        let moving = mean(at(1.0)..at(p));
        let after = mean(at(q)..at(q + 4.0));
        let still = e[at(p + ease) + 2..at(q - ease)]
            .iter()
            .cloned()
            .fold(0.0, f64::max);
        assert!(
            moving > 0.5 && after > 0.5 * moving && still < 1e-3 * moving,
            "{strategy:?}: summed joint speed {moving} before the pause, {still} held, \
             {after} after"
        );
        // Coming in is no faster than the dance itself: the largest summed joint speed
        // from the end of the hold to a beat after the music is back stays within the
        // largest of the music before the pause.
        let fastest = |r: std::ops::Range<usize>| e[r].iter().cloned().fold(0.0, f64::max);
        let coming_in = fastest(at(q - ease)..at(q + ease));
        assert!(
            coming_in <= fastest(at(1.0)..at(p)),
            "{strategy:?}: {coming_in} coming in against {} dancing",
            fastest(at(1.0)..at(p))
        );
        let held_s = report["warp"]["held_s"].as_f64().unwrap();
        assert!(
            (held_s - (q - p - 2.0 * ease)).abs() < 0.05,
            "{strategy:?}: held {held_s} s, pause {p}..{q}, ease {ease}"
        );
        assert_eq!(report["pauses_s"].as_array().unwrap().len(), 1);
        let ev = evaluate(&m, &y, &clip);
        assert!(
            ev.beats.bas_aist_excess > 0.25,
            "{strategy:?}: {:?}",
            ev.beats
        );
        assert!(ev.jerk_ratio < 5.0, "{strategy:?}: jerk {}", ev.jerk_ratio);
    }
}

/// The report says how much distinct source motion a dance plays (`warp.source_s`): never
/// more than its style's clips hold, nor than the song at the fastest speed played; a
/// style with a few seconds of material (Charleston: two clips, about 8 s) repeats it
/// over a 30 s song, where salsa's two dozen clips need not.
#[test]
fn the_report_counts_the_source_motion_a_dance_plays() {
    let lib = library();
    let (bytes, m, _) = music("race1-jt_0-30s.ogg");
    let mut played = std::collections::BTreeMap::new();
    for style in ["charleston", "salsa"] {
        let (_, report) = dance(
            &bytes,
            &GenerateOptions {
                style: Some(style.into()),
                ..Default::default()
            },
        );
        let warp = &report["warp"];
        let source = warp["source_s"].as_f64().unwrap();
        let material: f64 = lib
            .clips
            .iter()
            .filter(|c| c.style.as_deref() == Some(style))
            .map(|c| (c.frame_count - 1) as f64 / c.fps)
            .sum();
        let fastest = warp["max_speed"].as_f64().unwrap() * m.duration_s;
        assert!(
            source > 0.0 && source <= material + 1e-9 && source <= fastest + 1e-9,
            "{style}: {source:.2} s of {material:.2} s, song {:.2} s",
            m.duration_s
        );
        played.insert(style, source);
    }
    assert!(
        played["charleston"] < 0.5 * m.duration_s && played["salsa"] > played["charleston"],
        "{played:?} over {:.2} s",
        m.duration_s
    );
}

/// A style of a few seconds of motion is not looped over a song it was not asked for: at
/// 170 BPM, the tempo the two Charleston clips (about 8 s of motion) step at, the style
/// prior paid Charleston's discount on every repeat and the dance played 4.3 s of one
/// clip over the 30 s. It pays only for motion not yet danced (docs/matching.md), so the
/// dance shows at least half its length in distinct motion, still on the beat; asked for,
/// Charleston is danced, and loops.
#[test]
fn a_thin_style_is_not_looped_over_a_song_under_any() {
    let (bytes, m, y) = music("music/laboratory_30s.ogg");
    let (clip, report) = dance(&bytes, &GenerateOptions::default());
    let source = report["warp"]["source_s"].as_f64().unwrap();
    assert!(
        source >= 0.5 * m.duration_s,
        "{source:.1} s of motion over {:.1} s: {:?}",
        m.duration_s,
        report["segments"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| s["clip"].as_str().unwrap().to_string())
            .collect::<Vec<_>>()
    );
    let e = evaluate(&m, &y, &clip);
    assert!(e.beats.bas_aist_excess >= 0.25, "{:?}", e.beats);
    let (_, asked) = dance(
        &bytes,
        &GenerateOptions {
            style: Some("charleston".into()),
            ..Default::default()
        },
    );
    let looped = asked["warp"]["source_s"].as_f64().unwrap();
    assert!(looped < 0.5 * m.duration_s, "{looped:.1} s");
}

/// Every style of the bundled library is in the graph, and a style asked for is the only
/// one danced.
#[test]
fn every_style_is_in_play_and_a_style_restricts_the_dance() {
    let lib = library();
    let per_style = store::graph::nodes_per_style(&lib.graph);
    for style in ["modern", "salsa", "lambada", "charleston"] {
        assert!(
            per_style.get(style).copied().unwrap_or(0) > 0,
            "{per_style:?}"
        );
    }
    let (bytes, _, _) = music("race1-jt_0-30s.ogg");
    for style in ["modern", "charleston", "lambada"] {
        let (_, report) = dance(
            &bytes,
            &GenerateOptions {
                style: Some(style.into()),
                ..Default::default()
            },
        );
        let offered = report["windows_offered_per_style"].as_object().unwrap();
        assert_eq!(offered.keys().collect::<Vec<_>>(), [style], "{offered:?}");
        assert_eq!(offered[style], report["windows_offered"], "{offered:?}");
        for s in report["segments"].as_array().unwrap() {
            assert_eq!(s["style"], style, "{s}");
            for c in s["clips"].as_array().unwrap() {
                let clip = lib
                    .clips
                    .iter()
                    .find(|k| k.name == c.as_str().unwrap())
                    .unwrap();
                assert_eq!(clip.style.as_deref(), Some(style));
            }
        }
        // Even a style with one clip (lambada) dances near the playback limit of 1.5× when
        // a few of its windows play there, rather than at any speed (2.3–2.6× on this
        // song when only bands with 24 windows counted). Slower than 0.67× is allowed: a
        // warp eases to rest at a clip's end.
        let hi = report["warp"]["max_speed"].as_f64().unwrap();
        assert!(hi < 1.6, "{style}: {}", report["warp"]);
    }
    let err = generate::generate(
        lib,
        &bytes,
        &GenerateOptions {
            style: Some("tango".into()),
            ..Default::default()
        },
        &mut |_, _| true,
    )
    .unwrap_err();
    assert_eq!(err.code(), "unknown_style");
}

/// Under `any` each style is offered in the speed band it would get alone
/// (docs/matching.md, "Under `any`, each style in its own band"): at 142 BPM salsa fills
/// the narrowest band, where modern has no window, and one band for all styles offered
/// salsa alone (298 windows); modern is now offered what `--style modern` offers it.
#[test]
fn under_any_each_style_is_offered_in_its_own_band() {
    let (bytes, _, _) = music("music/chaos-fog_30s.ogg");
    let (_, any) = dance(&bytes, &GenerateOptions::default());
    let (_, modern) = dance(
        &bytes,
        &GenerateOptions {
            style: Some("modern".into()),
            ..Default::default()
        },
    );
    let offered = any["windows_offered_per_style"].as_object().unwrap();
    let total: u64 = offered.values().map(|v| v.as_u64().unwrap()).sum();
    assert_eq!(Some(total), any["windows_offered"].as_u64(), "{offered:?}");
    let alone = modern["windows_offered"].as_u64().unwrap();
    assert!(alone > 0);
    assert!(
        offered.get("modern").and_then(|v| v.as_u64()).unwrap_or(0) >= alone,
        "{offered:?} against {alone} modern windows offered alone"
    );
    assert!(offered["salsa"].as_u64().unwrap() > alone, "{offered:?}");
}

/// Known pose jumps are repaired at ingest and leave no jerk spike: a marker swap in CMU
/// 60_15 (frames ~732-733, the left leg for one frame), and in 60_08 a leg snap below the
/// detector's threshold (frames ~2942-2946, repaired from the manifest) next to two
/// detected jumps close together (3072-3075 and 3089-3091, repaired as one stretch).
#[test]
fn known_pose_jumps_are_repaired_without_a_jerk_spike() {
    for (name, from, to) in [
        ("60_15", 720, 750),
        ("60_08", 2925, 2965),
        ("60_08", 3060, 3105),
    ] {
        let (peak, p95) = jerk_peak(name, from, to);
        assert!(
            peak < 5.0 * p95,
            "{name} frames {from}-{to}: jerk {peak:.3} vs p95 {p95:.3}"
        );
    }
}

/// Rotation flips are found at ingest and repaired on their limb: in the CMU modern-dance
/// clips a thigh turns 180° about itself for a few 120 fps frames (the knee jumps by half the
/// thigh's length and back: the right one in 05_18, the left in 05_20). Measured at the clip's own frame rate, where a
/// time-warped dance can land on any frame, the source file holds a jerk spike above 5× its
/// 95th percentile there and the stored clip does not (that the rest of the body keeps its
/// captured motion: `motion::flip`'s unit tests).
#[test]
fn rotation_flips_are_repaired_on_their_limb() {
    let lib = library();
    for (name, from_s, to_s) in [("05_18", 10.70, 11.25), ("05_20", 5.55, 5.75)] {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join(format!("data/motions/cmu/{name}.bvh.gz"));
        let raw = motion::load_file(&path).unwrap();
        let before = own_rate_jerk_ratio(&raw, 1.0, from_s, to_s);
        let clip = lib.clips.iter().find(|c| c.name == name).unwrap();
        let stored = Clip {
            skeleton: lib.skeleton.clone(),
            frame_time: 1.0 / clip.fps,
            values: clip.values.clone(),
        };
        let after = own_rate_jerk_ratio(&stored, lib.unit_m, from_s, to_s);
        assert!(
            before > 5.0,
            "{name}: the source's flip shows at {before:.2}×"
        );
        assert!(after < 5.0, "{name}: {after:.2}× after the repair");
    }
}

/// A thigh that flips to the other solve for good (a step: the knee jumps by 24–33 cm round
/// the hip–ankle line in one 120 fps frame while the ankle goes on) is spread round that
/// line at ingest, and a limb repaired on its own does not take on its parent's twitch
/// (05_19 turns the pelvis by 9° in one frame inside a thigh flip): in the stored clip the
/// joint moves, from frame to frame within 0.2 s of the spot, no faster than 1.5× the
/// captured motion around it (the source's largest frame-to-frame move there, leaving out
/// the jump itself). Spread over two frames only, or curved against the pelvis, the stored
/// knee and ankle moved 17–21 cm in a frame, 2.3–3.8× that.
#[test]
fn thigh_steps_are_spread_and_limb_repairs_follow_the_world() {
    let lib = library();
    for (name, joint, frame) in [
        ("05_05", "RightLeg", 874),
        ("05_17", "RightLeg", 703),
        ("05_18", "RightLeg", 1458),
        ("05_19", "RightFoot", 420),
    ] {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join(format!("data/motions/cmu/{name}.bvh.gz"));
        let raw = motion::load_file(&path).unwrap();
        let clip = lib.clips.iter().find(|c| c.name == name).unwrap();
        let stored = Clip {
            skeleton: lib.skeleton.clone(),
            frame_time: 1.0 / clip.fps,
            values: clip.values.clone(),
        };
        let j = lib.skeleton.joint_index(joint).unwrap();
        let unit = |c: &Clip| dancegraph::motion::units::unit_m(c).unwrap().unit_m;
        // Frame-to-frame moves of the joint relative to the root, in metres.
        let moves = |c: &Clip| {
            let p = fk::clip_positions_m(c, unit(c));
            (frame - 24..frame + 24)
                .map(|f| ((p[f + 1][j] - p[f + 1][0]) - (p[f][j] - p[f][0])).length())
                .collect::<Vec<f64>>()
        };
        let captured = moves(&raw);
        let jump = (0..captured.len())
            .max_by(|&a, &b| captured[a].total_cmp(&captured[b]))
            .unwrap();
        let around = (0..captured.len())
            .filter(|i| i.abs_diff(jump) > 1)
            .map(|i| captured[i])
            .fold(0.0, f64::max);
        let repaired = moves(&stored).into_iter().fold(0.0, f64::max);
        assert!(
            repaired <= 1.5 * around,
            "{name} {joint}: {repaired:.3} m in a frame against {around:.3} m captured around \
             (the jump: {:.3} m)",
            captured[jump]
        );
    }
}

/// The largest summed root-relative joint jerk (third differences at the clip's own frame
/// rate) within `from_s..to_s` over its 95th percentile in the whole clip.
fn own_rate_jerk_ratio(clip: &Clip, unit_m: f64, from_s: f64, to_s: f64) -> f64 {
    let (jerk, p95) = summed_jerk(&fk::clip_positions_m(clip, unit_m), 1);
    let fps = clip.fps();
    let (a, b) = ((from_s * fps) as usize - 3, (to_s * fps) as usize - 3);
    jerk[a..b].iter().fold(0.0f64, |m, v| m.max(*v)) / p95
}

/// Summed root-relative joint jerk from samples `step` frames apart (entry `i` ends at
/// frame `3·step + i·step`), and its 95th percentile.
fn summed_jerk(pts: &[Vec<glam::DVec3>], step: usize) -> (Vec<f64>, f64) {
    let rel = |t: usize, j: usize| pts[t][j] - pts[t][0];
    let jerk: Vec<f64> = (3 * step..pts.len())
        .step_by(step)
        .map(|t| {
            (0..pts[t].len())
                .map(|j| {
                    let d = rel(t, j) - 3.0 * rel(t - step, j) + 3.0 * rel(t - 2 * step, j)
                        - rel(t - 3 * step, j);
                    d.length()
                })
                .sum()
        })
        .collect();
    let mut sorted = jerk.clone();
    sorted.sort_by(f64::total_cmp);
    let p95 = sorted[(sorted.len() as f64 * 0.95) as usize];
    (jerk, p95)
}

/// The largest summed root-relative joint jerk at 30 Hz of a bundled clip (as stored,
/// cleaned) within frames `from..to`, and the clip's 95th percentile of it.
fn jerk_peak(name: &str, from: usize, to: usize) -> (f64, f64) {
    let lib = library();
    let clip = lib.clips.iter().find(|c| c.name == name).unwrap();
    let frames = Clip {
        skeleton: lib.skeleton.clone(),
        frame_time: 1.0 / clip.fps,
        values: clip.values.clone(),
    };
    // At 30 Hz: every other frame of 60 fps.
    let (jerk, p95) = summed_jerk(&fk::clip_positions_m(&frames, lib.unit_m), 2);
    let around = jerk[(from - 6) / 2..(to - 6) / 2]
        .iter()
        .fold(0.0f64, |a, b| a.max(*b));
    (around, p95)
}

/// Rendered features follow the playback speed as `motion::features::rendered_at` says:
/// the same motion played 1.25× as fast, measured afresh.
#[test]
fn features_as_rendered_follow_the_speed() {
    let lib = library();
    let clip = lib.clips.iter().find(|c| c.name == "61_08").unwrap();
    let frames = Clip {
        skeleton: lib.skeleton.clone(),
        frame_time: 1.0 / clip.fps,
        values: clip.values[..clip.channel_count * 900].to_vec(),
    };
    let pts = fk::clip_points_m(&frames, lib.unit_m);
    let native = motion::segment_features(&pts, &lib.skeleton, clip.fps).unwrap();
    // 1.25× as fast: the same frames stamped at 1.25 × the frame rate.
    let fast = motion::segment_features(&pts, &lib.skeleton, clip.fps * 1.25).unwrap();
    let predicted = motion::features::rendered_at(&native.clone().try_into().unwrap(), 1.25);
    let names = motion::feature_names();
    for (i, name) in names.iter().enumerate() {
        let rel = (fast[i] - predicted[i]).abs() / predicted[i].abs().max(1e-6);
        let tolerance = if motion::features::speed_exponent(i) == 0 {
            0.02
        } else {
            0.12
        };
        if *name == "direction_change_var" {
            // Not a power law: joints slower than `DIRECTION_MIN_SPEED` have no direction,
            // and at 1.25× more of them pass the gate, so the variance grows faster than
            // speed². It must still grow at least as predicted.
            assert!(
                fast[i] >= predicted[i],
                "{name}: measured {} predicted {}",
                fast[i],
                predicted[i]
            );
        } else if *name != "footsteps" {
            // (`footsteps` is a count, but a contact needs the foot slower than
            // `CONTACT_SPEED`, so played faster a step can drop out: no power law either.)
            assert!(
                rel < tolerance,
                "{name}: measured {} predicted {}",
                fast[i],
                predicted[i]
            );
        }
    }
}

/// Between its beats a dance plays within the playback limits (0.67–1.5×), also where
/// the pins ask for more than a C¹ warp can give (a slow step between two fast ones):
/// there the warp lets a pin go, and the report counts it. Narrowing the steps
/// (`align::fit`) leaves such runs rare (69 pins let go in about 10,800 on the bundled
/// tracks), so the dance and twelve random walks of one song are played.
#[test]
fn a_dance_plays_within_the_playback_limits_letting_pins_go_where_needed() {
    let (bytes, _, _) = music("music/mirror_30s.ogg");
    let mut released = 0;
    let walks = (0..12).map(|seed| (Strategy::Random, seed));
    for (strategy, seed) in std::iter::once((Strategy::Matched, 0)).chain(walks) {
        let (_, report) = dance(
            &bytes,
            &GenerateOptions {
                strategy,
                seed,
                ..Default::default()
            },
        );
        let w = &report["warp"];
        let (lo, hi) = (
            w["min_speed"].as_f64().unwrap(),
            w["max_speed"].as_f64().unwrap(),
        );
        assert!(
            lo >= 0.67 - 1e-6 && hi <= 1.5 + 1e-6,
            "{strategy:?} {seed}: {w}"
        );
        released += w["released_pins"].as_u64().unwrap();
    }
    assert!(released > 0, "no pin let go on these thirteen dances");
}
