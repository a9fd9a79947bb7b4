// LAMMPS styles of gepdem, registered at run time (no PLUGIN package in
// Debian's LAMMPS 29Sep2021): `bond_style gepdem/soft` evaluates native_dem's
// soft-bond law through its C ABI, and `fix gepdem/damping` applies the same
// Cundall local damping and rotational-inertia scaling as the native solver.
// Each style is one class; gepdem_register_styles() puts them in LAMMPS's maps.

#define OMPI_SKIP_MPICXX 1
#include "fmt_compat.h"

#include "atom.h"
#include "bond.h"
#include "comm.h"
#include "domain.h"
#include "error.h"
#include "fix.h"
#include "force.h"
#include "lammps.h"
#include "memory.h"
#include "modify.h"
#include "neigh_list.h"
#include "neighbor.h"
#include "pair.h"
#include "update.h"

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "gepdem_law.h"

using namespace LAMMPS_NS;

static_assert(sizeof(GepdemSoftBondParams) == 96, "SoftBondParams layout");
static_assert(sizeof(GepdemSoftBond) == 136, "SoftBond layout");
static_assert(sizeof(GepdemBondHistory) == 32, "BondHistory layout");
static_assert(sizeof(GepdemBondResponse) == 48, "BondResponse layout");
static_assert(sizeof(GepdemLinearContact) == 32, "LinearContact layout");

namespace {

// Per-atom arrays (fix property/atom) that carry each bond's history with its
// owning atom across neighbour rebuilds and MPI migration. Slot m belongs to
// the m-th bond in atom->bond_atom[i].
const char *HISTORY = "gepdem_bond_history";    // HISTORY_COLUMNS per bond slot
const char *REST = "gepdem_bond_rest";          // REST_COLUMNS per bond slot: length (0 = not yet bonded), dx, dy
const char *INERTIA = "gepdem_inertia_scale";   // per-atom vector
// Shear history of contacts between never-bonded pairs: per atom, a number of
// slots of (partner tag, shear displacement, step last updated). A pair's
// history lives at the atom of the pair that the computing rank owns; when
// the pair moves to the partner's rank it is picked up from the ghost copy.
const char *CONTACTS = "gepdem_contact_history";
// The slot count is the array's width over CONTACT_COLUMNS; gepdem sizes it
// from the scene's largest and smallest radii, since a coarse adherend disc on
// a bond line of small adhesive discs touches many. The used slots of a row
// are kept at its front (a freed slot takes the last used one), so a lookup
// scans only the contacts a particle has, not the width: with a fixed scan of
// 32 slots the LAMMPS joint crosscheck took 13 min in CI.
const int CONTACT_COLUMNS = 3;

double **custom_array(Atom *atom, Error *error, const char *name, int min_cols, int *cols_out = nullptr)
{
  int flag = 0, cols = 0;
  int index = atom->find_custom(name, flag, cols);
  if (index < 0 || flag != 1 || cols < min_cols)
    error->all(FLERR, std::string("gepdem: per-atom array d2_") + name + " with " + std::to_string(min_cols) +
                          " columns is missing; define it with fix property/atom");
  if (cols_out) *cols_out = cols;
  return atom->darray[index];
}

double *custom_vector(Atom *atom, Error *error, const char *name)
{
  int flag = 0, cols = 0;
  int index = atom->find_custom(name, flag, cols);
  if (index < 0 || flag != 1 || cols != 0)
    error->all(FLERR, std::string("gepdem: per-atom vector d_") + name + " is missing; define it with fix property/atom");
  return atom->dvector[index];
}

const int HISTORY_COLUMNS = 5;    // shear_disp, rotation, max_edge_stretch, state, edge_stress
const int REST_COLUMNS = 3;       // rest length, and the rest vector from the owning atom to its partner

double sign0(double x) { return (x > 0.0) - (x < 0.0); }

// Contact stiffness is a soft bond's: `emod_pa kratio rmul` as style arguments.
// Contacts stay symmetric: compression_ratio 1, no tension stiffening.
GepdemSoftBondParams contact_stiffness(char **arg)
{
  GepdemSoftBondParams p{};
  p.emod_pa = std::atof(arg[0]);
  p.kratio = std::atof(arg[1]);
  p.rmul = std::atof(arg[2]);
  p.ref_strength_pa = p.beta = p.cut = 1.0;
  p.compression_ratio = 1.0;
  p.tension_stiffening = 0.0;
  return p;
}

// The native ContactModel::between: the force stiffnesses of a bond between the two discs.
GepdemLinearContact contact_between(const GepdemSoftBondParams &p, double friction, double ri, double rj)
{
  GepdemSoftBond twin;
  gepdem_soft_bond_new(&p, ri, rj, ri + rj, &twin);
  return GepdemLinearContact{twin.kn * twin.area, twin.ks * twin.area, friction, twin.lever_i};
}

class BondGepdemSoft : public Bond {
 public:
  explicit BondGepdemSoft(LAMMPS *lmp) : Bond(lmp) { writedata = 0; }
  ~BondGepdemSoft() override
  {
    if (allocated) memory->destroy(setflag);
  }

