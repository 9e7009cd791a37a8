//! Smooth time warps: music time → clip frame through knots that pin motion accents to
//! music beats (docs/synthesis.md).
//!
//! The warp is a monotone cubic Hermite spline (Fritsch & Carlson 1980; tangents by the
//! weighted harmonic mean of Fritsch & Butland 1984, as in PCHIP), so the playback speed
//! `F'(t)` is continuous. At a knot that pins an accent the tangent is lowered by
//! [`EASE`]: the body slows into the beat and speeds away from it, within the playback
//! limits, which deepens the accent where the music has its beat.

/// Knot tangents at accents are this fraction of the Fritsch–Carlson tangent.
pub const EASE: f64 = 0.7;
/// Outside its knots a warp goes straight on when the clip has this much motion left.
pub const ROOM_S: f64 = 1.0;

/// Playback speed limits, as clip seconds per music second.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpeedLimits {
    pub min: f64,
    pub max: f64,
}

impl Default for SpeedLimits {
    fn default() -> Self {
        SpeedLimits {
            min: 0.67,
            max: 1.5,
        }
    }
}

/// A knot: clip `frame` shows at music time `t`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Knot {
    pub t: f64,
    pub frame: f64,
    /// The knot pins an accent to a beat (its tangent is eased).
    pub accent: bool,
}

/// A monotone C¹ warp through knots.
#[derive(Debug, Clone, PartialEq)]
pub struct Warp {
    t: Vec<f64>,
    f: Vec<f64>,
    /// Tangents (frames per music second) at the knots.
    m: Vec<f64>,
    /// Clip frames available outside the knots (the clip's first and last frame).
    lo: f64,
    hi: f64,
}

fn pchip_tangents(t: &[f64], f: &[f64]) -> Vec<f64> {
    let n = t.len();
    let h: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    let d: Vec<f64> = (0..n - 1).map(|i| (f[i + 1] - f[i]) / h[i]).collect();
    let mut m = vec![0.0; n];
    if n == 2 {
        m[0] = d[0];
        m[1] = d[0];
        return m;
    }
    for i in 1..n - 1 {
        if d[i - 1] * d[i] <= 0.0 {
            m[i] = 0.0;
        } else {
            let w1 = 2.0 * h[i] + h[i - 1];
            let w2 = h[i] + 2.0 * h[i - 1];
            m[i] = (w1 + w2) / (w1 / d[i - 1] + w2 / d[i]);
        }
    }
    // One-sided three-point ends, kept monotone (the PCHIP end rule).
    let end = |h0: f64, h1: f64, d0: f64, d1: f64| {
        let mut v = ((2.0 * h0 + h1) * d0 - h0 * d1) / (h0 + h1);
        if v * d0 <= 0.0 {
            v = 0.0;
        } else if d0 * d1 <= 0.0 && v.abs() > 3.0 * d0.abs() {
            v = 3.0 * d0;
        }
        v
    };
    m[0] = end(h[0], h[1], d[0], d[1]);
    m[n - 1] = end(h[n - 2], h[n - 3], d[n - 2], d[n - 3]);
    m
}

/// Largest derivative of the Hermite cubic on an interval of secant `d` with end
/// tangents `m0`, `m1` (all in the same units).
fn max_slope(m0: f64, m1: f64, d: f64) -> f64 {
    // p'(s) = m0·(1 − 4s + 3s²) + m1·(3s² − 2s) + 6d·(s − s²), s ∈ [0, 1].
    let a = 3.0 * m0 + 3.0 * m1 - 6.0 * d;
    let b = -4.0 * m0 - 2.0 * m1 + 6.0 * d;
    let c = m0;
    let mut best = m0.max(m1);
    if a < 0.0 {
        let s = -b / (2.0 * a);
        if (0.0..=1.0).contains(&s) {
            best = best.max(a * s * s + b * s + c);
        }
    }
    best
}

