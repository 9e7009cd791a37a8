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
/// Most passes over the intervals that keep the warp's speed within its limits.
const SWEEPS: usize = 60;
/// Values tried for a tangent between its neighbouring secants ([`settle`]).
const SETTLE_STEPS: usize = 64;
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

/// Speed of each interval between knots (frames per music second).
fn secants(t: &[f64], f: &[f64]) -> Vec<f64> {
    t.windows(2)
        .zip(f.windows(2))
        .map(|(t, f)| (f[1] - f[0]) / (t[1] - t[0]))
        .collect()
}

/// PCHIP tangents at knots `t` with interval secants `d`.
fn pchip_tangents(t: &[f64], d: &[f64]) -> Vec<f64> {
    let n = t.len();
    let h: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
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

/// Smallest and largest derivative of the Hermite cubic on an interval of secant `d`
/// with end tangents `m0`, `m1` (all in the same units).
fn slope_range(m0: f64, m1: f64, d: f64) -> (f64, f64) {
    // p'(s) = m0·(1 − 4s + 3s²) + m1·(3s² − 2s) + 6d·(s − s²), s ∈ [0, 1]: a parabola
    // in s, so its extremes are at the ends or at its vertex.
    let a = 3.0 * m0 + 3.0 * m1 - 6.0 * d;
    let b = -4.0 * m0 - 2.0 * m1 + 6.0 * d;
    let c = m0;
    let (mut lo, mut hi) = (m0.min(m1), m0.max(m1));
    if a != 0.0 {
        let s = -b / (2.0 * a);
        if (0.0..=1.0).contains(&s) {
            let v = a * s * s + b * s + c;
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    (lo, hi)
}

/// How far the speed on an interval (secant `d`, end tangents `m0`, `m1`) leaves the
/// limits `[lo, hi]` (or its own secant, where that is outside them), relative to them.
fn excess(m0: f64, m1: f64, d: f64, lo: f64, hi: f64) -> f64 {
    let (slowest, fastest) = slope_range(m0, m1, d);
    ((lo.min(d) - slowest) / lo)
        .max((fastest - hi.max(d)) / hi)
        .max(0.0)
}

/// Where the sweeps leave an interval outside the limits (its neighbours' secants pull
/// the shared tangents the other way: a slow step between two fast ones), move each of
/// its tangents, one at a time, to the value between the neighbouring secants that
/// leaves the smaller excess on both sides, until no move helps. The tangent of an
/// `eased` knot (one pinning an accent) may rise only where one of its intervals
/// overshoots: filling in the slow-down into a beat would move the accent off it.
/// `d` are the interval secants, `m` the knot tangents.
fn settle(d: &[f64], m: &mut [f64], eased: &[bool], lo: f64, hi: f64) {
    let n = m.len();
    for _ in 0..SWEEPS {
        let mut moved = false;
        for i in 0..n {
            let cost = |x: f64, m: &[f64]| {
                let left = if i > 0 {
                    excess(m[i - 1], x, d[i - 1], lo, hi)
                } else {
                    0.0
                };
                let right = if i + 1 < n {
                    excess(x, m[i + 1], d[i], lo, hi)
                } else {
                    0.0
                };
                left.max(right)
            };
            let now = cost(m[i], m);
            if now <= 1e-12 {
                continue;
            }
            let near = [i.checked_sub(1).map(|j| d[j]), d.get(i).copied()];
            let (a, b) = near
                .into_iter()
                .flatten()
                .fold((m[i], m[i]), |(a, b), v| (a.min(v), b.max(v)));
            let (mut best, mut best_cost) = (m[i], now);
            // An eased accent gets faster into its beat only to take an overshoot away
            // (as the sweeps do), never to fill in a dip.
            let overshoot = (i > 0 && slope_range(m[i - 1], m[i], d[i - 1]).1 > hi.max(d[i - 1]))
                || (i + 1 < n && slope_range(m[i], m[i + 1], d[i]).1 > hi.max(d[i]));
            let b = if eased[i] && !overshoot {
                b.min(m[i])
            } else {
                b
            };
            for k in 0..=SETTLE_STEPS {
                let x = a + (b - a) * k as f64 / SETTLE_STEPS as f64;
                let c = cost(x, m);
                if c < best_cost - 1e-12 {
                    (best, best_cost) = (x, c);
                }
            }
            if best != m[i] {
                m[i] = best;
                moved = true;
            }
        }
        if !moved {
            break;
        }
    }
}

impl Warp {
    /// The warp through `knots` (strictly increasing in both `t` and `frame`), with the
    /// accents' tangents eased and every tangent kept within `limits` × `fps`.
    pub fn new(knots: &[Knot], fps: f64, limits: SpeedLimits) -> Warp {
        Self::fit(knots, fps, limits, true)
    }

    /// The warp through as many of `knots` as a C¹ warp within `limits` allows, and the
    /// knots it keeps. Where the sweeps and [`settle`] leave an interval outside the
    /// limits (no C¹ cubic through the pins stays inside them: a slow step between two
    /// fast ones), one inner knot of the worst interval is let go — the one whose removal
    /// leaves the smaller excess — and the warp is refitted, until every interval is
    /// within the limits. Two knots always are: their tangents are their secant.
    pub fn within_limits(knots: &[Knot], fps: f64, limits: SpeedLimits) -> (Warp, Vec<Knot>) {
        let mut kept = knots.to_vec();
        let mut warp = Warp::new(&kept, fps, limits);
        while let Some((i, _)) = warp.worst_interval(fps, limits) {
            // Inner knots of interval i (the two ends of the stretch stay); the refit
            // with the smaller summed excess is the next warp.
            let Some((_, _, fewer, refit)) = [i, i + 1]
                .into_iter()
                .filter(|&j| j > 0 && j + 1 < kept.len())
                .map(|j| {
                    let mut fewer = kept.clone();
                    fewer.remove(j);
                    let w = Warp::new(&fewer, fps, limits);
                    (w.total_excess(fps, limits), j, fewer, w)
                })
                .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)))
            else {
                break;
            };
            (kept, warp) = (fewer, refit);
        }
        (warp, kept)
    }

    /// Excess of each interval over the limits ([`excess`]).
    fn excesses(&self, fps: f64, limits: SpeedLimits) -> impl Iterator<Item = f64> + '_ {
        let (lo, hi) = (limits.min * fps, limits.max * fps);
        let d = secants(&self.t, &self.f);
        (0..d.len()).map(move |i| excess(self.m[i], self.m[i + 1], d[i], lo, hi))
    }

    /// The interval leaving the limits furthest, with its excess; `None` within them.
    fn worst_interval(&self, fps: f64, limits: SpeedLimits) -> Option<(usize, f64)> {
        self.excesses(fps, limits)
            .enumerate()
            .filter(|&(_, e)| e > 1e-9)
            .max_by(|a, b| a.1.total_cmp(&b.1))
    }

    fn total_excess(&self, fps: f64, limits: SpeedLimits) -> f64 {
        self.excesses(fps, limits).sum()
    }

    /// [`Warp::new`], with or without [`settle`] after the sweeps.
    fn fit(knots: &[Knot], fps: f64, limits: SpeedLimits, settle_conflicts: bool) -> Warp {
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
        let d = secants(&t, &f);
        let mut m = pchip_tangents(&t, &d);
        let (lo, hi) = (limits.min * fps, limits.max * fps);
        for (mi, k) in m.iter_mut().zip(knots) {
            if k.accent {
                *mi *= EASE;
            }
            *mi = mi.clamp(lo, hi);
        }
        // Keep the fastest and the slowest moment of every interval within the limits
        // by pulling tangents towards the secant (the secant itself is within the limits
        // whenever the knots are). An eased tangent beside a fast step overshoots it:
        // both tangents are pulled. A large tangent beside a slow step dips its middle
        // below the floor: only a tangent above the secant is pulled, so an eased accent
        // keeps its ease. A tangent is shared by two intervals, so a pull for one can
        // push the other out: sweep until none is pulled, at most `SWEEPS` times.
        for _ in 0..SWEEPS {
            let mut pulled = false;
            for (i, &d) in d.iter().enumerate() {
                let (slowest, fastest) = slope_range(m[i], m[i + 1], d);
                if fastest > hi.max(d) + 1e-9 {
                    m[i] = 0.5 * (m[i] + d);
                    m[i + 1] = 0.5 * (m[i + 1] + d);
                    pulled = true;
                } else if slowest < lo.min(d) - 1e-9 {
                    // Only a tangent above the secant dips the middle: an eased accent
                    // below it keeps its ease.
                    for j in [i, i + 1] {
                        if m[j] > d {
                            m[j] = 0.5 * (m[j] + d);
                        }
                    }
                    pulled = true;
                }
            }
            if !pulled {
                break;
            }
        }
        if settle_conflicts {
            let eased: Vec<bool> = knots.iter().map(|k| k.accent).collect();
            settle(&d, &mut m, &eased, lo, hi);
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

    /// Music time at which the warp shows clip frame `frame`, for a frame between the
    /// warp's ends (clamped to them): the warp is monotone, so the knot interval holding
    /// the frame is bisected.
    pub fn time_at(&self, frame: f64) -> f64 {
        let n = self.t.len();
        if n < 2 || frame <= self.f[0] {
            return self.t[0];
        }
        if frame >= self.f[n - 1] {
            return self.t[n - 1];
        }
        let i = self.f.partition_point(|&x| x <= frame) - 1;
        let (mut lo, mut hi) = (self.t[i], self.t[i + 1]);
        for _ in 0..48 {
            let mid = 0.5 * (lo + hi);
            if self.frame_at(mid) < frame {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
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
    fn time_at_inverts_frame_at_between_the_ends() {
        let k = knots(&[
            (0.0, 0.0, false),
            (0.5, 40.0, true),
            (1.0, 65.0, true),
            (1.5, 95.0, true),
            (2.0, 120.0, false),
        ]);
        let w = Warp::new(&k, 60.0, SpeedLimits::default());
        for i in 0..=200 {
            let t = 2.0 * i as f64 / 200.0;
            let back = w.time_at(w.frame_at(t));
            assert!((back - t).abs() < 1e-9, "{t}: {back}");
        }
        // Frames beyond the ends clamp to them.
        assert_eq!(w.time_at(-5.0), 0.0);
        assert_eq!(w.time_at(500.0), 2.0);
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

    /// 300 random knot sets one beat (0.3-0.7 s) apart, some pinning accents, each step
    /// at a speed inside the playback limits and within `ratio` of the step before; per
    /// set, the warp's slowest and fastest speed between its first and last knot over
    /// the limits (below 1 or above 1 where it leaves them).
    fn extremes_over_random_knots(ratio: f64, settle_conflicts: bool) -> Vec<(f64, f64)> {
        extremes_over_random_knots_of(ratio, |k, fps, limits| {
            Warp::fit(k, fps, limits, settle_conflicts)
        })
    }

    /// [`extremes_over_random_knots`] for any way `fit` of making a warp from knots.
    fn extremes_over_random_knots_of(
        ratio: f64,
        fit: impl Fn(&[Knot], f64, SpeedLimits) -> Warp,
    ) -> Vec<(f64, f64)> {
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let fps = 120.0;
        let limits = SpeedLimits::default();
        (0..300)
            .map(|_| {
                let mut k = vec![Knot {
                    t: 0.0,
                    frame: 0.0,
                    accent: false,
                }];
                let mut v = 0.68 + 0.81 * next();
                for _ in 0..8 {
                    let last = *k.last().unwrap();
                    let h = 0.3 + 0.4 * next();
                    k.push(Knot {
                        t: last.t + h,
                        frame: last.frame + v * fps * h,
                        accent: next() < 0.6,
                    });
                    let (lo, hi) = ((v / ratio).max(0.68), (v * ratio).min(1.49));
                    v = lo + (hi - lo) * next();
                }
                let w = fit(&k, fps, limits);
                let end = k.last().unwrap().t;
                (0..=2000).fold((f64::INFINITY, 0.0f64), |(s, f), i| {
                    let r = w.rate_at(end * i as f64 / 2000.0) / fps;
                    (s.min(r / limits.min), f.max(r / limits.max))
                })
            })
            .collect()
    }

    #[test]
    fn stays_within_the_limits_between_knots_within_them() {
        // Steps that change speed gradually: inside the limits everywhere (a large
        // tangent beside a slow step must not dip the middle of it below the floor).
        for (slowest, fastest) in extremes_over_random_knots(1.3, true) {
            assert!(
                slowest >= 1.0 - 1e-9 && fastest <= 1.0 + 1e-9,
                "{slowest} {fastest}"
            );
        }
        // Any steps inside the limits: a slow step between two fast ones can leave no
        // C¹ spline inside them; settling the shared tangents leaves every set at most
        // as far out as the sweeps alone, and some much closer.
        let excess = |(s, f): (f64, f64)| (1.0 - s).max(f - 1.0).max(0.0);
        let settled = extremes_over_random_knots(f64::INFINITY, true);
        let swept = extremes_over_random_knots(f64::INFINITY, false);
        let mut closer = 0;
        for (a, b) in settled.into_iter().zip(swept) {
            assert!(excess(a) <= excess(b) + 1e-9, "{a:?} against {b:?}");
            closer += usize::from(excess(a) < 0.5 * excess(b));
        }
        assert!(closer >= 10, "{closer} sets closer");
    }

    #[test]
    fn letting_pins_go_keeps_any_steps_within_the_limits() {
        // A slow step between two fast ones: no C¹ cubic through all four pins stays
        // inside the limits; letting one inner pin go does, and keeps the ends.
        let k = knots(&[
            (0.0, 0.0, false),
            (0.5, 44.0, true),
            (1.0, 65.0, true),
            (1.5, 109.0, true),
            (2.0, 153.0, false),
        ]);
        let all = Warp::new(&k, 60.0, SpeedLimits::default());
        assert!(all.worst_interval(60.0, SpeedLimits::default()).is_some());
        let (w, kept) = Warp::within_limits(&k, 60.0, SpeedLimits::default());
        assert!(kept.len() < k.len() && kept.len() >= 2);
        assert_eq!((kept[0], *kept.last().unwrap()), (k[0], k[4]));
        assert!(kept.iter().all(|x| k.contains(x)));
        for kn in &kept {
            assert!((w.frame_at(kn.t) - kn.frame).abs() < 1e-9);
        }
        for i in 0..=2000 {
            let r = w.rate_at(i as f64 * 0.001) / 60.0;
            assert!((0.67 - 1e-9..=1.5 + 1e-9).contains(&r), "{r}");
        }
        // Over any steps inside the limits (where the sweeps and the settle alone leave
        // some sets outside them, test above), every warp is inside them.
        for (slowest, fastest) in extremes_over_random_knots_of(f64::INFINITY, |k, fps, l| {
            Warp::within_limits(k, fps, l).0
        }) {
            assert!(
                slowest >= 1.0 - 1e-9 && fastest <= 1.0 + 1e-9,
                "{slowest} {fastest}"
            );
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
