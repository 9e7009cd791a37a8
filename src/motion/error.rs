//! Every way a motion file or an analysis can fail, with a stable code for the HTTP error table.

use std::path::PathBuf;

use crate::error_code::ErrorCode;

#[derive(Debug, thiserror::Error)]
pub enum MotionError {
    // The io error is part of the message, not a `source`, so a printed cause chain shows it once.
    #[error("cannot read {path}: {error}")]
    Io {
        path: PathBuf,
        error: std::io::Error,
    },
    #[error("not a BVH file: {0}")]
    NotBvh(String),
    #[error("gzip data is corrupt: {0}")]
    BadGzip(String),
    #[error("file is too large: {size} bytes or more, the limit is {limit}")]
    TooLarge { size: u64, limit: u64 },
    #[error("line {line}: Frames: {frames} exceeds the limit of {limit} frames")]
    TooManyFrames {
        line: usize,
        frames: u64,
        limit: u64,
    },
    #[error("Frames: says {declared} but the file has {found} data rows")]
    FrameCountMismatch { declared: usize, found: usize },
    #[error("line {line}: expected {expected} channel values, found {found}")]
    ChannelCountMismatch {
        line: usize,
        expected: usize,
        found: usize,
    },
    #[error("line {line}: {token:?} is not a finite number")]
    BadNumber { line: usize, token: String },
    #[error("line {line}: bad hierarchy: {message}")]
    BadHierarchy { line: usize, message: String },
    #[error("line {line}: bad Frame Time {value:?} (must be 0.001 to 1 seconds)")]
    BadFrameTime { line: usize, value: String },
    #[error("BVH parser rejected the file: {0}")]
    ParseFailed(String),
    #[error("the file has no motion frames")]
    NoMotion,
    #[error("motion is too short: {what}")]
    TooShort { what: String },
    #[error("skeletons differ: {}", .0.join("; "))]
    TopologyMismatch(Vec<String>),
    #[error("skeleton lacks joints the analysis needs: {}", .0.join(", "))]
    MissingJoints(Vec<String>),
    #[error("bad analysis options: {0}")]
    BadOptions(String),
}

impl MotionError {
    /// Stable snake_case identifier, for API error bodies.
    pub fn code(&self) -> ErrorCode {
        match self {
            MotionError::Io { .. } => ErrorCode::Io,
            MotionError::NotBvh(_) => ErrorCode::NotBvh,
            MotionError::BadGzip(_) => ErrorCode::BadGzip,
            MotionError::TooLarge { .. } => ErrorCode::TooLarge,
            MotionError::TooManyFrames { .. } => ErrorCode::TooManyFrames,
            MotionError::FrameCountMismatch { .. } => ErrorCode::FrameCountMismatch,
            MotionError::ChannelCountMismatch { .. } => ErrorCode::ChannelCountMismatch,
            MotionError::BadNumber { .. } => ErrorCode::BadNumber,
            MotionError::BadHierarchy { .. } => ErrorCode::BadHierarchy,
            MotionError::BadFrameTime { .. } => ErrorCode::BadFrameTime,
            MotionError::ParseFailed(_) => ErrorCode::ParseFailed,
            MotionError::NoMotion => ErrorCode::NoMotion,
            MotionError::TooShort { .. } => ErrorCode::TooShort,
            MotionError::TopologyMismatch(_) => ErrorCode::TopologyMismatch,
            MotionError::MissingJoints(_) => ErrorCode::MissingJoints,
            MotionError::BadOptions(_) => ErrorCode::BadOptions,
        }
    }
}
