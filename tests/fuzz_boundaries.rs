//! Mutation fuzzing of the two input boundaries: thousands of corrupted BVH and
//! audio files must give errors (or a result), never a panic or an abort.
//! Deterministic: a fixed seed, so a failure reproduces.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn fixture(path: &str) -> Vec<u8> {
    std::fs::read(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/fixtures")
            .join(path),
    )
    .unwrap()
}

fn gunzip(bytes: &[u8]) -> Vec<u8> {
    use std::io::Read;
    let mut out = Vec::new();
    flate2::read::GzDecoder::new(bytes)
        .read_to_end(&mut out)
        .unwrap();
    out
}

/// One random corruption: flip bytes, cut, duplicate a slice, or splice digits.
fn mutate(rng: &mut ChaCha8Rng, input: &[u8]) -> Vec<u8> {
    let mut v = input.to_vec();
    match rng.gen_range(0..6) {
        0 => {
            for _ in 0..rng.gen_range(1..20) {
                let i = rng.gen_range(0..v.len());
                v[i] = rng.gen();
            }
        }
        1 => v.truncate(rng.gen_range(0..v.len())),
        2 => {
            let a = rng.gen_range(0..v.len());
            let b = (a + rng.gen_range(1..4096)).min(v.len());
            let chunk = v[a..b].to_vec();
            let at = rng.gen_range(0..v.len());
            v.splice(at..at, chunk);
        }
        3 => {
            let i = rng.gen_range(0..v.len());
            let junk: &[u8] = [
                b"9999999999999".as_slice(),
                b"-1",
                b"nan",
                b"{",
                b"}",
                b"\r\n",
                b"\t",
                b"1e308",
            ][rng.gen_range(0..8)];
            v.splice(i..i, junk.iter().copied());
        }
        4 => {
            let a = rng.gen_range(0..v.len());
            let b = (a + rng.gen_range(1..2048)).min(v.len());
            v.drain(a..b);
        }
        _ => {
            // Zero a whole region (headers, tables).
            let a = rng.gen_range(0..v.len());
            let b = (a + rng.gen_range(1..512)).min(v.len());
            v[a..b].fill(0);
        }
    }
    v
}

#[test]
fn corrupted_bvh_never_panics() {
    // A short real clip keeps each parse cheap.
    let text = gunzip(&fixture("motion/bandai_dance_short_first450.bvh.gz"));
    let short: Vec<u8> = {
        let s = String::from_utf8(text).unwrap();
        let motion = s.find("MOTION").unwrap();
        let rows: Vec<&str> = s[motion..].lines().skip(3).take(40).collect();
        format!(
            "{}MOTION\nFrames: 40\nFrame Time: 0.0333333\n{}\n",
            &s[..motion],
            rows.join("\n")
        )
        .into_bytes()
    };
    assert!(
        dancegraph::motion::parse_bvh(&short).is_ok(),
        "the seed input parses"
    );
    let mut rng = ChaCha8Rng::seed_from_u64(2009);
    let mut errors = 0;
    for _ in 0..1500 {
        let input = mutate(&mut rng, &short);
        let outcome = std::panic::catch_unwind(|| {
            dancegraph::motion::parse_bvh(&input).map(|c| {
                // Whatever parses must also survive the analysis.
                let _ = dancegraph::motion::analyze(&c, &Default::default());
            })
        });
        match outcome {
            Ok(Err(e)) => {
                errors += 1;
                assert!(!e.to_string().is_empty() && !e.code().is_empty());
            }
            Ok(Ok(())) => {}
            Err(_) => panic!(
                "parse_bvh panicked on input {:?}",
                String::from_utf8_lossy(&input[..input.len().min(300)])
            ),
        }
    }
    assert!(errors > 500, "most corruptions must be caught: {errors}");
}

#[test]
fn corrupted_audio_never_panics() {
    let mut rng = ChaCha8Rng::seed_from_u64(2002);
    for (name, rounds) in [
        ("music/race1_2s_u8.wav", 60),
        ("music/race1_2s_alac.m4a", 60),
        ("music/race1_12s.mp3", 25),
        ("music/race1_12s.ogg", 25),
        ("music/race1_12s.flac", 25),
        ("music/race1_12s.opus", 25),
        ("music/race1_1s_5.1.opus", 25),
    ] {
        let seed = fixture(name);
        for _ in 0..rounds {
            let input = mutate(&mut rng, &seed);
            let outcome = std::panic::catch_unwind(|| {
                dancegraph::music::analyze_bytes(&input, &dancegraph::music::Limits::default())
                    .map(|_| ())
            });
            match outcome {
                Ok(Err(e)) => assert!(!e.code().is_empty()),
                Ok(Ok(())) => {}
                Err(_) => panic!("analyze_bytes panicked on a mutation of {name}"),
            }
        }
    }
}
