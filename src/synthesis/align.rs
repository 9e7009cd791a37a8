//! Which motion accents land on which music beats: a dynamic programme over a stretch of
//! clip (a run of units the clip plays without a cut) and the music beats it covers
//! (docs/synthesis.md).
//!
//! The stretch's first frame lands on its first beat and its last frame on its last beat.
//! In between, each accent `k` (clip frame `a_k`, weight `w_k`) may be pinned to one beat
//! `i` (time `b_i`, strength `s_i`). A chain of pins is scored
//!
//! ```text
//! Σ_pins w_k·(½ + ½·s_i) − Σ_unpinned w_j·(1 − exp(−d_j² / 2σ²)) − λ Σ_steps ln²(v / v̄)
//! ```
//!
//! where a step between consecutive pins plays at speed `v = Δframes / fps / Δt`, which
//! must stay within the playback limits, `v̄` is the stretch's mean speed, an unpinned
//! accent lands where the straight line between its neighbouring pins puts it, `d_j` from
//! the nearest beat, and σ = 50 ms is the tolerance of the beat-alignment score. The best
//! chain becomes the knots of the warp.
//!
//! The programme bounds each step's mean speed, but the warp is a C¹ cubic that eases into
//! every pinned accent, so a step near the top of the limits peaks above it and the fit
//! lets a pin go (`Warp::within_limits`), which moves every beat around it. [`fit`] then
//! runs the programme again with the steps' bounds narrowed, and keeps the chain whose
//! fitted warp puts the most accent weight on the beats.

use super::timewarp::{Knot, SpeedLimits, Warp};
use crate::motion::Accent;

/// Tolerance of a beat hit, seconds (the BAS σ).
pub const SIGMA_S: f64 = 0.05;
/// Weight of the speed-smoothness term.
pub const SMOOTHNESS: f64 = 2.0;
/// An accent is considered for the beats up to this many beat periods from where a
/// constant speed would put it.
const REACH_BEATS: f64 = 1.5;
/// Narrowings of the steps' speed bounds (in log speed, about the middle of the limits)
/// that [`fit`] tries while the fit of the chain before lets pins go. An eased accent
/// between two steps of one speed makes the cubic peak at about 1.15× the step's mean
/// (`timewarp`), so 0.8 is enough room for a step beside one eased pin at the top.
const NARROWINGS: [f64; 3] = [1.0, 0.9, 0.8];

/// Music beats of the stretch: times (the first and last are its ends) and strengths in
/// `[0, 1]` (1 = the song's strong beats).
#[derive(Debug, Clone, Copy)]
pub struct BeatGrid<'a> {
    pub times: &'a [f64],
    pub strengths: &'a [f64],
}

/// The stretch of clip a run plays: frames `[c0, c1]` at `fps`, and the clip's accents
/// (in frame order; those outside the stretch are ignored).
#[derive(Debug, Clone, Copy)]
pub struct Stretch<'a> {
    pub c0: f64,
    pub c1: f64,
    pub accents: &'a [Accent],
    pub fps: f64,
}

/// The accents strictly inside `stretch` that show when it plays over `span_t` seconds of
/// music: at its mean speed (`Accent::shows_at`; all of them when the span is not
/// positive).
fn shown(stretch: Stretch<'_>, span_t: f64) -> Vec<Accent> {
    let speed = (stretch.c1 - stretch.c0) / stretch.fps / span_t;
    stretch
        .accents
        .iter()
        .copied()
        .filter(|a| a.frame > stretch.c0 && a.frame < stretch.c1)
        .filter(|a| !(speed.is_finite() && speed > 0.0) || a.shows_at(speed, stretch.fps))
        .collect()
}

/// How well an accent `d` seconds from a beat lands on it: the BAS kernel
/// `exp(−d² / 2σ²)`.
pub(super) fn hit(d: f64) -> f64 {
    (-d * d / (2.0 * SIGMA_S * SIGMA_S)).exp()
}

fn miss(d: f64) -> f64 {
    1.0 - hit(d)
}

/// Index of the nearest of the sorted `times` to `t` (`None` when there are none).
fn nearest_index(t: f64, times: &[f64]) -> Option<usize> {
    let i = times.partition_point(|&b| b < t);
    [i.checked_sub(1), (i < times.len()).then_some(i)]
        .into_iter()
        .flatten()
        .min_by(|&x, &y| (times[x] - t).abs().total_cmp(&(times[y] - t).abs()))
}