  // bond_style gepdem/soft contact_emod_pa contact_kratio contact_rmul friction
  void settings(int narg, char **arg) override
  {
    if (narg != 4) error->all(FLERR, std::string("bond_style gepdem/soft expects: contact_emod_pa contact_kratio contact_rmul friction"));
    contact_params = contact_stiffness(arg);
    friction = std::atof(arg[3]);
  }

  // bond_coeff T emod_pa kratio rmul ref_strength_pa beta friction_angle_rad softening_factor cut
  //            compression_ratio tension_stiffening break_rule law dilatation_sensitivity
  void coeff(int narg, char **arg) override
  {
    if (narg != 14)
      error->all(FLERR, std::string("bond_coeff for gepdem/soft expects a type and 13 soft-bond parameters: emod_pa kratio "
                                    "rmul ref_strength_pa beta friction_angle_rad softening_factor cut compression_ratio "
                                    "tension_stiffening break_rule law dilatation_sensitivity"));
    if (!allocated) allocate();
    int type = std::atoi(arg[0]);
    if (type < 1 || type > atom->nbondtypes) error->all(FLERR, std::string("gepdem/soft: bond type out of range"));
    GepdemSoftBondParams &p = params[type];
    p.emod_pa = std::atof(arg[1]);
    p.kratio = std::atof(arg[2]);
    p.rmul = std::atof(arg[3]);
    p.ref_strength_pa = std::atof(arg[4]);
    p.beta = std::atof(arg[5]);
    p.friction_angle_rad = std::atof(arg[6]);
    p.softening_factor = std::atof(arg[7]);
    p.cut = std::atof(arg[8]);
    p.compression_ratio = std::atof(arg[9]);
    p.tension_stiffening = std::atof(arg[10]);
    p.break_rule = std::atoi(arg[11]);
    p.law = std::atoi(arg[12]);
    p.dilatation_sensitivity = std::atof(arg[13]);
    if (!(p.compression_ratio > 0.0) || !(p.tension_stiffening >= 0.0))
      error->all(FLERR, std::string("gepdem/soft: compression_ratio must be > 0 and tension_stiffening >= 0"));
    if (p.law != GEPDEM_LAW_SOFT && p.law != GEPDEM_LAW_VOID_GROWTH)
      error->all(FLERR, std::string("gepdem/soft: law must be 0 (soft) or 1 (void_growth)"));
    if (p.law == GEPDEM_LAW_VOID_GROWTH && comm->nprocs > 1)
      error->all(FLERR, std::string("gepdem/soft: the void_growth law fits each atom's deformation from all its bonds, "
                                    "which this style gathers on one MPI rank only; run without mpirun"));
    setflag[type] = 1;
  }

  void init_style() override
  {
    if (!atom->radius_flag || !atom->omega_flag || !atom->torque_flag)
      error->all(FLERR, std::string("bond_style gepdem/soft needs atom_style sphere (radius, omega, torque)"));
    if (force->newton_bond == 0) error->all(FLERR, std::string("bond_style gepdem/soft needs newton_bond on"));
  }

  double equilibrium_distance(int) override { return 0.0; }
  void write_restart(FILE *) override {}
  void read_restart(FILE *) override {}
  double single(int, double, int, int, double &) override { return 0.0; }

