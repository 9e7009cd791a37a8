//! Uploaded audio bytes through the decoder, with the service's limits.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let limits = dancegraph::music::Limits::default();
    if let Ok(d) = dancegraph::music::decode::decode(data, &limits) {
        assert!(d.samples.iter().all(|s| s.is_finite() || s.is_nan()));
        assert!((8_000..=384_000).contains(&d.sample_rate));
    }
});
