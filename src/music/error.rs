//! One clear error per kind of bad input.

use crate::error_code::ErrorCode;

/// Why a music file could not be analysed. `code()` is stable (HTTP error table).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MusicError {
    #[error("the file is empty")]
    Empty,
    #[error("the file is too large: {bytes} bytes (limit {limit})")]
    TooLarge { bytes: usize, limit: usize },
    #[error("the music is too long: {duration_s:.0} s (limit {limit_s:.0} s)")]
    TooLong { duration_s: f64, limit_s: f64 },
    #[error("too many audio channels: {channels} (limit {limit})")]
    TooManyChannels { channels: usize, limit: usize },
    #[error("unsupported audio format: {0} cannot be decoded")]
    UnsupportedFormat(String),
    #[error("not an audio file (no known audio container or codec found)")]
    NotAudio,
    #[error("the file is truncated: only {decoded_s:.1} s of {declared_s:.1} s could be decoded")]
    Truncated { decoded_s: f64, declared_s: f64 },
    #[error("decoding failed: {0}")]
    DecodeFailed(String),
    #[error("the music is silent")]
    Silence,
    #[error("no beat found in the music")]
    NoBeat,
    #[error("unsupported sample rate: {rate} Hz (must be {min} to {max} Hz)")]
    BadSampleRate { rate: u64, min: u32, max: u32 },
    #[error(transparent)]
    Cancelled(#[from] crate::cancel::Cancelled),
}

impl MusicError {
    pub fn code(&self) -> ErrorCode {
        match self {
            MusicError::Empty => ErrorCode::Empty,
            MusicError::TooLarge { .. } => ErrorCode::TooLarge,
            MusicError::TooLong { .. } => ErrorCode::TooLong,
            MusicError::TooManyChannels { .. } => ErrorCode::TooManyChannels,
            MusicError::UnsupportedFormat(_) => ErrorCode::UnsupportedFormat,
            MusicError::NotAudio => ErrorCode::NotAudio,
            MusicError::Truncated { .. } => ErrorCode::Truncated,
            MusicError::DecodeFailed(_) => ErrorCode::DecodeFailed,
            MusicError::Silence => ErrorCode::Silence,
            MusicError::NoBeat => ErrorCode::NoBeat,
            MusicError::BadSampleRate { .. } => ErrorCode::BadSampleRate,
            MusicError::Cancelled(_) => ErrorCode::Cancelled,
        }
    }
}