  void compute(int eflag, int vflag) override
  {
    ev_init(eflag, vflag);
    const int per_atom = atom->bond_per_atom;
    double **history = custom_array(atom, error, HISTORY, HISTORY_COLUMNS * per_atom);
    double **rest = custom_array(atom, error, REST, REST_COLUMNS * per_atom);
    double **x = atom->x, **v = atom->v, **f = atom->f, **omega = atom->omega, **torque = atom->torque;
    double *radius = atom->radius;
    const double dt = update->dt;
    // On the setup pass the increments are zero, as in the native solver's first force evaluation.
    const double step_dt = update->setupflag ? 0.0 : dt;
    const std::vector<double> &dilatation = dilatation_from_bonds(history, rest);
    // LAMMPS reorders, migrates and re-images atoms only when it rebuilds its
    // neighbour lists (and a setup pass may follow new coefficients), so each
    // bond's partner and constants hold from one rebuild to the next.
    const size_t bond_slots = (size_t) atom->nlocal * per_atom;
    if (update->setupflag || neighbor->ago == 0 || cached.size() != bond_slots) cached.assign(bond_slots, CachedBond{});
    for (int i = 0; i < atom->nlocal; i++) {
      for (int m = 0; m < atom->num_bond[i]; m++) {
        int type = atom->bond_type[i][m];
        if (type <= 0) continue;
        double *h = &history[i][HISTORY_COLUMNS * m];
        CachedBond &cache = cached[(size_t) i * per_atom + m];
        int j = cache.partner;
        if (j < 0) {
          j = atom->map(atom->bond_atom[i][m]);
          if (j < 0) {
            // A broken bond's pair may drift far apart; an intact bond's may not.
            if ((int) h[3] >= GEPDEM_BROKEN_TENSION) continue;
            error->one(FLERR, std::string("gepdem/soft: the partner of an intact bond is missing: lost from the box, or beyond the ghost cutoff (raise comm_modify cutoff)"));
          }
          j = cache.partner = domain->closest_image(i, j);
        }
        double dx = x[j][0] - x[i][0], dy = x[j][1] - x[i][1];
        double distance = std::sqrt(dx * dx + dy * dy);
        double *r0 = &rest[i][REST_COLUMNS * m];
        if (r0[0] == 0.0) {
          r0[0] = distance;
          r0[1] = dx;
          r0[2] = dy;
        }
        if (cache.constants.rest_length_m != r0[0])
          gepdem_soft_bond_new(&params[type], radius[i], radius[j], r0[0], &cache.constants);
        const GepdemSoftBond &bond = cache.constants;
        const double around = dilatation.empty() ? 0.0 : 0.5 * (dilatation[i] + dilatation[j]);
        GepdemBondHistory hist{h[0], h[1], h[2], (int) h[3]};
        double nx = dx / distance, ny = dy / distance, tx = -ny, ty = nx;
        double lever_i = bond.lever_i * distance, lever_j = distance - lever_i;
        double rvx = v[j][0] - v[i][0], rvy = v[j][1] - v[i][1];
        double slip = rvx * tx + rvy * ty - (omega[i][2] * lever_i + omega[j][2] * lever_j);
        double fjx = 0.0, fjy = 0.0, ti = 0.0, tj = 0.0, e = 0.0, edge = 0.0;
        if (hist.state <= GEPDEM_SOFTENING) {
          GepdemBondResponse r;
          gepdem_soft_bond_update(&bond, &hist, distance, slip * step_dt, (omega[j][2] - omega[i][2]) * step_dt, around, &r);
          if (hist.state <= GEPDEM_SOFTENING) {
            fjx = -nx * r.normal_force + tx * r.shear_force;
            fjy = -ny * r.normal_force + ty * r.shear_force;
            ti = -lever_i * r.shear_force - r.moment;
            tj = -lever_j * r.shear_force + r.moment;
            if (eflag) e = gepdem_soft_bond_stored_energy(&bond, &hist, &r);
            edge = r.edge_stress;
          } else {
            hist.shear_disp = 0.0;    // the contact that replaces it starts without history
          }
        } else {
          // A broken bond leaves its pair to the frictional contact law.
          if (cache.contact.normal_stiffness == 0.0)
            cache.contact = contact_between(contact_params, friction, radius[i], radius[j]);
          const GepdemLinearContact &c = cache.contact;
          lever_i = c.lever_i * distance;
          lever_j = distance - lever_i;
          slip = rvx * tx + rvy * ty - (omega[i][2] * lever_i + omega[j][2] * lever_j);
          GepdemContactResponse r;
          gepdem_linear_contact_update(&c, radius[i] + radius[j] - distance, &hist.shear_disp, slip * step_dt, &r);
          fjx = nx * r.normal_force + tx * r.shear_force;
          fjy = ny * r.normal_force + ty * r.shear_force;
          ti = -lever_i * r.shear_force;
          tj = -lever_j * r.shear_force;
          e = r.stored_energy;
        }
        h[0] = hist.shear_disp;
        h[1] = hist.rotation;
        h[2] = hist.max_edge_stretch;
        h[3] = hist.state;
        h[4] = edge;
        f[j][0] += fjx;
        f[j][1] += fjy;
        f[i][0] -= fjx;
        f[i][1] -= fjy;
        torque[i][2] += ti;
        torque[j][2] += tj;
        if (eflag) energy += e;
      }
    }
  }

