//! Reading a rig: a BVH hierarchy (its bare offsets are the rest pose) or a glTF skin (its
//! joint nodes' transforms are the rest pose, metres by the glTF spec).

use std::collections::HashMap;

use glam::{DMat4, DQuat, DVec3};

use super::{RigError, Role};
use crate::motion::rotation::{position_axis, rotation_axis};
use crate::motion::{Channel, Joint, Skeleton};

/// Largest rig accepted: the BVH parser's own joint limit applies to glTF too.
pub const MAX_JOINTS: usize = crate::motion::bvh::MAX_JOINTS;

/// A parsed rig before roles are assigned.
#[derive(Debug, Clone)]
pub struct Loaded {
    pub skeleton: Skeleton,
    pub rest: Vec<DQuat>,
    /// Metres per unit when the format says (glTF).
    pub unit_m: Option<f64>,
    pub format: &'static str,
}

pub fn load(bytes: &[u8]) -> Result<Loaded, RigError> {
    let text_start = bytes
        .strip_prefix(b"\xEF\xBB\xBF")
        .unwrap_or(bytes)
        .iter()
        .position(|b| !b.is_ascii_whitespace())
        .map(|i| &bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes)[i..])
        .unwrap_or_default();
    if bytes.starts_with(&[0x1f, 0x8b]) || text_start.starts_with(b"HIERARCHY") {
        let clip = crate::motion::parse_bvh(bytes)?;
        let n = clip.skeleton.joints.len();
        return Ok(Loaded {
            skeleton: clip.skeleton,
            rest: vec![DQuat::IDENTITY; n],
            unit_m: None,
            format: "bvh",
        });
    }
    if bytes.starts_with(b"glTF") || text_start.starts_with(b"{") {
        return load_gltf(bytes);
    }
    Err(RigError::UnknownFormat)
}

fn gltf_error(e: impl std::fmt::Display) -> RigError {
    RigError::Gltf(e.to_string())
}

/// Translation and rotation of a matrix whose scale must be 1 (`what` names it).
fn rigid(m: DMat4, what: &str) -> Result<(DVec3, DQuat), RigError> {
    let (scale, rotation, translation) = m.to_scale_rotation_translation();
    if (scale - DVec3::ONE).abs().max_element() > 1e-3 {
        return Err(RigError::Gltf(format!(
            "{what} is scaled by {scale:?}: only the nodes above the skeleton may scale it"
        )));
    }
    Ok((translation, rotation.normalize()))
}

/// The glTF node forest: each node's parent and local matrix, world matrices on demand.
struct NodeForest {
    parent: Vec<Option<usize>>,
    local: Vec<DMat4>,
    world: Vec<Option<DMat4>>,
}

impl NodeForest {
    fn new(doc: &gltf::Gltf) -> NodeForest {
        let count = doc.nodes().len();
        let mut parent: Vec<Option<usize>> = vec![None; count];
        for n in doc.nodes() {
            for c in n.children() {
                parent[c.index()] = Some(n.index());
            }
        }
        let local = doc
            .nodes()
            .map(|n| glam::Mat4::from_cols_array_2d(&n.transform().matrix()).as_dmat4())
            .collect();
        NodeForest {
            parent,
            local,
            world: vec![None; count],
        }
    }

    /// World matrix of node `i`, parents first (a glTF node graph is a forest, so this
    /// ends; a file whose parents loop is refused).
    fn world(&mut self, i: usize) -> Result<DMat4, RigError> {
        self.world_at(i, 0)
    }

    fn world_at(&mut self, i: usize, depth: usize) -> Result<DMat4, RigError> {
        if let Some(m) = self.world[i] {
            return Ok(m);
        }
        if depth > self.parent.len() {
            return Err(RigError::Gltf("the node hierarchy has a cycle".into()));
        }
        let m = match self.parent[i] {
            Some(p) => self.world_at(p, depth + 1)? * self.local[i],
            None => self.local[i],
        };
        self.world[i] = Some(m);
        Ok(m)
    }
}