impl Warp {
    /// The warp through `knots` (strictly increasing in both `t` and `frame`), with the
    /// accents' tangents eased and every tangent kept within `limits` × `fps`.
    pub fn new(knots: &[Knot], fps: f64, limits: SpeedLimits) -> Warp {
        let t: Vec<f64> = knots.iter().map(|k| k.t).collect();
        let f: Vec<f64> = knots.iter().map(|k| k.frame).collect();
        if knots.len() < 2 {
            return Warp {
                m: vec![fps; t.len()],
                t,
                f,
                lo: f64::NEG_INFINITY,
                hi: f64::INFINITY,
            };
        }
        let mut m = pchip_tangents(&t, &f);
        let (lo, hi) = (limits.min * fps, limits.max * fps);
        for (mi, k) in m.iter_mut().zip(knots) {
            if k.accent {
                *mi *= EASE;
            }
            *mi = mi.clamp(lo, hi);
        }
        // Keep the fastest moment of every interval within the limit: pull the tangents
        // back towards the secant until it is (the secant itself is within the limits
        // whenever the knots are).
        for i in 0..t.len() - 1 {
            let d = (f[i + 1] - f[i]) / (t[i + 1] - t[i]);
            for _ in 0..30 {
                if max_slope(m[i], m[i + 1], d) <= hi.max(d) + 1e-9 {
                    break;
                }
                m[i] = 0.5 * (m[i] + d);
                m[i + 1] = 0.5 * (m[i + 1] + d);
            }
        }
        Warp {
            t,
            f,
            m,
            lo: f64::NEG_INFINITY,
            hi: f64::INFINITY,
        }
    }

    /// The same warp, easing to rest at the clip's first frame `lo` before the first knot
    /// and at its last frame `hi` after the last one, where going on at the end tangent
    /// would run out of clip (a frozen frame would make the speed jump).
    pub fn within(mut self, lo: f64, hi: f64) -> Warp {
        self.lo = lo;
        self.hi = hi;
        self
    }

    /// Extrapolation `tau ≥ 0` seconds beyond an end knot moving at `m` frames per second
    /// towards a bound `room` frames away: straight on when the clip has at least
    /// [`ROOM_S`] of motion there, else the quadratic that leaves the knot at `m` and comes
    /// to rest on the bound, `m·τ − m²τ²/(4·room)` for `τ ≤ 2·room/m`.
    fn beyond(m: f64, tau: f64, room: f64) -> f64 {
        if m <= 0.0 || room >= m * ROOM_S {
            return m * tau;
        }
        let room = room.max(0.0);
        if room <= 0.0 {
            return 0.0;
        }
        let t = tau.min(2.0 * room / m);
        m * t - m * m * t * t / (4.0 * room)
    }

    /// A warp of constant speed `rate` (frames per music second) through one point.
    pub fn linear(t0: f64, frame0: f64, rate: f64) -> Warp {
        Warp {
            t: vec![t0],
            f: vec![frame0],
            m: vec![rate],
            lo: f64::NEG_INFINITY,
            hi: f64::INFINITY,
        }
    }

    pub fn start(&self) -> (f64, f64) {
        (self.t[0], self.f[0])
    }

    pub fn end(&self) -> (f64, f64) {
        (
            *self.t.last().expect("knots"),
            *self.f.last().expect("knots"),
        )
    }

    /// Clip frame shown at music time `t`; outside the knots the end tangent goes on.
    pub fn frame_at(&self, t: f64) -> f64 {
        let n = self.t.len();
        if t <= self.t[0] {
            return self.f[0] - Self::beyond(self.m[0], self.t[0] - t, self.f[0] - self.lo);
        }
        if t >= self.t[n - 1] {
            return self.f[n - 1]
                + Self::beyond(self.m[n - 1], t - self.t[n - 1], self.hi - self.f[n - 1]);
        }
        let i = self.t.partition_point(|&x| x <= t) - 1;
        let h = self.t[i + 1] - self.t[i];
        let s = (t - self.t[i]) / h;
        let (s2, s3) = (s * s, s * s * s);
        (2.0 * s3 - 3.0 * s2 + 1.0) * self.f[i]
            + (s3 - 2.0 * s2 + s) * h * self.m[i]
            + (-2.0 * s3 + 3.0 * s2) * self.f[i + 1]
            + (s3 - s2) * h * self.m[i + 1]
    }

