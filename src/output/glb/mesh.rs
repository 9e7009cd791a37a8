//! A visible body for the skin: one low-poly capsule per bone, in the rest pose, each
//! vertex bound with weight 1 to the joint the bone hangs from.

use glam::DVec3;

/// Segments around a capsule and rings per half-sphere cap.
const SEGMENTS: usize = 8;
const CAP_RINGS: usize = 2;
/// Bones shorter than this (metres) get no capsule: zero-length helper joints.
const MIN_BONE_M: f64 = 1e-4;

/// Skinned triangle mesh data, ready for accessors.
#[derive(Debug, Default, Clone)]
pub struct SkinnedMesh {
    pub positions: Vec<[f32; 3]>,
    pub normals: Vec<[f32; 3]>,
    pub joints: Vec<[u16; 4]>,
    pub weights: Vec<[f32; 4]>,
    pub indices: Vec<u32>,
}

/// A bone of the rest pose: from `a` to `b` (metres, world), moved by `joint`.
#[derive(Debug, Clone, Copy)]
pub struct Bone {
    pub a: DVec3,
    pub b: DVec3,
    pub joint: usize,
}

/// Capsule radius for a bone of `length` metres: thick enough to see, thin enough not to
/// swallow short bones.
fn radius(length: f64) -> f64 {
    (0.2 * length).clamp(0.006, 0.05)
}

/// Two unit vectors perpendicular to `u` and to each other.
fn basis(u: DVec3) -> (DVec3, DVec3) {
    let helper = if u.x.abs() < 0.9 { DVec3::X } else { DVec3::Y };
    let v = u.cross(helper).normalize();
    (v, u.cross(v))
}

/// The mesh for `bones`; when no bone is long enough, one small sphere at `fallback`
/// (a glTF primitive needs vertices).
pub fn capsules(bones: &[Bone], fallback: (DVec3, usize)) -> SkinnedMesh {
    let mut mesh = SkinnedMesh::default();
    for bone in bones {
        let length = bone.a.distance(bone.b);
        if length >= MIN_BONE_M {
            add_capsule(&mut mesh, bone.a, bone.b, radius(length), bone.joint);
        }
    }
    if mesh.positions.is_empty() {
        let (p, joint) = fallback;
        add_capsule(&mut mesh, p, p, 0.05, joint);
    }
    mesh
}

fn add_capsule(mesh: &mut SkinnedMesh, a: DVec3, b: DVec3, r: f64, joint: usize) {
    let axis = b - a;
    let u = if axis.length() > 0.0 {
        axis.normalize()
    } else {
        DVec3::Y
    };
    let (v, w) = basis(u);
    let base = mesh.positions.len() as u32;
    let mut push = |p: DVec3, centre: DVec3| {
        let n = (p - centre).normalize_or(u);
        mesh.positions.push(p.as_vec3().to_array());
        mesh.normals.push(n.as_vec3().to_array());
        mesh.joints.push([joint as u16, 0, 0, 0]);
        mesh.weights.push([1.0, 0.0, 0.0, 0.0]);
    };
    // Pole of cap a, its rings out to the equator, then cap b's rings back to its pole.
    push(a - u * r, a);
    let ring_angle = |k: usize| k as f64 * std::f64::consts::FRAC_PI_2 / CAP_RINGS as f64;
    let around = |s: usize| {
        let t = s as f64 * std::f64::consts::TAU / SEGMENTS as f64;
        v * t.cos() + w * t.sin()
    };
    for k in 1..=CAP_RINGS {
        let phi = ring_angle(k);
        for s in 0..SEGMENTS {
            push(a + (-u * phi.cos() + around(s) * phi.sin()) * r, a);
        }
    }
    for k in (1..=CAP_RINGS).rev() {
        let phi = ring_angle(k);
        for s in 0..SEGMENTS {
            push(b + (u * phi.cos() + around(s) * phi.sin()) * r, b);
        }
    }
    push(b + u * r, b);

    let rings = 2 * CAP_RINGS;
    let ring = |k: usize, s: usize| base + 1 + (k * SEGMENTS + s % SEGMENTS) as u32;
    let top = base + 1 + (rings * SEGMENTS) as u32;
    let mut tris: Vec<[u32; 3]> = Vec::with_capacity(2 * SEGMENTS * rings);
    for s in 0..SEGMENTS {
        tris.push([base, ring(0, s + 1), ring(0, s)]);
        for k in 0..rings - 1 {
            let (p, q) = (ring(k, s), ring(k, s + 1));
            let (p2, q2) = (ring(k + 1, s), ring(k + 1, s + 1));
            tris.push([p, q, q2]);
            tris.push([p, q2, p2]);
        }
        tris.push([ring(rings - 1, s), ring(rings - 1, s + 1), top]);
    }
    // Counter-clockwise seen from outside, whatever the basis' handedness.
    for t in &mut tris {
        let p = |i: u32| DVec3::from(mesh.positions[i as usize].map(f64::from));
        let n = |i: u32| DVec3::from(mesh.normals[i as usize].map(f64::from));
        let face = (p(t[1]) - p(t[0])).cross(p(t[2]) - p(t[0]));
        if face.dot(n(t[0]) + n(t[1]) + n(t[2])) < 0.0 {
            t.swap(1, 2);
        }
    }
    mesh.indices.extend(tris.into_iter().flatten());
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_capsule_is_closed_outward_and_bound_to_its_joint() {
        let bone = Bone {
            a: DVec3::ZERO,
            b: DVec3::new(0.0, 0.4, 0.0),
            joint: 3,
        };
        let m = capsules(&[bone], (DVec3::ZERO, 0));
        assert_eq!(m.positions.len(), 2 + 2 * CAP_RINGS * SEGMENTS);
        assert!(m.joints.iter().all(|j| j[0] == 3));
        // Closed surface: every edge is shared by exactly two triangles.
        let mut edges = std::collections::HashMap::new();
        for t in m.indices.chunks(3) {
            for (x, y) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
                *edges.entry((x.min(y), x.max(y))).or_insert(0) += 1;
            }
        }
        assert!(edges.values().all(|&c| c == 2), "{edges:?}");
        // Outward: the signed volume is positive and close to the capsule's.
        let p = |i: u32| DVec3::from(m.positions[i as usize].map(f64::from));
        let volume: f64 = m
            .indices
            .chunks(3)
            .map(|t| p(t[0]).dot(p(t[1]).cross(p(t[2]))) / 6.0)
            .sum();
        let r = radius(0.4);
        let exact =
            std::f64::consts::PI * r * r * 0.4 + 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
        assert!(
            volume > 0.5 * exact && volume < exact,
            "{volume} vs {exact}"
        );
    }

    #[test]
    fn no_long_bone_gives_one_sphere_at_the_fallback() {
        let tiny = Bone {
            a: DVec3::ONE,
            b: DVec3::ONE,
            joint: 1,
        };
        let m = capsules(&[tiny], (DVec3::new(0.0, 1.0, 0.0), 2));
        assert!(!m.positions.is_empty());
        assert!(m.joints.iter().all(|j| j[0] == 2));
    }
}