/// Distance from `t` to the nearest of the sorted `times`.
pub(super) fn nearest(t: f64, times: &[f64]) -> f64 {
    nearest_index(t, times).map_or(f64::INFINITY, |i| (times[i] - t).abs())
}

/// Knots pinning the stretch's accents to the beats of `grid`. Falls back to the two end
/// knots when no chain keeps within the limits.
pub fn align(grid: BeatGrid<'_>, stretch: Stretch<'_>, limits: SpeedLimits) -> Vec<Knot> {
    let Stretch {
        c0,
        c1,
        accents,
        fps,
    } = stretch;
    let b = grid.times;
    let n = b.len();
    let ends = vec![
        Knot {
            t: b[0],
            frame: c0,
            accent: false,
        },
        Knot {
            t: b[n - 1],
            frame: c1,
            accent: false,
        },
    ];
    if n < 3 || c1 <= c0 {
        return ends;
    }
    let span_t = b[n - 1] - b[0];
    let mean = (c1 - c0) / fps / span_t;
    let period = span_t / (n - 1) as f64;
    // Accents strictly inside, at least a frame from the ends.
    let inner: Vec<Accent> = accents
        .iter()
        .copied()
        .filter(|a| a.frame > c0 + 1.0 && a.frame < c1 - 1.0)
        .collect();
    // Candidates: (beat, accent index); 0 and last are the fixed ends.
    let mut cands: Vec<(usize, Option<usize>, f64)> = vec![(0, None, c0)];
    for (i, &bt) in b.iter().enumerate().take(n - 1).skip(1) {
        let expect = c0 + (bt - b[0]) * mean * fps;
        let reach = REACH_BEATS * period * mean * fps;
        for (k, a) in inner.iter().enumerate() {
            if (a.frame - expect).abs() <= reach {
                cands.push((i, Some(k), a.frame));
            }
        }
    }
    cands.push((n - 1, None, c1));
    // cands is sorted by beat; DP over predecessors with smaller beat and frame.
    let m = cands.len();
    let mut score = vec![f64::NEG_INFINITY; m];
    let mut back = vec![usize::MAX; m];
    score[0] = 0.0;
    for j in 1..m {
        let (i, k, f) = cands[j];
        let gain = k.map_or(0.0, |k| {
            inner[k].weight * (0.5 + 0.5 * grid.strengths.get(i).copied().unwrap_or(1.0))
        });
        for p in 0..j {
            let (i0, k0, f0) = cands[p];
            if i0 >= i || f0 >= f || score[p] == f64::NEG_INFINITY {
                continue;
            }
            let dt = b[i] - b[i0];
            let v = (f - f0) / fps / dt;
            if v < limits.min || v > limits.max {
                continue;
            }
            // Accents skipped between the two pins, where the straight line puts them.
            let from = k0.map_or(0, |k| k + 1);
            let mut lost = 0.0;
            for a in &inner[from..] {
                if a.frame >= f {
                    break;
                }
                if a.frame <= f0 {
                    continue;
                }
                let t = b[i0] + (a.frame - f0) / (f - f0) * dt;
                lost += a.weight * miss(nearest(t, b));
            }
            let s = score[p] + gain - lost - SMOOTHNESS * (v / mean).ln().powi(2);
            if s > score[j] {
                score[j] = s;
                back[j] = p;
            }
        }
    }
    if score[m - 1] == f64::NEG_INFINITY {
        return ends;
    }
    let mut knots = Vec::new();
    let mut j = m - 1;
    loop {
        let (i, k, f) = cands[j];
        knots.push(Knot {
            t: b[i],
            frame: f,
            accent: k.is_some(),
        });
        if j == 0 {
            break;
        }
        j = back[j];
    }
    knots.reverse();
    knots
}

/// A stretch's warp: the knots of the chain that survive the C¹ fit, the warp through
/// them, how many pins the fit let go, and the accents it was fitted to (those strictly
/// inside the stretch that show at the speed it plays at).
#[derive(Debug, Clone)]
pub struct Fitted {
    pub warp: Warp,
    pub knots: Vec<Knot>,
    pub released: usize,
    pub shown: Vec<Accent>,
}

