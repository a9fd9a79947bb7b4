// The C++ side of gepdem's LIGGGHTS worker (Debian's LIGGGHTS 3.8.0).
//
// LIGGGHTS has no bonded granular model and no runtime bond_map, and its C API
// has no setter for fix external's callback. So:
//  * soft bonds are computed by the worker in Rust (native_dem's law) from a
//    `fix external pf/callback`, whose callback is set here through the C++
//    FixExternal::set_callback; the trampoline hands Rust the atom arrays;
//  * `pair_style gran` (re-registered in force->pair_map) is LIGGGHTS's own
//    granular pair style with the scene's bonded pairs taken out of its
//    neighbour list: never-bonded pairs touch through LIGGGHTS's contact model.
//
// Serial only: bonded pairs are looked up by tag among local atoms.

#define OMPI_SKIP_MPICXX 1

#include "atom.h"
#include "comm.h"
#include "error.h"
#include "fix.h"
#include "fix_external.h"
#include "force.h"
#include "lammps.h"
#include "modify.h"
#include "neigh_list.h"
#include "neighbor.h"
#include "pair_gran.h"
#include "update.h"

#include <cstdint>
#include <cstring>
#include <unordered_set>

// Debian's pair_gran_proxy.h cannot be included: through utils.h it needs
// style_*.h files generated at LIGGGHTS's build and not shipped. This is the
// class as that header declares it (same base, members and virtuals, so the
// same layout); libliggghts exports its methods and typeinfo.
namespace LIGGGHTS {
namespace PairStyles {
class IGranularPairStyle;
}
}    // namespace LIGGGHTS
namespace LAMMPS_NS {
class PairGranProxy : public PairGran {
  LIGGGHTS::PairStyles::IGranularPairStyle *impl;

 public:
  PairGranProxy(LAMMPS *lmp);
  virtual ~PairGranProxy();
  virtual void settings(int nargs, char **args);
  virtual void init_granular();
  virtual void write_restart_settings(FILE *fp);
  virtual void read_restart_settings(FILE *fp, const int major, const int minor);
  virtual void compute_force(int eflag, int vflag, int addflag);
  virtual int get_history_offset(const std::string hname);
  virtual double stressStrainExponent();
  virtual bool contact_match(const std::string mtype, const std::string model);
  virtual int64_t hashcode();
};
}    // namespace LAMMPS_NS

using namespace LAMMPS_NS;

extern "C" {
// What the Rust callback sees of the atoms, once per force evaluation.
struct GepdemAtoms {
  int nlocal;
  const int *tag;
  double **x, **v, **f, **omega, **torque;
  const double *radius, *rmass;
  int setup;           // 1 while LIGGGHTS sets up a run (forces recomputed, no time passes)
  int64_t step;        // the step being completed
};
typedef void (*GepdemPostForce)(void *ctx, const GepdemAtoms *atoms);
}

namespace {

// Every scene bond (intact or broken) as an unordered pair of atom tags.
std::unordered_set<uint64_t> bonded_pairs;

uint64_t pair_key(int a, int b)
{
  uint32_t lo = (uint32_t) (a < b ? a : b), hi = (uint32_t) (a < b ? b : a);
  return ((uint64_t) lo << 32) | hi;
}

// `pair_style gran ARGS` in the worker: LIGGGHTS's own granular pair style
// (its class, contact models and history), except that the scene's bonded
// pairs are removed from its neighbour list before it computes. It replaces
// the creator of `gran` itself, not a new name, because LIGGGHTS's contact
// history fix finds its pair by the exact style name "gran". LIGGGHTS's granular lists ignore special_bonds, and a bonded pair
// must feel only its bond (or, once broken, the native contact law the worker
// applies to it), as on the native engine. Modify's fix_map is private in
// LIGGGHTS 3.8, Force's pair_map is not: hence a pair style, not a fix.
class PairGepdemGran : public PairGranProxy {
 public:
  explicit PairGepdemGran(LAMMPS *lmp) : PairGranProxy(lmp) {}
  void init_granular()
  {
    if (comm->nprocs != 1) error->all(FLERR, "pair_style gran in gepdem's LIGGGHTS worker is serial-only");
    PairGranProxy::init_granular();
  }
  void compute_force(int eflag, int vflag, int addflag)
  {
    // The list changes only when rebuilt; setup may follow a rebuild, and
    // filtering an already filtered list changes nothing.
    if (neighbor->ago == 0 || update->setupflag) filter();
    PairGranProxy::compute_force(eflag, vflag, addflag);
  }

