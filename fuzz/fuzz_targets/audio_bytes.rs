//! Uploaded audio bytes through the decoder, with the service's limits.
#![no_main]

use libfuzzer_sys::fuzz_target;

/// The boundary catches panics of the parsers it wraps (symphonia, bvh_anim) and
/// answers with an error, as the service does: only a panic that escapes it, or an
/// abort, is a crash. libFuzzer's hook would abort on every panic, caught or not.
fn quiet_caught_panics() {
    std::panic::set_hook(Box::new(|_| {}));
}

fuzz_target!(init: quiet_caught_panics(), |data: &[u8]| {
    let limits = dancegraph::music::Limits::default();
    if let Ok(d) = dancegraph::music::decode::decode(data, &limits) {
        assert!(d.samples.iter().all(|s| s.is_finite() || s.is_nan()));
        assert!((8_000..=384_000).contains(&d.sample_rate));
    }
});
