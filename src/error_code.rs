//! The one table of error codes: every error the service or the pipeline can
//! report, with its HTTP status and title.
//!
//! The table is a single macro invocation, so the enum, the list of all codes
//! and the lookups are generated from the same rows: adding a code is one row,
//! and every `match` on [`ErrorCode`] elsewhere must handle it. docs/api.md and
//! openapi.yaml are tested against [`ErrorCode::ALL`] (`tests/api_error_table.rs`).

use std::fmt;

macro_rules! error_codes {
    ($( $(#[$doc:meta])* $variant:ident = ($code:literal, $status:literal, $title:literal), )*) => {
        /// A stable, snake_case error identifier (the `code` of a problem document).
        #[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
        pub enum ErrorCode {
            $( $(#[$doc])* $variant, )*
        }

        impl ErrorCode {
            /// Every code, in table order.
            pub const ALL: &'static [ErrorCode] = &[ $( ErrorCode::$variant, )* ];

            pub const fn as_str(self) -> &'static str {
                match self { $( ErrorCode::$variant => $code, )* }
            }

            /// The HTTP status of a problem document with this code.
            pub const fn status(self) -> u16 {
                match self { $( ErrorCode::$variant => $status, )* }
            }

            /// The problem document's `title`.
            pub const fn title(self) -> &'static str {
                match self { $( ErrorCode::$variant => $title, )* }
            }
        }
    };
}

error_codes! {
    // Requests
    BadRequest = ("bad_request", 400, "Malformed request"),
    EmptyUpload = ("empty_upload", 400, "The upload is empty"),
    MissingFile = ("missing_file", 400, "No file in the upload"),
    InvalidOption = ("invalid_option", 400, "Invalid option value"),
    UnknownOption = ("unknown_option", 400, "Unknown option"),
    UnknownStyle = ("unknown_style", 400, "The library has no motion of that style"),
    InvalidIdempotencyKey = ("invalid_idempotency_key", 400, "Invalid Idempotency-Key header"),
    NoInput = ("no_input", 400, "Nothing to ingest"),
    Unauthorized = ("unauthorized", 401, "Missing or wrong bearer token"),
    LibraryAdminDisabled = ("library_admin_disabled", 403, "Changing the library is disabled on this server"),
    NotFound = ("not_found", 404, "No such route"),
    UnknownJob = ("unknown_job", 404, "No such job"),
    UnknownClip = ("unknown_clip", 404, "No such clip"),
    UnknownRig = ("unknown_rig", 404, "No such rig"),
    MethodNotAllowed = ("method_not_allowed", 405, "Method not allowed"),
    NotAcceptable = ("not_acceptable", 406, "No acceptable representation"),
    RequestTimeout = ("request_timeout", 408, "The request took too long"),
    JobNotFinished = ("job_not_finished", 409, "The job has not finished yet"),
    JobFailed = ("job_failed", 409, "The job failed"),
    JobCancelled = ("job_cancelled", 409, "The job was cancelled"),
    JobAlreadyFinished = ("job_already_finished", 409, "The job has already finished"),
    DuplicateClip = ("duplicate_clip", 409, "The clip is already in the library"),
    PayloadTooLarge = ("payload_too_large", 413, "The upload is too large"),
    UriTooLong = ("uri_too_long", 414, "The request URI is too long"),
    UnsupportedMediaType = ("unsupported_media_type", 415, "Unsupported content type"),
    RangeNotSatisfiable = ("range_not_satisfiable", 416, "The requested range is not satisfiable"),
    IdempotencyKeyReused = ("idempotency_key_reused", 422, "The Idempotency-Key was used for a different request"),
    HeadersTooLarge = ("headers_too_large", 431, "The request headers are too large"),
    // Music (found by the worker)
    Empty = ("empty", 422, "The audio is empty"),
    TooLarge = ("too_large", 413, "The file is too large"),
    TooLong = ("too_long", 422, "The music is too long"),
    TooManyChannels = ("too_many_channels", 422, "The audio has too many channels"),
    BadSampleRate = ("bad_sample_rate", 422, "The audio's sample rate is out of range"),
    UnsupportedFormat = ("unsupported_format", 415, "Unsupported audio format"),
    NotAudio = ("not_audio", 422, "The upload is not audio"),
    Truncated = ("truncated", 422, "The file is truncated"),
    DecodeFailed = ("decode_failed", 422, "The audio could not be decoded"),
    Silence = ("silence", 422, "The music is silent"),
    NoBeat = ("no_beat", 422, "No beat found in the music"),
    NoMusicSegments = ("no_music_segments", 422, "The music has no 16-beat segment"),
    // Motion (BVH uploads and files)
    NotBvh = ("not_bvh", 422, "The upload is not BVH"),
    BadGzip = ("bad_gzip", 422, "The gzip data is corrupt"),
    BadHierarchy = ("bad_hierarchy", 422, "The BVH hierarchy is malformed"),
    BadFrameTime = ("bad_frame_time", 422, "The BVH frame time is out of range"),
    TooManyFrames = ("too_many_frames", 422, "The clip has too many frames"),
    FrameCountMismatch = ("frame_count_mismatch", 422, "The BVH frame count does not match its data"),
    ChannelCountMismatch = ("channel_count_mismatch", 422, "A BVH frame has the wrong number of values"),
    BadNumber = ("bad_number", 422, "The BVH holds a value that is not a number"),
    ParseFailed = ("parse_failed", 422, "The BVH could not be parsed"),
    NoMotion = ("no_motion", 422, "The BVH has no motion frames"),
    TopologyMismatch = ("topology_mismatch", 422, "The clip's skeleton does not fit the library"),
    TooShort = ("too_short", 422, "The clip is too short for a 16-beat segment"),
    MissingJoints = ("missing_joints", 422, "The skeleton lacks joints the analysis needs"),
    InvalidRig = ("invalid_rig", 422, "The rig cannot be used"),
    Io = ("io", 500, "A file could not be read"),
    BadOptions = ("bad_options", 500, "Invalid analysis options"),
    // Generation, jobs and storage
    Cancelled = ("cancelled", 409, "The job was cancelled"),
    Interrupted = ("interrupted", 500, "The job was interrupted while running, twice"),
    EmptyLibrary = ("empty_library", 503, "The motion library is empty"),
    UnknownLibrary = ("unknown_library", 503, "The motion library does not exist"),
    LibraryNotLoaded = ("library_not_loaded", 503, "The motion library is not loaded"),
    QueueFull = ("queue_full", 503, "The job queue is full"),
    ShuttingDown = ("shutting_down", 503, "The server is shutting down"),
    StorageUnavailable = ("storage_unavailable", 503, "The database cannot be written"),
    NoPath = ("no_path", 500, "The motion graph has no path that long"),
    InvalidGraph = ("invalid_graph", 500, "The motion graph is invalid"),
    InvalidMusicFeatures = ("invalid_music_features", 500, "The music features are invalid"),
    InvalidMusicStats = ("invalid_music_stats", 500, "The music feature statistics are invalid"),
    InvalidCorrelationModel = ("invalid_correlation_model", 500, "The correlation model is invalid"),
    BundledLibraryMissing = ("bundled_library_missing", 500, "The bundled motion library cannot be read"),
    DatabaseError = ("database_error", 500, "Database error"),
    DatabaseCorrupt = ("database_corrupt", 500, "Corrupt data in the database"),
    InternalError = ("internal_error", 500, "Internal error"),
}

impl ErrorCode {
    /// The code spelled `s`, as stored in a job row.
    pub fn parse(s: &str) -> Option<ErrorCode> {
        ErrorCode::ALL.iter().copied().find(|c| c.as_str() == s)
    }

    /// A server-side failure: its detail stays in the log, not in the answer.
    pub const fn is_internal(self) -> bool {
        self.status() == 500
    }
}

impl fmt::Display for ErrorCode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Read a code as its string: `code.len()`, `code.starts_with(..)`.
impl std::ops::Deref for ErrorCode {
    type Target = str;
    fn deref(&self) -> &str {
        self.as_str()
    }
}

impl PartialEq<str> for ErrorCode {
    fn eq(&self, other: &str) -> bool {
        self.as_str() == other
    }
}

impl PartialEq<&str> for ErrorCode {
    fn eq(&self, other: &&str) -> bool {
        self.as_str() == *other
    }
}

impl serde::Serialize for ErrorCode {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.as_str())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_are_unique_snake_case_with_error_statuses() {
        for (i, c) in ErrorCode::ALL.iter().enumerate() {
            assert!((400..600).contains(&c.status()), "{c}");
            assert!(
                c.chars().all(|ch| ch.is_ascii_lowercase() || ch == '_'),
                "{c}"
            );
            assert!(!c.title().is_empty(), "{c}");
            assert!(
                ErrorCode::ALL[i + 1..]
                    .iter()
                    .all(|d| d.as_str() != c.as_str()),
                "duplicate {c}"
            );
            assert_eq!(ErrorCode::parse(c), Some(*c));
        }
        assert_eq!(ErrorCode::parse("never_heard_of_it"), None);
    }

    /// Every code is produced somewhere: a code only the table knows is a lie in the docs.
    #[test]
    fn every_code_is_used_outside_the_table() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
        let mut text = String::new();
        let mut stack = vec![root];
        while let Some(dir) = stack.pop() {
            for entry in std::fs::read_dir(dir).unwrap() {
                let path = entry.unwrap().path();
                if path.is_dir() {
                    stack.push(path);
                } else if path.extension().is_some_and(|e| e == "rs")
                    && !path.ends_with("error_code.rs")
                {
                    text.push_str(&std::fs::read_to_string(&path).unwrap());
                }
            }
        }
        let unused: Vec<_> = ErrorCode::ALL
            .iter()
            .filter(|c| {
                let name = format!("{c:?}");
                let used = |p: &str| {
                    text.match_indices(p).any(|(i, _)| {
                        !text[i + p.len()..].starts_with(|ch: char| ch.is_alphanumeric())
                    })
                };
                !used(&format!("ErrorCode::{name}")) && !used(&format!("Code::{name}"))
            })
            .collect();
        assert!(unused.is_empty(), "codes never produced: {unused:?}");
    }
}
