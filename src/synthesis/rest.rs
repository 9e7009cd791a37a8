//! Holding still where the music is silent: before it starts and after it ends
//! (`MusicAnalysis::sounding_s`). A dancer waits for the music and stops with it; dancing
//! on through a silence would put movement where there is nothing to dance to.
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

/// Where the dance holds still, and how it comes in and out of it.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Rest {
    /// The music starts sounding here (`None`: it sounds from the start).
    pub start_s: Option<f64>,
    /// The music stops sounding here (`None`: it sounds to the end).
    pub end_s: Option<f64>,
    /// How long the dance takes to come out of rest and to come to rest.
    pub ease_s: f64,
}

/// The ease lasts one beat, within these bounds (seconds).
const EASE_S: (f64, f64) = (0.3, 1.0);

impl Rest {
    /// No rest: the dance moves from the first frame to the last.
    pub const NONE: Rest = Rest {
        start_s: None,
        end_s: None,
        ease_s: 0.0,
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
        }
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
        (t, 1.0)
    }

    /// Seconds of `[0, duration_s]` in which the dance holds still (the eases not counted).
    pub fn held_s(&self, duration_s: f64) -> f64 {
        let before = self.start_s.map_or(0.0, |a| (a - self.ease_s).max(0.0));
        let after = self
            .end_s
            .map_or(0.0, |b| (duration_s - b - self.ease_s).max(0.0));
        (before + after).min(duration_s.max(0.0))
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
        }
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
    fn the_eases_are_continuous_in_time_and_in_speed() {
        let r = rest();
        let h = 1e-6;
        for t in [9.5, 10.0, 40.0, 40.5] {
            let (before, rate_before) = r.dance_time(t - h);
            let (after, rate_after) = r.dance_time(t + h);
            assert!((after - before).abs() < 3.0 * h, "τ jumps at {t}");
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
            let numeric = (r.dance_time(t + h).0 - r.dance_time(t - h).0) / (2.0 * h);
            assert!(
                (numeric - rate).abs() < 1e-4,
                "rate at {t}: {rate} vs {numeric}"
            );
        }
    }

    #[test]
    fn music_from_edge_to_edge_or_unmeasured_is_no_rest() {
        assert_eq!(
            Rest::outside(Some([0.0, 30.0]), 30.0, 0.5),
            Rest {
                start_s: None,
                end_s: None,
                ease_s: 0.5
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
