//! The edit list of an MP4's sound track (ISO/IEC 14496-12 §8.6.6), which symphonia 0.5
//! reads but does not apply: an AAC encoder's priming samples (1024 from ffmpeg, 2112
//! from Apple's), decoded before the first real one, are skipped by its first edit's
//! `media_time`, and the padding after the last by its `segment_duration`. Kept, they
//! would put every beat of an M4A 23–48 ms late against the song as it plays.
//!
//! The boxes are walked over the untrusted bytes with every size checked against its
//! parent, a bounded number of boxes per level, and nothing allocated.

/// What the first edit keeps of the track, in the track's own samples (its media
/// timescale, which for audio is its sample rate).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Edit {
    /// Samples to drop at the start.
    pub skip: u64,
    /// Samples to keep from there (`None`: to the end).
    pub keep: Option<u64>,
    /// The track's media timescale (samples per second of `skip` and `keep`).
    pub timescale: u32,
}

/// Boxes read per level: real files hold a handful (a `moov` has one `trak` per track).
const MAX_BOXES: usize = 64;

/// The boxes of `buf`: (type, payload).
fn boxes(buf: &[u8]) -> impl Iterator<Item = ([u8; 4], &[u8])> {
    let mut rest = buf;
    std::iter::from_fn(move || {
        let head = rest.get(..8)?;
        let size32 = u32::from_be_bytes([head[0], head[1], head[2], head[3]]) as u64;
        let kind = [head[4], head[5], head[6], head[7]];
        let (size, header) = match size32 {
            0 => (rest.len() as u64, 8),
            1 => {
                let big = rest.get(8..16)?;
                (u64::from_be_bytes(big.try_into().ok()?), 16)
            }
            s => (s, 8),
        };
        if size < header as u64 || size > rest.len() as u64 {
            return None;
        }
        let (this, next) = rest.split_at(size as usize);
        rest = next;
        Some((kind, &this[header..]))
    })
    .take(MAX_BOXES)
}

fn child<'a>(buf: &'a [u8], kind: &[u8; 4]) -> Option<&'a [u8]> {
    boxes(buf).find(|(k, _)| k == kind).map(|(_, p)| p)
}

fn be32(b: &[u8], at: usize) -> Option<u32> {
    Some(u32::from_be_bytes(b.get(at..at + 4)?.try_into().ok()?))
}

fn be64(b: &[u8], at: usize) -> Option<u64> {
    Some(u64::from_be_bytes(b.get(at..at + 8)?.try_into().ok()?))
}

/// The timescale of an `mvhd` or `mdhd` payload (after version and flags: two times of
/// 4 bytes, or of 8 in version 1, then the timescale).
fn timescale(payload: &[u8]) -> Option<u32> {
    let at = if *payload.first()? == 1 { 20 } else { 12 };
    be32(payload, at).filter(|&t| t > 0)
}

/// The first edit that plays media (an empty edit, `media_time` −1, only delays the
/// start and is passed over): (`segment_duration` in the movie's timescale,
/// `media_time` in the track's).
fn first_edit(elst: &[u8]) -> Option<(u64, u64)> {
    let version = *elst.first()?;
    let count = be32(elst, 4)? as usize;
    let width = if version == 1 { 20 } else { 12 };
    (0..count.min(MAX_BOXES)).find_map(|i| {
        let at = 8 + i * width;
        let (duration, media_time) = if version == 1 {
            (be64(elst, at)?, be64(elst, at + 8)? as i64)
        } else {
            (
                u64::from(be32(elst, at)?),
                i64::from(be32(elst, at + 4)? as i32),
            )
        };
        (media_time >= 0).then_some((duration, media_time as u64))
    })
}

