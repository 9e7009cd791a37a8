//! dancegraph: music in, dance out.
//!
//! The pipeline reads top to bottom: [`music`] analyses the song, [`motion`] the
//! mocap library, [`graph`] links motion segments into a motion graph, [`matching`]
//! picks a path through it for the song, [`synthesis`] turns that path into a
//! beat-synchronous dance, [`rig`] puts it on a user's own skeleton and [`output`]
//! writes it (BVH, JSON, glTF). [`store`] keeps the library in SQLite, [`jobs`] and
//! [`api`] serve it over HTTP.

pub mod api;
pub mod cancel;
pub mod cli;
pub mod config;
pub mod error_code;
pub mod evaluation;
pub mod generate;
pub mod graph;
pub mod jobs;
pub mod matching;
pub mod motion;
pub mod music;
pub mod output;
pub mod rig;
pub mod startup;
pub mod store;
pub mod synthesis;
pub mod telemetry;