    /// Playback speed (frames per music second) at music time `t`.
    pub fn rate_at(&self, t: f64) -> f64 {
        let n = self.t.len();
        let h = 1e-4;
        if t <= self.t[0] || t >= self.t[n - 1] {
            return (self.frame_at(t + h) - self.frame_at(t - h)) / (2.0 * h);
        }
        let i = self.t.partition_point(|&x| x <= t) - 1;
        let h = self.t[i + 1] - self.t[i];
        let s = (t - self.t[i]) / h;
        let d = (self.f[i + 1] - self.f[i]) / h;
        let (m0, m1) = (self.m[i], self.m[i + 1]);
        m0 * (1.0 - 4.0 * s + 3.0 * s * s) + m1 * (3.0 * s * s - 2.0 * s) + 6.0 * d * (s - s * s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn knots(pairs: &[(f64, f64, bool)]) -> Vec<Knot> {
        pairs
            .iter()
            .map(|&(t, frame, accent)| Knot { t, frame, accent })
            .collect()
    }

    #[test]
    fn passes_through_its_knots_monotone_and_c1() {
        let k = knots(&[
            (0.0, 0.0, false),
            (0.5, 30.0, true),
            (1.0, 55.0, true),
            (1.5, 90.0, true),
            (2.0, 118.0, false),
        ]);
        let w = Warp::new(&k, 60.0, SpeedLimits::default());
        for kn in &k {
            assert!((w.frame_at(kn.t) - kn.frame).abs() < 1e-9);
        }
        let mut prev = w.frame_at(0.0);
        let mut prev_rate = w.rate_at(0.0);
        for i in 1..=2000 {
            let t = i as f64 * 0.001;
            let f = w.frame_at(t);
            assert!(f > prev, "monotone at {t}");
            let r = w.rate_at(t);
            // C¹: the rate moves little between neighbouring instants, also across knots.
            assert!(
                (r - prev_rate).abs() < 1.0,
                "rate jumps at {t}: {prev_rate} -> {r}"
            );
            // The numeric derivative agrees with rate_at.
            assert!(((f - prev) / 0.001 - r).abs() < 0.5);
            assert!(
                (0.67 * 60.0 - 1e-6..=1.5 * 60.0 + 1e-6).contains(&r),
                "{r} at {t}"
            );
            prev = f;
            prev_rate = r;
        }
    }

    #[test]
    fn accents_are_eased_within_the_limits() {
        let k = knots(&[(0.0, 0.0, false), (1.0, 60.0, true), (2.0, 120.0, false)]);
        let w = Warp::new(&k, 60.0, SpeedLimits::default());
        assert!((w.rate_at(1.0) - EASE * 60.0).abs() < 1e-6);
        // Faster between the beats to make up for it.
        assert!(w.rate_at(0.5) > 60.0 && w.rate_at(1.5) > 60.0);
        // An accent already at the lower limit is not slowed further.
        let slow = knots(&[(0.0, 0.0, false), (1.0, 41.0, true), (2.0, 82.0, false)]);
        let w = Warp::new(&slow, 60.0, SpeedLimits::default());
        assert!(w.rate_at(1.0) >= 0.67 * 60.0 - 1e-9);
    }

    #[test]
    fn extends_with_its_end_tangents() {
        let w = Warp::new(
            &knots(&[(1.0, 10.0, false), (2.0, 70.0, false)]),
            60.0,
            SpeedLimits::default(),
        );
        assert!((w.frame_at(0.0) - (10.0 - 60.0)).abs() < 1e-9);
        assert!((w.frame_at(3.0) - 130.0).abs() < 1e-9);
        let l = Warp::linear(2.0, 100.0, 30.0);
        assert!((l.frame_at(3.0) - 130.0).abs() < 1e-12);
    }
}
