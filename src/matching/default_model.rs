//! The default correlation model, built from published music-and-movement
//! findings rather than learned (docs/correlation-model.md lists each pair,
//! its source, and how far our features only approximate the published ones).
//!
//! Each pair is a target for the dance rather than a prediction: the window's motion
//! feature, z-scored over the windows the song can use, should equal the music feature
//! z-scored within the song (slope = sign · 1, intercept 0). A regression of strength r
//! would have slope r and pull every window towards the library's mean, so the dance
//! would follow the music at a fraction of the energy range it has.

use super::correlation::{CorrelationModel, FeaturePair, PairKind};

/// The name the default model is stored and requested under.
pub const DEFAULT_MODEL_NAME: &str = "default";

/// Assumed strength of every literature pair: the learning threshold, since the
/// sources report direction and significance, not a value on our features.
pub const ASSUMED_R: f64 = 0.5;

/// Slope of every literature pair (times its sign): the dance's energy in units of what
/// the song's windows span follows the music's in units of what the song spans
/// (docs/correlation-model.md, "The default model").
pub const TARGET_SLOPE: f64 = 1.0;

const BURGER_PULSE: &str =
    "Burger, Thompson, Luck, Saarikallio & Toiviainen 2013, Front. Psychol. 4:183: clear pulses are \
embodied with the whole body (more movement of various body parts)";
const SHIRATORI_LOUD: &str =
    "Shiratori, Nakazawa & Ikeuchi 2006, Dancing-to-music character animation (CGF 25(3)): \
the music's intensity (its spectral power, i.e. loudness) is matched to the motion's \
intensity (joint speed) segment by segment";
const VAN_DYCK: &str =
    "Van Dyck, Moelants, Demey, Deweppe, Coussement & Leman 2013, The impact of the bass \
drum on human dance movement (Music Perception 30(4)): a louder beat made dancers move \
more intensely";

/// (music name, motion name, kind, sign, source). docs/correlation-model.md says why the
/// spectral-flux pairs of earlier versions are left out.
const PAIRS: &[(&str, &str, PairKind, i8, &str)] = &[
    (
        "loudness_db",
        "velocity_mean",
        PairKind::Level,
        1,
        SHIRATORI_LOUD,
    ),
    (
        "loudness_db",
        "velocity_mean",
        PairKind::Delta,
        1,
        SHIRATORI_LOUD,
    ),
    (
        "loudness_db",
        "acceleration_mean",
        PairKind::Level,
        1,
        VAN_DYCK,
    ),
    (
        "beat_sum",
        "velocity_mean",
        PairKind::Level,
        1,
        BURGER_PULSE,
    ),
];

/// The literature model, resolved against the feature names of this build;
/// pairs whose names are missing are skipped with a warning.
pub fn default_model(music_names: &[&str], motion_names: &[&str]) -> CorrelationModel {
    let pairs = PAIRS
        .iter()
        .filter_map(|&(music, motion, kind, sign, source)| {
            let mi = music_names.iter().position(|n| *n == music);
            let vi = motion_names.iter().position(|n| *n == motion);
            let (Some(mi), Some(vi)) = (mi, vi) else {
                tracing::warn!(
                    music,
                    motion,
                    "default correlation pair skipped: feature name not in this build"
                );
                return None;
            };
            Some(FeaturePair {
                music_feature: mi,
                motion_feature: vi,
                music_name: music.into(),
                motion_name: motion.into(),
                kind,
                r: sign as f64 * ASSUMED_R,
                slope: sign as f64 * TARGET_SLOPE,
                intercept: 0.0,
                source: source.into(),
                sign,
            })
        })
        .collect();
    CorrelationModel {
        name: DEFAULT_MODEL_NAME.into(),
        provenance: format!(
            "literature defaults (docs/correlation-model.md): slope = sign x {TARGET_SLOPE} on z-scored features, assumed r = sign x {ASSUMED_R}"
        ),
        pairs,
    }
}
