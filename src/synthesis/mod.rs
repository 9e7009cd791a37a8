//! Synthesis: time-warp each chosen segment onto the music's beats, align and
//! blend the transitions, on the library's skeleton. The writers are in
//! [`crate::output`].

pub mod compose;
pub mod footlock;
pub mod pose;
pub mod timewarp;

// The BVH and BVH-JSON writers moved to `output`; these paths keep working.
pub use crate::output::bvh as bvh_out;
pub use crate::output::bvh::write_bvh;
pub use crate::output::bvh_json as json_out;
pub use compose::{synthesize, Dance, DanceSegment, Placement, SynthesisError, SynthesisOptions};
pub use footlock::{lock_feet, two_bone_ik, FootLockOptions, FootLockReport};
