//! Holding still where the music is silent: before it starts, after it ends
//! (`MusicAnalysis::sounding_s`) and in its pauses (`MusicAnalysis::pauses_s`). A dancer
//! waits for the music, stops with it and freezes when it stops; dancing on through a
//! silence would put movement where there is nothing to dance to.
//!
//! The dance is shown on its own clock `τ(t)` (music time in, dance time out): `τ = t`
//! while the music sounds, so every beat stays where it was pinned; outside, `τ` is held,
//! and in between it eases, C¹, over `ease_s`:
//!
//! * into the music starting at `a`: `τ = a − w/2` before `a − w`, then
//!   `τ = a − w/2 + u²/(2w)` with `u = t − (a − w)`: speed 0 → 1 over the last `w`
//!   seconds before the music, as a dancer takes the count before coming in;
//! * out of the music ending at `b`: `τ = b + u − u²/(2w)`, `u = t − b ≤ w`, then held at
//!   `b + w/2`: the movement runs out over `w` seconds after the last sound.
//!
//! A pause `[p, q]` does both: the movement runs out after `p` and is held at `p + w/2`,
//! and over the last `w` before `q` the clock comes in again from `q − w/2`. The dance has
//! gone on underneath (its beats are the music's, which go on through the pause), so the
//! pose it comes in from is not the held one: over that last `w` the held pose is blended
//! into the incoming dance (`coming_in`), and the dance after the pause is moved on the
//! floor so that it comes in where the held pose stands (`compose.rs`).

use crate::motion::ease::blend_weight;

/// A silence inside the song where the dance holds still.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pause {
    /// The music stops here ...
    pub from_s: f64,
    /// ... and sounds again here.
    pub to_s: f64,
    /// How long the movement takes to run out, and to come in again.
    pub ease_s: f64,
}

impl Pause {
    /// The dance time of the pose held through the pause.
    pub fn held_at(&self) -> f64 {
        self.from_s + self.ease_s / 2.0
    }

    /// The dance time the movement comes in from, at music time `to_s − ease_s`.
    pub fn comes_in_from(&self) -> f64 {
        self.to_s - self.ease_s / 2.0
    }

    /// Seconds held still (the eases not counted).
    fn held_s(&self) -> f64 {
        (self.to_s - self.from_s - 2.0 * self.ease_s).max(0.0)
    }
}

/// Where the dance holds still, and how it comes in and out of it.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Rest {
    /// The music starts sounding here (`None`: it sounds from the start).
    pub start_s: Option<f64>,
    /// The music stops sounding here (`None`: it sounds to the end).
    pub end_s: Option<f64>,
    /// How long the dance takes to come out of rest and to come to rest.
    pub ease_s: f64,
    /// Silences inside the song, in order, none overlapping.
    pub pauses: Vec<Pause>,
}

/// The ease lasts one beat, within these bounds (seconds).
const EASE_S: (f64, f64) = (0.3, 1.0);

impl Rest {
    /// No rest: the dance moves from the first frame to the last.
    pub const NONE: Rest = Rest {
        start_s: None,
        end_s: None,
        ease_s: 0.0,
        pauses: Vec::new(),
    };

    /// Rest outside `sounding` = `[start, end]` of a song lasting `duration_s`, easing
    /// over one `beat_s`. Music that sounds from the song's first instant (or to its last)
    /// has no rest there.
    pub fn outside(sounding: Option<[f64; 2]>, duration_s: f64, beat_s: f64) -> Rest {
        let Some([a, b]) = sounding else {
            return Rest::NONE;
        };
        let ease_s = if beat_s.is_finite() {
            beat_s.clamp(EASE_S.0, EASE_S.1)
        } else {
            EASE_S.0
        };
        Rest {
            start_s: (a > 0.0).then_some(a),
            end_s: (b < duration_s).then_some(b),
            ease_s,
            pauses: Vec::new(),
        }
    }

    /// Also hold still in `pauses` (`[start, end]` each, seconds, in order), those inside
    /// the span where the music sounds. A pause's ease is at most a third of it, so the
    /// dance holds still for at least a third.
    pub fn with_pauses(mut self, pauses: &[[f64; 2]]) -> Rest {
        if self.ease_s <= 0.0 {
            return self;
        }
        let (lo, hi) = (
            self.start_s.unwrap_or(f64::NEG_INFINITY),
            self.end_s.unwrap_or(f64::INFINITY),
        );
        let mut last = lo;
        for &[p, q] in pauses {
            if !(p.is_finite() && q.is_finite() && p >= last && q > p && q <= hi) {
                continue;
            }
            self.pauses.push(Pause {
                from_s: p,
                to_s: q,
                ease_s: self.ease_s.min((q - p) / 3.0),
            });
            last = q;
        }
        self
    }