/// The warp that pins the stretch's accents to the beats of `grid` within `limits`:
/// [`align`]'s chain fitted by `Warp::within_limits`, and, where that fit lets
/// pins go, the chains of narrower step bounds ([`NARROWINGS`]) fitted too; the one whose
/// warp lands the most accent weight on beats ([`landed`]) wins, the first on a tie.
pub fn fit(grid: BeatGrid<'_>, stretch: Stretch<'_>, limits: SpeedLimits) -> Fitted {
    // The accents the dance will show: those of the stretch at the speed it plays at.
    let span_t = match (grid.times.first(), grid.times.last()) {
        (Some(a), Some(b)) => b - a,
        _ => 0.0,
    };
    let shown = shown(stretch, span_t);
    let stretch = Stretch {
        accents: &shown,
        ..stretch
    };
    let mut best: Option<(f64, Fitted)> = None;
    let mid = (limits.min * limits.max).sqrt();
    for narrow in NARROWINGS {
        let bounds = SpeedLimits {
            min: mid * (limits.min / mid).powf(narrow),
            max: mid * (limits.max / mid).powf(narrow),
        };
        let chain = align(grid, stretch, bounds);
        let chosen = chain.len();
        let (warp, knots) = Warp::within_limits(&chain, stretch.fps, limits);
        let released = chosen - knots.len();
        let score = landed(&warp, grid, stretch);
        if best.as_ref().is_none_or(|(b, _)| score > *b + 1e-9) {
            best = Some((
                score,
                Fitted {
                    warp,
                    knots,
                    released,
                    shown: Vec::new(),
                },
            ));
        }
        if released == 0 {
            break;
        }
    }
    let mut fitted = best.expect("NARROWINGS is not empty").1;
    fitted.shown = shown;
    fitted
}