 private:
  // Compacts each atom's neighbours, and in step the contact history LIGGGHTS
  // keeps beside them (a touch flag and dnum doubles per neighbour).
  void filter()
  {
    if (!list || bonded_pairs.empty()) return;
    const int nd = dnum();
    int **touch = listgranhistory ? listgranhistory->firstneigh : NULL;
    double **shear = listgranhistory ? listgranhistory->firstdouble : NULL;
    int *tag = atom->tag;
    for (int ii = 0; ii < list->inum; ii++) {
      int i = list->ilist[ii];
      int *jlist = list->firstneigh[i];
      int kept = 0;
      for (int jj = 0; jj < list->numneigh[i]; jj++) {
        int j = jlist[jj] & NEIGHMASK;
        if (bonded_pairs.count(pair_key(tag[i], tag[j]))) continue;
        if (kept != jj) {
          jlist[kept] = jlist[jj];
          if (touch && touch[i]) touch[i][kept] = touch[i][jj];
          if (shear && shear[i] && nd > 0)
            std::memmove(&shear[i][nd * kept], &shear[i][nd * jj], sizeof(double) * nd);
        }
        kept++;
      }
      list->numneigh[i] = kept;
    }
  }
};

Pair *create_gran(LAMMPS *lmp) { return new PairGepdemGran(lmp); }

struct Callback {
  LAMMPS *lmp;
  GepdemPostForce fn;
  void *ctx;
};
Callback callback;

// fix external's callback: its own force array is zeroed (the worker writes
// f and torque directly, because local damping must see the total force), and
// Rust gets the arrays it needs.
void trampoline(void *ptr, bigint step, int nlocal, int *tag, double **x, double **fexternal)
{
  Callback *cb = static_cast<Callback *>(ptr);
  Atom *atom = cb->lmp->atom;
  for (int i = 0; i < nlocal; i++) fexternal[i][0] = fexternal[i][1] = fexternal[i][2] = 0.0;
  GepdemAtoms atoms;
  atoms.nlocal = nlocal;
  atoms.tag = tag;
  atoms.x = x;
  atoms.v = atom->v;
  atoms.f = atom->f;
  atoms.omega = atom->omega;
  atoms.torque = atom->torque;
  atoms.radius = atom->radius;
  atoms.rmass = atom->rmass;
  atoms.setup = cb->lmp->update->setupflag;
  atoms.step = step;
  cb->fn(cb->ctx, &atoms);
}

}    // namespace

extern "C" void gepdem_liggghts_register(void *handle)
{
  LAMMPS *lmp = static_cast<LAMMPS *>(handle);
  (*lmp->force->pair_map)["gran"] = &create_gran;
}

// pairs: 2·n atom tags.
extern "C" void gepdem_liggghts_set_bonded(const int *pairs, int n)
{
  bonded_pairs.clear();
  for (int k = 0; k < n; k++) bonded_pairs.insert(pair_key(pairs[2 * k], pairs[2 * k + 1]));
}

// 0: attached; 1: no fix with that ID; 2: the fix is not fix external.
extern "C" int gepdem_liggghts_attach(void *handle, const char *fix_id, GepdemPostForce fn, void *ctx)
{
  LAMMPS *lmp = static_cast<LAMMPS *>(handle);
  int ifix = lmp->modify->find_fix(fix_id);
  if (ifix < 0) return 1;
  FixExternal *fix = dynamic_cast<FixExternal *>(lmp->modify->fix[ifix]);
  if (!fix) return 2;
  callback.lmp = lmp;
  callback.fn = fn;
  callback.ctx = ctx;
  fix->set_callback(&trampoline, &callback);
  return 0;
}

extern "C" int gepdem_liggghts_ranks(void *handle) { return static_cast<LAMMPS *>(handle)->comm->nprocs; }
