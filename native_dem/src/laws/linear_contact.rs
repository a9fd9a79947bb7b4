//! Linear frictional contact between unbonded discs (including the pair left
//! behind when a bond breaks). Its stiffness per unit area equals the soft
//! bond's, so a broken bond's pair touches with the stiffness it had bonded.

#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinearContact {
    /// Normal force stiffness (N/m).
    pub normal_stiffness: f64,
    /// Tangential force stiffness (N/m).
    pub shear_stiffness: f64,
    pub friction: f64,
    pub lever_i: f64,
}

#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct ContactResponse {
    /// Compressive normal force, positive when the discs push apart (N).
    pub normal_force: f64,
    /// Shear force acting on j along the tangent (N).
    pub shear_force: f64,
    pub overlap: f64,
}

impl LinearContact {
    /// `overlap` = r_i + r_j − distance (m); `shear_disp` is the contact's
    /// accumulated tangential displacement, updated in place (and capped on slip).
    pub fn update(&self, overlap: f64, shear_disp: &mut f64, shear_increment: f64) -> ContactResponse {
        if overlap <= 0.0 {
            *shear_disp = 0.0;
            return ContactResponse::default();
        }
        let normal_force = self.normal_stiffness * overlap;
        *shear_disp += shear_increment;
        let mut shear_force = -self.shear_stiffness * *shear_disp;
        let limit = self.friction * normal_force;
        if shear_force.abs() > limit {
            shear_force = limit.copysign(shear_force);
            *shear_disp = -shear_force / self.shear_stiffness;
        }
        ContactResponse { normal_force, shear_force, overlap }
    }

    /// Elastic energy held by a contact that `update` left at `overlap` with
    /// `shear_force` (J). Asked for only when energy is checked, so the
    /// division stays off the per-step path.
    pub fn stored_energy(&self, overlap: f64, shear_force: f64) -> f64 {
        if overlap <= 0.0 {
            return 0.0;
        }
        0.5 * (self.normal_stiffness * overlap * overlap + shear_force * shear_force / self.shear_stiffness)
    }
}
