//! A clip as a library keeps it: retargeted onto the library skeleton, glitches repaired,
//! with its motion beats and accents.

use super::Accent;

#[derive(Debug, Clone)]
pub struct StoredClip {
    pub id: i64,
    pub name: String,
    pub style: Option<String>,
    pub fps: f64,
    pub frame_count: usize,
    pub channel_count: usize,
    /// `frame_count * channel_count` channel values (file units, degrees), frame-major.
    pub values: Vec<f64>,
    /// Motion beats, in frames.
    pub beat_frames: Vec<f64>,
    /// Speed minima of the whole body, in frames (`motion::accents`).
    pub accents: Vec<Accent>,
    pub tempo_bpm: f64,
}

impl StoredClip {
    pub fn frame(&self, i: usize) -> &[f64] {
        &self.values[i * self.channel_count..(i + 1) * self.channel_count]
    }
}