 private:
  std::vector<GepdemSoftBondParams> params;
  GepdemSoftBondParams contact_params{};
  double friction = 0.0;
  std::vector<GepdemStrainFit> fits;
  std::vector<double> dilatation;
  // Per bond slot (atom i, slot m): the partner's local index (-1: not looked
  // up since the last rebuild), the law's constants (a rest length of 0: not
  // built) and, once broken, its contact's (a stiffness of 0: not built), so
  // that a step neither maps tags nor rebuilds constants.
  struct CachedBond {
    int partner = -1;
    GepdemSoftBond constants{};
    GepdemLinearContact contact{};
  };
  std::vector<CachedBond> cached;

  // Each atom's J − 1 fitted to its intact bonds at this step, as native's
  // dilatation_from_bonds; empty when no bond type reads it. On the setup
  // pass no rest vector is recorded yet, so every atom reads 0, as native
  // does there (its current vectors equal the rest vectors).
  const std::vector<double> &dilatation_from_bonds(double **history, double **rest)
  {
    dilatation.clear();
    bool needed = false;
    for (int t = 1; t < (int) params.size(); t++)
      needed |= params[t].law == GEPDEM_LAW_VOID_GROWTH && params[t].dilatation_sensitivity != 0.0;
    if (!needed) return dilatation;
    const int n = atom->nlocal + atom->nghost;
    fits.assign(n, GepdemStrainFit{});
    double **x = atom->x;
    for (int i = 0; i < atom->nlocal; i++) {
      for (int m = 0; m < atom->num_bond[i]; m++) {
        if (atom->bond_type[i][m] <= 0) continue;
        const double *h = &history[i][HISTORY_COLUMNS * m];
        const double *r0 = &rest[i][REST_COLUMNS * m];
        if ((int) h[3] >= GEPDEM_BROKEN_TENSION || r0[0] == 0.0) continue;
        int j = atom->map(atom->bond_atom[i][m]);
        if (j < 0) continue;
        j = domain->closest_image(i, j);
        const double dx = x[j][0] - x[i][0], dy = x[j][1] - x[i][1];
        gepdem_strain_fit_add(&fits[i], dx, dy, r0[1], r0[2]);
        gepdem_strain_fit_add(&fits[j], dx, dy, r0[1], r0[2]);
      }
    }
    dilatation.resize(n);
    for (int a = 0; a < n; a++) dilatation[a] = gepdem_strain_fit_dilatation(&fits[a]);
    return dilatation;
  }

  void allocate()
  {
    allocated = 1;
    int n = atom->nbondtypes;
    params.assign(n + 1, GepdemSoftBondParams{});
    memory->create(setflag, n + 1, "bond:setflag");
    for (int k = 1; k <= n; k++) setflag[k] = 0;
  }
};

// fix ID group gepdem/damping alpha
// Cundall local damping on the group's forces and torques, then the torque
// divided by the per-atom rotational-inertia factor d_gepdem_inertia_scale.
class FixGepdemDamping : public Fix {
 public:
  FixGepdemDamping(LAMMPS *lmp, int narg, char **arg) : Fix(lmp, narg, arg)
  {
    if (narg != 4) error->all(FLERR, std::string("fix gepdem/damping expects one argument: the local damping coefficient"));
    alpha = std::atof(arg[3]);
  }
  int setmask() override { return FixConst::POST_FORCE; }
  void setup(int vflag) override { post_force(vflag); }
  void post_force(int) override
  {
    double *scale = custom_vector(atom, error, INERTIA);
    double **f = atom->f, **v = atom->v, **torque = atom->torque, **omega = atom->omega;
    for (int i = 0; i < atom->nlocal; i++) {
      if (!(atom->mask[i] & groupbit)) continue;
      for (int d = 0; d < 2; d++) f[i][d] -= alpha * std::fabs(f[i][d]) * sign0(v[i][d]);
      torque[i][2] -= alpha * std::fabs(torque[i][2]) * sign0(omega[i][2]);
      torque[i][2] /= scale[i];
    }
  }