    /// The dance's time at music time `t`, and its rate `dτ/dt` (1 where the dance moves
    /// as pinned, 0 where it holds still).
    pub fn dance_time(&self, t: f64) -> (f64, f64) {
        let w = self.ease_s;
        if let Some(a) = self.start_s {
            if t < a {
                if w <= 0.0 {
                    return (a, 0.0);
                }
                let u = t - (a - w);
                if u <= 0.0 {
                    return (a - w / 2.0, 0.0);
                }
                return (a - w / 2.0 + u * u / (2.0 * w), u / w);
            }
        }
        if let Some(b) = self.end_s {
            if t > b {
                if w <= 0.0 {
                    return (b, 0.0);
                }
                let u = t - b;
                if u >= w {
                    return (b + w / 2.0, 0.0);
                }
                return (b + u - u * u / (2.0 * w), 1.0 - u / w);
            }
        }
        if let Some(p) = self.pause_at(t) {
            let w = p.ease_s;
            let u = t - p.from_s;
            if u < w {
                return (p.from_s + u - u * u / (2.0 * w), 1.0 - u / w);
            }
            let v = t - (p.to_s - w);
            if v <= 0.0 {
                return (p.held_at(), 0.0);
            }
            return (p.comes_in_from() + v * v / (2.0 * w), v / w);
        }
        (t, 1.0)
    }

    /// The pause `t` falls in (strictly inside it).
    fn pause_at(&self, t: f64) -> Option<&Pause> {
        self.pauses
            .iter()
            .find(|p| t > p.from_s && t < p.to_s && p.ease_s > 0.0)
    }

    /// While the dance comes in after pause `k`: `(k, weight of the held pose)`, the
    /// weight easing from 1 at `to_s − ease_s` to 0 at `to_s` (`blend_weight`).
    pub fn coming_in(&self, t: f64) -> Option<(usize, f64)> {
        self.pauses.iter().enumerate().find_map(|(k, p)| {
            let v = t - (p.to_s - p.ease_s);
            (p.ease_s > 0.0 && v >= 0.0 && t < p.to_s).then(|| (k, blend_weight(v / p.ease_s)))
        })
    }

    /// How many pauses the dance has come in from by music time `t` (their blend has
    /// begun): the index of the floor placement the dance is shown with.
    pub fn pauses_entered(&self, t: f64) -> usize {
        self.pauses
            .iter()
            .filter(|p| p.ease_s > 0.0 && t >= p.to_s - p.ease_s)
            .count()
    }

