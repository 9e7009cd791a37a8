//! Binary glTF 2.0 (`.glb`) through `gltf-json`: the skeleton as a node hierarchy with a
//! skin over a capsule mesh, and the dance as one animation: the root's translation and
//! every joint's rotation as quaternions, linear interpolation, times in seconds. Metres,
//! +Y up, +Z forward, as glTF requires (and as the library's skeleton already is).

mod animation;
mod buffers;
pub mod mesh;

use glam::{DMat4, DQuat, DVec3};
use gltf::json;
use json::validation::Checked::Valid;

use super::{Figure, Timeline};
use crate::synthesis::Dance;
use buffers::Builder;

/// World transforms of the rest pose, metres: one per joint, then the End Sites.
struct Rest {
    joint_positions: Vec<DVec3>,
    joint_rotations: Vec<DQuat>,
}

fn rest_pose(figure: &Figure) -> Rest {
    let skel = &figure.skeleton;
    let mut pos: Vec<DVec3> = Vec::with_capacity(skel.joints.len());
    let mut rot: Vec<DQuat> = Vec::with_capacity(skel.joints.len());
    for (j, joint) in skel.joints.iter().enumerate() {
        let t = DVec3::from(joint.offset) * figure.unit_m;
        let (p, q) = match joint.parent {
            None => (t, figure.rest[j]),
            Some(pi) => (pos[pi] + rot[pi] * t, rot[pi] * figure.rest[j]),
        };
        pos.push(p);
        rot.push(q.normalize());
    }
    Rest {
        joint_positions: pos,
        joint_rotations: rot,
    }
}

fn bones(figure: &Figure, rest: &Rest) -> Vec<mesh::Bone> {
    let skel = &figure.skeleton;
    let mut out = Vec::new();
    for (j, joint) in skel.joints.iter().enumerate() {
        if let Some(p) = joint.parent {
            out.push(mesh::Bone {
                a: rest.joint_positions[p],
                b: rest.joint_positions[j],
                joint: p,
            });
        }
        if let Some(e) = joint.end_site {
            let tip = rest.joint_positions[j]
                + rest.joint_rotations[j] * (DVec3::from(e) * figure.unit_m);
            out.push(mesh::Bone {
                a: rest.joint_positions[j],
                b: tip,
                joint: j,
            });
        }
    }
    out
}

fn f32x3(v: DVec3) -> [f32; 3] {
    v.as_vec3().to_array()
}

fn f32x4(q: DQuat) -> [f32; 4] {
    let q = q.normalize();
    [q.x as f32, q.y as f32, q.z as f32, q.w as f32]
}

/// The joint nodes, children linked; returns their indices (node `i` is joint `i`).
fn joint_nodes(b: &mut Builder, figure: &Figure) -> Vec<json::Index<json::Node>> {
    let skel = &figure.skeleton;
    let mut children: Vec<Vec<json::Index<json::Node>>> = vec![Vec::new(); skel.joints.len()];
    for (i, j) in skel.joints.iter().enumerate() {
        if let Some(p) = j.parent {
            children[p].push(json::Index::new(i as u32));
        }
    }
    skel.joints
        .iter()
        .zip(children)
        .enumerate()
        .map(|(i, (joint, kids))| {
            let rest = figure.rest[i];
            b.root.push(json::Node {
                name: Some(joint.name.clone()),
                translation: Some(f32x3(DVec3::from(joint.offset) * figure.unit_m)),
                rotation: (!rest.abs_diff_eq(DQuat::IDENTITY, 1e-12))
                    .then(|| json::scene::UnitQuaternion(f32x4(rest))),
                children: (!kids.is_empty()).then_some(kids),
                ..Default::default()
            })
        })
        .collect()
}

/// The capsule mesh, its skin, and the node carrying both.
fn skinned_mesh(
    b: &mut Builder,
    figure: &Figure,
    joints: &[json::Index<json::Node>],
) -> json::Index<json::Node> {
    let rest = rest_pose(figure);
    let root = figure
        .skeleton
        .joints
        .iter()
        .position(|j| j.parent.is_none())
        .unwrap_or(0);
    let m = mesh::capsules(
        &bones(figure, &rest),
        (
            rest.joint_positions.get(root).copied().unwrap_or_default(),
            root,
        ),
    );
    let positions = b.vec3_attribute(&m.positions, true);
    let normals = b.vec3_attribute(&m.normals, false);
    let joint_ids = b.joints_attribute(&m.joints);
    let weights = b.weights_attribute(&m.weights);
    let indices = b.indices(&m.indices);
    let material = b.root.push(json::Material {
        name: Some("body".into()),
        pbr_metallic_roughness: json::material::PbrMetallicRoughness {
            base_color_factor: json::material::PbrBaseColorFactor([0.75, 0.72, 0.68, 1.0]),
            metallic_factor: json::material::StrengthFactor(0.0),
            roughness_factor: json::material::StrengthFactor(0.8),
            ..Default::default()
        },
        ..Default::default()
    });
    let attributes = [
        (json::mesh::Semantic::Positions, positions),
        (json::mesh::Semantic::Normals, normals),
        (json::mesh::Semantic::Joints(0), joint_ids),
        (json::mesh::Semantic::Weights(0), weights),
    ]
    .into_iter()
    .map(|(s, a)| (Valid(s), a))
    .collect();
    let mesh = b.root.push(json::Mesh {
        name: Some("capsules".into()),
        primitives: vec![json::mesh::Primitive {
            attributes,
            indices: Some(indices),
            material: Some(material),
            mode: Valid(json::mesh::Mode::Triangles),
            extensions: None,
            extras: Default::default(),
            targets: None,
        }],
        extensions: None,
        extras: Default::default(),
        weights: None,
    });
    // Column-major inverse of each joint's rest world matrix.
    let ibm: Vec<[f32; 16]> = rest
        .joint_positions
        .iter()
        .zip(&rest.joint_rotations)
        .map(|(p, q)| {
            DMat4::from_rotation_translation(*q, *p)
                .inverse()
                .as_mat4()
                .to_cols_array()
        })
        .collect();
    let ibm = b.matrices(&ibm);
    let skin = b.root.push(json::Skin {
        name: Some("skeleton".into()),
        inverse_bind_matrices: Some(ibm),
        joints: joints.to_vec(),
        skeleton: joints.get(root).copied(),
        extensions: None,
        extras: Default::default(),
    });
    b.root.push(json::Node {
        name: Some("body".into()),
        mesh: Some(mesh),
        skin: Some(skin),
        ..Default::default()
    })
}

/// The `.glb` file of `dance` on `figure`.
pub fn write_glb(figure: &Figure, dance: &Dance, timeline: &Timeline<'_>) -> Vec<u8> {
    let mut b = Builder::new();
    let joints = joint_nodes(&mut b, figure);
    let body = skinned_mesh(&mut b, figure, &joints);
    animation::add(&mut b, figure, dance, timeline, &joints);
    let roots: Vec<_> = figure
        .skeleton
        .joints
        .iter()
        .zip(&joints)
        .filter(|(j, _)| j.parent.is_none())
        .map(|(_, n)| *n)
        .chain(std::iter::once(body))
        .collect();
    let scene = b.root.push(json::Scene {
        name: Some("dance".into()),
        nodes: roots,
        extensions: None,
        extras: Default::default(),
    });
    b.root.scene = Some(scene);
    b.root.asset = json::Asset {
        generator: Some(format!("dancegraph {}", env!("CARGO_PKG_VERSION"))),
        ..Default::default()
    };
    b.finish()
}