 private:
  double alpha;
};

// The group's velocity and the protocol's speed-up (gepdem's `SpeedUp`):
// during step n it moves at factor(n) times (vx, vy), 1 up to step `from`,
// rising linearly to `factor` at step `to`. Parsed from five arguments.
struct CarriedVelocity {
  double vx = 0.0, vy = 0.0, factor = 1.0;
  bigint from = 0, to = 0;
  CarriedVelocity() = default;
  explicit CarriedVelocity(char **arg)
      : vx(std::atof(arg[0])), vy(std::atof(arg[1])), factor(std::atof(arg[4])),
        from(std::atoll(arg[2])), to(std::atoll(arg[3]))
  {
  }
  double at(bigint step) const
  {
    if (step <= from) return 1.0;
    if (step >= to) return factor;
    bigint ramp = to - from > 1 ? to - from : 1;
    return 1.0 + (factor - 1.0) * (double) (step - from) / (double) ramp;
  }
  // x moves by v·Δt at this step's speed, with v set to it.
  void carry(Atom *atom, int groupbit, double dt, bigint step) const
  {
    double f = at(step), **x = atom->x, **v = atom->v;
    for (int i = 0; i < atom->nlocal; i++)
      if (atom->mask[i] & groupbit) {
        v[i][0] = vx * f;
        v[i][1] = vy * f;
        for (int d = 0; d < 2; d++) x[i][d] += v[i][d] * dt;
      }
  }
};

// fix ID group gepdem/carry vx vy from to factor
// A prescribed group carried at its velocity (times the speed-up), its spin
// left as set and its force left alone, since that is the load the test reads.
// `fix move linear` would place it at x0 + v·t, which no speed-up can follow.
class FixGepdemCarry : public Fix {
 public:
  FixGepdemCarry(LAMMPS *lmp, int narg, char **arg) : Fix(lmp, narg, arg)
  {
    if (narg != 8)
      error->all(FLERR, std::string("fix gepdem/carry expects five arguments: vx vy from_step to_step factor"));
    velocity = CarriedVelocity(&arg[3]);
    time_integrate = 1;
  }
  int setmask() override { return FixConst::INITIAL_INTEGRATE; }
  void initial_integrate(int) override { velocity.carry(atom, groupbit, update->dt, update->ntimestep); }

 private:
  CarriedVelocity velocity;
};

// fix ID group gepdem/pin alpha vx vy from to factor
// A pin that is carried like gepdem/carry but turns freely, passing no
// moment (native_dem's `turns_freely`): x moves by v·Δt, and the spin follows
// the locally damped torque over the scaled inertia. `fix move` would hold the
// spin at its initial rate, so the pin would pass a moment once the arm turns
// faster, as a DCB arm does when the crack-tip zone softens. The force is left
// alone, since it is the load the test reads.
class FixGepdemPin : public Fix {
 public:
  FixGepdemPin(LAMMPS *lmp, int narg, char **arg) : Fix(lmp, narg, arg)
  {
    if (narg != 9)
      error->all(FLERR, std::string("fix gepdem/pin expects six arguments: the local damping coefficient, "
                                    "then vx vy from_step to_step factor"));
    alpha = std::atof(arg[3]);
    velocity = CarriedVelocity(&arg[4]);
    time_integrate = 1;
  }
  int setmask() override { return FixConst::INITIAL_INTEGRATE | FixConst::POST_FORCE | FixConst::FINAL_INTEGRATE; }
  void init() override
  {
    if (!atom->radius_flag || !atom->omega_flag || !atom->rmass_flag)
      error->all(FLERR, std::string("fix gepdem/pin needs atom_style sphere (radius, omega, per-atom mass)"));
  }
  void setup(int vflag) override { post_force(vflag); }
  void initial_integrate(int) override
  {
    kick();
    velocity.carry(atom, groupbit, update->dt, update->ntimestep);
  }
  // The damped torque is taken here, at the spin the forces were computed
  // with, and used for this step's second half-kick and the next step's first.
  void post_force(int) override
  {
    double **torque = atom->torque, **omega = atom->omega;
    drive.assign(atom->nlocal, 0.0);
    for (int i = 0; i < atom->nlocal; i++)
      if (atom->mask[i] & groupbit) drive[i] = torque[i][2] - alpha * std::fabs(torque[i][2]) * sign0(omega[i][2]);
  }
  void final_integrate() override { kick(); }