/// The first edit of the file's first sound track, if it has one.
pub fn sound_edit(bytes: &[u8]) -> Option<Edit> {
    let moov = child(bytes, b"moov")?;
    let movie_scale = timescale(child(moov, b"mvhd")?)?;
    boxes(moov)
        .filter(|(k, _)| k == b"trak")
        .find_map(|(_, trak)| {
            let mdia = child(trak, b"mdia")?;
            let handler = child(mdia, b"hdlr")?;
            if handler.get(8..12)? != b"soun" {
                return None;
            }
            let media_scale = timescale(child(mdia, b"mdhd")?)?;
            let (duration, skip) = first_edit(child(child(trak, b"edts")?, b"elst")?)?;
            let keep = (duration > 0).then(|| {
                (duration as u128 * u128::from(media_scale) / u128::from(movie_scale)) as u64
            });
            Some(Edit {
                skip,
                keep,
                timescale: media_scale,
            })
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bx(kind: &[u8; 4], payload: &[u8]) -> Vec<u8> {
        let mut b = ((payload.len() + 8) as u32).to_be_bytes().to_vec();
        b.extend(kind);
        b.extend(payload);
        b
    }

    fn header(version: u8, scale: u32) -> Vec<u8> {
        let mut p = vec![version, 0, 0, 0];
        p.extend(vec![0; if version == 1 { 16 } else { 8 }]);
        p.extend(scale.to_be_bytes());
        p.extend([0; 8]);
        p
    }

    fn elst(entries: &[(u32, i32)]) -> Vec<u8> {
        let mut p = vec![0, 0, 0, 0];
        p.extend((entries.len() as u32).to_be_bytes());
        for &(d, t) in entries {
            p.extend(d.to_be_bytes());
            p.extend(t.to_be_bytes());
            p.extend([0, 1, 0, 0]);
        }
        bx(b"elst", &p)
    }

    fn track(handler: &[u8; 4], rate: u32, edits: &[(u32, i32)]) -> Vec<u8> {
        let mut hdlr = vec![0; 8];
        hdlr.extend(handler);
        hdlr.extend([0; 12]);
        let mdia = [bx(b"mdhd", &header(0, rate)), bx(b"hdlr", &hdlr)].concat();
        bx(
            b"trak",
            &[bx(b"edts", &elst(edits)), bx(b"mdia", &mdia)].concat(),
        )
    }

    fn file(tracks: &[Vec<u8>]) -> Vec<u8> {
        let moov = [vec![bx(b"mvhd", &header(0, 1000))], tracks.to_vec()].concat();
        [bx(b"ftyp", b"M4A \0\0\0\0"), bx(b"moov", &moov.concat())].concat()
    }

    #[test]
    fn reads_the_priming_and_the_length_of_the_sound_track() {
        let f = file(&[
            track(b"vide", 30_000, &[(5000, 0)]),
            track(b"soun", 44_100, &[(11_991, 1024)]),
        ]);
        let e = sound_edit(&f).unwrap();
        assert_eq!(e.skip, 1024);
        assert_eq!(e.keep, Some(11_991 * 44_100 / 1000));
        assert_eq!(e.timescale, 44_100);
    }

    #[test]
    fn an_empty_edit_first_is_passed_over() {
        let f = file(&[track(b"soun", 48_000, &[(200, -1), (10_000, 2112)])]);
        assert_eq!(sound_edit(&f).unwrap().skip, 2112);
    }

    #[test]
    fn broken_boxes_give_no_edit() {
        let f = file(&[track(b"soun", 44_100, &[(11_991, 1024)])]);
        for cut in [0, 8, 20, f.len() / 2, f.len() - 1] {
            assert_eq!(sound_edit(&f[..cut]), None, "cut at {cut}");
        }
        // A box claiming more bytes than its parent holds.
        let mut big = f.clone();
        let at = big.windows(4).position(|w| w == b"moov").unwrap() - 4;
        big[at..at + 4].copy_from_slice(&u32::MAX.to_be_bytes());
        assert_eq!(sound_edit(&big), None);
        // An edit list claiming a billion entries reads what is there.
        let mut many = f.clone();
        let at = many.windows(4).position(|w| w == b"elst").unwrap() + 8;
        many[at..at + 4].copy_from_slice(&1_000_000_000u32.to_be_bytes());
        assert_eq!(sound_edit(&many).map(|e| e.skip), Some(1024));
        assert_eq!(sound_edit(b"not an mp4 at all"), None);
    }
}
