//! Which joint of a skeleton plays which part of the body: SMPL's 24 joints as the common
//! vocabulary, name presets for the usual conventions (CMU, Mixamo, SMPL, Unreal's
//! mannequin, DAZ/Poser), an explicit mapping for anything else, and the spine and neck
//! found along the hierarchy when a preset does not name them.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::motion::Skeleton;

/// A body part, named as in SMPL. `*_shoulder` is the upper arm's root (SMPL's
/// convention), `*_collar` the clavicle, `*_foot` the toe joint, `*_hand` the knuckles.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Role {
    Pelvis,
    LeftHip,
    RightHip,
    Spine1,
    LeftKnee,
    RightKnee,
    Spine2,
    LeftAnkle,
    RightAnkle,
    Spine3,
    LeftFoot,
    RightFoot,
    Neck,
    LeftCollar,
    RightCollar,
    Head,
    LeftShoulder,
    RightShoulder,
    LeftElbow,
    RightElbow,
    LeftWrist,
    RightWrist,
    LeftHand,
    RightHand,
}

impl Role {
    pub const ALL: [Role; 24] = [
        Role::Pelvis,
        Role::LeftHip,
        Role::RightHip,
        Role::Spine1,
        Role::LeftKnee,
        Role::RightKnee,
        Role::Spine2,
        Role::LeftAnkle,
        Role::RightAnkle,
        Role::Spine3,
        Role::LeftFoot,
        Role::RightFoot,
        Role::Neck,
        Role::LeftCollar,
        Role::RightCollar,
        Role::Head,
        Role::LeftShoulder,
        Role::RightShoulder,
        Role::LeftElbow,
        Role::RightElbow,
        Role::LeftWrist,
        Role::RightWrist,
        Role::LeftHand,
        Role::RightHand,
    ];

    /// Roles every rig must have: the legs carry the root's scale and the feet.
    pub const REQUIRED: [Role; 7] = [
        Role::Pelvis,
        Role::LeftHip,
        Role::RightHip,
        Role::LeftKnee,
        Role::RightKnee,
        Role::LeftAnkle,
        Role::RightAnkle,
    ];

    pub fn name(self) -> String {
        serde_json::to_value(self)
            .ok()
            .and_then(|v| v.as_str().map(str::to_string))
            .unwrap_or_default()
    }

    pub fn parse(name: &str) -> Option<Role> {
        serde_json::from_value(serde_json::Value::String(name.trim().to_ascii_lowercase())).ok()
    }

