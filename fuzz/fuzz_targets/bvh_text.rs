//! BVH text (plain or gzipped) through the validating parser and, when it
//! parses, the motion analysis: errors are fine, panics and aborts are not.
#![no_main]

use libfuzzer_sys::fuzz_target;

/// The boundary catches panics of the parsers it wraps (symphonia, bvh_anim) and
/// answers with an error, as the service does: only a panic that escapes it, or an
/// abort, is a crash. libFuzzer's hook would abort on every panic, caught or not.
fn quiet_caught_panics() {
    std::panic::set_hook(Box::new(|_| {}));
}

fuzz_target!(init: quiet_caught_panics(), |data: &[u8]| {
    if let Ok(clip) = dancegraph::motion::parse_bvh(data) {
        let _ = dancegraph::motion::analyze(&clip, &Default::default());
    }
});
