//! The demo's one camera: a pinhole with the principal point at the image centre and a focal length
//! of one image width (a horizontal field of view of about 53°), looking along +z. It turns a node
//! centre `[u, v, z]` (normalized image coordinates and depth, docs/data.md § A benchmark bundle)
//! into camera coordinates `[x, y, z]` in metres (x right, y down, z forward) and back, and builds
//! the 2D and 3D grounding boxes of a node of a given size.

use chronograph_core::domain::Target;
use nalgebra::{Matrix3, Vector3};

/// Image width and height in pixels of every demo frame.
pub const WIDTH: u32 = 320;
pub const HEIGHT: u32 = 240;

/// The intrinsics in normalized image units: u = fx·x/z + cx, v = fy·y/z + cy.
fn intrinsics() -> Matrix3<f64> {
    let fx = 1.0;
    let fy = f64::from(WIDTH) / f64::from(HEIGHT);
    Matrix3::new(fx, 0.0, 0.5, 0.0, fy, 0.5, 0.0, 0.0, 1.0)
}

/// `[u, v, z]` to `[x, y, z]` metres.
pub fn unproject(c: [f64; 3]) -> [f64; 3] {
    let k = intrinsics();
    let inv = k.try_inverse().unwrap_or_else(Matrix3::identity);
    let p = inv * Vector3::new(c[0], c[1], 1.0) * c[2];
    [p.x, p.y, p.z]
}

/// `[x, y, z]` metres to `[u, v, z]`.
pub fn project(p: [f64; 3]) -> [f64; 3] {
    let q = intrinsics() * Vector3::new(p[0], p[1], p[2]);
    [q.x / q.z, q.y / q.z, p[2]]
}

fn round4(x: f64) -> f64 {
    (x * 10_000.0).round() / 10_000.0
}

/// The normalized image box of a node of half extents `half` (metres) centred at `c`.
pub fn box2d(c: [f64; 3], half: [f64; 3]) -> Target {
    let z = c[2].max(0.1);
    let k = intrinsics();
    let hu = (k[(0, 0)] * half[0] / z).max(0.005);
    let hv = (k[(1, 1)] * half[1] / z).max(0.005);
    Target::Box2d {
        min: [round4((c[0] - hu).max(0.0)), round4((c[1] - hv).max(0.0))],
        max: [round4((c[0] + hu).min(1.0)), round4((c[1] + hv).min(1.0))],
    }
}

/// The metric box of a node of half extents `half` centred at `c`.
pub fn box3d(c: [f64; 3], half: [f64; 3]) -> Target {
    let p = unproject(c);
    Target::Box3d {
        min: [
            round4(p[0] - half[0]),
            round4(p[1] - half[1]),
            round4(p[2] - half[2]),
        ],
        max: [
            round4(p[0] + half[0]),
            round4(p[1] + half[1]),
            round4(p[2] + half[2]),
        ],
    }
}

/// The centre of a target: what the oracle answers.
pub fn target_center(t: &Target) -> Vec<f64> {
    match t {
        Target::Box2d { min, max } => vec![(min[0] + max[0]) / 2.0, (min[1] + max[1]) / 2.0],
        Target::Box3d { min, max } => (0..3).map(|k| (min[k] + max[k]) / 2.0).collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn projection_round_trips() {
        let c = [0.3, 0.7, 1.8];
        let back = project(unproject(c));
        for k in 0..3 {
            assert!((back[k] - c[k]).abs() < 1e-12);
        }
        assert_eq!(unproject([0.5, 0.5, 2.0]), [0.0, 0.0, 2.0]);
    }
}