    /// Which side of the body, for pairing left and right.
    pub fn side(self) -> Side {
        let n = self.name();
        if n.starts_with("left_") {
            Side::Left
        } else if n.starts_with("right_") {
            Side::Right
        } else {
            Side::Middle
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    Left,
    Right,
    Middle,
}

/// Chains from the body's centre outwards: each mapped role must lie below the mapped
/// roles before it in its chain.
const CHAINS: &[&[Role]] = &[
    &[
        Role::Pelvis,
        Role::LeftHip,
        Role::LeftKnee,
        Role::LeftAnkle,
        Role::LeftFoot,
    ],
    &[
        Role::Pelvis,
        Role::RightHip,
        Role::RightKnee,
        Role::RightAnkle,
        Role::RightFoot,
    ],
    &[
        Role::Pelvis,
        Role::Spine1,
        Role::Spine2,
        Role::Spine3,
        Role::Neck,
        Role::Head,
    ],
    &[
        Role::Spine3,
        Role::LeftCollar,
        Role::LeftShoulder,
        Role::LeftElbow,
        Role::LeftWrist,
        Role::LeftHand,
    ],
    &[
        Role::Spine3,
        Role::RightCollar,
        Role::RightShoulder,
        Role::RightElbow,
        Role::RightWrist,
        Role::RightHand,
    ],
];

/// A naming convention.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Preset {
    Cmu,
    Mixamo,
    Smpl,
    Unreal,
    Daz,
}

type Table = &'static [(Role, &'static [&'static str])];

/// CMU's ASF conversions and Mixamo share their limb names (Mixamo adds `mixamorig:`).
const CMU: Table = &[
    (Role::Pelvis, &["hips"]),
    (Role::LeftHip, &["leftupleg"]),
    (Role::RightHip, &["rightupleg"]),
    (Role::LeftKnee, &["leftleg"]),
    (Role::RightKnee, &["rightleg"]),
    (Role::LeftAnkle, &["leftfoot"]),
    (Role::RightAnkle, &["rightfoot"]),
    (Role::LeftFoot, &["lefttoebase"]),
    (Role::RightFoot, &["righttoebase"]),
    (Role::Head, &["head"]),
    (Role::LeftCollar, &["leftshoulder"]),
    (Role::RightCollar, &["rightshoulder"]),
    (Role::LeftShoulder, &["leftarm"]),
    (Role::RightShoulder, &["rightarm"]),
    (Role::LeftElbow, &["leftforearm"]),
    (Role::RightElbow, &["rightforearm"]),
    (Role::LeftWrist, &["lefthand"]),
    (Role::RightWrist, &["righthand"]),
    (Role::LeftHand, &["leftfingerbase", "lefthandmiddle1"]),
    (Role::RightHand, &["rightfingerbase", "righthandmiddle1"]),
];

const SMPL: Table = &[
    (Role::Pelvis, &["pelvis"]),
    (Role::LeftHip, &["left_hip", "l_hip"]),
    (Role::RightHip, &["right_hip", "r_hip"]),
    (Role::Spine1, &["spine1"]),
    (Role::LeftKnee, &["left_knee", "l_knee"]),
    (Role::RightKnee, &["right_knee", "r_knee"]),
    (Role::Spine2, &["spine2"]),
    (Role::LeftAnkle, &["left_ankle", "l_ankle"]),
    (Role::RightAnkle, &["right_ankle", "r_ankle"]),
    (Role::Spine3, &["spine3"]),
    (Role::LeftFoot, &["left_foot", "l_foot"]),
    (Role::RightFoot, &["right_foot", "r_foot"]),
    (Role::Neck, &["neck"]),
    (Role::LeftCollar, &["left_collar", "l_collar"]),
    (Role::RightCollar, &["right_collar", "r_collar"]),
    (Role::Head, &["head"]),
    (Role::LeftShoulder, &["left_shoulder", "l_shoulder"]),
    (Role::RightShoulder, &["right_shoulder", "r_shoulder"]),
    (Role::LeftElbow, &["left_elbow", "l_elbow"]),
    (Role::RightElbow, &["right_elbow", "r_elbow"]),
    (Role::LeftWrist, &["left_wrist", "l_wrist"]),
    (Role::RightWrist, &["right_wrist", "r_wrist"]),
    (Role::LeftHand, &["left_hand", "l_hand"]),
    (Role::RightHand, &["right_hand", "r_hand"]),
];

/// The UE4 and UE5 mannequins (UE5 has five spine joints: found along the chain).
const UNREAL: Table = &[
    (Role::Pelvis, &["pelvis"]),
    (Role::LeftHip, &["thigh_l"]),
    (Role::RightHip, &["thigh_r"]),
    (Role::LeftKnee, &["calf_l"]),
    (Role::RightKnee, &["calf_r"]),
    (Role::LeftAnkle, &["foot_l"]),
    (Role::RightAnkle, &["foot_r"]),
    (Role::LeftFoot, &["ball_l"]),
    (Role::RightFoot, &["ball_r"]),
    (Role::Neck, &["neck_01"]),
    (Role::Head, &["head"]),
    (Role::LeftCollar, &["clavicle_l"]),
    (Role::RightCollar, &["clavicle_r"]),
    (Role::LeftShoulder, &["upperarm_l"]),
    (Role::RightShoulder, &["upperarm_r"]),
    (Role::LeftElbow, &["lowerarm_l"]),
    (Role::RightElbow, &["lowerarm_r"]),
    (Role::LeftWrist, &["hand_l"]),
    (Role::RightWrist, &["hand_r"]),
    (Role::LeftHand, &["middle_01_l"]),
    (Role::RightHand, &["middle_01_r"]),
];

/// DAZ Genesis / Poser / Second Life style.
const DAZ: Table = &[
    (Role::Pelvis, &["hip"]),
    (Role::LeftHip, &["lthigh"]),
    (Role::RightHip, &["rthigh"]),
    (Role::LeftKnee, &["lshin"]),
    (Role::RightKnee, &["rshin"]),
    (Role::LeftAnkle, &["lfoot"]),
    (Role::RightAnkle, &["rfoot"]),
    (Role::LeftFoot, &["ltoe"]),
    (Role::RightFoot, &["rtoe"]),
    (Role::Neck, &["neck"]),
    (Role::Head, &["head"]),
    (Role::LeftCollar, &["lcollar"]),
    (Role::RightCollar, &["rcollar"]),
    (Role::LeftShoulder, &["lshldr"]),
    (Role::RightShoulder, &["rshldr"]),
    (Role::LeftElbow, &["lforearm"]),
    (Role::RightElbow, &["rforearm"]),
    (Role::LeftWrist, &["lhand"]),
    (Role::RightWrist, &["rhand"]),
    (Role::LeftHand, &["lmid1"]),
    (Role::RightHand, &["rmid1"]),
];

impl Preset {
    /// In order of preference when several fit: Mixamo's names are CMU's with a prefix.
    pub const ALL: [Preset; 5] = [
        Preset::Mixamo,
        Preset::Cmu,
        Preset::Smpl,
        Preset::Unreal,
        Preset::Daz,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Preset::Cmu => "cmu",
            Preset::Mixamo => "mixamo",
            Preset::Smpl => "smpl",
            Preset::Unreal => "unreal",
            Preset::Daz => "daz",
        }
    }

    pub fn parse(name: &str) -> Option<Preset> {
        let name = name.trim().to_ascii_lowercase();
        Preset::ALL.into_iter().find(|p| p.name() == name)
    }

    fn table(self) -> Table {
        match self {
            Preset::Cmu | Preset::Mixamo => CMU,
            Preset::Smpl => SMPL,
            Preset::Unreal => UNREAL,
            Preset::Daz => DAZ,
        }
    }

    /// A joint name as this convention writes it: lower case, without a namespace
    /// (`mixamorig:Hips`, `Armature|Hips`); Mixamo names must carry their prefix.
    fn key(self, name: &str) -> Option<String> {
        let lower = name.trim().to_ascii_lowercase();
        let bare = lower
            .rsplit([':', '|'])
            .next()
            .unwrap_or(&lower)
            .to_string();
        match self {
            Preset::Mixamo => {
                let prefixed = lower.starts_with("mixamorig");
                let bare = bare
                    .strip_prefix("mixamorig")
                    .map(|rest| rest.trim_start_matches(|c: char| c.is_ascii_digit() || c == '_'))
                    .map(str::to_string)
                    .unwrap_or(bare);
                prefixed.then_some(bare)
            }
            _ => Some(bare),
        }
    }

    /// Roles of the joints this convention names.
    pub fn assign(self, skel: &Skeleton) -> Vec<Option<Role>> {
        let keys: Vec<Option<String>> = skel.joints.iter().map(|j| self.key(&j.name)).collect();
        let mut roles = vec![None; skel.joints.len()];
        for (role, names) in self.table() {
            let found = names.iter().find_map(|n| {
                keys.iter()
                    .position(|k| k.as_deref() == Some(*n))
                    .filter(|&j| roles[j].is_none())
            });
            if let Some(j) = found {
                roles[j] = Some(*role);
            }
        }
        roles
    }

    /// The convention naming most of the required roles, if any names all of them.
    pub fn detect(skel: &Skeleton) -> Option<Preset> {
        let score = |p: Preset| {
            let roles = p.assign(skel);
            let required = Role::REQUIRED
                .iter()
                .filter(|r| roles.contains(&Some(**r)))
                .count();
            (required, roles.iter().flatten().count())
        };
        Preset::ALL
            .into_iter()
            .map(|p| (p, score(p)))
            .filter(|(_, (required, _))| *required == Role::REQUIRED.len())
            // Earlier presets win ties; `max_by_key` keeps the last maximum, so go backwards.
            .rev()
            .max_by_key(|(_, s)| *s)
            .map(|(p, _)| p)
    }
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MappingError {
    #[error("unknown role `{0}` (roles: {roles})", roles = Role::ALL.map(Role::name).join(", "))]
    UnknownRole(String),
    #[error("no joint `{0}` in the rig")]
    UnknownJoint(String),
    #[error("joint `{joint}` is given two roles, {a} and {b}")]
    TwoRoles { joint: String, a: String, b: String },
    #[error("the rig lacks {}: name a preset that fits or give an explicit mapping", .0.join(", "))]
    Missing(Vec<String>),
    #[error("`{below}` ({below_role}) must lie below `{above}` ({above_role}) in the hierarchy")]
    Order {
        above: String,
        above_role: String,
        below: String,
        below_role: String,
    },
}

/// The path from `from` down to `to` (both included), if `to` lies below `from`.
fn path_down(skel: &Skeleton, from: usize, to: usize) -> Option<Vec<usize>> {
    let mut path = vec![to];
    let mut at = to;
    while at != from {
        at = skel.joints[at].parent?;
        path.push(at);
    }
    path.reverse();
    Some(path)
}

fn has_length(skel: &Skeleton, j: usize) -> bool {
    let [x, y, z] = skel.joints[j].offset;
    (x * x + y * y + z * z).sqrt() > 1e-9
}

/// Fills the spine and neck roles a preset left empty, from the hierarchy: the chest
/// (`spine3`) is where the collars (or arms) hang, `spine1` the first joint above the
/// pelvis, `spine2` one in between; the neck is the first joint above the chest on the way
/// to the head. Zero-length helper joints are passed over.
pub fn derive_spine(skel: &Skeleton, roles: &mut [Option<Role>]) {
    let find = |roles: &[Option<Role>], r: Role| roles.iter().position(|x| *x == Some(r));
    let Some(pelvis) = find(roles, Role::Pelvis) else {
        return;
    };
    let chest = find(roles, Role::Spine3).or_else(|| {
        [
            Role::LeftCollar,
            Role::LeftShoulder,
            Role::RightCollar,
            Role::RightShoulder,
            Role::Neck,
            Role::Head,
        ]
        .into_iter()
        .find_map(|r| find(roles, r))
        .and_then(|j| skel.joints[j].parent)
    });
    let Some(chest) = chest else { return };
    let Some(path) = path_down(skel, pelvis, chest) else {
        return;
    };
    let between: Vec<usize> = path[1..path.len() - 1]
        .iter()
        .copied()
        .filter(|&j| has_length(skel, j) && roles[j].is_none())
        .collect();
    let set = |roles: &mut [Option<Role>], j: usize, r: Role| {
        if roles[j].is_none() && find(roles, r).is_none() {
            roles[j] = Some(r);
        }
    };
    if chest != pelvis {
        set(roles, chest, Role::Spine3);
    }
    if let Some(&first) = between.first() {
        set(roles, first, Role::Spine1);
    }
    if between.len() >= 2 {
        set(roles, between[between.len() / 2], Role::Spine2);
    }
    if let Some(head) = find(roles, Role::Head) {
        if let Some(path) = path_down(skel, chest, head) {
            if let Some(&neck) = path[1..path.len() - 1]
                .iter()
                .find(|&&j| has_length(skel, j) && roles[j].is_none())
            {
                set(roles, neck, Role::Neck);
            }
        }
    }
}

/// Checks a role assignment: the required roles exist and each chain runs downwards.
pub fn validate(skel: &Skeleton, roles: &[Option<Role>]) -> Result<(), MappingError> {
    let find = |r: Role| roles.iter().position(|x| *x == Some(r));
    let missing: Vec<String> = Role::REQUIRED
        .iter()
        .filter(|r| find(**r).is_none())
        .map(|r| r.name())
        .collect();
    if !missing.is_empty() {
        return Err(MappingError::Missing(missing));
    }
    for chain in CHAINS {
        let mapped: Vec<(Role, usize)> = chain
            .iter()
            .filter_map(|r| find(*r).map(|j| (*r, j)))
            .collect();
        for w in mapped.windows(2) {
            let ((ra, a), (rb, b)) = (w[0], w[1]);
            if a == b || path_down(skel, a, b).is_none() {
                return Err(MappingError::Order {
                    above: skel.joints[a].name.clone(),
                    above_role: ra.name(),
                    below: skel.joints[b].name.clone(),
                    below_role: rb.name(),
                });
            }
        }
    }
    Ok(())
}

/// The roles of `skel`: the preset's names (or none), then `explicit` (role → joint name)
/// on top, then the spine found along the hierarchy; validated.
pub fn assign(
    skel: &Skeleton,
    preset: Option<Preset>,
    explicit: &BTreeMap<String, String>,
) -> Result<Vec<Option<Role>>, MappingError> {
    let mut roles = preset.map_or_else(|| vec![None; skel.joints.len()], |p| p.assign(skel));
    let mut given: BTreeMap<usize, Role> = BTreeMap::new();
    for (role_name, joint_name) in explicit {
        let role =
            Role::parse(role_name).ok_or_else(|| MappingError::UnknownRole(role_name.clone()))?;
        let j = skel
            .joint_index(joint_name)
            .ok_or_else(|| MappingError::UnknownJoint(joint_name.clone()))?;
        if let Some(other) = given.insert(j, role) {
            return Err(MappingError::TwoRoles {
                joint: joint_name.clone(),
                a: other.name(),
                b: role.name(),
            });
        }
    }
    for (&j, &role) in &given {
        for r in roles.iter_mut() {
            if *r == Some(role) {
                *r = None;
            }
        }
        roles[j] = Some(role);
    }
    derive_spine(skel, &mut roles);
    validate(skel, &roles)?;
    Ok(roles)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::{Channel, Joint};

    fn skeleton(joints: &[(&str, Option<usize>, [f64; 3])]) -> Skeleton {
        Skeleton {
            joints: joints
                .iter()
                .map(|(n, p, o)| Joint {
                    name: n.to_string(),
                    parent: *p,
                    offset: *o,
                    channels: vec![Channel::Zrotation, Channel::Xrotation, Channel::Yrotation],
                    end_site: None,
                })
                .collect(),
        }
    }

    /// Hips, two spine joints, neck, head, arms and legs under `prefix` names.
    fn mixamo_like(prefix: &str) -> Skeleton {
        let n = |s: &str| format!("{prefix}{s}");
        let names: Vec<(String, Option<usize>, [f64; 3])> = vec![
            (n("Hips"), None, [0.0, 1.0, 0.0]),
            (n("Spine"), Some(0), [0.0, 0.1, 0.0]),
            (n("Spine1"), Some(1), [0.0, 0.1, 0.0]),
            (n("Spine2"), Some(2), [0.0, 0.1, 0.0]),
            (n("Neck"), Some(3), [0.0, 0.1, 0.0]),
            (n("Head"), Some(4), [0.0, 0.1, 0.0]),
            (n("LeftShoulder"), Some(3), [0.05, 0.1, 0.0]),
            (n("LeftArm"), Some(6), [0.1, 0.0, 0.0]),
            (n("LeftForeArm"), Some(7), [0.25, 0.0, 0.0]),
            (n("LeftHand"), Some(8), [0.25, 0.0, 0.0]),
            (n("LeftUpLeg"), Some(0), [0.1, -0.05, 0.0]),
            (n("LeftLeg"), Some(10), [0.0, -0.4, 0.0]),
            (n("LeftFoot"), Some(11), [0.0, -0.4, 0.0]),
            (n("LeftToeBase"), Some(12), [0.0, -0.05, 0.1]),
            (n("RightUpLeg"), Some(0), [-0.1, -0.05, 0.0]),
            (n("RightLeg"), Some(14), [0.0, -0.4, 0.0]),
            (n("RightFoot"), Some(15), [0.0, -0.4, 0.0]),
        ];
        let refs: Vec<(&str, Option<usize>, [f64; 3])> =
            names.iter().map(|(a, b, c)| (a.as_str(), *b, *c)).collect();
        skeleton(&refs)
    }

    #[test]
    fn roles_have_smpl_names() {
        assert_eq!(Role::LeftShoulder.name(), "left_shoulder");
        assert_eq!(Role::parse("Spine3"), Some(Role::Spine3));
        assert_eq!(Role::parse("tail"), None);
        assert_eq!(Role::RightHand.side(), Side::Right);
        assert_eq!(Role::Neck.side(), Side::Middle);
    }

    #[test]
    fn mixamo_is_told_apart_by_its_prefix_and_the_spine_is_found() {
        let skel = mixamo_like("mixamorig:");
        assert_eq!(Preset::detect(&skel), Some(Preset::Mixamo));
        assert_eq!(Preset::detect(&mixamo_like("")), Some(Preset::Cmu));
        let roles = assign(&skel, Some(Preset::Mixamo), &BTreeMap::new()).unwrap();
        let of = |name: &str| roles[skel.joint_index(&format!("mixamorig:{name}")).unwrap()];
        assert_eq!(of("Spine"), Some(Role::Spine1));
        assert_eq!(of("Spine1"), Some(Role::Spine2));
        assert_eq!(of("Spine2"), Some(Role::Spine3));
        assert_eq!(of("Neck"), Some(Role::Neck));
        assert_eq!(of("LeftArm"), Some(Role::LeftShoulder));
        assert_eq!(of("LeftToeBase"), Some(Role::LeftFoot));
        assert!(!roles.contains(&Some(Role::RightFoot)), "no right toe here");
    }

    #[test]
    fn explicit_mapping_overrides_and_is_checked() {
        let skel = mixamo_like("");
        let map = |pairs: &[(&str, &str)]| -> BTreeMap<String, String> {
            pairs
                .iter()
                .map(|(a, b)| (a.to_string(), b.to_string()))
                .collect()
        };
        // The explicit role moves the preset's.
        let roles = assign(&skel, Some(Preset::Cmu), &map(&[("head", "Neck")])).unwrap();
        assert_eq!(roles[skel.joint_index("Neck").unwrap()], Some(Role::Head));
        assert_eq!(roles[skel.joint_index("Head").unwrap()], None);
        assert!(matches!(
            assign(&skel, None, &map(&[("tail", "Hips")])),
            Err(MappingError::UnknownRole(_))
        ));
        assert!(matches!(
            assign(&skel, None, &map(&[("pelvis", "Root")])),
            Err(MappingError::UnknownJoint(_))
        ));
        assert!(matches!(
            assign(&skel, None, &map(&[("pelvis", "Hips")])),
            Err(MappingError::Missing(m)) if m.contains(&"left_knee".to_string())
        ));
        // A knee above its hip is refused.
        let swapped = map(&[("left_hip", "LeftLeg"), ("left_knee", "LeftUpLeg")]);
        assert!(matches!(
            assign(&skel, Some(Preset::Cmu), &swapped),
            Err(MappingError::Order { .. })
        ));
        assert!(matches!(
            assign(&skel, None, &map(&[("pelvis", "Hips"), ("spine1", "Hips")])),
            Err(MappingError::TwoRoles { .. })
        ));
    }

    #[test]
    fn a_skeleton_without_legs_matches_no_preset() {
        let skel = skeleton(&[("Hips", None, [0.0; 3]), ("Head", Some(0), [0.0, 1.0, 0.0])]);
        assert_eq!(Preset::detect(&skel), None);
    }
}