    /// Seconds of `[0, duration_s]` in which the dance holds still (the eases not counted).
    pub fn held_s(&self, duration_s: f64) -> f64 {
        let before = self.start_s.map_or(0.0, |a| (a - self.ease_s).max(0.0));
        let after = self
            .end_s
            .map_or(0.0, |b| (duration_s - b - self.ease_s).max(0.0));
        let paused: f64 = self.pauses.iter().map(Pause::held_s).sum();
        (before + after + paused).min(duration_s.max(0.0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rest() -> Rest {
        Rest {
            start_s: Some(10.0),
            end_s: Some(40.0),
            ease_s: 0.5,
            pauses: Vec::new(),
        }
    }

    /// The same, with a 4 s pause at 20 s and a 0.9 s one at 30 s.
    fn paused() -> Rest {
        rest().with_pauses(&[[20.0, 24.0], [30.0, 30.9]])
    }

    #[test]
    fn the_dance_keeps_its_clock_while_the_music_sounds() {
        for t in [10.0, 12.3, 25.0, 40.0] {
            assert_eq!(rest().dance_time(t), (t, 1.0));
        }
    }

    #[test]
    fn it_holds_still_before_and_after_the_music() {
        let r = rest();
        assert_eq!(r.dance_time(0.0), (9.75, 0.0));
        assert_eq!(r.dance_time(9.5), (9.75, 0.0));
        assert_eq!(r.dance_time(40.5), (40.25, 0.0));
        assert_eq!(r.dance_time(50.0), (40.25, 0.0));
        assert!((r.held_s(50.0) - (9.5 + 9.5)).abs() < 1e-12);
    }

    #[test]
    fn it_holds_still_in_a_pause_and_comes_in_again_before_the_music_does() {
        let r = paused();
        assert_eq!(r.pauses.len(), 2);
        // The short pause eases over a third of itself.
        assert!((r.pauses[1].ease_s - 0.3).abs() < 1e-12);
        // Held from 20.5 to 23.5 on the pose of 20.25 ...
        for t in [20.5, 22.0, 23.5] {
            assert_eq!(r.dance_time(t), (20.25, 0.0));
            assert_eq!(r.coming_in(t).map(|c| c.0), (t >= 23.5).then_some(0));
        }
        // ... then the clock comes in from 23.75, blended from the held pose.
        let (tau, rate) = r.dance_time(23.75);
        assert!((tau - 23.8125).abs() < 1e-12 && (rate - 0.5).abs() < 1e-12);
        let (k, held) = r.coming_in(23.75).unwrap();
        assert!(k == 0 && (held - 0.5).abs() < 1e-12);
        assert_eq!(r.dance_time(24.0), (24.0, 1.0));
        assert_eq!(r.coming_in(24.0), None);
        // The floor placement changes where the blend begins.
        assert_eq!(r.pauses_entered(23.49), 0);
        assert_eq!(r.pauses_entered(23.5), 1);
        assert_eq!(r.pauses_entered(35.0), 2);
        // Held: both ends less their eases, and each pause less its two.
        assert!((r.held_s(50.0) - (9.5 + 9.5 + 3.0 + 0.3)).abs() < 1e-9);
    }

    #[test]
    fn pauses_outside_the_music_or_out_of_order_are_left_out() {
        let r = rest().with_pauses(&[[5.0, 8.0], [20.0, 24.0], [22.0, 26.0], [39.0, 41.0]]);
        assert_eq!(r.pauses.len(), 1);
        assert_eq!(r.pauses[0].from_s, 20.0);
        // Without a known span of sound there is no rest and no pause.
        assert!(Rest::NONE.with_pauses(&[[1.0, 3.0]]).pauses.is_empty());
    }

    #[test]
    fn the_eases_are_continuous_in_time_and_in_speed() {
        let r = paused();
        let h = 1e-6;
        // Where a pause's blend begins (23.5, 30.6) the clock restarts from the incoming
        // pose, which the held pose still covers entirely: the speed is 0 on both sides.
        let comes_in = |t: f64| {
            r.pauses
                .iter()
                .any(|p| (t - (p.to_s - p.ease_s)).abs() < 1e-9)
        };
        for t in [
            9.5, 10.0, 20.0, 20.5, 23.5, 24.0, 30.0, 30.3, 30.6, 30.9, 40.0, 40.5,
        ] {
            let (before, rate_before) = r.dance_time(t - h);
            let (after, rate_after) = r.dance_time(t + h);
            if comes_in(t) {
                assert_eq!(r.coming_in(t).unwrap().1, 1.0, "held pose at {t}");
                assert!(r.coming_in(t - h).is_none());
            } else {
                assert!((after - before).abs() < 3.0 * h, "τ jumps at {t}");
            }
            assert!(
                (rate_after - rate_before).abs() < 1e-5,
                "speed jumps at {t}"
            );
        }
        // Monotone, and its rate is its derivative.
        let mut last = f64::NEG_INFINITY;
        for i in 0..=5000 {
            let t = i as f64 * 0.01;
            let (tau, rate) = r.dance_time(t);
            assert!(tau >= last);
            last = tau;
            if comes_in(t) {
                continue;
            }
            let numeric = (r.dance_time(t + h).0 - r.dance_time(t - h).0) / (2.0 * h);
            assert!(
                (numeric - rate).abs() < 1e-4,
                "rate at {t}: {rate} vs {numeric}"
            );
        }
        // The held pose's weight eases out smoothly: no jump in the blend.
        for k in 0..300 {
            let t = 23.5 + k as f64 * 0.5 / 300.0;
            let (a, b) = (r.coming_in(t).unwrap().1, r.coming_in(t + 1e-4).unwrap().1);
            assert!(b <= a && a - b < 1e-3, "{t}: {a} → {b}");
        }
    }

    #[test]
    fn music_from_edge_to_edge_or_unmeasured_is_no_rest() {
        assert_eq!(
            Rest::outside(Some([0.0, 30.0]), 30.0, 0.5),
            Rest {
                start_s: None,
                end_s: None,
                ease_s: 0.5,
                pauses: Vec::new(),
            }
        );
        assert_eq!(Rest::outside(None, 30.0, 0.5), Rest::NONE);
        for t in [0.0, 15.0, 30.0] {
            assert_eq!(Rest::NONE.dance_time(t), (t, 1.0));
        }
        // The ease lasts a beat, within 0.3–1 s.
        assert_eq!(Rest::outside(Some([2.0, 30.0]), 40.0, 2.0).ease_s, 1.0);
        assert_eq!(Rest::outside(Some([2.0, 30.0]), 40.0, 0.1).ease_s, 0.3);
    }
}