 private:
  double alpha;
  CarriedVelocity velocity;
  std::vector<double> drive;

  void kick()
  {
    double *scale = custom_vector(atom, error, INERTIA);
    double **omega = atom->omega, *radius = atom->radius, *rmass = atom->rmass;
    for (int i = 0; i < atom->nlocal && i < (int) drive.size(); i++)
      if (atom->mask[i] & groupbit) {
        double inertia = 0.5 * rmass[i] * radius[i] * radius[i] * scale[i];
        omega[i][2] += drive[i] * (0.5 * update->dt / inertia);
      }
  }
};

// pair_style gepdem/contact cutoff_m emod_pa kratio rmul friction ; pair_coeff * *
// The linear frictional contact of native_dem for pairs that were never
// bonded (special_bonds lj 0 keeps bonded pairs out of its neighbour list;
// a bond that breaks hands its pair to the bond style's contact). Serial:
// the history lives at the lower-tag atom, which must be local.
class PairGepdemContact : public Pair {
 public:
  explicit PairGepdemContact(LAMMPS *lmp) : Pair(lmp) { writedata = 0; }
  ~PairGepdemContact() override
  {
    if (allocated) {
      memory->destroy(setflag);
      memory->destroy(cutsq);
    }
  }

  void settings(int narg, char **arg) override
  {
    if (narg != 5) error->all(FLERR, std::string("pair_style gepdem/contact expects: cutoff_m emod_pa kratio rmul friction"));
    cutoff = std::atof(arg[0]);
    params = contact_stiffness(&arg[1]);
    friction = std::atof(arg[4]);
  }

  void coeff(int, char **) override
  {
    if (!allocated) allocate();
    for (int i = 1; i <= atom->ntypes; i++)
      for (int j = i; j <= atom->ntypes; j++) setflag[i][j] = 1;
  }

  double init_one(int, int) override { return cutoff; }

  void compute(int eflag, int vflag) override
  {
    ev_init(eflag, vflag);
    int columns = 0;
    double **history = custom_array(atom, error, CONTACTS, CONTACT_COLUMNS, &columns);
    slots = columns / CONTACT_COLUMNS;
    double **x = atom->x, **v = atom->v, **f = atom->f, **omega = atom->omega, **torque = atom->torque;
    double *radius = atom->radius;
    tagint *tag = atom->tag;
    const double now = (double) update->ntimestep;
    const double step_dt = update->setupflag ? 0.0 : update->dt;
    // Slots not updated on the last step belong to pairs now computed elsewhere, or gone.
    for (int a = 0; a < atom->nlocal; a++) {
      double *row = history[a];
      for (int s = 0; s < slots && row[CONTACT_COLUMNS * s] != 0.0;) {
        if (row[CONTACT_COLUMNS * s + 2] < now - 1.0)
          release(row, &row[CONTACT_COLUMNS * s]);
        else
          s++;
      }
    }
    if (neighbor->ncalls != thinned_at_build || reach_first.size() != (size_t) list->inum + 1) keep_pairs_in_reach();
    for (int ii = 0; ii < list->inum; ii++) {
      int a = list->ilist[ii];
      for (int k = reach_first[ii]; k < reach_first[ii + 1]; k++) {
        int b = in_reach[k];
        // The native solver orders every pair by index, i before j: do the same by tag.
        int i = tag[a] < tag[b] ? a : b, j = tag[a] < tag[b] ? b : a;
        double dx = x[j][0] - x[i][0], dy = x[j][1] - x[i][1];
        const double rsq = dx * dx + dy * dy, reach = radius[i] + radius[j];
        // Most listed pairs are apart, beyond any rounding of the distance: they
        // need no square root unless a contact of theirs has just ended.
        const bool apart = rsq > reach * reach * (1.0 + 1e-9);
        double *slot = apart ? find_slot(history, a, b, now, false) : nullptr;
        if (apart && !slot) continue;
        double distance = std::sqrt(rsq);
        double overlap = reach - distance;
        if (!apart) slot = find_slot(history, a, b, now, overlap > 0.0);
        if (!slot) continue;
        GepdemLinearContact &c = reach_law[k];
        if (c.normal_stiffness == 0.0) c = contact_between(params, friction, radius[i], radius[j]);
        double nx = dx / distance, ny = dy / distance, tx = -ny, ty = nx;
        double lever_i = c.lever_i * distance, lever_j = distance - lever_i;
        double slip = (v[j][0] - v[i][0]) * tx + (v[j][1] - v[i][1]) * ty - (omega[i][2] * lever_i + omega[j][2] * lever_j);
        GepdemContactResponse r;
        gepdem_linear_contact_update(&c, overlap, &slot[1], slip * step_dt, &r);
        slot[2] = now;
        if (overlap <= 0.0) release(history[a], slot);    // the contact has ended
        double fjx = nx * r.normal_force + tx * r.shear_force, fjy = ny * r.normal_force + ty * r.shear_force;
        f[j][0] += fjx;
        f[j][1] += fjy;
        f[i][0] -= fjx;
        f[i][1] -= fjy;
        torque[i][2] += -lever_i * r.shear_force;
        torque[j][2] += -lever_j * r.shear_force;
        if (eflag) eng_vdwl += r.stored_energy;
      }
    }
  }

