//! Synthesis: time-warp each chosen window so its accents land on the music's beats,
//! place and blend the transitions, pin the feet, write BVH or JSON on the library's
//! skeleton.

pub mod align;
pub mod bvh_out;
pub mod compose;
pub mod json_out;
pub mod pose;
pub mod timewarp;

pub use crate::motion::footlock::{lock_feet, two_bone_ik, FootLockOptions, FootLockReport};
pub use bvh_out::write_bvh;
pub use compose::{
    synthesize, Dance, DanceSegment, Placement, Source, SynthesisError, SynthesisOptions,
    WarpReport,
};
pub use timewarp::{Knot, SpeedLimits, Warp};
