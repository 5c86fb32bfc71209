//! The flat state vector's layout: where each body's block sits, and the raw readers and
//! writers of 3-vectors and `[w, x, y, z]` quaternions that only this crate uses.

use glam::{DQuat, DVec3};

/// Offsets into the flat state vector of a system with `n` quadrotors.
///
/// ```text
/// payload   [0..13)            x0 [m, world] (3), v0 [m/s, world] (3),
///                              attitude quaternion R0 [w,x,y,z] (4), Omega0 [rad/s, payload body] (3)
/// link i    [13+6i .. 19+6i)   q_i unit direction quad→payload [world] (3),
///                              omega_i [rad/s, world] (3), with q_i · omega_i = 0
/// quad i    [13+6n+7i .. +7)   attitude quaternion R_i [w,x,y,z] (4), Omega_i [rad/s, quad body] (3)
/// ```
/// Total length `13 + 13 n`. The time derivative uses the same layout (quaternion slots hold
/// quaternion derivatives).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StateLayout {
    n: usize,
}

impl StateLayout {
    /// Length of the payload block.
    pub const PAYLOAD: usize = 13;
    /// Length of one link block.
    pub const LINK: usize = 6;
    /// Length of one quad-attitude block.
    pub const QUAD: usize = 7;

    /// Layout for `n` quadrotors.
    pub const fn new(n: usize) -> Self {
        Self { n }
    }
    /// Number of quadrotors.
    pub const fn n(&self) -> usize {
        self.n
    }
    /// Length of the flat state vector, `13 + 13 n`.
    pub const fn len(&self) -> usize {
        Self::PAYLOAD + (Self::LINK + Self::QUAD) * self.n
    }
    /// Always false (a state has at least the payload block).
    pub const fn is_empty(&self) -> bool {
        false
    }
    /// Offset of link `i`'s block.
    pub const fn link(&self, i: usize) -> usize {
        Self::PAYLOAD + Self::LINK * i
    }
    /// Offset of quad `i`'s attitude block.
    pub const fn quad(&self, i: usize) -> usize {
        Self::PAYLOAD + Self::LINK * self.n + Self::QUAD * i
    }
}

#[inline]
pub(crate) fn v3(s: &[f64], o: usize) -> DVec3 {
    DVec3::new(s[o], s[o + 1], s[o + 2])
}
#[inline]
pub(crate) fn set_v3(s: &mut [f64], o: usize, v: DVec3) {
    s[o] = v.x;
    s[o + 1] = v.y;
    s[o + 2] = v.z;
}
/// Quaternion stored `[w, x, y, z]` at offset `o`.
#[inline]
pub(crate) fn quat(s: &[f64], o: usize) -> DQuat {
    DQuat::from_xyzw(s[o + 1], s[o + 2], s[o + 3], s[o])
}
#[inline]
pub(crate) fn set_quat(s: &mut [f64], o: usize, q: DQuat) {
    s[o] = q.w;
    s[o + 1] = q.x;
    s[o + 2] = q.y;
    s[o + 3] = q.z;
}
