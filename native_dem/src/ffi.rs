//! The soft-bond and contact laws over a C ABI, so that the LAMMPS and
//! LIGGGHTS styles evaluate exactly this crate's code: one source of truth.
//! The C declarations are in `src/engine/lammps/gepdem_law.h`.

use crate::dim::Vect;
use crate::laws::void_growth_bond::StrainFit;
use crate::laws::{BondHistory, BondResponse, ContactResponse, LinearContact, SoftBond, SoftBondParams};

/// Builds the constants of a bond between discs of radii `ri`, `rj` bonded at `distance`.
///
/// # Safety
/// `params` and `out` must be valid pointers.
#[no_mangle]
pub unsafe extern "C" fn gepdem_soft_bond_new(
    params: *const SoftBondParams,
    ri: f64,
    rj: f64,
    distance: f64,
    out: *mut SoftBond,
) {
    *out = SoftBond::new(&*params, ri, rj, distance);
}

/// Advances one bond by one step; returns the new state (as `BondState`'s
/// discriminant) if it changed this step, else −1.
///
/// # Safety
/// All pointers must be valid.
#[no_mangle]
pub unsafe extern "C" fn gepdem_soft_bond_update(
    bond: *const SoftBond,
    history: *mut BondHistory,
    distance: f64,
    shear_increment: f64,
    rotation_increment: f64,
    local_dilatation: f64,
    response: *mut BondResponse,
) -> i32 {
    match (*bond).update(&mut *history, distance, shear_increment, rotation_increment, local_dilatation, &mut *response)
    {
        Some(state) => state as i32,
        None => -1,
    }
}

/// Adds one intact bond to a disc's deformation fit: `dx, dy` and `d0x, d0y`
/// are the current and rest vectors between the bond's two discs (m), in
/// either direction (the sign cancels).
///
/// # Safety
/// `fit` must be valid.
#[no_mangle]
pub unsafe extern "C" fn gepdem_strain_fit_add(fit: *mut StrainFit, dx: f64, dy: f64, d0x: f64, d0y: f64) {
    (*fit).add(Vect::new(dx, dy), Vect::new(d0x, d0y));
}

/// J − 1 of a disc's fitted deformation (0 where its bonds do not span the plane).
///
/// # Safety
/// `fit` must be valid.
#[no_mangle]
pub unsafe extern "C" fn gepdem_strain_fit_dilatation(fit: *const StrainFit) -> f64 {
    (*fit).dilatation()
}

/// Elastic energy stored in one bond after `gepdem_soft_bond_update` produced `response` (J).
///
/// # Safety
/// All pointers must be valid.
#[no_mangle]
pub unsafe extern "C" fn gepdem_soft_bond_stored_energy(
    bond: *const SoftBond,
    history: *const BondHistory,
    response: *const BondResponse,
) -> f64 {
    (*bond).stored_energy(&*history, &*response)
}

/// The frictional contact of two discs whose bond is gone, or never was.
///
/// # Safety
/// All pointers must be valid.
#[no_mangle]
pub unsafe extern "C" fn gepdem_linear_contact_update(
    contact: *const LinearContact,
    overlap: f64,
    shear_disp: *mut f64,
    shear_increment: f64,
    response: *mut ContactResponse,
) {
    *response = (*contact).update(overlap, &mut *shear_disp, shear_increment);
}