/// Accent weight the warp lands on beats: `Σ w_k·(½ + ½·s_i)·exp(−d_k² / 2σ²)` over the
/// accents strictly inside the stretch, `d_k` from the music time the warp shows accent
/// `k` at to the nearest beat `i`: the programme's gain, scored on the fitted warp.
pub fn landed(warp: &Warp, grid: BeatGrid<'_>, stretch: Stretch<'_>) -> f64 {
    let b = grid.times;
    stretch
        .accents
        .iter()
        .filter(|a| a.frame > stretch.c0 && a.frame < stretch.c1)
        .map(|a| {
            let t = warp.time_at(a.frame);
            nearest_index(t, b).map_or(0.0, |i| {
                let s = grid.strengths.get(i).copied().unwrap_or(1.0);
                a.weight * (0.5 + 0.5 * s) * (1.0 - miss(b[i] - t))
            })
        })
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::accents::MAX_REACH_S;

    fn acc(frames: &[f64]) -> Vec<Accent> {
        frames
            .iter()
            .map(|&frame| Accent {
                frame,
                weight: 1.0,
                reach: MAX_REACH_S,
            })
            .collect()
    }

    #[test]
    fn irregular_accents_are_pinned_to_a_regular_beat() {
        // Beats every 0.5 s; the clip (60 fps) has accents every ~30 frames, jittered.
        let beats: Vec<f64> = (0..9).map(|i| 10.0 + 0.5 * i as f64).collect();
        let strengths = vec![1.0; beats.len()];
        let accents = acc(&[33.0, 58.0, 95.0, 118.0, 152.0, 177.0, 212.0]);
        let k = align(
            BeatGrid {
                times: &beats,
                strengths: &strengths,
            },
            Stretch {
                c0: 0.0,
                c1: 240.0,
                accents: &accents,
                fps: 60.0,
            },
            SpeedLimits::default(),
        );
        let pinned: Vec<&Knot> = k.iter().filter(|k| k.accent).collect();
        assert_eq!(pinned.len(), 7, "{k:?}");
        for p in &pinned {
            // Each pin sits on a beat.
            assert!(beats.iter().any(|&b| (b - p.t).abs() < 1e-12));
        }
        for w in k.windows(2) {
            let v = (w[1].frame - w[0].frame) / 60.0 / (w[1].t - w[0].t);
            assert!((0.67..=1.5).contains(&v), "{v}");
        }
    }

    #[test]
    fn accents_too_close_together_are_not_all_pinned() {
        // Two accents 0.1 s apart cannot both land on beats 0.5 s apart at ≥ 0.67×.
        let beats: Vec<f64> = (0..5).map(|i| 0.5 * i as f64).collect();
        let strengths = vec![1.0; 5];
        let accents = acc(&[30.0, 36.0, 90.0]);
        let k = align(
            BeatGrid {
                times: &beats,
                strengths: &strengths,
            },
            Stretch {
                c0: 0.0,
                c1: 120.0,
                accents: &accents,
                fps: 60.0,
            },
            SpeedLimits::default(),
        );
        let pinned = k.iter().filter(|k| k.accent).count();
        assert_eq!(pinned, 2, "{k:?}");
    }

    #[test]
    fn stronger_beats_win_when_the_motion_is_at_half_time() {
        // 8 beats of 0.4 s over 3.2 s of clip at its own speed; accents halfway between
        // beats, every two beats: they may go to the even or to the odd beats.
        let beats: Vec<f64> = (0..9).map(|i| 0.4 * i as f64).collect();
        let accents = acc(&[36.0, 84.0, 132.0, 180.0]);
        let pinned_parity = |strong: usize| {
            let strengths: Vec<f64> = (0..9)
                .map(|i| if i % 2 == strong { 1.0 } else { 0.0 })
                .collect();
            let k = align(
                BeatGrid {
                    times: &beats,
                    strengths: &strengths,
                },
                Stretch {
                    c0: 0.0,
                    c1: 192.0,
                    accents: &accents,
                    fps: 60.0,
                },
                SpeedLimits::default(),
            );
            let on = |parity: usize| {
                k.iter()
                    .filter(|k| k.accent && ((k.t / 0.4).round() as usize) % 2 == parity)
                    .count()
            };
            (on(strong), on(1 - strong))
        };
        for strong in [0, 1] {
            let (on_strong, on_weak) = pinned_parity(strong);
            assert!(
                on_strong >= 3 && on_strong > on_weak,
                "{strong}: {on_strong} vs {on_weak}"
            );
        }
    }

    #[test]
    fn fit_lands_at_least_what_the_first_chain_does_and_more_where_pins_were_let_go() {
        // 200 runs of 16 beats of 0.5 s over a clip at 60 fps, accents jittered about a
        // pulse a little faster or slower than the beat (steps near the speed limits).
        let mut seed = 7u64;
        let mut uniform = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let beats: Vec<f64> = (0..17).map(|i| 0.5 * i as f64).collect();
        let strengths = vec![1.0; beats.len()];
        let grid = BeatGrid {
            times: &beats,
            strengths: &strengths,
        };
        let limits = SpeedLimits::default();
        let (mut better, mut released_before, mut released_after) = (0, 0, 0);
        for _ in 0..200 {
            let pulse = 30.0 * (0.8 + 0.5 * uniform());
            let c1 = 16.0 * 30.0 * (0.85 + 0.3 * uniform());
            let mut accents = Vec::new();
            let mut f = pulse * uniform();
            while f < c1 {
                accents.push(Accent {
                    frame: f + 8.0 * (uniform() - 0.5),
                    weight: 0.2 + 0.8 * uniform(),
                    reach: MAX_REACH_S,
                });
                f += pulse * (0.6 + 0.8 * uniform());
            }
            let stretch = Stretch {
                c0: 0.0,
                c1,
                accents: &accents,
                fps: 60.0,
            };
            let chain = align(grid, stretch, limits);
            let (warp, kept) = Warp::within_limits(&chain, 60.0, limits);
            let first = landed(&warp, grid, stretch);
            let fitted = fit(grid, stretch, limits);
            let now = landed(&fitted.warp, grid, stretch);
            assert!(now >= first - 1e-9, "{now} < {first}");
            // The fitted warp stays within the limits between the run's ends.
            for k in 0..=800 {
                let v = fitted.warp.rate_at(8.0 * k as f64 / 800.0) / 60.0;
                assert!(v >= limits.min - 1e-6 && v <= limits.max + 1e-6, "{v}");
            }
            released_before += chain.len() - kept.len();
            released_after += fitted.released;
            better += usize::from(now > first + 1e-9);
        }
        assert!(released_before > 0, "no run had pins let go");
        assert!(better > 0, "narrower steps never landed more");
        assert!(
            released_after < released_before,
            "{released_after} vs {released_before}"
        );
    }
}
