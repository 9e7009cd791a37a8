//! The accents of the library's clips as the user's rig would show them.
//!
//! An accent is a speed minimum of the whole body (`motion::accents`), and a body of other
//! proportions — longer legs, a 43-joint spine and hands — weighs its joints' speeds
//! otherwise: retargeted after synthesis, the minima the time warp pinned to the beats move
//! off them (BAS on the DAZ rig 0.70 against 0.79 on the library skeleton). So when a dance
//! is made for a rig, synthesis pins the rig's accents instead: each stretch of clip the
//! dance plays is retargeted onto the rig first, and its accents found there
//! (docs/output-formats.md, "Your rig").

use super::retarget::retarget;
use super::{Rig, RigError, Role};
use crate::motion::accents::{
    accents_within, summed_speed, Accent, MEAN_WINDOW_S, MIN_WINDOW_S, WINDOW_S,
};
use crate::motion::{fk, Clip, StoredClip};
use crate::output::Figure;
use crate::synthesis::{Dance, WarpReport};

/// Motion retargeted on each side of a stretch, so that an accent near its ends is judged
/// with the same window as anywhere else.
const MARGIN_S: f64 = WINDOW_S + MEAN_WINDOW_S;

/// The accents of `clip` within `ranges` (inclusive clip frames, merged) as the rig shows
/// them: summed speed over every joint of the rig, as `dancegraph evaluate` measures a
/// dance written on it.
pub fn clip_accents_on_rig(
    source: &Figure,
    roles: &[Option<Role>],
    clip: &StoredClip,
    ranges: &[(usize, usize)],
    rig: &Rig,
) -> Result<Vec<Accent>, RigError> {
    let cc = clip.channel_count.max(1);
    let n = clip.frame_count.min(clip.values.len() / cc);
    let margin = (MARGIN_S * clip.fps).ceil() as usize;
    let mut out = Vec::new();
    for &(s, e) in ranges {
        if n == 0 || s > e || s >= n {
            continue;
        }
        let (lo, hi) = (s.saturating_sub(margin), (e + margin).min(n - 1));
        let stretch = Dance {
            fps: clip.fps,
            channel_count: cc,
            values: clip.values[lo * cc..(hi + 1) * cc].to_vec(),
            seams_s: Vec::new(),
            placements: Vec::new(),
            warp: WarpReport::default(),
        };
        let (figure, on_rig, _) = retarget(source, roles, &stretch, rig)?;
        let joints = figure.skeleton.joints.len();
        let frames = Clip {
            skeleton: figure.skeleton,
            frame_time: 1.0 / clip.fps,
            values: on_rig.values,
        };
        let points = fk::clip_positions_m(&frames, figure.unit_m);
        let e_rig = summed_speed(&points, joints, clip.fps);
        out.extend(
            accents_within(&e_rig, clip.fps, 0, MIN_WINDOW_S)
                .into_iter()
                .map(|a| Accent {
                    frame: a.frame + lo as f64,
                    ..a
                })
                .filter(|a| a.frame >= s as f64 && a.frame <= e as f64),
        );
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use crate::motion::glitch::merge_spans;

    #[test]
    fn ranges_join_where_they_overlap_or_touch() {
        let r = vec![(30, 40), (0, 10), (11, 12), (5, 8), (42, 50)];
        assert_eq!(merge_spans(r, 0), vec![(0, 12), (30, 40), (42, 50)]);
    }
}
