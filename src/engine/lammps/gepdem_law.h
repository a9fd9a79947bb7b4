// C view of native_dem's laws (native_dem/src/laws, exported by native_dem/src/ffi.rs).
// Layouts mirror the #[repr(C)] Rust structs field by field.
#pragma once

extern "C" {

struct GepdemSoftBondParams {
  double emod_pa, kratio, rmul, ref_strength_pa, beta, friction_angle_rad, softening_factor, cut;
  double compression_ratio;     // κ: k_n in compression is κ·k_n; 1 is the paper's law (never leave it 0)
  double tension_stiffening;    // h: tension stress × (1 + h·u/d₀); 0 is the paper's law
  int break_rule;    // 0: breaks at γ·σ_t, 1: at (1−γ)·σ_t
  int law;           // native_dem::laws::BondLaw: 0 soft, 1 void_growth
  double dilatation_sensitivity;   // α of void_growth
};

struct GepdemSoftBond {
  double rest_length_m, kn, ks, rbar, area, inertia, tensile_strength, cohesion, tan_friction;
  double onset_stretch, break_stretch, break_strength, lever_i;
  double compression_ratio, tension_stiffening_per_m;
  int law;
  double dilatation_sensitivity;
};

enum { GEPDEM_INTACT = 0, GEPDEM_SOFTENING = 1, GEPDEM_BROKEN_TENSION = 2, GEPDEM_BROKEN_SHEAR = 3 };

struct GepdemBondHistory {
  double shear_disp, rotation, max_edge_stretch;
  int state;
};

struct GepdemBondResponse {
  double normal_force, shear_force, moment, edge_stress, shear_stress, stretch;
};

// A disc's running sums for its fitted deformation gradient (void_growth_bond.rs).
struct GepdemStrainFit {
  double a_xx, a_xy, a_yx, a_yy, b_xx, b_xy, b_yy;
};

enum { GEPDEM_LAW_SOFT = 0, GEPDEM_LAW_VOID_GROWTH = 1 };

struct GepdemLinearContact {
  double normal_stiffness, shear_stiffness, friction, lever_i;
};

struct GepdemContactResponse {
  double normal_force, shear_force, stored_energy, overlap;
};

void gepdem_soft_bond_new(const GepdemSoftBondParams *params, double ri, double rj, double distance,
                          GepdemSoftBond *out);
int gepdem_soft_bond_update(const GepdemSoftBond *bond, GepdemBondHistory *history, double distance,
                            double shear_increment, double rotation_increment, double local_dilatation,
                            GepdemBondResponse *response);
double gepdem_soft_bond_stored_energy(const GepdemSoftBond *bond, const GepdemBondHistory *history,
                                      const GepdemBondResponse *response);
void gepdem_strain_fit_add(GepdemStrainFit *fit, double dx, double dy, double d0x, double d0y);
double gepdem_strain_fit_dilatation(const GepdemStrainFit *fit);
void gepdem_linear_contact_update(const GepdemLinearContact *contact, double overlap, double *shear_disp,
                                  double shear_increment, GepdemContactResponse *response);
}
