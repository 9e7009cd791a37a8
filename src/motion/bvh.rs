//! BVH reading behind a validating boundary.
//!
//! The text is checked here first (size, frame count, every row's value count, finite numbers)
//! because `bvh_anim` panics or aborts on some malformed input (a huge `Frames:` makes it try a
//! huge allocation). Only then does `bvh_anim`, the parser of record, read it (inside
//! `catch_unwind`), and its view of the hierarchy must agree with ours. The [`Clip`] is built
//! from our own tokens because `bvh_anim` stores `f32` and we want the file's full precision.

use super::{Channel, Clip, Joint, MotionError, Skeleton};
use std::io::Read;
use std::path::Path;

/// Largest BVH text accepted, after decompression.
pub const MAX_BYTES: u64 = 64 * 1024 * 1024;
/// Largest `Frames:` value accepted (over 2 hours at 120 fps).
pub const MAX_FRAMES: u64 = 1_000_000;
/// Largest number of joints accepted.
pub const MAX_JOINTS: usize = 1_000;
const MAX_DEPTH: usize = 256;

const GZIP_MAGIC: [u8; 2] = [0x1f, 0x8b];

/// Reads a `.bvh` or gzipped `.bvh.gz` file (recognised by the gzip magic, not the name).
pub fn load_file(path: &Path) -> Result<Clip, MotionError> {
    let io = |error| MotionError::Io {
        path: path.to_path_buf(),
        error,
    };
    let file = std::fs::File::open(path).map_err(io)?;
    let len = file.metadata().map_err(io)?.len();
    if len > MAX_BYTES {
        return Err(MotionError::TooLarge {
            size: len,
            limit: MAX_BYTES,
        });
    }
    let mut bytes = Vec::with_capacity(len as usize);
    file.take(MAX_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(io)?;
    parse_bvh(&bytes)
}

/// Parses BVH text, or gzipped BVH text, into a [`Clip`].
pub fn parse_bvh(bytes: &[u8]) -> Result<Clip, MotionError> {
    parse_text(&decompressed(bytes)?)
}

/// The BVH text of plain or gzipped bytes (capped at [`MAX_BYTES`] after
/// decompression): what a clip's content hash is taken over.
pub fn decompressed(bytes: &[u8]) -> Result<std::borrow::Cow<'_, [u8]>, MotionError> {
    if bytes.starts_with(&GZIP_MAGIC) {
        return gunzip_capped(bytes).map(std::borrow::Cow::Owned);
    }
    Ok(std::borrow::Cow::Borrowed(bytes))
}

fn gunzip_capped(bytes: &[u8]) -> Result<Vec<u8>, MotionError> {
    let mut out = Vec::with_capacity(bytes.len().saturating_mul(4).min(MAX_BYTES as usize));
    flate2::read::MultiGzDecoder::new(bytes)
        .take(MAX_BYTES + 1)
        .read_to_end(&mut out)
        .map_err(|e| MotionError::BadGzip(e.to_string()))?;
    Ok(out)
}

fn parse_text(bytes: &[u8]) -> Result<Clip, MotionError> {
    if bytes.len() as u64 > MAX_BYTES {
        return Err(MotionError::TooLarge {
            size: bytes.len() as u64,
            limit: MAX_BYTES,
        });
    }
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    let clip = validate_and_read(bytes)?;
    cross_check_with_bvh_anim(bytes, &clip)?;
    Ok(clip)
}

/// Lines with their 1-based numbers, `\r` stripped.
struct Lines<'a> {
    rest: &'a [u8],
    number: usize,
}

impl<'a> Lines<'a> {
    fn new(bytes: &'a [u8]) -> Self {
        Lines {
            rest: bytes,
            number: 0,
        }
    }

    /// Next line holding at least one token.
    fn next_nonempty(&mut self) -> Option<(usize, &'a [u8])> {
        while !self.rest.is_empty() {
            let (line, rest) = match memchr_newline(self.rest) {
                Some(i) => (&self.rest[..i], &self.rest[i + 1..]),
                None => (self.rest, &self.rest[self.rest.len()..]),
            };
            self.rest = rest;
            self.number += 1;
            if line.iter().any(|b| !is_space(*b)) {
                return Some((self.number, line));
            }
        }
        None
    }
}

fn memchr_newline(s: &[u8]) -> Option<usize> {
    s.iter().position(|b| *b == b'\n')
}

#[inline]
fn is_space(b: u8) -> bool {
    matches!(b, b' ' | b'\t' | b'\r' | b'\x0b' | b'\x0c')
}

fn tokens(line: &[u8]) -> impl Iterator<Item = &[u8]> {
    line.split(|b| is_space(*b)).filter(|t| !t.is_empty())
}

