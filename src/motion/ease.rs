//! The smooth weight blends and locks ease with.

/// Blend weight, 1 at `u = 0` down to 0 at `u = 1`: the quintic "smootherstep"
/// `1 − (6u⁵ − 15u⁴ + 10u³)`. Like Kovar et al.'s cubic it has zero slope at both ends;
/// its second derivative is zero there too, so the acceleration does not jump where a
/// blend starts or stops (no jerk spike at the seams).
pub fn blend_weight(u: f64) -> f64 {
    let u = u.clamp(0.0, 1.0);
    1.0 - u * u * u * (u * (6.0 * u - 15.0) + 10.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blend_weight_is_smooth_and_monotone() {
        assert_eq!(blend_weight(0.0), 1.0);
        assert_eq!(blend_weight(1.0), 0.0);
        assert!((blend_weight(0.5) - 0.5).abs() < 1e-12);
        let mut prev = 1.0;
        for i in 1..=100 {
            let w = blend_weight(i as f64 / 100.0);
            assert!(w <= prev);
            prev = w;
        }
        // Zero slope and curvature at both ends: no velocity or acceleration jump where
        // the blend starts or stops.
        assert!((blend_weight(1e-3) - 1.0).abs() < 1e-8 && blend_weight(1.0 - 1e-3) < 1e-8);
    }
}