/// The skin's joint nodes in skeleton order (depth-first from its one root, children in
/// node order, so parents come first), each with its nearest ancestor that is a joint too.
fn skin_joints(
    doc: &gltf::Gltf,
    parent: &[Option<usize>],
) -> Result<Vec<(usize, Option<usize>)>, RigError> {
    let skin = doc.skins().next().ok_or_else(|| {
        RigError::Gltf("the file has no skin: export the character with its armature".into())
    })?;
    let joints: Vec<usize> = skin.joints().map(|n| n.index()).collect();
    if joints.is_empty() || joints.len() > MAX_JOINTS {
        return Err(RigError::Gltf(format!(
            "the skin has {} joints (1 to {MAX_JOINTS} accepted)",
            joints.len()
        )));
    }
    let joint_parent = |i: usize| {
        let mut at = parent[i];
        while let Some(p) = at {
            if joints.contains(&p) {
                return Some(p);
            }
            at = parent[p];
        }
        None
    };
    let roots: Vec<usize> = joints
        .iter()
        .copied()
        .filter(|&j| joint_parent(j).is_none())
        .collect();
    let [root] = roots[..] else {
        return Err(RigError::Gltf(format!(
            "the skin's joints form {} separate trees; one skeleton is needed",
            roots.len()
        )));
    };
    let mut order = Vec::with_capacity(joints.len());
    let mut stack = vec![root];
    while let Some(j) = stack.pop() {
        order.push((j, joint_parent(j)));
        let mut kids: Vec<usize> = joints
            .iter()
            .copied()
            .filter(|&c| joint_parent(c) == Some(j))
            .collect();
        kids.reverse();
        stack.extend(kids);
    }
    Ok(order)
}

/// BVH-style channels: the root moves and turns, every other joint turns.
fn rig_channels(is_root: bool) -> Vec<Channel> {
    let rotations = [Channel::Zrotation, Channel::Xrotation, Channel::Yrotation];
    if is_root {
        [Channel::Xposition, Channel::Yposition, Channel::Zposition]
            .into_iter()
            .chain(rotations)
            .collect()
    } else {
        rotations.to_vec()
    }
}

fn load_gltf(bytes: &[u8]) -> Result<Loaded, RigError> {
    let doc = gltf::Gltf::from_slice(bytes).map_err(gltf_error)?;
    let nodes: Vec<gltf::Node> = doc.nodes().collect();
    let mut forest = NodeForest::new(&doc);
    let order = skin_joints(&doc, &forest.parent)?;
    let index_of: HashMap<usize, usize> = order
        .iter()
        .enumerate()
        .map(|(k, &(n, _))| (n, k))
        .collect();
    let root = order[0].0;
    let root_world = forest.world(root)?;
    let (scale, root_rotation, root_translation) = root_world.to_scale_rotation_translation();
    if !(scale.min_element() > 0.0 && scale.max_element() / scale.min_element() < 1.001) {
        return Err(RigError::Gltf(format!(
            "the skeleton is scaled unevenly ({scale:?})"
        )));
    }
    let unit_m = scale.x;
    let mut out_joints = Vec::with_capacity(order.len());
    let mut rest = Vec::with_capacity(order.len());
    for &(n, joint_parent) in &order {
        let name = nodes[n]
            .name()
            .map(str::to_string)
            .unwrap_or_else(|| format!("joint{n}"));
        let (offset, rotation, parent_index) = match joint_parent {
            None => (root_translation / unit_m, root_rotation.normalize(), None),
            Some(p) => {
                let rel = forest.world(p)?.inverse() * forest.world(n)?;
                let (t, q) = rigid(rel, &format!("joint `{name}`"))?;
                (t, q, Some(index_of[&p]))
            }
        };
        out_joints.push(Joint {
            name,
            parent: parent_index,
            offset: offset.to_array(),
            channels: rig_channels(parent_index.is_none()),
            end_site: None,
        });
        rest.push(rotation);
    }
    if out_joints
        .iter()
        .any(|j| j.offset.iter().any(|v| !v.is_finite()))
    {
        return Err(RigError::Gltf("a joint transform is not finite".into()));
    }
    Ok(Loaded {
        skeleton: Skeleton { joints: out_joints },
        rest,
        unit_m: Some(unit_m),
        format: "gltf",
    })
}

/// Gives the root three position channels and every joint that rotates (or has a role)
/// three rotation channels, so any retargeted pose can be written exactly.
pub fn complete_channels(skel: &mut Skeleton, roles: &[Option<Role>]) {
    for (j, joint) in skel.joints.iter_mut().enumerate() {
        let positions = joint
            .channels
            .iter()
            .filter(|c| position_axis(**c).is_some())
            .count();
        if joint.parent.is_none() && positions < 3 {
            joint.channels.retain(|c| position_axis(*c).is_none());
            let mut full = vec![Channel::Xposition, Channel::Yposition, Channel::Zposition];
            full.append(&mut joint.channels);
            joint.channels = full;
        }
        let axes: Vec<usize> = joint
            .channels
            .iter()
            .filter_map(|c| rotation_axis(*c))
            .collect();
        let needs = !axes.is_empty() || roles[j].is_some() || joint.parent.is_none();
        if needs && axes.len() < 3 {
            for (axis, c) in [
                (2, Channel::Zrotation),
                (0, Channel::Xrotation),
                (1, Channel::Yrotation),
            ] {
                if !axes.contains(&axis) {
                    joint.channels.push(c);
                }
            }
        }
    }
}