 private:
  double cutoff = 0.0, friction = 0.0;
  int slots = 0;
  GepdemSoftBondParams params{};
  // The list's pairs whose discs can touch before the next rebuild, per
  // list->ilist entry (in_reach[reach_first[ii] .. reach_first[ii + 1]]),
  // and each one's contact law, built when it first touches (a stiffness
  // of 0: not yet).
  std::vector<int> reach_first, in_reach;
  std::vector<GepdemLinearContact> reach_law;
  bigint thinned_at_build = -1;    // neighbor->ncalls when they were picked

  // The list's one cutoff is the largest discs' reach, so around a small disc
  // it holds mostly pairs that cannot touch. LAMMPS's granular styles ask for
  // a list by radius (a size request), which the installed headers cannot
  // express (no neigh_request.h), so the list is thinned here at each rebuild:
  // a pair farther apart than its radii and the skin stays apart until the
  // next one, since no atom moves half a skin without a rebuild. That holds
  // only from the rebuild's positions, so a setup pass without a rebuild
  // (`run N pre no`) keeps the pairs picked then. A neighbour list holds the
  // image within reach, as for LAMMPS's own pair styles.
  void keep_pairs_in_reach()
  {
    thinned_at_build = neighbor->ncalls;
    double **x = atom->x;
    double *radius = atom->radius;
    const double skin = neighbor->skin;
    reach_first.assign(1, 0);
    in_reach.clear();
    for (int ii = 0; ii < list->inum; ii++) {
      int a = list->ilist[ii];
      for (int jj = 0; jj < list->numneigh[a]; jj++) {
        int b = list->firstneigh[a][jj] & NEIGHMASK;
        const double dx = x[b][0] - x[a][0], dy = x[b][1] - x[a][1], reach = radius[a] + radius[b] + skin;
        if (dx * dx + dy * dy <= reach * reach * (1.0 + 1e-9)) in_reach.push_back(b);
      }
      reach_first.push_back((int) in_reach.size());
    }
    reach_law.assign(in_reach.size(), GepdemLinearContact{});
  }

  int used_slots(const double *row) const
  {
    int n = 0;
    while (n < slots && row[CONTACT_COLUMNS * n] != 0.0) n++;
    return n;
  }

  // Frees `slot` of `row`, moving the row's last used slot into its place.
  void release(double *row, double *slot)
  {
    double *last = &row[CONTACT_COLUMNS * (used_slots(row) - 1)];
    if (last != slot)
      for (int c = 0; c < CONTACT_COLUMNS; c++) slot[c] = last[c];
    last[0] = 0.0;
  }

  double *slot_of(double *row, tagint partner, double fresh_from)
  {
    for (int s = 0; s < slots && row[CONTACT_COLUMNS * s] != 0.0; s++) {
      double *slot = &row[CONTACT_COLUMNS * s];
      if (slot[0] == (double) partner && slot[2] >= fresh_from) return slot;
    }
    return nullptr;
  }