fn text(token: &[u8]) -> String {
    String::from_utf8_lossy(token).into_owned()
}

fn number(line: usize, token: &[u8]) -> Result<f64, MotionError> {
    let bad = || MotionError::BadNumber {
        line,
        token: text(token),
    };
    let s = std::str::from_utf8(token).map_err(|_| bad())?;
    // Rust also accepts "inf", "nan", "infinity": refused by the finiteness check.
    let v: f64 = s.parse().map_err(|_| bad())?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(bad())
    }
}

fn channel(token: &[u8]) -> Option<Channel> {
    Some(match token.to_ascii_lowercase().as_slice() {
        b"xposition" => Channel::Xposition,
        b"yposition" => Channel::Yposition,
        b"zposition" => Channel::Zposition,
        b"xrotation" => Channel::Xrotation,
        b"yrotation" => Channel::Yrotation,
        b"zrotation" => Channel::Zrotation,
        _ => return None,
    })
}

#[derive(Clone, Copy)]
enum Block {
    Joint(usize),
    EndSite(usize),
}

/// Shortest and longest `Frame Time:` accepted: 1 to 1000 frames per second.
/// Outside that range the durations and frame counts derived from it overflow.
pub const FRAME_TIME_RANGE: std::ops::RangeInclusive<f64> = 1e-3..=1.0;

fn hier(line: usize, message: &str) -> MotionError {
    MotionError::BadHierarchy {
        line,
        message: message.to_string(),
    }
}

fn validate_and_read(bytes: &[u8]) -> Result<Clip, MotionError> {
    let mut lines = Lines::new(bytes);
    expect_hierarchy_keyword(&mut lines)?;
    let (joints, last_line) = read_hierarchy(&mut lines)?;
    let channel_count: usize = joints.iter().map(|j| j.channels.len()).sum();
    if channel_count == 0 {
        return Err(hier(last_line, "no joint has channels"));
    }
    let (declared, frame_time) = read_motion_header(&mut lines, last_line)?;
    let values = read_frames(&mut lines, declared, channel_count)?;
    Ok(Clip {
        skeleton: Skeleton { joints },
        frame_time,
        values,
    })
}

fn expect_hierarchy_keyword(lines: &mut Lines<'_>) -> Result<(), MotionError> {
    match lines.next_nonempty() {
        None => Err(MotionError::NotBvh("the file is empty".into())),
        Some((_, l)) if tokens(l).next() == Some(b"HIERARCHY".as_slice()) => Ok(()),
        Some((n, l)) => {
            let shown: String = text(l).chars().take(40).collect();
            Err(MotionError::NotBvh(format!(
                "line {n} should be HIERARCHY, found {:?}",
                shown.trim()
            )))
        }
    }
}

/// The joints between `HIERARCHY` and `MOTION`, checked as they come.
#[derive(Default)]
struct Hierarchy {
    joints: Vec<Joint>,
    has_offset: Vec<bool>,
    stack: Vec<Block>,
    pending: Option<Block>,
    closed: bool,
}

/// Reads up to and including `MOTION`; returns the joints and the line number reached.
fn read_hierarchy(lines: &mut Lines<'_>) -> Result<(Vec<Joint>, usize), MotionError> {
    let mut h = Hierarchy::default();
    let mut last_line = 1;
    loop {
        let Some((n, line)) = lines.next_nonempty() else {
            return Err(hier(last_line, "file ends before MOTION"));
        };
        last_line = n;
        let mut toks = tokens(line);
        let first = toks.next().unwrap_or_default();
        if h.pending.is_some() && first != b"{" {
            return Err(hier(n, "expected { after a joint or End Site name"));
        }
        match first {
            b"ROOT" | b"JOINT" => h.joint(n, first, toks)?,
            b"End" => h.end_site(n, toks)?,
            b"{" => h.open(n)?,
            b"}" => h.close(n)?,
            b"OFFSET" => h.offset(n, toks)?,
            b"CHANNELS" => h.channels(n, toks)?,
            b"MOTION" if h.closed => break,
            b"MOTION" => return Err(hier(n, "MOTION before the hierarchy is closed")),
            other => return Err(hier(n, &format!("unexpected {:?}", text(other)))),
        }
    }
    if h.joints.is_empty() {
        return Err(hier(last_line, "no ROOT joint"));
    }
    Ok((h.joints, last_line))
}

