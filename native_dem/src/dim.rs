//! Everything that makes this solver two-dimensional lives here.
//!
//! Discs of unit out-of-plane thickness (the PFC2D convention). A 3-D port
//! swaps this module: vectors become `Vector3`, rotations become vectors, and
//! the disc and bond-section formulas below become their sphere/circle
//! counterparts. The rest of the solver only uses the names defined here.

use nalgebra::Vector2;

/// Position, velocity and force vectors.
pub type Vect = Vector2<f64>;

/// Angular velocity, torque and rotation: a scalar about the out-of-plane axis in 2-D.
pub type Spin = f64;

/// Out-of-plane thickness of every disc and bond (m).
pub const THICKNESS_M: f64 = 1.0;

/// Unit tangent obtained by rotating `n` a quarter turn anticlockwise.
#[inline(always)]
pub fn perp(n: Vect) -> Vect {
    Vect::new(-n.y, n.x)
}

/// The out-of-plane component of `a × b`.
#[inline(always)]
pub fn cross(a: Vect, b: Vect) -> f64 {
    a.x * b.y - a.y * b.x
}

/// Mass of a disc of radius `r` (m) and density `rho` (kg/m³).
pub fn particle_mass(rho: f64, r: f64) -> f64 {
    rho * std::f64::consts::PI * r * r * THICKNESS_M
}

/// Polar moment of inertia of that disc about its centre.
pub fn particle_inertia(mass: f64, r: f64) -> f64 {
    0.5 * mass * r * r
}

/// Volume (area × thickness) a particle occupies, for porosity.
pub fn particle_volume(r: f64) -> f64 {
    std::f64::consts::PI * r * r * THICKNESS_M
}

/// Cross-section of a bond of radius `rbar`: a rectangle 2·rbar wide, `THICKNESS_M` deep.
/// Returns (area A, second moment I about the out-of-plane axis).
pub fn bond_section(rbar: f64) -> (f64, f64) {
    let area = 2.0 * rbar * THICKNESS_M;
    let inertia = 2.0 * rbar.powi(3) * THICKNESS_M / 3.0;
    (area, inertia)
}
