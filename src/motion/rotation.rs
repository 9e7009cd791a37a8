//! Euler angles as BVH writes them, in f64.
//!
//! BVH rotation channels listed `Z Y X` mean `R = Rz·Ry·Rx` acting on column vectors: the
//! rotations are intrinsic, in listed order. Each joint may list its own order.

use super::Channel;
use glam::{DMat3, DQuat, DVec3};

/// Axis index (0 = X, 1 = Y, 2 = Z) of a rotation channel.
pub fn rotation_axis(c: Channel) -> Option<usize> {
    match c {
        Channel::Xrotation => Some(0),
        Channel::Yrotation => Some(1),
        Channel::Zrotation => Some(2),
        _ => None,
    }
}

/// Axis index of a position channel.
pub fn position_axis(c: Channel) -> Option<usize> {
    match c {
        Channel::Xposition => Some(0),
        Channel::Yposition => Some(1),
        Channel::Zposition => Some(2),
        _ => None,
    }
}

fn unit(axis: usize) -> DVec3 {
    match axis {
        0 => DVec3::X,
        1 => DVec3::Y,
        _ => DVec3::Z,
    }
}

/// Rotation about one principal axis by `degrees`.
pub fn axis_rotation(axis: usize, degrees: f64) -> DQuat {
    let (s, c) = (degrees.to_radians() * 0.5).sin_cos();
    let v = unit(axis) * s;
    DQuat::from_xyzw(v.x, v.y, v.z, c)
}

/// The joint's local rotation from its channel values (`values[k]` belongs to `channels[k]`;
/// position channels are skipped).
pub fn joint_rotation(channels: &[Channel], values: &[f64]) -> DQuat {
    let mut q = DQuat::IDENTITY;
    for (c, v) in channels.iter().zip(values) {
        if let Some(axis) = rotation_axis(*c) {
            q *= axis_rotation(axis, *v);
        }
    }
    q
}

/// Element (row, column) of a glam matrix, which is stored by columns.
fn at(m: &DMat3, r: usize, c: usize) -> f64 {
    m.col(c)[r]
}

/// Inverse of [`joint_rotation`]: angles in degrees for the rotation channels of `channels`,
/// in their listed order (index k of the result is the k-th rotation channel; unused
/// entries are 0). Near gimbal lock the third angle is set to 0.
pub fn euler_for_channels(q: DQuat, channels: &[Channel]) -> [f64; 3] {
    let mut axes: Vec<usize> = channels.iter().filter_map(|c| rotation_axis(*c)).collect();
    let listed = axes.len().min(3);
    if listed == 0 {
        return [0.0; 3];
    }
    // Fewer than three rotation channels: decompose over a completed order; the rotation is
    // only exact if it lies in the span of the listed axes.
    for a in 0..3 {
        if axes.len() < 3 && !axes.contains(&a) {
            axes.push(a);
        }
    }
    let (i, j, k) = (axes[0], axes[1], axes[2]);
    let m = DMat3::from_quat(q.normalize());
    // +1 for cyclic orders (XYZ, YZX, ZXY), -1 for the others.
    let s = if (j + 3 - i) % 3 == 1 { 1.0 } else { -1.0 };
    let sin_b = (s * at(&m, i, k)).clamp(-1.0, 1.0);
    let b = sin_b.asin();
    let (a, c);
    if sin_b.abs() < 1.0 - 1e-12 {
        a = (-s * at(&m, j, k)).atan2(at(&m, k, k));
        c = (-s * at(&m, i, j)).atan2(at(&m, i, i));
    } else {
        // Gimbal lock: only a combination of the outer angles is defined.
        a = (s * at(&m, k, j)).atan2(at(&m, j, j));
        c = 0.0;
    }
    let mut out = [a.to_degrees(), b.to_degrees(), c.to_degrees()];
    for v in out.iter_mut().skip(listed) {
        *v = 0.0;
    }
    out
}

/// Angle in radians between two rotations (0 = identical; q and -q are the same rotation).
pub fn angle_between(a: DQuat, b: DQuat) -> f64 {
    let d = a.normalize().dot(b.normalize()).abs().min(1.0);
    2.0 * d.acos()
}

/// One joint's channel values from its local translation and rotation, in the order of
/// `channels` (position channels take the translation's component, rotation channels the
/// Euler angles of [`euler_for_channels`]). `out` holds `channels.len()` values.
pub fn write_local(channels: &[Channel], translation: DVec3, rotation: DQuat, out: &mut [f64]) {
    let euler = euler_for_channels(rotation, channels);
    let mut k = 0;
    for (c, o) in channels.iter().zip(out.iter_mut()) {
        if let Some(axis) = position_axis(*c) {
            *o = translation[axis];
        } else if rotation_axis(*c).is_some() {
            *o = euler[k];
            k += 1;
        }
    }
}