fn bone_length(skel: &Skeleton, roles: &[Option<Role>], a: Role, b: Role) -> Option<f64> {
    let find = |r: Role| roles.iter().position(|x| *x == Some(r));
    let (ja, jb) = (find(a)?, find(b)?);
    let pts = crate::motion::fk::rest_points(skel);
    Some(pts[ja].distance(pts[jb]))
}

/// Thigh plus shin, averaged over both legs, in skeleton units (0 if unmapped). The rest
/// pose's rotations do not change bone lengths, so the bare offsets serve for any rig.
pub fn leg_length_units(skel: &Skeleton, roles: &[Option<Role>]) -> f64 {
    let side = |hip, knee, ankle| {
        Some(bone_length(skel, roles, hip, knee)? + bone_length(skel, roles, knee, ankle)?)
    };
    let legs: Vec<f64> = [
        side(Role::LeftHip, Role::LeftKnee, Role::LeftAnkle),
        side(Role::RightHip, Role::RightKnee, Role::RightAnkle),
    ]
    .into_iter()
    .flatten()
    .collect();
    if legs.is_empty() {
        0.0
    } else {
        legs.iter().sum::<f64>() / legs.len() as f64
    }
}

/// Thigh and shank are 0.245 and 0.246 of stature (Drillis & Contini 1966).
pub const LEG_FRACTION_OF_HEIGHT: f64 = 0.491;

/// Standing height in skeleton units, from the legs.
pub fn leg_height_units(skel: &Skeleton, roles: &[Option<Role>]) -> f64 {
    leg_length_units(skel, roles) / LEG_FRACTION_OF_HEIGHT
}

/// Metres per unit of a BVH rig: CMU's ASF unit for CMU conversions, else whichever of
/// millimetres, centimetres or metres gives a human height (1–2.5 m), else the unit
/// that makes the body 1.7 m tall.
pub fn guess_unit_m(skel: &Skeleton, roles: &[Option<Role>]) -> f64 {
    let h = leg_height_units(skel, roles);
    if let Some(u) = crate::motion::units::known_unit_m(skel, h).filter(|u| *u != 0.01) {
        return u;
    }
    for unit in [0.001, 0.01, 1.0] {
        if (1.0..=2.5).contains(&(h * unit)) {
            return unit;
        }
    }
    if h > 0.0 {
        crate::motion::units::STANDARD_HEIGHT_M / h
    } else {
        1.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn channels_are_completed_where_rotation_is_needed() {
        let mut skel = Skeleton {
            joints: vec![
                Joint {
                    name: "hip".into(),
                    parent: None,
                    offset: [0.0; 3],
                    channels: vec![Channel::Yposition, Channel::Yrotation],
                    end_site: None,
                },
                Joint {
                    name: "tail".into(),
                    parent: Some(0),
                    offset: [0.0, 1.0, 0.0],
                    channels: vec![],
                    end_site: None,
                },
                Joint {
                    name: "knee".into(),
                    parent: Some(0),
                    offset: [0.0, -1.0, 0.0],
                    channels: vec![],
                    end_site: None,
                },
            ],
        };
        complete_channels(&mut skel, &[Some(Role::Pelvis), None, Some(Role::LeftKnee)]);
        use Channel::*;
        assert_eq!(
            skel.joints[0].channels,
            vec![Xposition, Yposition, Zposition, Yrotation, Zrotation, Xrotation]
        );
        assert!(
            skel.joints[1].channels.is_empty(),
            "a joint without a role stays still"
        );
        assert_eq!(
            skel.joints[2].channels,
            vec![Zrotation, Xrotation, Yrotation]
        );
    }

    #[test]
    fn neither_bvh_nor_gltf_is_refused() {
        assert!(matches!(
            load(b"PK\x03\x04zip"),
            Err(RigError::UnknownFormat)
        ));
        assert!(matches!(load(b"{\"asset\": 1}"), Err(RigError::Gltf(_))));
    }
}
