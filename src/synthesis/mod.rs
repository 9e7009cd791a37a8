//! Synthesis: time-warp each chosen window so its accents land on the music's beats,
//! place and blend the transitions, pin the feet, on the library's skeleton. The
//! writers are in [`crate::output`].

pub mod align;
pub mod compose;
pub mod landing;
pub mod pose;
pub mod rest;
pub mod timewarp;

// The BVH and BVH-JSON writers moved to `output`; these paths keep working.
pub use crate::motion::footlock::{lock_feet, two_bone_ik, FootLockOptions, FootLockReport};
pub use crate::output::bvh as bvh_out;
pub use crate::output::bvh::write_bvh;
pub use crate::output::bvh_json as json_out;
pub use compose::{
    synthesize, Dance, DanceSegment, Placement, Source, SynthesisError, SynthesisOptions,
    WarpReport,
};
pub use rest::Rest;
pub use timewarp::{Knot, SpeedLimits, Warp};
