//! BVH text (plain or gzipped) through the validating parser and, when it
//! parses, the motion analysis: errors are fine, panics and aborts are not.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(clip) = dancegraph::motion::parse_bvh(data) {
        let _ = dancegraph::motion::analyze(&clip, &Default::default());
    }
});