impl Hierarchy {
    fn joint<'a>(
        &mut self,
        n: usize,
        keyword: &[u8],
        toks: impl Iterator<Item = &'a [u8]>,
    ) -> Result<(), MotionError> {
        if self.closed {
            return Err(hier(n, "only one ROOT hierarchy is supported"));
        }
        let parent = match (keyword, self.stack.last()) {
            (b"ROOT", None) if self.joints.is_empty() => None,
            (b"JOINT", Some(Block::Joint(p))) => Some(*p),
            _ => return Err(hier(n, "ROOT or JOINT in the wrong place")),
        };
        let name: Vec<String> = toks.map(text).collect();
        if name.is_empty() {
            return Err(hier(n, "joint without a name"));
        }
        if self.joints.len() >= MAX_JOINTS {
            return Err(hier(n, &format!("more than {MAX_JOINTS} joints")));
        }
        self.joints.push(Joint {
            name: name.join(" "),
            parent,
            offset: [0.0; 3],
            channels: Vec::new(),
            end_site: None,
        });
        self.has_offset.push(false);
        self.pending = Some(Block::Joint(self.joints.len() - 1));
        Ok(())
    }

    fn end_site<'a>(
        &mut self,
        n: usize,
        mut toks: impl Iterator<Item = &'a [u8]>,
    ) -> Result<(), MotionError> {
        if toks.next() != Some(b"Site".as_slice()) {
            return Err(hier(n, "expected End Site"));
        }
        match self.stack.last() {
            Some(Block::Joint(p)) if self.joints[*p].end_site.is_none() => {
                self.pending = Some(Block::EndSite(*p));
                Ok(())
            }
            _ => Err(hier(n, "End Site in the wrong place")),
        }
    }

    fn open(&mut self, n: usize) -> Result<(), MotionError> {
        let Some(b) = self.pending.take() else {
            return Err(hier(n, "unexpected {"));
        };
        if self.stack.len() >= MAX_DEPTH {
            return Err(hier(n, "hierarchy nested too deeply"));
        }
        self.stack.push(b);
        Ok(())
    }

    fn close(&mut self, n: usize) -> Result<(), MotionError> {
        match self.stack.pop() {
            None => return Err(hier(n, "unbalanced }")),
            Some(Block::Joint(j)) if !self.has_offset[j] => {
                return Err(hier(
                    n,
                    &format!("joint {:?} has no OFFSET", self.joints[j].name),
                ))
            }
            Some(Block::EndSite(j)) if self.joints[j].end_site.is_none() => {
                return Err(hier(n, "End Site without OFFSET"))
            }
            _ => {}
        }
        if self.stack.is_empty() {
            self.closed = true;
        }
        Ok(())
    }

    fn offset<'a>(
        &mut self,
        n: usize,
        toks: impl Iterator<Item = &'a [u8]>,
    ) -> Result<(), MotionError> {
        let vals: Vec<&[u8]> = toks.collect();
        if vals.len() != 3 {
            return Err(hier(
                n,
                &format!("OFFSET needs 3 numbers, found {}", vals.len()),
            ));
        }
        let o = [
            number(n, vals[0])?,
            number(n, vals[1])?,
            number(n, vals[2])?,
        ];
        match self.stack.last() {
            Some(Block::Joint(j)) => {
                self.joints[*j].offset = o;
                self.has_offset[*j] = true;
            }
            Some(Block::EndSite(j)) => self.joints[*j].end_site = Some(o),
            None => return Err(hier(n, "OFFSET outside a joint")),
        }
        Ok(())
    }

    fn channels<'a>(
        &mut self,
        n: usize,
        mut toks: impl Iterator<Item = &'a [u8]>,
    ) -> Result<(), MotionError> {
        let Some(Block::Joint(j)) = self.stack.last().copied() else {
            return Err(hier(n, "CHANNELS outside a joint"));
        };
        if !self.joints[j].channels.is_empty() {
            return Err(hier(n, "second CHANNELS line for one joint"));
        }
        let count = toks.next().unwrap_or_default();
        let count: usize = std::str::from_utf8(count)
            .ok()
            .and_then(|s| s.parse().ok())
            .ok_or_else(|| hier(n, "CHANNELS needs a count"))?;
        let names: Vec<&[u8]> = toks.collect();
        if names.len() != count {
            return Err(hier(
                n,
                &format!(
                    "joint {:?}: CHANNELS {count} lists {} channels",
                    self.joints[j].name,
                    names.len()
                ),
            ));
        }
        let mut chans = Vec::with_capacity(count);
        for t in names {
            let c = channel(t).ok_or_else(|| hier(n, &format!("unknown channel {:?}", text(t))))?;
            if chans.contains(&c) {
                return Err(hier(n, &format!("channel {:?} listed twice", text(t))));
            }
            chans.push(c);
        }
        self.joints[j].channels = chans;
        Ok(())
    }
}

/// The tokens of a `Frames:` or `Frame Time:` line.
fn header_tokens(line: &[u8]) -> Vec<&[u8]> {
    line.split(|b| is_space(*b) || *b == b':')
        .filter(|t| !t.is_empty())
        .collect()
}