  // The history slot of pair (a, b) at a, the atom this rank owns. If a has
  // none, b's (possibly a ghost copy, current as of the last exchange) is
  // taken over. A new slot is opened only for a touching pair.
  double *find_slot(double **history, int a, int b, double now, bool touching)
  {
    tagint *tag = atom->tag;
    if (double *own = slot_of(history[a], tag[b], now - 1.0)) return own;
    double *inherited = slot_of(history[b], tag[a], now - 1.0);
    if (!touching && !inherited) return nullptr;
    int used = used_slots(history[a]);
    if (used == slots)
      error->one(FLERR, "gepdem/contact: particle " + std::to_string(tag[a]) + " has more than " + std::to_string(slots) +
                            " unbonded contacts, the width of d2_gepdem_contact_history over 3; widen it in the input script");
    double *free_slot = &history[a][CONTACT_COLUMNS * used];
    free_slot[0] = (double) tag[b];
    free_slot[1] = inherited ? inherited[1] : 0.0;
    free_slot[2] = now;
    if (inherited) release(history[b], inherited);
    return free_slot;
  }

  void allocate()
  {
    allocated = 1;
    int n = atom->ntypes;
    memory->create(setflag, n + 1, n + 1, "pair:setflag");
    memory->create(cutsq, n + 1, n + 1, "pair:cutsq");
    for (int i = 1; i <= n; i++)
      for (int j = i; j <= n; j++) setflag[i][j] = 0;
  }
};

Bond *create_soft_bond(LAMMPS *lmp) { return new BondGepdemSoft(lmp); }
Pair *create_contact(LAMMPS *lmp) { return new PairGepdemContact(lmp); }
Fix *create_damping(LAMMPS *lmp, int narg, char **arg) { return new FixGepdemDamping(lmp, narg, arg); }
Fix *create_pin(LAMMPS *lmp, int narg, char **arg) { return new FixGepdemPin(lmp, narg, arg); }
Fix *create_carry(LAMMPS *lmp, int narg, char **arg) { return new FixGepdemCarry(lmp, narg, arg); }

}    // namespace

extern "C" void gepdem_register_styles(void *handle)
{
  auto *lmp = static_cast<LAMMPS *>(handle);
  (*lmp->force->bond_map)["gepdem/soft"] = &create_soft_bond;
  (*lmp->modify->fix_map)["gepdem/damping"] = &create_damping;
  (*lmp->modify->fix_map)["gepdem/pin"] = &create_pin;
  (*lmp->modify->fix_map)["gepdem/carry"] = &create_carry;
  (*lmp->force->pair_map)["gepdem/contact"] = &create_contact;
}

// MPI helpers for the worker: rank and size of LAMMPS's world, a broadcast of
// rank 0's decision, and every bond slot's state and edge stress on every rank.
extern "C" void gepdem_world(void *handle, int *rank, int *size)
{
  auto *lmp = static_cast<LAMMPS *>(handle);
  *rank = lmp->comm->me;
  *size = lmp->comm->nprocs;
}

extern "C" int gepdem_broadcast_int(void *handle, int value)
{
  auto *lmp = static_cast<LAMMPS *>(handle);
  MPI_Bcast(&value, 1, MPI_INT, 0, lmp->world);
  return value;
}

// out_state/out_stress: natoms × per_atom, indexed by (tag − 1)·per_atom + slot.
extern "C" void gepdem_gather_bond_columns(void *handle, int natoms, int per_atom, double *out_state, double *out_stress)
{
  auto *lmp = static_cast<LAMMPS *>(handle);
  Atom *atom = lmp->atom;
  int flag = 0, cols = 0;
  int index = atom->find_custom(HISTORY, flag, cols);
  std::vector<double> state((size_t) natoms * per_atom, 0.0), stress((size_t) natoms * per_atom, 0.0);
  if (index >= 0 && cols >= HISTORY_COLUMNS * per_atom) {
    double **history = atom->darray[index];
    for (int i = 0; i < atom->nlocal; i++) {
      size_t base = (size_t) (atom->tag[i] - 1) * per_atom;
      for (int m = 0; m < atom->num_bond[i] && m < per_atom; m++) {
        state[base + m] = history[i][HISTORY_COLUMNS * m + 3];
        stress[base + m] = history[i][HISTORY_COLUMNS * m + 4];
      }
    }
  }
  MPI_Allreduce(state.data(), out_state, natoms * per_atom, MPI_DOUBLE, MPI_SUM, lmp->world);
  MPI_Allreduce(stress.data(), out_stress, natoms * per_atom, MPI_DOUBLE, MPI_SUM, lmp->world);
}
