//! The dance as one glTF animation: per joint a rotation channel (and a translation
//! channel for the root and any joint whose translation moves), linear interpolation,
//! keys at the dance's frame times plus one at the song's end.

use gltf::json;
use json::validation::Checked::Valid;

use super::{f32x3, f32x4, Builder};
use crate::motion::rotation::rotation_axis;
use crate::output::json::continuous;
use crate::output::{Figure, Poses, Timeline};
use crate::synthesis::Dance;

/// A channel whose every key is within this of the first is written with two keys.
const CONSTANT_EPS: f32 = 1e-7;

/// A key track of one node property.
struct Track<const N: usize> {
    node: usize,
    keys: Vec<[f32; N]>,
}

impl<const N: usize> Track<N> {
    fn is_constant(&self) -> bool {
        let first = self.keys.first().copied().unwrap_or([0.0; N]);
        self.keys.iter().all(|k| {
            k.iter()
                .zip(&first)
                .all(|(a, b)| (a - b).abs() <= CONSTANT_EPS)
        })
    }
}

/// Rotation tracks of the joints that have rotation channels, translation tracks of the
/// root and of joints whose translation changes.
fn tracks(figure: &Figure, dance: &Dance) -> (Vec<Track<4>>, Vec<Track<3>>) {
    let skel = &figure.skeleton;
    let frames = dance.frame_count();
    let rotating: Vec<usize> = (0..skel.joints.len())
        .filter(|&j| {
            skel.joints[j]
                .channels
                .iter()
                .any(|c| rotation_axis(*c).is_some())
        })
        .collect();
    let mut rotations: Vec<Track<4>> = rotating
        .iter()
        .map(|&node| Track {
            node,
            keys: Vec::with_capacity(frames + 1),
        })
        .collect();
    let mut translations: Vec<Track<3>> = (0..skel.joints.len())
        .map(|node| Track {
            node,
            keys: Vec::with_capacity(frames + 1),
        })
        .collect();
    let mut previous = vec![None; skel.joints.len()];
    let mut poses = Poses::new(figure, dance);
    while let Some(p) = poses.next_pose() {
        for track in &mut rotations {
            let q = continuous(p.local_rotations[track.node], previous[track.node]);
            previous[track.node] = Some(q);
            track.keys.push(f32x4(q));
        }
        for track in &mut translations {
            track.keys.push(f32x3(p.local_translations[track.node]));
        }
    }
    translations.retain(|t| skel.joints[t.node].parent.is_none() || !t.is_constant());
    (rotations, translations)
}

/// Adds the animation `dance` to the document.
pub fn add(
    b: &mut Builder,
    figure: &Figure,
    dance: &Dance,
    timeline: &Timeline<'_>,
    nodes: &[json::Index<json::Node>],
) {
    let frames = dance.frame_count();
    if frames == 0 {
        return;
    }
    let (mut rotations, mut translations) = tracks(figure, dance);
    let mut times: Vec<f32> = (0..frames).map(|i| (i as f64 / dance.fps) as f32).collect();
    // The last frame falls up to one frame period before the song ends: hold it until
    // the end so the animation lasts exactly as long as the song.
    let last = (frames - 1) as f64 / dance.fps;
    if timeline.duration_s > last + 1e-3 {
        times.push(timeline.duration_s as f32);
        for t in &mut rotations {
            t.keys.push(*t.keys.last().expect("one key per frame"));
        }
        for t in &mut translations {
            t.keys.push(*t.keys.last().expect("one key per frame"));
        }
    }
    let end = *times.last().expect("at least one frame");
    let all_times = b.times(&times);
    let mut two_times = None;
    let mut samplers = Vec::new();
    let mut channels = Vec::new();
    let mut channel =
        |b: &mut Builder,
         node: usize,
         property: json::animation::Property,
         constant: bool,
         output: &dyn Fn(&mut Builder) -> json::Index<json::Accessor>| {
            let input = if constant && end > 0.0 {
                *two_times.get_or_insert_with(|| b.times(&[0.0, end]))
            } else {
                all_times
            };
            samplers.push(json::animation::Sampler {
                input,
                interpolation: Valid(json::animation::Interpolation::Linear),
                output: output(b),
                extensions: None,
                extras: Default::default(),
            });
            channels.push(json::animation::Channel {
                sampler: json::Index::new(samplers.len() as u32 - 1),
                target: json::animation::Target {
                    node: nodes[node],
                    path: Valid(property),
                    extensions: None,
                    extras: Default::default(),
                },
                extensions: None,
                extras: Default::default(),
            });
        };
    use json::animation::Property;
    for t in &translations {
        let constant = t.is_constant() && end > 0.0;
        let keys = held(&t.keys, constant);
        channel(b, t.node, Property::Translation, constant, &|b| {
            b.vec3_output(&keys)
        });
    }
    for t in &rotations {
        let constant = t.is_constant() && end > 0.0;
        let keys = held(&t.keys, constant);
        channel(b, t.node, Property::Rotation, constant, &|b| {
            b.vec4_output(&keys)
        });
    }
    b.root.push(json::Animation {
        name: Some("dance".into()),
        channels,
        samplers,
        extensions: None,
        extras: Default::default(),
    });
}

/// A channel's keys: all of them, or for a constant channel its first key twice (for the
/// song's start and end).
fn held<T: Copy>(keys: &[T], constant: bool) -> std::borrow::Cow<'_, [T]> {
    if constant {
        vec![keys[0]; 2].into()
    } else {
        keys.into()
    }
}