/// `Frames: N` and `Frame Time: t`, both bounded.
fn read_motion_header(
    lines: &mut Lines<'_>,
    last_line: usize,
) -> Result<(usize, f64), MotionError> {
    let (n, line) = lines
        .next_nonempty()
        .ok_or_else(|| hier(last_line, "missing Frames:"))?;
    let toks = header_tokens(line);
    if toks.first() != Some(&b"Frames".as_slice()) {
        return Err(hier(n, "expected Frames:"));
    }
    let count_tok = toks.get(1).copied().unwrap_or_default();
    let count_str = std::str::from_utf8(count_tok).unwrap_or("");
    if count_str.is_empty() || !count_str.bytes().all(|b| b.is_ascii_digit()) {
        return Err(MotionError::BadNumber {
            line: n,
            token: text(count_tok),
        });
    }
    // All digits: a parse failure can only be overflow, so it is too many frames.
    let declared: u64 = count_str.parse().unwrap_or(u64::MAX);
    if declared > MAX_FRAMES {
        return Err(MotionError::TooManyFrames {
            line: n,
            frames: declared,
            limit: MAX_FRAMES,
        });
    }

    let (n, line) = lines
        .next_nonempty()
        .ok_or_else(|| hier(n, "missing Frame Time:"))?;
    let toks = header_tokens(line);
    if toks.first() != Some(&b"Frame".as_slice()) || toks.get(1) != Some(&b"Time".as_slice()) {
        return Err(hier(n, "expected Frame Time:"));
    }
    let ft_tok = toks.get(2).copied().unwrap_or_default();
    let frame_time = number(n, ft_tok)
        .ok()
        .filter(|t| FRAME_TIME_RANGE.contains(t))
        .ok_or_else(|| MotionError::BadFrameTime {
            line: n,
            value: text(ft_tok),
        })?;
    Ok((declared as usize, frame_time))
}

/// The data rows: exactly `declared` rows of `channel_count` finite numbers.
fn read_frames(
    lines: &mut Lines<'_>,
    declared: usize,
    channel_count: usize,
) -> Result<Vec<f64>, MotionError> {
    // Reserve no more than the remaining text could hold (2 bytes per value at least).
    let cap = declared
        .saturating_mul(channel_count)
        .min(lines.rest.len() / 2 + channel_count);
    let mut values = Vec::with_capacity(cap);
    let mut found = 0usize;
    while let Some((n, line)) = lines.next_nonempty() {
        let before = values.len();
        for t in tokens(line) {
            if values.len() - before == channel_count {
                values.push(0.0); // counted below as one too many
                break;
            }
            values.push(number(n, t)?);
        }
        let got = values.len() - before;
        if got != channel_count {
            let found_count = if got > channel_count {
                tokens(line).count()
            } else {
                got
            };
            return Err(MotionError::ChannelCountMismatch {
                line: n,
                expected: channel_count,
                found: found_count,
            });
        }
        found += 1;
        if found > declared {
            // Keep counting rows for the message, without storing them.
            let mut more = found;
            while lines.next_nonempty().is_some() {
                more += 1;
            }
            return Err(MotionError::FrameCountMismatch {
                declared,
                found: more,
            });
        }
    }
    if found != declared {
        return Err(MotionError::FrameCountMismatch { declared, found });
    }
    if found == 0 {
        return Err(MotionError::NoMotion);
    }
    Ok(values)
}

/// Runs `bvh_anim` on text that already passed our checks and requires the same reading.
fn cross_check_with_bvh_anim(bytes: &[u8], clip: &Clip) -> Result<(), MotionError> {
    let parsed = std::panic::catch_unwind(|| bvh_anim::from_bytes(bytes))
        .map_err(|_| MotionError::ParseFailed("the BVH parser panicked".into()))?
        .map_err(|e| MotionError::ParseFailed(e.to_string()))?;
    let theirs: Vec<_> = parsed.joints().map(|j| j.data().clone()).collect();
    let ours = &clip.skeleton.joints;
    if theirs.len() != ours.len() {
        return Err(MotionError::ParseFailed(format!(
            "{} joints read by the parser, {} by validation",
            theirs.len(),
            ours.len()
        )));
    }
    for (t, o) in theirs.iter().zip(ours) {
        let name = t.name().to_string();
        if name.trim() != o.name || t.channels().len() != o.channels.len() {
            return Err(MotionError::ParseFailed(format!(
                "joint {:?} read differently by the parser ({name:?}, {} channels)",
                o.name,
                t.channels().len()
            )));
        }
    }
    if parsed.num_frames() != clip.frame_count() {
        return Err(MotionError::ParseFailed(format!(
            "{} frames read by the parser, {} by validation",
            parsed.num_frames(),
            clip.frame_count()
        )));
    }
    Ok(())
}
